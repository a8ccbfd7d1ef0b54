//! Every config in configs/ runs end to end with the real binaries over Zenoh on loopback
//! and passes; and the trajectory it writes shows, recomputed here from the CSV alone, what
//! the theory (in discrete time, DESIGN.md) says it should.

use crate::common::*;

/// Run `configs/<name>.toml`; check the verdict and the files; return the run folder.
fn run_paper_config(
    name: &str,
) -> (
    tempfile::TempDir,
    serde_json::Value,
    Vec<String>,
    Vec<Vec<f64>>,
) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(name);
    let config = repo().join("configs").join(format!("{name}.toml"));
    let output = run_config(&config, &out, name);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{name}: stdout:\n{stdout}\nstderr:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(stdout.contains("verdict PASS"), "{stdout}");
    let report = report(&out);
    assert_eq!(report["verdict"], "pass");
    // Every agent runs the manifest's law: the monitor names none as departing from it.
    assert!(
        report["summary"]["off_law"].is_null(),
        "{}",
        report["summary"]
    );
    assert_eq!(report["plots"], "plots.png");
    assert_plot(&out.join("plots.png"));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.starts_with(&format!("# Run `{name}`: PASS")), "{md}");
    for f in [
        "trajectory.csv",
        "report.json",
        "world.json",
        "config.toml",
        "logs/world.log",
        "logs/monitor.log",
        "logs/agent-0.log",
    ] {
        assert!(out.join(f).exists(), "{name}: {f} missing");
    }
    assert_every_agent_reported(name, &report);
    let (header, rows) = trajectory(&out);
    let steps = report["ticks"].as_u64().unwrap() - 1;
    assert_eq!(rows.len() as u64, steps + 1, "one row per tick");
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0] as usize, k, "rows are ticks 0..=steps in order");
        assert_eq!(row.len(), header.len());
    }
    (dir, report, header, rows)
}

/// The agents' telemetry, relayed by the world in its state, reached the monitor from
/// every agent: in lockstep once per tick, the last included, none of it unmatched.
fn assert_every_agent_reported(name: &str, report: &serde_json::Value) {
    let transport = &report["transport"];
    let ticks = report["ticks"].as_u64().unwrap();
    let per_agent = transport["telemetry_per_agent"].as_array().unwrap();
    assert_eq!(per_agent.len() as u64, report["n_agents"].as_u64().unwrap());
    for (k, a) in transport["agents"].as_array().unwrap().iter().enumerate() {
        let got = a["telemetry"].as_u64().unwrap();
        assert!(got > 0, "{name}: no telemetry from agent {k}");
        assert_eq!(per_agent[k].as_u64(), Some(got), "{name}: agent {k}");
        if report["mode"] == "lockstep" {
            assert_eq!(got, ticks, "{name}: agent {k}'s telemetry, lockstep");
            assert_eq!(
                (a["seq_gaps"].as_u64(), a["seq_repeats"].as_u64()),
                (Some(0), Some(0))
            );
        }
    }
    assert_eq!(transport["telemetry_unmatched"], 0, "{name}");
    assert_eq!(
        transport["rejected_by_monitor_per_topic"]["telemetry"], 0,
        "{name}"
    );
}

fn series(header: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let c = column(header, name);
    rows.iter().map(|r| r[c]).collect()
}

/// The largest relative change of `s_o` and the largest change of `alpha_o` from tick 0.
fn drift(header: &[String], rows: &[Vec<f64>]) -> (f64, f64) {
    let s = series(header, rows, "s_o");
    let a = series(header, rows, "alpha_o");
    let rel_s = s
        .iter()
        .map(|v| (v - s[0]).abs() / s[0])
        .fold(0.0, f64::max);
    let d_alpha = a
        .iter()
        .map(|v| enclose_core::wrap_angle(v - a[0]).abs())
        .fold(0.0, f64::max);
    (rel_s, d_alpha)
}

