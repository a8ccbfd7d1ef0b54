//! Lockstep runs through a Zenoh router of the launcher's own, end to end: the router is
//! killed and restarted (`router-restart`) and the world must lose nothing to it; an agent
//! is killed (`crash`) and the world must tell that loss from the router's.

use std::path::Path;
use std::time::Duration;

use crate::common::*;
use serde_json::Value;

/// Eight agents on a ring around a static target, random frames, fixed law, lockstep,
/// `steps` ticks of 10 ms, then `faults` (TOML `[[faults]]` tables).
fn ring(name: &str, steps: u64, faults: &str) -> String {
    let n = 8;
    let point = |k: usize, r: f64, phase: f64| {
        let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64 + phase;
        format!("[{:.4}, {:.4}]", r * a.cos(), r * a.sin())
    };
    let pattern: Vec<String> = (0..n).map(|k| point(k, 1.0, 0.0)).collect();
    let initial: Vec<String> = (0..n).map(|k| point(k, 1.4, 0.2)).collect();
    format!(
        r#"name = "{name}"
[swarm]
law = "fixed"
gain = 1.0
pattern = [{}]
initial = [{}]
[target]
motion = "static"
start = [0.1, -0.05]
[sensing]
frames = "random"
seed = 3
[clock]
dt = 0.01
steps = {steps}
command_timeout_ms = 500
{faults}
"#,
        pattern.join(", "),
        initial.join(", ")
    )
}

fn json(path: &Path) -> Value {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// `enclose run CONFIG --out OUT [EXTRA..]` that must pass; returns the report.
fn run_passing_with(config: &Path, out: &Path, test: &str, extra: &[&str]) -> Value {
    let mut cmd = enclose();
    cmd.arg("run")
        .arg(config)
        .arg("--out")
        .arg(out)
        .args(["--swarm", &swarm(test), "--timeout", "240"])
        .args(extra);
    let o = run_with_timeout(cmd, Duration::from_secs(300));
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    report(out)
}

/// `trajectory.csv` rows by step, as the exact text the monitor wrote.
fn rows_by_step(dir: &Path) -> std::collections::BTreeMap<u64, String> {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| (l.split(',').next().unwrap().parse().unwrap(), l.to_string()))
        .collect()
}

/// The router goes in the middle of a lockstep run: the world waits for it and for every
/// agent at the tick it was at, so no command is missed, the motion is exactly that of the
/// same run without the fault, and report.md's fault summary says what world.json says.
#[test]
fn a_router_restart_in_lockstep_misses_no_command_and_is_reported_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let faulty = write_config(
        dir.path(),
        "router.toml",
        &ring(
            "router0",
            300,
            "[[faults]]\nkind = \"router-restart\"\nstart = 1.0\nduration = 0.3\n",
        ),
    );
    let out = dir.path().join("run");
    let r = run_passing_with(&faulty, &out, "router0", &[]);
    let world = json(&out.join("world.json"));
    // No command missed, and the outage was seen.
    assert_eq!(world_summary(&out).missed, [0; 8], "{world}");
    let outages = world["router_outages"].as_array().unwrap();
    assert_eq!(outages.len(), 1, "{world}");
    let at = outages[0][0].as_u64().unwrap();
    assert!((100..=130).contains(&at), "{world}");
    // Every agent went and came back while the world stood at that tick.
    let changes = world["liveliness"].as_array().unwrap();
    for k in 0..8 {
        for present in [false, true] {
            let c = changes
                .iter()
                .find(|c| c["agent"] == k && c["present"] == present)
                .unwrap_or_else(|| panic!("agent {k} present={present}: {world}"));
            assert_eq!(c["tick"], at, "{world}");
        }
    }
    // report.md counts what world.json counts.
    let f = &r["faults"][0];
    let lost: u64 = world_summary(&out).missed.iter().sum();
    assert_eq!(f["commands_lost"].as_u64(), Some(lost), "{f}");
    let unseen = f["ticks_not_seen"].as_u64().unwrap();
    assert_eq!(
        Some(unseen),
        r["summary"]["ticks_missing_in_router_restarts"].as_u64(),
        "{r}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let line = md
        .lines()
        .find(|l| l.starts_with("- faults[0] `router-restart`"))
        .unwrap_or_else(|| panic!("{md}"));
    assert!(line.contains("; 0 commands not applied"), "{line}");
    assert_eq!(
        line.contains(&format!("{unseen} of its ticks never reached the monitor")),
        unseen > 0,
        "{line}"
    );
    // The trajectory is the fault-free one, row for row (the monitor may have missed the
    // state or two published as the router went).
    let clean = write_config(dir.path(), "clean.toml", &ring("router0", 300, ""));
    let clean_out = dir.path().join("clean");
    run_passing_with(&clean, &clean_out, "router0-clean", &[]);
    let (a, b) = (rows_by_step(&out), rows_by_step(&clean_out));
    assert_eq!(b.len(), 301);
    assert_eq!(
        a.len() as u64 + unseen,
        301,
        "rows seen plus ticks not seen"
    );
    for (step, row) in &a {
        assert_eq!(Some(row), b.get(step), "step {step}");
    }
}

/// Through a router, a killed agent is a real loss: the router confirms it and the world
/// goes on without it at once (no router outage, no waiting), while a restarted one
/// rejoins.
#[test]
fn a_crash_through_a_router_is_confirmed_with_the_router_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "crash.toml",
        &ring(
            "rcrash",
            400,
            "[[faults]]\nkind = \"crash\"\nstart = 1.0\nagents = [1]\n\
             [[faults]]\nkind = \"crash\"\nstart = 2.0\nrestart_after = 0.5\nagents = [5]\n",
        ),
    );
    let out = dir.path().join("run");
    let r = run_passing_with(&config, &out, "rcrash", &["--local-router"]);
    let world = json(&out.join("world.json"));
    assert_eq!(world["router_outages"], serde_json::json!([]), "{world}");
    let missed = world_summary(&out).missed;
    for (k, &m) in missed.iter().enumerate() {
        match k {
            // Dead from about tick 100 to the end.
            1 => assert!((280..=305).contains(&m), "{world}"),
            // Gone for 50 ticks and the restarted process's start-up, then back.
            5 => assert!(m >= 40 && m < missed[1], "{world}"),
            _ => assert_eq!(m, 0, "agent {k}: {world}"),
        }
    }
    // Each loss was seen once, and nobody else was taken for lost.
    let changes = world["liveliness"].as_array().unwrap();
    let gone: Vec<u64> = changes
        .iter()
        .filter(|c| c["present"] == false)
        .map(|c| c["agent"].as_u64().unwrap())
        .collect();
    assert_eq!(gone, [1, 5], "{world}");
    // The world did not wait a command timeout per tick for the dead agent: at most a few
    // (until the loss is confirmed), not hundreds.
    let timeouts = std::fs::read_to_string(out.join("logs/world.log"))
        .unwrap()
        .matches("no command within")
        .count();
    assert!(timeouts <= 5, "{timeouts} command timeouts");
    assert!(world["wall_secs"].as_f64().unwrap() < 20.0, "{world}");
    // The restarted agent came back, and the monitor saw the run to its end.
    assert!(
        changes
            .iter()
            .any(|c| c["agent"] == 5 && c["present"] == true),
        "{world}"
    );
    assert_eq!(r["complete"], true);
    assert_eq!(invariant(&r, "ticks")["status"], "holds");
}
