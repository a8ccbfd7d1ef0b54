//! Real clients we did not write, reading what enclose publishes: the Python `eclipse-zenoh`
//! package follows the monitor's JSON status.

use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common::*;

#[test]
fn python_zenoh_follows_the_monitor_status() {
    let py = python();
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
    let mut follower = Command::new(&py)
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
    assert_eq!(
        seen["all_hold_every_time"], true,
        "a passing run never shows a violation live: {seen}"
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

#[test]
fn python_mcap_reads_the_recording_and_replay_reproduces_the_report() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "rec.toml",
        &three_agents(
            "rec",
            "rotating",
            0.4,
            300,
            "",
            "frames = \"random\"\nnoise_std = 0.002\nseed = 8",
        ),
    );
    let out = dir.path().join("out");
    let r = run_passing(&config, &out, "rec");
    let recording = out.join("recording.mcap");
    let o = run_with_timeout(
        {
            let mut c = Command::new(&py);
            c.arg(repo().join("tests/python/read_recording.py"))
                .arg(&recording);
            c
        },
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let seen: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let topics = seen["topics"].as_object().unwrap();
    let swarm = r["swarm"].as_str().unwrap();
    let ticks = r["ticks"].as_u64().unwrap();
    assert_eq!(ticks, 301);
    let count = |t: &str| {
        topics
            .get(&format!("enclose/{swarm}/{t}"))
            .unwrap_or_else(|| panic!("no channel {t} in {topics:?}"))["count"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(count("state"), ticks);
    let mut asked = 0;
    for k in 0..3 {
        assert_eq!(
            count(&format!("telemetry/{k}")),
            r["transport"]["telemetry_per_agent"][k].as_u64().unwrap()
        );
        // Lockstep: one observation per agent per tick, and one more each time the world
        // asked again for a late command (a loaded machine), which the agent answers with
        // the same command once more.
        let obs = count(&format!("obs/{k}"));
        assert!(
            obs >= ticks,
            "agent {k}: {obs} observations in {ticks} ticks"
        );
        asked += obs - ticks;
        assert_eq!(count(&format!("cmd/{k}")), obs, "agent {k}");
        assert_eq!(
            count(&format!("alive/agent/{k}")),
            1,
            "each agent's token appeared once"
        );
    }
    assert_eq!(
        asked,
        world_summary(&out).asked_again,
        "observations sent again"
    );
    assert_eq!(
        topics[&format!("enclose/{swarm}/obs/0")]["message_encoding"],
        enclose_core::wire::SCHEMA_NAME,
        "the raw channels are named after the wire's schema version"
    );
    let state = &topics[&format!("enclose/{swarm}/state")];
    assert_eq!(state["message_encoding"], "json");
    assert_eq!(state["schema_encoding"], "jsonschema");
    assert_eq!(state["schema"], "enclose.State");
    assert_eq!(seen["metadata"], serde_json::json!(["enclose"]));
    assert!(
        count("monitor/status") >= 1,
        "the monitor's own status is recorded too"
    );
    assert_eq!(seen["first_state"]["header"]["tick"], 0);
    assert_eq!(seen["first_state"]["agents"].as_array().unwrap().len(), 3);

    // enclose replay re-runs the analysis and reproduces the report and the trajectory.
    let replayed = dir.path().join("replayed");
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("replay").arg(&recording).arg("--out").arg(&replayed);
            c
        },
        Duration::from_secs(120),
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let again = report(&replayed);
    for key in ["verdict", "ticks", "invariants", "summary", "transport"] {
        assert_eq!(again[key], r[key], "replay differs in `{key}`");
    }
    assert!(
        std::fs::read(replayed.join("trajectory.csv")).unwrap()
            == std::fs::read(out.join("trajectory.csv")).unwrap()
    );
    assert_plot(&replayed.join("plots.png"));
    // Not a recording: a clear error, exit 2 or 3, no panic.
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("replay").arg(out.join("report.json"));
            c
        },
        Duration::from_secs(30),
    );
    assert_eq!(o.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not an MCAP file"));
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("replay").arg(dir.path().join("nope.mcap"));
            c
        },
        Duration::from_secs(30),
    );
    assert_eq!(o.status.code(), Some(2));
}