fn unwrap(angles: &[f64]) -> Vec<f64> {
    let mut out = vec![angles[0]];
    for w in angles.windows(2) {
        let d = enclose_core::wrap_angle(w[1] - w[0]);
        out.push(out.last().unwrap() + d);
    }
    out
}

#[test]
fn fig2_example1_controller_1_holds_s_o_and_alpha_o_in_random_frames() {
    let (_d, report, header, rows) = run_paper_config("fig2-example1");
    let (max_rel_s, max_da) = drift(&header, &rows);
    assert!(max_rel_s <= 1e-9, "s_o drifted by {max_rel_s:e}");
    assert!(max_da <= 1e-9, "alpha_o drifted by {max_da:e}");
    // The paper's example: s_o 0.97, alpha_o 0.78 rad.
    let (s, a) = (
        series(&header, &rows, "s_o"),
        series(&header, &rows, "alpha_o"),
    );
    assert!((s[0] - 0.97).abs() < 1e-3 && (a[0] - 0.78).abs() < 1e-3);
    // gamma_minus vanishes exponentially; gamma does not (the target keeps moving).
    let gm = series(&header, &rows, "gamma_minus");
    let g = series(&header, &rows, "gamma");
    assert!(
        gm.last().unwrap() / gm[0] < 1e-12,
        "gamma_minus {} -> {}",
        gm[0],
        gm.last().unwrap()
    );
    assert!(g.last().unwrap() / g[0] > 1e-3);
    assert_eq!(invariant(&report, "commands")["holds"], true);
}

#[test]
fn fig2_example2_no_distance_sensing_with_noise_does_not_drift() {
    let (_d, report, header, rows) = run_paper_config("fig2-example2");
    let (max_rel_s, max_da) = drift(&header, &rows);
    // Noise makes s_o and alpha_o wander a little, but neither drifts away.
    assert!(
        max_rel_s < 0.01 && max_da < 0.01,
        "s_o {max_rel_s:e}, alpha_o {max_da:e}"
    );
    assert!(
        max_rel_s > 1e-6,
        "with noise the truth is not exactly constant: {max_rel_s:e}"
    );
    let gm = series(&header, &rows, "gamma_minus");
    assert!(gm.last().unwrap() < &(gm[0] * 1e-3));
    assert_eq!(report["summary"]["tolerances"]["formation_exact"], false);
}

#[test]
fn fig2_example3_printed_controller_2_turns_and_grows_as_sampling_predicts() {
    let (_d, report, header, rows) = run_paper_config("fig2-example3");
    let (gain, dt, dalpha) = (1.0f64, 0.01f64, 0.5f64);
    let a = gain * dt;
    let turn = (a * dalpha.tan()).atan();
    let growth = (1.0 + (a * dalpha.tan()).powi(2)).sqrt();
    let s = series(&header, &rows, "s_o");
    let al = unwrap(&series(&header, &rows, "alpha_o"));
    for k in 1..rows.len() {
        assert!(
            (al[k] - al[k - 1] - turn).abs() < 1e-9,
            "tick {k}: turned {} not {turn}",
            al[k] - al[k - 1]
        );
        assert!(
            (s[k] / s[k - 1] - growth).abs() < 1e-12,
            "tick {k}: grew {} not {growth}",
            s[k] / s[k - 1]
        );
    }
    // DESIGN.md: +3.0 % over 2000 steps at K = 1, h = 0.01, da = 0.5.
    let total = s.last().unwrap() / s[0];
    assert!((total - 1.030).abs() < 0.001, "{total}");
    assert!(
        (s[0] - 2.22).abs() < 1e-3,
        "the paper's scale 2.22 at t = 0"
    );
    assert_eq!(report["law"], "rotating");
}

