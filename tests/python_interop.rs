//! Real clients we did not write, reading what enclose publishes: the Python `eclipse-zenoh`
//! package follows the monitor's JSON status.

mod common;

use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;

#[test]
fn python_zenoh_follows_the_monitor_status() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "py.toml",
        &three_agents(
            "py",
            "fixed",
            0.0,
            1500,
            "",
            "frames = \"random\"\nseed = 3",
        ),
    );
    let run = ByHand::new(dir.path(), "pystatus");
    let out = dir.path().join("out");
    let mut wor = run.world(&config, &["--out", out.to_str().unwrap()]);
    let _agents = run.agents(&[0, 1, 2]);
    // The follower connects to the world's endpoint and subscribes before the monitor
    // starts (the run waits for the monitor), so it sees the whole run.
    let key = format!("enclose/{}/monitor/status", run.swarm);
    let mut follower = Command::new(python())
        .arg(repo().join("tests/python/follow_status.py"))
        .args([&run.listen, &key, "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err_lines = std::io::BufReader::new(follower.stderr.take().unwrap()).lines();
    let first = err_lines
        .next()
        .expect("the follower says something")
        .unwrap();
    assert_eq!(
        first,
        "subscribed",
        "the Python client failed: {first} {:?}",
        err_lines.map_while(Result::ok).collect::<Vec<_>>()
    );
    let mut mon = run.monitor(&["--out", out.to_str().unwrap(), "--status-hz", "20"]);
    assert_eq!(mon.wait(Duration::from_secs(120)).code(), Some(0));
    assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(0));
    let output = follower.wait_with_output().unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stdout)
    );
    let seen: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(seen["count"].as_u64().unwrap() >= 3, "{seen}");
    assert_eq!(
        seen["encodings"],
        serde_json::json!(["application/json"]),
        "{seen}"
    );
    let last = &seen["last"];
    assert_eq!(last["complete"], true);
    assert_eq!(last["tick"], 1500);
    assert_eq!(last["all_hold"], true);
    assert_eq!(last["swarm"], run.swarm.as_str());
    let names: Vec<&str> = last["invariants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["name"].as_str().unwrap())
        .collect();
    for n in [
        "scale",
        "angle",
        "centroid",
        "formation",
        "agent-collisions",
        "agreement-scale",
        "commands",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    assert_eq!(last["agents"].as_array().unwrap().len(), 3);
    assert_eq!(last["agents"][1]["alive"], true);
    // The status agrees with the report written at the end.
    let r = report(&out);
    assert_eq!(r["ticks"], seen["last"]["ticks_seen"]);
}
