//! Real robots over ROS 2 (`[world] backend = "ros2"`, docs/ros2.md), end to end against a
//! client we did not write: `zenoh-ros2-sdk` (rmw_zenoh-compatible, pure Python) plays a
//! fleet of differential-drive robots (tests/python/ros2_fleet.py) that subscribe their
//! `cmd_vel` and publish their poses at 100 Hz, through a Zenoh router standing in for
//! rmw_zenohd. The real world, agents and monitor run configs/unicycle-ros2.toml on them.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Duration;

use enclose_core::config::{Backend, Config, Model};
use enclose_core::contracts::world::WorldSummary;
use enclose_ros2::graph::{POSE_STAMPED, TWIST};
use serde_json::{json, Value};
use wait_timeout::ChildExt;

use crate::common::*;

/// The fleet's Python process: its standard input held open until the run is over.
struct Fleet {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: std::io::Lines<BufReader<ChildStdout>>,
    out: PathBuf,
}

impl Fleet {
    /// Start the fleet of `config`'s robots at their initial poses (robot `silence.0` goes
    /// quiet `silence.1` s after its first Twist); returns once its endpoints are declared.
    fn start(dir: &Path, port: u16, config: &Config, silence: Option<(&str, f64)>) -> Self {
        let (Backend::Ros2(ros2), Model::Unicycle { headings, .. }) =
            (&config.backend, &config.model)
        else {
            panic!("a ROS 2 unicycle config")
        };
        let robots: Vec<Value> = (0..config.n_agents())
            .map(|k| {
                let p = config.initial[k];
                json!([ros2.robots[k], p.x, p.y, headings[k]])
            })
            .collect();
        let out = dir.join("fleet.json");
        let mut c = Command::new(python());
        c.arg(repo().join("tests/python/ros2_fleet.py"))
            .args(["--port", &port.to_string(), "--robots"])
            .arg(Value::Array(robots).to_string())
            .arg("--out")
            .arg(&out);
        if let Some((name, after)) = silence {
            c.args(["--silence", name, "--silence-after", &after.to_string()]);
        }
        let log = std::fs::File::create(dir.join("fleet.log")).unwrap();
        let mut child = c
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .unwrap();
        let stdin = child.stdin.take();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let ready = lines.next().and_then(Result::ok).unwrap_or_default();
        assert_eq!(ready, "fleet ready", "{}", tail(&dir.join("fleet.log")));
        Self {
            child,
            stdin,
            lines,
            out,
        }
    }

    /// Wait for its first Twist.
    fn await_driving(&mut self) {
        let line = self.lines.next().and_then(Result::ok).unwrap_or_default();
        assert_eq!(line, "driving");
    }

    /// Close its input: it writes what it saw and leaves.
    fn finish(mut self) -> Value {
        drop(self.stdin.take());
        let status = self.child.wait_timeout(Duration::from_secs(60)).unwrap();
        assert_eq!(status.and_then(|s| s.code()), Some(0), "the fleet failed");
        serde_json::from_str(&std::fs::read_to_string(&self.out).unwrap()).unwrap()
    }
}

impl Drop for Fleet {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What a run on the fleet left.
struct FleetRun {
    report: Value,
    world: WorldSummary,
    fleet: Value,
}

/// The fleet is eight robots in Python at 100 Hz, most of a core: the tests of this file
/// take turns, so that one's fleet does not starve another's (its poses would go stale).
static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A run of configs/unicycle-ros2.toml under way on the fleet, through a router on loopback.
struct OnFleet {
    _turn: std::sync::MutexGuard<'static, ()>,
    dir: tempfile::TempDir,
    fleet: Fleet,
    world: Proc,
    monitor: Proc,
    _agents: Vec<Proc>,
    _router: Proc,
}

impl OnFleet {
    /// Start the router, the fleet, the agents, the monitor and the world, for `steps` ticks.
    fn start(test: &str, steps: u64, silence: Option<(&str, f64)>) -> Self {
        let _ = python();
        let turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
        let dir = tempfile::tempdir().unwrap();
        let port = free_port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let mut router = {
            let mut c = enclose();
            c.args(["router", "--listen", &endpoint]);
            Proc::start("router", c, &dir.path().join("router.log"))
        };
        let up = router.lines().next().unwrap().unwrap();
        assert!(up.contains("listening on"), "{up}");
        let text = std::fs::read_to_string(repo().join("configs/unicycle-ros2.toml"))
            .unwrap()
            .replace("tcp/localhost:7447", &endpoint)
            .replace("steps = 2000", &format!("steps = {steps}"));
        let config_path = write_config(dir.path(), "ros2.toml", &text);
        let config = Config::from_toml_str(&text).unwrap();
        let fleet = Fleet::start(dir.path(), port, &config, silence);
        let run = ByHand::new(dir.path(), test);
        let out = dir.path().join("out");
        let out_arg = out.to_str().unwrap();
        let ids: Vec<usize> = (0..config.n_agents()).collect();
        let agents = run.agents(&ids);
        let monitor = run.monitor(&["--out", out_arg]);
        let world = run.world(&config_path, &["--out", out_arg]);
        Self {
            _turn: turn,
            dir,
            fleet,
            world,
            monitor,
            _agents: agents,
            _router: router,
        }
    }