#[test]
fn fig3_rotating_sampled_keeps_s_o_and_turns_exactly() {
    let (_d, _report, header, rows) = run_paper_config("fig3-circle");
    let (gain, dt, dalpha) = (1.0f64, 0.01f64, 0.6f64);
    let phi = dt * gain * dalpha.tan();
    let al = unwrap(&series(&header, &rows, "alpha_o"));
    let (max_rel_s, _) = drift(&header, &rows);
    assert!(max_rel_s <= 1e-9, "s_o drifted by {max_rel_s:e}");
    for k in 1..rows.len() {
        assert!((al[k] - al[k - 1] - phi).abs() < 1e-9, "tick {k}");
    }
    let off = (al.last().unwrap() - al[0] - phi * (rows.len() - 1) as f64).abs();
    assert!(
        off < 1e-9,
        "alpha_o is {off:e} off dt K tan(da) per tick after the run"
    );
}

/// The paper law's side of `enclose compare` (tests/compare.rs runs both sides): Controller
/// 2 sampled-exact from off the ring; gamma_minus shrinks by (1 - K_c dt)^2 per tick, so it
/// is below 1 % of its start after ln(100) / (2 K_c) = 2.30 s.
#[test]
fn fig3_compare_paper_side_reaches_its_ring_at_the_predicted_time() {
    let (_d, report, header, rows) = run_paper_config("fig3-compare");
    assert_eq!(report["law"], "rotating-sampled");
    let gm = series(&header, &rows, "gamma_minus");
    let t = series(&header, &rows, "t");
    let k = gm.iter().position(|g| *g < 0.01 * gm[0]).unwrap();
    let predicted = (100.0f64).ln() / (2.0 * -(1.0f64 - 0.01).ln() / 0.01);
    assert!((t[k] - predicted).abs() <= 0.011, "{} vs {predicted}", t[k]);
}

/// The worst relative error of `s_o` against Remark 5's closed form `s_star + (s_o(0) -
/// s_star)(1 - dt k_s)^k`, and of `alpha_o` against `alpha_o(0) + k turn`.
fn steered(header: &[String], rows: &[Vec<f64>], s_star: f64, a: f64, turn: f64) -> (f64, f64) {
    let s = series(header, rows, "s_o");
    let al = unwrap(&series(header, rows, "alpha_o"));
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..rows.len() {
        let closed = s_star + (s[0] - s_star) * (1.0 - a).powi(k as i32);
        worst.0 = worst.0.max((s[k] - closed).abs() / closed);
        worst.1 = worst.1.max((al[k] - al[0] - turn * k as f64).abs());
    }
    worst
}

/// Remark 5: agent 0 knows distances and steers s_o from about 1.08 to s_star = 1.5 under
/// Controller 1; s_o follows the closed form and alpha_o stays where it was, recomputed
/// here from the CSV alone, and the monitor checked the same tick by tick.
#[test]
fn remark5_scale_one_agent_steers_s_o_in_closed_form() {
    let (_d, report, header, rows) = run_paper_config("remark5-scale");
    let (ds, da) = steered(&header, &rows, 1.5, 0.8 * 0.01, 0.0);
    eprintln!("remark5-scale fixed: s_o vs closed form {ds:e}, alpha_o constant to {da:e}");
    assert!(ds <= 1e-12 && da <= 1e-12, "s_o {ds:e}, alpha_o {da:e}");
    let s = series(&header, &rows, "s_o");
    assert!((s[0] - 1.076).abs() < 1e-3 && (s.last().unwrap() - 1.5).abs() < 1e-3);
    for name in ["steered-scale", "scale", "angle", "centroid", "formation"] {
        assert_eq!(invariant(&report, name)["status"], "holds", "{name}");
    }
    assert!(
        invariant(&report, "steered-scale")["measured"]
            .as_f64()
            .unwrap()
            < 1e-12
    );
}

