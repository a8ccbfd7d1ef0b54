//! Hostile and corrupt input from processes we did not write: a mutation fuzzer in Python
//! (eclipse-zenoh) floods every key of a lockstep run with mutated copies of real payloads.
//! Nothing it sends may change the run: the same trajectory, byte for byte, as without it,
//! no missed command, and every message it sent counted as rejected by its receiver.

use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common::*;

/// Seven agents on a heptagon, random frames: the trial of issue 10.
fn seven_agents(name: &str, steps: u64) -> String {
    let ring = |r: f64, phase: f64| -> String {
        (0..7)
            .map(|i| {
                let a = phase + i as f64 * std::f64::consts::TAU / 7.0;
                format!("[{:.4}, {:.4}]", r * a.cos(), r * a.sin())
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        r#"name = "{name}"
[swarm]
law = "fixed"
gain = 1.0
pattern = [{}]
initial = [{}]
[target]
motion = "sinusoid"
start = [0.2, -0.1]
velocity = [0.05, 0.0]
amplitude = [0.4, 0.3]
omega = [0.5, 0.8]
[sensing]
frames = "random"
seed = 4
[clock]
dt = 0.01
steps = {steps}
command_timeout_ms = 5000
"#,
        ring(1.0, 0.0),
        ring(1.15, 0.2)
    )
}

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_mutation_fuzzer_we_did_not_write_changes_nothing() {
    // Before any process starts: on a fresh clone this installs the client.
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(dir.path(), "seven.toml", &seven_agents("hostile", 2500));
    let clean = dir.path().join("clean");
    run_passing(&config, &clean, "hostile-clean");

    let run = ByHand::new(dir.path(), "hostile");
    let out = dir.path().join("fuzzed");
    let mut wor = run.world(&config, &["--out", out.to_str().unwrap()]);
    let _agents = run.agents(&(0..7).collect::<Vec<_>>());
    let mut mon = run.monitor(&["--out", out.to_str().unwrap()]);
    // It captures one genuine payload of every key (so it starts once the run does), then
    // mutates for 3 s, at most 200 000 messages, and stops early once it has heard 2000 of
    // the 2501 ticks: every message it sent reaches the world before the world ends (on an
    // idle machine the fuzzed run took 2.5 s and the world missed 14 000 sent after it).
    let fuzzer = Command::new(&py)
        .arg(repo().join("tests/python/mutation_fuzzer.py"))
        .args([&run.listen, &run.swarm, "7", "3", "200000", "2000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let fuzzed = fuzzer.wait_with_output().unwrap();
    assert!(
        fuzzed.status.success(),
        "{}",
        String::from_utf8_lossy(&fuzzed.stderr)
    );
    let sent: serde_json::Value = serde_json::from_slice(&fuzzed.stdout).unwrap();
    let verdict = mon.wait(Duration::from_secs(300)).code();
    assert_eq!(
        verdict,
        Some(0),
        "the monitor's verdict, fuzzed by {sent}: {}",
        std::fs::read_to_string(out.join("report.md")).unwrap_or_default()
    );
    assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(0), "world");

    // The truth is the clean run's, byte for byte.
    let a = std::fs::read(clean.join("trajectory.csv")).unwrap();
    let b = std::fs::read(out.join("trajectory.csv")).unwrap();
    assert!(a == b, "the fuzzer changed the trajectory ({sent})");
    let world = json(&out.join("world.json"));
    // Each agent's count, labelled with its id.
    for k in 0..7 {
        assert_eq!(world["missed"][k]["agent"], k, "{world}");
    }
    let missed: u64 = world_summary(&out).missed.iter().sum();
    assert_eq!(missed, 0, "{world}");
    assert!(sent["sent"].as_u64().unwrap() > 10_000, "{sent}");
    // Every message counted as rejected by the process it was for.
    let per_kind = |kind: &str| -> Vec<u64> {
        sent["by_kind"][kind]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect()
    };
    let cmd: u64 = per_kind("cmd").iter().sum();
    assert_eq!(world["rejected"].as_u64(), Some(cmd), "{world} {sent}");
    assert_eq!(world["stale"], 0, "{world}");
    let r = report(&out);
    assert_eq!(r["verdict"], "pass");
    let obs = per_kind("obs");
    for (k, &n) in obs.iter().enumerate() {
        assert_eq!(
            r["transport"]["rejected_observations_per_agent"][k].as_u64(),
            Some(n),
            "agent {k}"
        );
    }
    // Nothing genuine was pushed out of a queue: every telemetry message arrived, as in the
    // clean run.
    assert_eq!(
        r["transport"]["telemetry_per_agent"],
        report(&clean)["transport"]["telemetry_per_agent"]
    );
    let by_topic = &r["transport"]["rejected_by_monitor_per_topic"];
    assert_eq!(by_topic["state"], sent["by_kind"]["state"], "{by_topic}");
    // The agents' telemetry rides in their commands: a mutated state is rejected whole, and
    // what the world relays is fresh.
    assert_eq!(by_topic["telemetry"].as_u64(), Some(0), "{by_topic}");
    for log in ["world.log", "monitor.log", "agent-0.log", "agent-6.log"] {
        let text = std::fs::read_to_string(dir.path().join(log)).unwrap();
        assert!(!text.contains("panicked"), "{log}: {text}");
    }
}
