//! `[world]`: what the world is. `backend = "sim"` (the default) integrates the agents;
//! `backend = "ros2"` reads real robots' poses from ROS 2 and sends them their commands as
//! `geometry_msgs/msg/Twist` (over rmw_zenoh; docs/ros2.md), on the realtime clock only.

use std::time::Duration;

use serde::Deserialize;

use super::{invalid, ClockMode, ConfigError};

/// What the world is backed by.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Backend {
    /// The world integrates the agents itself (`q += dt u`).
    #[default]
    Sim,
    /// Real robots over ROS 2.
    Ros2(Ros2),
}

/// The message a robot's pose comes in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseType {
    /// `geometry_msgs/msg/PoseStamped` (a motion-capture system's, say).
    #[default]
    PoseStamped,
    /// `nav_msgs/msg/Odometry` (a robot's own odometry).
    Odometry,
}

/// `[world]` with `backend = "ros2"`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros2 {
    /// ROS domain id (the first key segment and liveliness field).
    pub domain_id: u32,
    /// The Zenoh router of the ROS 2 network (rmw_zenohd's default `tcp/localhost:7447`).
    pub connect: Vec<String>,
    /// The world's ROS 2 node name.
    pub node: String,
    /// Each robot's name, agent by agent.
    pub robots: Vec<String>,
    /// Each robot's pose topic (`pose_topic` with `{robot}` filled in).
    pub pose_topics: Vec<String>,
    /// Each robot's command topic (`cmd_vel_topic` with `{robot}` filled in).
    pub cmd_vel_topics: Vec<String>,
    /// What the poses are.
    pub pose_type: PoseType,
    /// A pose older than this (since it arrived) stops its robot.
    pub pose_timeout: Duration,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawWorld {
    #[serde(default)]
    backend: BackendName,
    domain_id: Option<u32>,
    connect: Option<Vec<String>>,
    node: Option<String>,
    robots: Option<Vec<String>>,
    pose_topic: Option<String>,
    cmd_vel_topic: Option<String>,
    pose_type: Option<PoseType>,
    pose_timeout_ms: Option<u64>,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum BackendName {
    #[default]
    Sim,
    Ros2,
}

/// `[world]` for a run of `n` agents on the `mode` clock.
pub(super) fn validate_world(
    w: RawWorld,
    n: usize,
    mode: ClockMode,
) -> Result<Backend, ConfigError> {
    if w.backend == BackendName::Sim {
        return refuse_ros2_keys(&w).map(|()| Backend::Sim);
    }
    if mode != ClockMode::Realtime {
        return Err(invalid(
            "world.backend",
            "\"ros2\" runs on the wall clock: set `[clock] mode = \"realtime\"` (real robots cannot wait in lockstep)",
        ));
    }
    let robots = w
        .robots
        .unwrap_or_else(|| (0..n).map(|k| format!("robot{k}")).collect());
    if robots.len() != n {
        return Err(invalid(
            "world.robots",
            format!(
                "{} names for {n} agents: give one robot per agent, in agent order",
                robots.len()
            ),
        ));
    }
    if let Some(bad) = robots.iter().find(|r| !ros_token(r)) {
        return Err(invalid(
            "world.robots",
            format!(
                "`{bad}` is not a ROS 2 name: letters, digits and `_`, not starting with a digit"
            ),
        ));
    }
    let node = w.node.unwrap_or_else(|| "enclose_world".into());
    if !ros_token(&node) {
        return Err(invalid(
            "world.node",
            format!("`{node}` is not a ROS 2 node name: letters, digits and `_`, not starting with a digit"),
        ));
    }
    let pose_topics = topics("world.pose_topic", w.pose_topic, "/{robot}/pose", &robots)?;
    let cmd_vel_topics = topics(
        "world.cmd_vel_topic",
        w.cmd_vel_topic,
        "/{robot}/cmd_vel",
        &robots,
    )?;
    let pose_timeout_ms = w.pose_timeout_ms.unwrap_or(100);
    if pose_timeout_ms == 0 {
        return Err(invalid("world.pose_timeout_ms", "must be at least 1"));
    }
    let connect = w
        .connect
        .unwrap_or_else(|| vec!["tcp/localhost:7447".into()]);
    if connect.is_empty() {
        return Err(invalid(
            "world.connect",
            "name the ROS 2 network's Zenoh router, e.g. [\"tcp/localhost:7447\"]",
        ));
    }
    Ok(Backend::Ros2(Ros2 {
        domain_id: w.domain_id.unwrap_or(0),
        connect,
        node,
        robots,
        pose_topics,
        cmd_vel_topics,
        pose_type: w.pose_type.unwrap_or_default(),
        pose_timeout: Duration::from_millis(pose_timeout_ms),
    }))
}

/// A simulated world with keys only a ROS 2 one reads: refused, naming the first.
fn refuse_ros2_keys(w: &RawWorld) -> Result<(), ConfigError> {
    let given = [
        ("domain_id", w.domain_id.is_some()),
        ("connect", w.connect.is_some()),
        ("node", w.node.is_some()),
        ("robots", w.robots.is_some()),
        ("pose_topic", w.pose_topic.is_some()),
        ("cmd_vel_topic", w.cmd_vel_topic.is_some()),
        ("pose_type", w.pose_type.is_some()),
        ("pose_timeout_ms", w.pose_timeout_ms.is_some()),
    ];
    match given.iter().find(|(_, set)| *set) {
        Some((key, _)) => Err(invalid(
            &format!("world.{key}"),
            "only a `backend = \"ros2\"` world reads it: set the backend or remove the key",
        )),
        None => Ok(()),
    }
}

/// Each robot's topic from `template` (or `default`), `{robot}` replaced by its name; the
/// topics must be ROS 2 names and differ from robot to robot.
fn topics(
    key: &str,
    template: Option<String>,
    default: &str,
    robots: &[String],
) -> Result<Vec<String>, ConfigError> {
    let template = template.unwrap_or_else(|| default.into());
    let topics: Vec<String> = robots
        .iter()
        .map(|r| template.replace("{robot}", r))
        .collect();
    if let Some(bad) = topics.iter().find(|t| !ros_topic(t)) {
        return Err(invalid(
            key,
            format!("`{bad}` is not an absolute ROS 2 topic name like `/robot0/pose`"),
        ));
    }
    if robots.len() > 1 && !template.contains("{robot}") {
        return Err(invalid(
            key,
            format!("`{template}` is the same topic for every robot: put `{{robot}}` in it"),
        ));
    }
    Ok(topics)
}

/// A ROS 2 name token: `[A-Za-z_][A-Za-z0-9_]*`.
fn ros_token(s: &str) -> bool {
    let mut bytes = s.bytes();
    bytes
        .next()
        .is_some_and(|b| b.is_ascii_alphabetic() || b == b'_')
        && bytes.all(|b| b.is_ascii_alphanumeric() || b == b'_')
}

/// An absolute ROS 2 topic name: `/`-separated tokens.
fn ros_topic(s: &str) -> bool {
    s.strip_prefix('/')
        .is_some_and(|rest| rest.split('/').all(ros_token))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(text: &str) -> RawWorld {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn a_ros2_world_defaults_every_robot_topic_from_its_name() {
        let Backend::Ros2(r) =
            validate_world(raw("backend = \"ros2\""), 2, ClockMode::Realtime).unwrap()
        else {
            panic!("not ros2")
        };
        assert_eq!(r.robots, ["robot0", "robot1"]);
        assert_eq!(r.pose_topics, ["/robot0/pose", "/robot1/pose"]);
        assert_eq!(r.cmd_vel_topics, ["/robot0/cmd_vel", "/robot1/cmd_vel"]);
        assert_eq!(r.pose_timeout, Duration::from_millis(100));
        assert_eq!(r.connect, ["tcp/localhost:7447"]);
    }

    #[test]
    fn lockstep_is_refused_by_name() {
        let e = validate_world(raw("backend = \"ros2\""), 2, ClockMode::Lockstep).unwrap_err();
        assert!(e.to_string().contains("world.backend"), "{e}");
        assert!(e.to_string().contains("realtime"), "{e}");
    }

    #[test]
    fn bad_names_and_topics_name_their_key() {
        for (text, key) in [
            ("backend = \"ros2\"\nrobots = [\"a\"]", "world.robots"),
            (
                "backend = \"ros2\"\nrobots = [\"a\", \"9b\"]",
                "world.robots",
            ),
            (
                "backend = \"ros2\"\npose_topic = \"/all/pose\"",
                "world.pose_topic",
            ),
            (
                "backend = \"ros2\"\ncmd_vel_topic = \"{robot}/cmd\"",
                "world.cmd_vel_topic",
            ),
            (
                "backend = \"ros2\"\npose_timeout_ms = 0",
                "world.pose_timeout_ms",
            ),
            ("backend = \"ros2\"\nnode = \"a-b\"", "world.node"),
            ("pose_topic = \"/{robot}/pose\"", "world.pose_topic"),
        ] {
            let e = validate_world(raw(text), 2, ClockMode::Realtime).unwrap_err();
            assert!(e.to_string().contains(key), "{text}: {e}");
        }
    }
}