/// The same steering under the sampled-exact Controller 2 (alpha_o turns dt K_c tan(dalpha)
/// per tick as without it, s_o follows the same closed form), and under Controller 1 with
/// the other agents' scales unknown, every agent normalising to an agreed pair (the steering
/// agent still measures metrically).
#[test]
fn remark5_scale_under_controller_2_and_with_unknown_scales_elsewhere() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/remark5-scale.toml")).unwrap();
    let rotating = text.replace(
        "law = \"fixed\"",
        "law = \"rotating-sampled\"\ndalpha = 0.5",
    );
    let normalised = text
        .replace(
            "scales = \"unit\"",
            "scales = [1.0, 1.7, 0.6, 2.2, 0.9, 1.3]",
        )
        .replace("initial =", "normalise = [0, 1]\ninitial =")
        .replace("steps = 1000", "steps = 2000");
    for (case, config, turn) in [
        ("rotating-sampled", rotating, 0.01 * 0.5f64.tan()),
        ("normalised", normalised, 0.0),
    ] {
        let name = format!("remark5-{case}");
        let config = write_config(dir.path(), &format!("{case}.toml"), &config);
        let out = dir.path().join(case);
        let report = run_passing(&config, &out, &name);
        let (header, rows) = trajectory(&out);
        let (ds, da) = steered(&header, &rows, 1.5, 0.8 * 0.01, turn);
        eprintln!("remark5-scale {case}: s_o vs closed form {ds:e}, alpha_o vs its turn {da:e}");
        assert!(
            ds <= 1e-12 && da <= 1e-11,
            "{case}: s_o {ds:e}, alpha_o {da:e}"
        );
        assert_eq!(invariant(&report, "steered-scale")["status"], "holds");
    }
}

/// Remark 5: Controller 1 -> 2 -> 1 -> 2 (the other way) at t = 3, 6, 8 s. From the CSV
/// alone: s_o never moves, and alpha_o turns by each stretch's angle per tick, changing at
/// exactly the switch ticks; the monitor checked both around every switch.
#[test]
fn remark5_switch_is_seamless_and_changes_the_rate_at_the_switch_tick() {
    let (_d, report, header, rows) = run_paper_config("remark5-switch");
    let (ds, _) = drift(&header, &rows);
    let al = unwrap(&series(&header, &rows, "alpha_o"));
    let phi = |dalpha: f64| 0.01 * dalpha.tan();
    let stretches = [(0, 0.0), (300, phi(0.6)), (600, 0.0), (800, phi(-0.4))];
    let mut worst_turn = 0.0f64;
    for k in 0..rows.len() - 1 {
        // The step from k to k + 1 answers the observation of tick k.
        let turn = stretches.iter().rev().find(|(t, _)| *t <= k).unwrap().1;
        worst_turn = worst_turn.max((al[k + 1] - al[k] - turn).abs());
    }
    eprintln!("remark5-switch: s_o drift {ds:e}, alpha_o turn error {worst_turn:e}");
    assert!(ds <= 1e-12, "s_o moved by {ds:e}");
    assert!(
        worst_turn <= 1e-12,
        "alpha_o turned {worst_turn:e} off the law in force"
    );
    for name in ["switch-scale", "switch-turn", "scale", "angle"] {
        let inv = invariant(&report, name);
        assert_eq!(inv["status"], "holds", "{name}");
    }
    // Two steps around each of the three switches.
    assert_eq!(invariant(&report, "switch-turn")["checked"], 6);
}

