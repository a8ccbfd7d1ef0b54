//! The fleet: one Zenoh session on the ROS 2 network, as one ROS 2 node with a pose
//! subscription and a `cmd_vel` publisher per robot, each with its liveliness token, so
//! that `ros2 node list` and `ros2 topic list -t` show the world like any other node.
//! Poses are kept, newest first, by Zenoh's callbacks; Twists go out on the caller's
//! thread. Dropping the fleet stops every robot (a zero Twist each) before it leaves, and
//! a [`Stopper`] does it from a signal handler.

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Instant, SystemTime};

use enclose_core::config::{PoseType, Ros2};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::{Session, Wait};

use crate::attachment::{Attachment, GID_BYTES};
use crate::cdr;
use crate::graph::{self, Kind, MessageType, Node};
use crate::msg::{Odometry, PoseStamped, Twist};

/// A robot's pose in the plane, as it last arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarPose {
    pub x: f64,
    pub y: f64,
    /// Heading, rad (the yaw of its orientation).
    pub yaw: f64,
    /// When it arrived here.
    pub at: Instant,
}

/// What can go wrong with the ROS 2 side.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("opening the ROS 2 session to {endpoints:?}: {message} (is the Zenoh router of the ROS 2 network, e.g. `ros2 run rmw_zenoh_cpp rmw_zenohd`, up there? `[world] connect` names it)")]
    Open {
        endpoints: Vec<String>,
        message: String,
    },
    #[error("declaring {what} on the ROS 2 session: {message}")]
    Declare { what: String, message: String },
    #[error("publishing a Twist on {topic}: {message}")]
    Publish { topic: String, message: String },
    #[error("encoding a Twist: {0}")]
    Encode(#[from] cdr::CdrError),
}

/// What the callbacks share with the world's thread.
#[derive(Default)]
struct Poses {
    newest: Mutex<Vec<Option<PlanarPose>>>,
    arrived: Condvar,
    /// Samples on a pose key that were not the pose type.
    rejected: Mutex<u64>,
}

impl Poses {
    fn lock(&self) -> MutexGuard<'_, Vec<Option<PlanarPose>>> {
        lock(&self.newest)
    }
}

/// One `cmd_vel` publisher with what its samples carry.
struct CmdVel {
    topic: String,
    publisher: Publisher<'static>,
    gid: [u8; GID_BYTES],
    sequence: i64,
}

/// The robots of a run, over ROS 2.
pub struct Fleet {
    session: Session,
    poses: Arc<Poses>,
    robots: Vec<String>,
    /// Shared with the [`Stopper`]s.
    cmd_vel: Arc<Mutex<Vec<CmdVel>>>,
    _subscribers: Vec<Subscriber<()>>,
    _tokens: Vec<LivelinessToken>,
}

impl Fleet {
    /// Join the ROS 2 network of `settings` as its node and declare every robot's topics.
    pub fn open(settings: &Ros2) -> Result<Self, Ros2Error> {
        let session = open_session(&settings.connect)?;
        let node = Node {
            domain_id: settings.domain_id,
            zid: session.zid().to_string(),
            id: 0,
            name: settings.node.clone(),
        };
        let n = settings.robots.len();
        let poses = Arc::new(Poses {
            newest: Mutex::new(vec![None; n]),
            ..Default::default()
        });
        let ty = match settings.pose_type {
            PoseType::PoseStamped => graph::POSE_STAMPED,
            PoseType::Odometry => graph::ODOMETRY,
        };
        let mut tokens = vec![token(&session, node.token())?];
        let mut subscribers = Vec::with_capacity(n);
        let mut cmd_vel = Vec::with_capacity(n);
        for k in 0..n {
            let (pose_topic, cmd_topic) = (&settings.pose_topics[k], &settings.cmd_vel_topics[k]);
            subscribers.push(subscribe(&session, settings, k, &ty, &poses)?);
            let sub_id = 1 + 2 * k as u32;
            tokens.push(token(
                &session,
                node.endpoint_token(sub_id, Kind::Subscription, pose_topic, &ty),
            )?);
            let key = graph::topic_key(settings.domain_id, cmd_topic, &graph::TWIST);
            let publisher = session
                .declare_publisher(key)
                .wait()
                .map_err(|e| declare_error(format!("the publisher of {cmd_topic}"), e))?;
            tokens.push(token(
                &session,
                node.endpoint_token(sub_id + 1, Kind::Publisher, cmd_topic, &graph::TWIST),
            )?);
            cmd_vel.push(CmdVel {
                topic: cmd_topic.clone(),
                publisher,
                gid: gid(&session, sub_id + 1),
                sequence: 0,
            });
        }
        tracing::info!(zid = %node.zid, node = %node.name, robots = n, "joined the ROS 2 network");
        Ok(Self {
            session,
            poses,
            robots: settings.robots.clone(),
            cmd_vel: Arc::new(Mutex::new(cmd_vel)),
            _subscribers: subscribers,
            _tokens: tokens,
        })
    }