    /// Wait for the monitor and the world to finish; what they and the fleet left.
    fn finish(mut self) -> FleetRun {
        let _ = self.monitor.wait(Duration::from_secs(120));
        let status = self.world.wait(Duration::from_secs(60));
        let log = self.dir.path().join("world.log");
        assert_eq!(status.code(), Some(0), "{}", tail(&log));
        let out = self.dir.path().join("out");
        FleetRun {
            report: report(&out),
            world: world_summary(&out),
            fleet: self.fleet.finish(),
        }
    }
}

/// configs/unicycle-ros2.toml for `steps` ticks on the fleet, to the end.
fn run_on_fleet(test: &str, steps: u64, silence: Option<(&str, f64)>) -> FleetRun {
    OnFleet::start(test, steps, silence).finish()
}

/// The robots as the fleet recorded them, by name.
fn robots(fleet: &Value) -> &serde_json::Map<String, Value> {
    fleet["robots"].as_object().unwrap()
}

#[test]
fn the_unicycle_config_on_a_ros2_fleet_passes_the_monitors_checks() {
    let r = run_on_fleet("ros2-fleet", 600, None);
    let failing: Vec<String> = r.report["invariants"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| i["status"] != "holds")
        .map(|i| {
            format!(
                "{} {} {} (tolerance {})",
                i["name"], i["status"], i["measured"], i["tolerance"]
            )
        })
        .collect();
    let (stale, missed) = (&r.world.stale_poses, &r.world.missed);
    assert_eq!(
        r.report["verdict"], "pass",
        "{failing:?}; stale poses {stale:?}, missed {missed:?}"
    );
    for name in ["scale", "angle", "centroid"] {
        let i = invariant(&r.report, name);
        eprintln!(
            "{name}: largest error {} (tolerance {}) over {} ticks checked",
            i["measured"], i["tolerance"], i["checked"]
        );
        assert_eq!(i["status"], "holds", "{i}");
    }
    assert_eq!(r.world.ticks, 601);
    assert_eq!(r.world.stale_poses, vec![0; 8], "{:?}", r.world);
    for (name, robot) in robots(&r.fleet) {
        assert!(robot["twists"].as_u64().unwrap() > 100, "{name}: {robot}");
        assert_eq!(
            robot["last"],
            json!([0.0, 0.0, 0.0]),
            "{name} stopped at the end"
        );
    }
    // The SDK's discovery lists the world's endpoints, with the types, and the hashes the
    // SDK computes itself from the message definitions for its own endpoints.
    let d = &r.fleet["discovery"];
    for k in 0..8 {
        let cmd = &d[format!("/robot{k}/cmd_vel")];
        assert_eq!(cmd["types"], json!([TWIST.ros_name]), "{cmd}");
        assert_eq!(cmd["sdk_hash"], TWIST.hash);
        assert_eq!(hash_of(&cmd["publishers"], "enclose_world"), TWIST.hash);
        let pose = &d[format!("/robot{k}/pose")];
        assert_eq!(pose["types"], json!([POSE_STAMPED.ros_name]), "{pose}");
        assert_eq!(pose["sdk_hash"], POSE_STAMPED.hash);
        assert_eq!(
            hash_of(&pose["subscribers"], "enclose_world"),
            POSE_STAMPED.hash
        );
    }
}

/// The type hash node `node`'s endpoint among `endpoints` announces.
fn hash_of<'a>(endpoints: &'a Value, node: &str) -> &'a str {
    endpoints
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["node_name"].as_str().unwrap().trim_start_matches('/') == node)
        .unwrap_or_else(|| panic!("no endpoint of {node} in {endpoints}"))["type_hash"]
        .as_str()
        .unwrap()
}

#[test]
fn a_robot_whose_pose_goes_quiet_is_stopped_and_counted() {
    let r = run_on_fleet("ros2-quiet", 400, Some(("robot3", 1.0)));
    let stale = &r.world.stale_poses;
    // Quiet from about 1 s in, for the rest of the 4 s run; the others never.
    assert!(stale[3] > 150, "{stale:?}");
    assert!(r.world.missed[3] >= stale[3] - 5, "{:?}", r.world.missed);
    for k in (0..8).filter(|&k| k != 3) {
        assert_eq!(stale[k], 0, "{stale:?}");
    }
    let quiet = &robots(&r.fleet)["robot3"];
    assert_eq!(quiet["silenced"], true);
    let after = quiet["twists_after_silence"].as_u64().unwrap();
    assert!(after > 100, "{quiet}");
    // Every Twist after its pose went stale is zero, but those sent in the pose timeout.
    let zero = quiet["zero_after_silence"].as_u64().unwrap();
    assert!(after - zero <= 30, "{quiet}");
}

#[test]
fn a_world_stopped_by_a_signal_stops_every_robot_first() {
    let mut run = OnFleet::start("ros2-signal", 2000, None);
    run.fleet.await_driving();
    let pid = nix::unistd::Pid::from_raw(run.world.pid() as i32);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).unwrap();
    let status = run.world.wait(Duration::from_secs(30));
    let log = tail(&run.dir.path().join("world.log"));
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("every robot sent a zero Twist"), "{log}");
    let OnFleet { fleet, .. } = run;
    let record = fleet.finish();
    for (name, robot) in robots(&record) {
        assert!(robot["twists"].as_u64().unwrap() > 0, "{name}: {robot}");
        assert_eq!(robot["last"], json!([0.0, 0.0, 0.0]), "{name} was stopped");
    }
}