/// Remark 5 on measurements: every agent runs Controller 2 while its own estimate of the
/// target's speed is below 0.15. Noise-free, all switch on the same ticks (read back from
/// the CSV: the turn starts and stops together, s_o never moves); with noise the estimates
/// split the agents near the threshold, and the monitor says when and what it cost.
#[test]
fn remark5_rule_switches_together_noise_free_and_splits_with_noise() {
    let (_d, quiet, header, rows) = run_paper_config("remark5-rule");
    let (ds, _) = drift(&header, &rows);
    let al = unwrap(&series(&header, &rows, "alpha_o"));
    let phi = 0.01 * 0.6f64.tan();
    let turning: Vec<bool> = al
        .windows(2)
        .map(|w| (w[1] - w[0] - phi).abs() < 1e-12)
        .collect();
    let still = al
        .windows(2)
        .filter(|w| (w[1] - w[0]).abs() < 1e-12)
        .count();
    assert_eq!(
        turning.iter().filter(|t| **t).count() + still,
        rows.len() - 1
    );
    let switches = turning.windows(2).filter(|w| w[0] != w[1]).count();
    eprintln!("remark5-rule: {switches} switches, s_o drift {ds:e}");
    assert!(
        switches >= 2 && ds <= 1e-12,
        "{switches} switches, s_o {ds:e}"
    );
    for name in ["rule-unanimous", "rule-scale", "scale", "angle"] {
        assert_eq!(invariant(&quiet, name)["status"], "holds", "{name}");
    }

    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/remark5-rule.toml")).unwrap();
    let noisy = write_config(
        dir.path(),
        "noisy.toml",
        &text.replace("seed = 11", "seed = 11\nnoise_std = 0.0001"),
    );
    let out = dir.path().join("noisy");
    let o = run_config(&noisy, &out, "remark5-rule-noisy");
    assert_ne!(o.status.code(), Some(0), "a split fails the run");
    let noisy = report(&out);
    let split = invariant(&noisy, "rule-unanimous");
    eprintln!(
        "remark5-rule noisy: split on {} ticks, first {:?}; rule-scale worst {}, formation {}",
        split["violations"],
        split["violation_intervals"][0],
        invariant(&noisy, "rule-scale")["measured"],
        invariant(&noisy, "formation")["measured"]
    );
    assert_eq!(split["status"], "violated");
    // The monitor still predicts every step from the law each agent ran.
    for name in ["scale", "angle", "centroid"] {
        assert_eq!(invariant(&noisy, name)["status"], "holds", "{name}");
    }
}

/// The Remark 5 configs on the wall clock: every command answers an observation a tick or
/// so old, and the monitor predicts each step from the tick and the law in force of each
/// command (and the steering term); the closed forms and the switch checks, which assume
/// every command answers its own tick, are not claimed.
#[test]
fn remark5_configs_hold_their_one_step_predictions_in_realtime() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["remark5-scale", "remark5-switch", "remark5-rule"] {
        let text = std::fs::read_to_string(repo().join(format!("configs/{name}.toml"))).unwrap();
        let config = write_config(
            dir.path(),
            &format!("{name}.toml"),
            &text.replace(
                "mode = \"lockstep\"",
                "mode = \"realtime\"\nagent_timeout_ms = 1000",
            ),
        );
        let out = dir.path().join(name);
        // Not the verdict: in real time the agents switch on the ticks of observations of
        // different ages, so a rule's switch can split them (and the formation pays for
        // it, more on a loaded machine); what is claimed is each step's prediction.
        run_config(&config, &out, &format!("{name}-realtime"));
        let report = report(&out);
        assert_eq!(report["mode"], "realtime");
        assert_eq!(report["complete"], true, "{name}");
        for inv in ["scale", "angle", "centroid"] {
            assert_eq!(invariant(&report, inv)["status"], "holds", "{name}: {inv}");
        }
        let names: Vec<&str> = report["invariants"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|i| i["name"].as_str())
            .collect();
        for lockstep_only in ["steered-scale", "switch-turn", "rule-unanimous"] {
            assert!(!names.contains(&lockstep_only), "{name}: {names:?}");
        }
    }
    let (header, rows) = trajectory(&dir.path().join("remark5-scale"));
    let s = series(&header, &rows, "s_o");
    assert!(
        (s.last().unwrap() - 1.5).abs() < 1e-3,
        "s_o ends at {}",
        s.last().unwrap()
    );
}

