//! Partial views (`[sensing] range`, `k_nearest`, `fov_deg`): the world sends each agent only
//! the teammates it sees, the agents fit the pattern to what they see, and the report says
//! the run is outside the theory.

use std::time::Duration;

use crate::common::*;

/// The suite's square (`common::square`) with aligned frames and `sensing` as `[sensing]`.
fn square_aligned(name: &str, steps: u64, sensing: &str) -> String {
    let text = square(name, steps, "", "");
    assert!(text.contains("frames = \"random\"\nseed = 5"));
    text.replace("frames = \"random\"\nseed = 5", sensing)
}

/// The agents' positions on the last row of trajectory.csv.
fn final_positions(dir: &std::path::Path, n: usize) -> Vec<[f64; 2]> {
    let (header, rows) = trajectory(dir);
    let last = rows.last().expect("a trajectory row");
    (0..n)
        .map(|k| {
            [
                last[column(&header, &format!("agent{k}_x"))],
                last[column(&header, &format!("agent{k}_y"))],
            ]
        })
        .collect()
}

fn precondition<'a>(report: &'a serde_json::Value, name: &str) -> Option<&'a serde_json::Value> {
    report["law_preconditions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
}

#[test]
fn a_range_that_sees_no_one_sends_each_agent_to_its_place_in_its_own_frame() {
    let dir = tempfile::tempdir().unwrap();
    // The agents start more than 1 m apart: a range of 1 cm sees no teammate, ever.
    let config = write_config(
        dir.path(),
        "blind.toml",
        &square_aligned("blind", 1500, "range = 0.01"),
    );
    let out = dir.path().join("out");
    let o = run_config(&config, &out, "partial-blind");
    let r = report(&out);
    assert_eq!(r["ticks"], 1501, "{}", String::from_utf8_lossy(&o.stderr));
    // Alone, the law takes s = 1 and alpha = 0 in its own (here the world's) frame: each
    // agent converges to target + c_k, the pattern at unit scale around the target.
    let target = [0.1, -0.05];
    let places = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    for (k, q) in final_positions(&out, 4).iter().enumerate() {
        for c in 0..2 {
            let want = target[c] + places[k][c];
            assert!(
                (q[c] - want).abs() < 1e-6,
                "agent {k} coordinate {c}: {} (want {want})",
                q[c]
            );
        }
    }
    let p = precondition(&r, "full-visibility").expect("the partial view is named");
    assert_eq!(p["holds"], false);
    assert!(
        p["reason"].as_str().unwrap().contains("range 0.01 m"),
        "{p}"
    );
    // The world never had to wait for a command: every agent answered every tick.
    let w = world_summary(&out);
    assert_eq!(w.missed.iter().sum::<u64>(), 0, "{w:?}");
}

#[test]
fn a_range_that_sees_everyone_moves_the_team_as_full_visibility_does() {
    let dir = tempfile::tempdir().unwrap();
    let full = write_config(dir.path(), "full.toml", &square_aligned("full", 400, ""));
    let wide = write_config(
        dir.path(),
        "wide.toml",
        &square_aligned("wide", 400, "range = 100.0\nfov_deg = 360.0"),
    );
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run_passing(&full, &a, "partial-full");
    let rb = report_after(&wide, &b, "partial-wide");
    let (pa, pb) = (final_positions(&a, 4), final_positions(&b, 4));
    for k in 0..4 {
        for c in 0..2 {
            // The view's fit re-centres the places of the agents in view: equal up to
            // rounding, not bit for bit.
            assert!(
                (pa[k][c] - pb[k][c]).abs() < 1e-12,
                "agent {k}: {:?} against {:?}",
                pa[k],
                pb[k]
            );
        }
    }
    assert!(precondition(&report(&a), "full-visibility").is_none());
    assert_eq!(
        precondition(&rb, "full-visibility").unwrap()["holds"],
        false,
        "a declared view is outside the theory even if it happens to see everyone"
    );
}

#[test]
fn one_nearest_neighbour_runs_to_the_end_outside_the_theory() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "k1.toml",
        &square_aligned("k1", 600, "k_nearest = 1\nnoise_std = 0.001\nseed = 3"),
    );
    let out = dir.path().join("out");
    let r = report_after(&config, &out, "partial-k1");
    assert_eq!(r["ticks"], 601);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("outside the theory"), "{md}");
    assert!(md.contains("full-visibility"), "{md}");
    assert!(md.contains("**Partial view, measured**"), "{md}");
    // One nearest teammate each, at every tick: four agents that see one each.
    let typed: enclose_core::contracts::report::Report = serde_json::from_value(r).unwrap();
    let g = typed
        .partial_view
        .expect("`partial_view` in report.json")
        .graph;
    assert_eq!(
        (g.min_degree, g.mean_degree, g.alone_agent_ticks),
        (1, 1.0, 0),
        "{g:?}"
    );
}

#[test]
fn a_partial_view_with_failover_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let text = square_aligned("refused", 100, "range = 2.0")
        .replace("[target]", "[swarm.failover]\n[target]");
    let config = write_config(dir.path(), "refused.toml", &text);
    let mut cmd = enclose();
    cmd.arg("check").arg(&config);
    let o = run_with_timeout(cmd, Duration::from_secs(60));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_ne!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("swarm.failover"), "{err}");
    assert!(err.contains("sensing.range"), "{err}");
}

/// `enclose run` whatever its verdict (a partial view may fail a check), asserting it ran to
/// its report; returns the report.
fn report_after(config: &std::path::Path, out: &std::path::Path, test: &str) -> serde_json::Value {
    let o = run_config(config, out, test);
    assert!(
        out.join("report.json").exists(),
        "no report: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    report(out)
}