    /// Each robot's newest pose, if any came.
    pub fn poses(&self) -> Vec<Option<PlanarPose>> {
        self.poses.lock().clone()
    }

    /// Samples on a pose topic that were not its type, so far.
    pub fn rejected(&self) -> u64 {
        *self
            .poses
            .rejected
            .lock()
            .unwrap_or_else(|e| e.into_inner())
    }

    /// Wait until every robot has sent a pose, or `deadline`; the robots still silent then.
    pub fn await_poses(&self, deadline: Instant) -> Vec<String> {
        let mut newest = self.poses.lock();
        loop {
            let missing: Vec<String> = newest
                .iter()
                .zip(&self.robots)
                .filter(|(p, _)| p.is_none())
                .map(|(_, r)| r.clone())
                .collect();
            let now = Instant::now();
            if missing.is_empty() || now >= deadline {
                return missing;
            }
            newest = self
                .poses
                .arrived
                .wait_timeout(newest, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }

    /// Send robot `k` its command.
    pub fn send(&mut self, k: usize, twist: &Twist) -> Result<(), Ros2Error> {
        send(&mut lock(&self.cmd_vel)[k], twist)
    }

    /// Stop every robot: a zero Twist each.
    pub fn stop_all(&mut self) {
        self.stopper().stop_all();
    }

    /// What stops every robot from elsewhere (a signal handler), while the fleet lives.
    pub fn stopper(&self) -> Stopper {
        Stopper {
            cmd_vel: Arc::clone(&self.cmd_vel),
            robots: self.robots.clone(),
            session: self.session.clone(),
        }
    }
}

/// Stops every robot of a [`Fleet`]: a zero Twist each.
#[derive(Clone)]
pub struct Stopper {
    cmd_vel: Arc<Mutex<Vec<CmdVel>>>,
    robots: Vec<String>,
    session: Session,
}

impl Stopper {
    /// A zero Twist to every robot.
    pub fn stop_all(&self) {
        for (c, robot) in lock(&self.cmd_vel).iter_mut().zip(&self.robots) {
            if let Err(e) = send(c, &Twist::default()) {
                tracing::warn!("stopping {robot}: {e}");
            }
        }
    }

    /// A zero Twist to every robot, then the session closed, so that they go out before
    /// the process does.
    pub fn stop_and_close(&self) {
        self.stop_all();
        if let Err(e) = self.session.close().wait() {
            tracing::debug!("closing the ROS 2 session: {e}");
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Put `twist` on `c`'s topic with its attachment.
fn send(c: &mut CmdVel, twist: &Twist) -> Result<(), Ros2Error> {
    let bytes = cdr::encode(twist)?;
    c.sequence += 1;
    let attachment = Attachment {
        sequence_number: c.sequence,
        source_timestamp: unix_nanos(),
        source_gid: c.gid,
    };
    c.publisher
        .put(bytes)
        .attachment(attachment.to_zbytes())
        .wait()
        .map_err(|e| Ros2Error::Publish {
            topic: c.topic.clone(),
            message: e.to_string(),
        })
}

impl Drop for Fleet {
    fn drop(&mut self) {
        self.stop_all();
        if let Err(e) = self.session.close().wait() {
            tracing::debug!("closing the ROS 2 session: {e}");
        }
    }
}

/// A client of the ROS 2 network's router, scouting nothing.
fn open_session(endpoints: &[String]) -> Result<Session, Ros2Error> {
    let failed = |message: String| Ros2Error::Open {
        endpoints: endpoints.to_vec(),
        message,
    };
    let mut config = zenoh::Config::default();
    let list = format!("{endpoints:?}");
    for (key, value) in [
        ("mode", "\"client\""),
        ("connect/endpoints", list.as_str()),
        ("scouting/multicast/enabled", "false"),
    ] {
        config
            .insert_json5(key, value)
            .map_err(|e| failed(format!("{key}: {e}")))?;
    }
    zenoh::open(config)
        .wait()
        .map_err(|e| failed(e.to_string()))
}

/// Robot `k`'s pose subscription: every sample decoded, the newest kept.
fn subscribe(
    session: &Session,
    settings: &Ros2,
    k: usize,
    ty: &MessageType,
    poses: &Arc<Poses>,
) -> Result<Subscriber<()>, Ros2Error> {
    let topic = &settings.pose_topics[k];
    let key = graph::subscription_key(settings.domain_id, topic, ty);
    let pose_type = settings.pose_type;
    let poses = Arc::clone(poses);
    let robot = settings.robots[k].clone();
    session
        .declare_subscriber(key)
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            match planar(&bytes, pose_type) {
                Some(p) => {
                    poses.lock()[k] = Some(p);
                    poses.arrived.notify_all();
                }
                None => {
                    let mut r = lock(&poses.rejected);
                    *r += 1;
                    if r.is_power_of_two() {
                        tracing::warn!(robot, "{} undecodable pose(s) so far", *r);
                    }
                }
            }
        })
        .wait()
        .map_err(|e| declare_error(format!("the subscription of {topic}"), e))
}

/// The planar pose in `bytes`, if they are a `pose_type` with finite numbers.
fn planar(bytes: &[u8], pose_type: PoseType) -> Option<PlanarPose> {
    let pose = match pose_type {
        PoseType::PoseStamped => cdr::decode::<PoseStamped>(bytes).ok()?.pose,
        PoseType::Odometry => cdr::decode::<Odometry>(bytes).ok()?.pose.pose,
    };
    let p = PlanarPose {
        x: pose.position.x,
        y: pose.position.y,
        yaw: pose.orientation.yaw(),
        at: Instant::now(),
    };
    (p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite()).then_some(p)
}

fn token(session: &Session, key: String) -> Result<LivelinessToken, Ros2Error> {
    session
        .liveliness()
        .declare_token(key.clone())
        .wait()
        .map_err(|e| declare_error(format!("the liveliness token {key}"), e))
}

fn declare_error(what: String, e: zenoh::Error) -> Ros2Error {
    Ros2Error::Declare {
        what,
        message: e.to_string(),
    }
}

/// A publisher's GID: its session's id with its entity id in the last bytes.
fn gid(session: &Session, entity: u32) -> [u8; GID_BYTES] {
    let mut g = session.zid().to_le_bytes();
    for (b, e) in g[GID_BYTES - 4..].iter_mut().zip(entity.to_le_bytes()) {
        *b ^= e;
    }
    g
}

fn unix_nanos() -> i64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Pose, PoseWithCovariance, Quaternion};

    #[test]
    fn poses_of_either_type_come_out_planar() {
        let pose = Pose {
            position: crate::msg::Point {
                x: 1.5,
                y: -2.0,
                z: 0.1,
            },
            orientation: Quaternion::from_yaw(0.7),
        };
        let stamped = cdr::encode(&PoseStamped {
            pose,
            ..Default::default()
        })
        .unwrap();
        let odom = cdr::encode(&Odometry {
            child_frame_id: "base_link".into(),
            pose: PoseWithCovariance {
                pose,
                ..Default::default()
            },
            ..Default::default()
        })
        .unwrap();
        for (bytes, ty) in [
            (&stamped, PoseType::PoseStamped),
            (&odom, PoseType::Odometry),
        ] {
            let p = planar(bytes, ty).unwrap();
            assert_eq!((p.x, p.y), (1.5, -2.0));
            assert!((p.yaw - 0.7).abs() < 1e-12);
        }
        assert!(planar(&stamped, PoseType::Odometry).is_none());
        assert!(planar(&stamped[..10], PoseType::PoseStamped).is_none());
    }
}