/// Unicycles through their offset points (sampled-exact inputs), within their limits:
/// Controller 1 keeps s_o and alpha_o of the offset points to rounding, as for single
/// integrators, while the robots turn.
#[test]
fn unicycle_offset_points_hold_s_o_and_alpha_o_exactly() {
    let (_d, report, header, rows) = run_paper_config("unicycle");
    assert_eq!(report["saturation"]["ticks"], 0, "{}", report["saturation"]);
    let (max_rel_s, max_da) = drift(&header, &rows);
    assert!(max_rel_s <= 1e-12, "s_o drifted by {max_rel_s:e}");
    assert!(max_da <= 1e-12, "alpha_o drifted by {max_da:e}");
    let h = column(&header, "heading3");
    let turned = rows
        .iter()
        .map(|r| (r[h] - rows[0][h]).abs())
        .fold(0.0, f64::max);
    assert!(turned > 0.5, "robot 3 turned by at most {turned} rad");
}

/// Outside the theory by a partial view (each agent sees the teammates within 2 m): every step
/// is still the law on what each agent saw, and what the Lemmas would claim is measured, as
/// the trajectory recomputed here says.
#[test]
fn partial_view_is_checked_step_by_step_and_measured_outside_the_theory() {
    let (_d, report, header, rows) = run_paper_config("partial-view");
    for name in ["scale-step", "angle-step", "centroid-step"] {
        let i = invariant(&report, name);
        assert!(i["measured"].as_f64().unwrap() < 1e-12, "{name}: {i}");
    }
    let typed: enclose_core::contracts::report::Report =
        serde_json::from_value(report.clone()).unwrap();
    let p = typed.partial_view.expect("report.json has `partial_view`");
    assert!(p.reason.contains("range 2 m"), "{}", p.reason);
    assert_eq!(p.ticks, rows.len() as u64);
    // The drift the theory would rule out, measured; as the trajectory has it.
    let s = series(&header, &rows, "s_o");
    let rel = s.last().unwrap() / s[0] - 1.0;
    assert!(rel.abs() > 1e-3, "s_o drifted only by {rel:e}");
    assert!(
        (p.s_o_drift_rel - rel).abs() < 1e-12,
        "{} vs {rel}",
        p.s_o_drift_rel
    );
    let a = unwrap(&series(&header, &rows, "alpha_o"));
    let turned = a.last().unwrap() - a[0];
    assert!(
        (p.alpha_o_drift_rad - turned).abs() < 1e-9,
        "{} vs {turned}",
        p.alpha_o_drift_rad
    );
    // gamma_minus settles below 1 % of its start from the tick after the last one above.
    let gm = series(&header, &rows, "gamma_minus");
    let last_above = gm.iter().rposition(|&g| g >= 0.01 * gm[0]).unwrap();
    assert!(last_above + 1 < gm.len(), "gamma_minus never settled");
    assert_eq!(p.gamma_minus_settled_tick, Some(last_above as u64 + 1));
    // Within 2 m everyone reaches everyone at every tick here, and nobody is ever alone.
    assert_eq!(p.graph.connected_ticks, p.ticks);
    assert_eq!(p.graph.first_disconnected_tick, None);
    assert!(
        p.graph.min_degree >= 1 && p.graph.mean_degree < 7.0,
        "{:?}",
        p.graph
    );
    // The agents' estimates spread while the formation forms and agree once it has.
    assert!(p.s_o_spread_max > 10.0 * p.s_o_spread_final, "{p:?}");
}

/// A config added to configs/ must get a test here, or in tests/failover.rs for the failover
/// configs, or in tests/ros2.rs for the ROS 2 one (and so must run and pass).
#[test]
fn every_config_in_configs_is_covered() {
    let mut found: Vec<String> = std::fs::read_dir(repo().join("configs"))
        .unwrap()
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".toml"))
                .map(str::to_string)
        })
        .collect();
    found.sort();
    assert_eq!(
        found,
        [
            "failover-kill",
            "failover-liar",
            "fig2-example1",
            "fig2-example2",
            "fig2-example3",
            "fig3-circle",
            "fig3-compare",
            "partial-view",
            "remark5-rule",
            "remark5-scale",
            "remark5-switch",
            "unicycle",
            "unicycle-ros2"
        ],
        "add a test for each new config"
    );
}
