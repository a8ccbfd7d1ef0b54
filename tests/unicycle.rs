//! Unicycle robots (`swarm.model = "unicycle"`) end to end, with the real binaries over
//! Zenoh on loopback: within their limits the offset points are exact single integrators
//! (configs/unicycle.toml, tests/paper_configs.rs); here, what the monitor says when the
//! limits bite, and the same robots run by hand in real time, where a command answers an
//! observation a tick or so old and the heading has turned since.

use std::time::Duration;

use crate::common::*;

/// configs/unicycle.toml with `edit` applied to its text.
fn unicycle_config(dir: &std::path::Path, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo().join("configs/unicycle.toml")).unwrap();
    write_config(dir, "unicycle.toml", &edit(text))
}

#[test]
fn limits_that_bite_are_reported_with_what_they_cost() {
    let dir = tempfile::tempdir().unwrap();
    let config = unicycle_config(dir.path(), |t| {
        t.replace("omega_max = 8.0", "omega_max = 3.0")
            .replace("steps = 2000", "steps = 400")
    });
    let out = dir.path().join("out");
    let o = run_config(&config, &out, "unicycle-limits");
    assert_eq!(
        o.status.code(),
        Some(1),
        "a violated invariant fails the run"
    );
    let r = report(&out);
    let s = &r["saturation"];
    let ticks = s["ticks"].as_u64().unwrap();
    assert!(ticks > 0, "{s}");
    let first = s["first_tick"].as_u64().unwrap();
    assert_eq!(s["omega_max"], 3.0);
    let per_agent: u64 = s["per_agent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_u64().unwrap())
        .sum();
    assert!(per_agent >= ticks, "{s}");
    // Nothing is violated before a limit bites; the scale is, from the tick after it.
    let scale = invariant(&r, "scale");
    assert_eq!(scale["status"], "violated", "{scale}");
    let violated = scale["first_violation_tick"].as_u64().unwrap();
    assert!(
        violated > first,
        "violated at {violated}, clamped from {first}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("limits were active on"), "{md}");
    assert!(md.contains("limits clamped its inputs"), "{md}");
}

#[test]
fn unicycles_by_hand_in_real_time_deviate_only_as_much_as_their_commands_lag() {
    let dir = tempfile::tempdir().unwrap();
    // Realtime, with tolerances for the lag: a command computed for the heading of its
    // observation is applied a tick or so later, after the robot has turned by omega dt.
    let config = unicycle_config(dir.path(), |t| {
        t.replace(
            "mode = \"lockstep\"",
            "mode = \"realtime\"\nagent_timeout_ms = 1000",
        )
            .replace("steps = 2000", "steps = 300")
            + "\n[monitor]\nscale_tolerance = 0.01\nangle_tolerance = 0.05\ncentroid_tolerance = 0.01\n"
    });
    let run = ByHand::new(dir.path(), "unicycle-hand");
    let out = dir.path().join("out");
    let out_arg = out.to_str().unwrap();
    let mut agents = run.agents(&[0, 1, 2, 3, 4, 5, 6, 7]);
    let mut mon = run.monitor(&["--out", out_arg]);
    let mut wor = run.world(&config, &["--out", out_arg]);
    let status = mon.wait(Duration::from_secs(120));
    let r = report(&out);
    assert_eq!(status.code(), Some(0), "{:#}", r["invariants"]);
    assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(0));
    for a in &mut agents {
        assert_eq!(
            a.wait(Duration::from_secs(60)).code(),
            Some(0),
            "{}",
            a.name
        );
    }
    assert_eq!(r["saturation"]["ticks"], 0, "{}", r["saturation"]);
    eprintln!(
        "realtime unicycles: scale {} angle {} centroid {}",
        invariant(&r, "scale")["measured"],
        invariant(&r, "angle")["measured"],
        invariant(&r, "centroid")["measured"]
    );
    // The headings are in the trajectory, and the robots turned.
    let (header, rows) = trajectory(&out);
    let h0 = column(&header, "heading0");
    let turned = rows
        .iter()
        .map(|row| (row[h0] - rows[0][h0]).abs())
        .fold(0.0, f64::max);
    assert!(turned > 0.1, "robot 0 turned by at most {turned} rad");
}