/// An external target driven by the Python `eclipse-zenoh` client: the world takes the
/// newest published JSON position each tick, rejects malformed ones and keeps the last good
/// one, and the monitor's invariants hold while the target moves as the client says.
#[test]
fn python_zenoh_drives_an_external_target() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let text = three_agents(
        "ext",
        "fixed",
        0.0,
        300,
        "mode = \"realtime\"",
        "frames = \"random\"\nseed = 2",
    )
    .replace(
        "motion = \"sinusoid\"\nstart = [0.5, 0.3]\nvelocity = [0.0, 0.0]\namplitude = [0.5, 0.5]\nomega = [0.5, 1.0]\nphase = [0.0, 0.0]",
        "motion = \"external\"\nstart = [0.5, 0.3]",
    );
    assert!(text.contains("external"));
    let config = write_config(dir.path(), "ext.toml", &text);
    let out = dir.path().join("run");
    let port = free_port();
    let name = swarm("ext");
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut driver = Command::new(&py)
        .arg(repo().join("tests/python/drive_target.py"))
        .args([&endpoint, &name])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut cmd = enclose();
    cmd.arg("run").arg(&config).arg("--out").arg(&out).args([
        "--swarm",
        &name,
        "--port",
        &port.to_string(),
    ]);
    let o = run_with_timeout(cmd, Duration::from_secs(120));
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let line = std::io::BufReader::new(driver.stdout.take().unwrap())
        .lines()
        .next()
        .expect("the driver reports what it sent")
        .unwrap();
    assert!(driver.wait().unwrap().success());
    let sent: serde_json::Value = serde_json::from_str(&line).unwrap();
    let positions: Vec<(f64, f64)> = sent["sent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    let (header, rows) = trajectory(&out);
    let (tx, ty) = (column(&header, "target_x"), column(&header, "target_y"));
    let mut seen = std::collections::BTreeSet::new();
    for row in &rows {
        let p = (row[tx], row[ty]);
        assert!(
            p == (0.5, 0.3) || positions.contains(&p),
            "tick {}: target at {p:?}, never published",
            row[0]
        );
        seen.insert(format!("{:.6}", p.0));
    }
    // The target moved as the client said: many distinct published positions, in order.
    assert!(
        seen.len() > 50,
        "only {} distinct target positions",
        seen.len()
    );
    let xs: Vec<f64> = rows.iter().map(|r| r[tx]).collect();
    assert!(
        xs.windows(2).all(|w| w[1] >= w[0]),
        "the target went backwards"
    );
    let world: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("world.json")).unwrap()).unwrap();
    let malformed = sent["malformed"].as_u64().unwrap();
    assert!(malformed > 0);
    // Those sent while the world listened were all rejected (a few may predate it).
    let rejected = world["target_rejected"].as_u64().unwrap();
    assert!(
        rejected > 0 && rejected <= malformed,
        "{rejected} of {malformed}"
    );
}

/// A recording its monitor did not finish (cut at 60 %, as a SIGKILL leaves it): `enclose
/// replay` says it is torn and where, replays it up to its last complete chunk, repairs it in
/// place (the torn original kept beside it), and Python's `mcap` then reads the repaired file,
/// every state of the replayed ticks in it.
#[test]
fn a_torn_recording_is_replayed_to_its_last_complete_chunk_and_repaired() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "torn.toml",
        &three_agents("torn", "fixed", 0.0, 600, "", ""),
    );
    let out = dir.path().join("out");
    run_passing(&config, &out, "torn");
    let whole = std::fs::read(out.join("recording.mcap")).unwrap();
    let torn = dir.path().join("torn.mcap");
    std::fs::write(&torn, &whole[..whole.len() * 6 / 10]).unwrap();
    let replayed = dir.path().join("replayed");
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("replay").arg(&torn).arg("--out").arg(&replayed);
            c
        },
        Duration::from_secs(120),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    // The replayed run ends before its last tick: a failed verdict, not a broken file.
    assert_eq!(
        o.status.code(),
        Some(1),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("was torn"), "{stdout}");
    assert_eq!(
        std::fs::read(dir.path().join("torn.mcap.torn"))
            .unwrap()
            .len(),
        whole.len() * 6 / 10,
        "the torn original is kept as it was"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(replayed.join("report.json")).unwrap())
            .unwrap();
    let ticks = report["ticks"].as_u64().unwrap();
    assert!(ticks > 0 && ticks < 601, "{ticks} ticks replayed");
    let o = run_with_timeout(
        {
            let mut c = Command::new(&py);
            c.arg(repo().join("tests/python/read_recording.py"))
                .arg(&torn);
            c
        },
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let seen: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(seen["metadata"], serde_json::json!(["enclose"]));
    let states = seen["topics"]
        .as_object()
        .unwrap()
        .iter()
        .find(|(t, _)| t.ends_with("/state"))
        .map(|(_, v)| v["count"].as_u64().unwrap());
    assert_eq!(states, Some(ticks), "{seen}");
}
