//! `enclose compare` end to end with the real binaries over Zenoh on loopback: the paper law
//! and the `encircle` baseline from one state (Fig. 3's setup), the baseline's own
//! convergence, and the precondition report of a run outside a law's theory.

use crate::common::*;
use std::time::Duration;

/// The agent and target columns of a trajectory's rows.
fn positions(header: &[String], rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let cols: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("agent") || h.starts_with("target"))
        .map(|(i, _)| i)
        .collect();
    rows.iter()
        .map(|r| cols.iter().map(|&i| r[i]).collect())
        .collect()
}

/// `enclose compare` with `args`, which must pass: its stdout.
fn compare_passing(args: &[&std::ffi::OsStr]) -> String {
    let mut cmd = enclose();
    cmd.arg("compare").args(args);
    let o = run_with_timeout(cmd, Duration::from_secs(500));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

/// The agents' mean speed over the step out of row `k` of a trajectory.
fn mean_speed(header: &[String], rows: &[Vec<f64>], k: usize) -> f64 {
    let t = column(header, "t");
    let dt = rows[k + 1][t] - rows[k][t];
    let agents: Vec<usize> = (0..)
        .map_while(|i| header.iter().position(|h| *h == format!("agent{i}_x")))
        .collect();
    agents
        .iter()
        .map(|&x| (rows[k + 1][x] - rows[k][x]).hypot(rows[k + 1][x + 1] - rows[k][x + 1]) / dt)
        .sum::<f64>()
        / agents.len() as f64
}

#[test]
fn fig3_compare_runs_both_laws_from_one_state_and_the_baseline_converges() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let fig3 = repo().join("configs/fig3-compare.toml");
    let stdout = compare_passing(&[fig3.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    let (paper, base) = (out.join("rotating-sampled"), out.join("encircle"));
    let (rp, rb) = (report(&paper), report(&base));
    assert_eq!(
        (&rp["verdict"], &rb["verdict"]),
        (&"pass".into(), &"pass".into())
    );
    assert_eq!(rb["law"], "encircle");
    // The baseline's own guarantees, checked by the monitor at the end of the run.
    for name in ["radius", "gaps", "angular-speed"] {
        let i = invariant(&rb, name);
        assert_eq!(i["status"], "holds", "{name}: {i}");
    }
    // Matched as the paper describes: the paper law's ring (s_o(0), |c_i| = 1) and its turn.
    let derived: toml::Table =
        toml::from_str(&std::fs::read_to_string(base.join("config.toml")).unwrap()).unwrap();
    let radius = derived["law"]["radius"].as_float().unwrap();
    let s_o0 = rp["summary"]["s_o_initial"].as_f64().unwrap();
    assert!((radius - s_o0).abs() < 1e-12, "{radius} vs {s_o0}");
    let omega = derived["law"]["omega"].as_float().unwrap();
    assert!((omega - 0.6f64.tan()).abs() < 1e-12);
    let ring = &rb["summary"]["ring_final"];
    assert!(
        (ring["radius_mean"].as_f64().unwrap() - radius).abs() < 0.01 * radius,
        "{ring}"
    );
    assert!(
        (ring["angular_speed"].as_f64().unwrap() - omega).abs() < 0.01 * omega,
        "{ring}"
    );
    // The two runs really share their initial state and the target's path, tick by tick.
    let (hp, rows_p) = trajectory(&paper);
    let (hb, rows_b) = trajectory(&base);
    assert_eq!(hp, hb);
    let (pp, pb) = (positions(&hp, &rows_p), positions(&hb, &rows_b));
    assert_eq!(pp[0], pb[0], "initial positions and target");
    let target = |rows: &[Vec<f64>]| -> Vec<(f64, f64)> {
        let i = column(&hp, "target_x");
        rows.iter().map(|r| (r[i], r[i + 1])).collect()
    };
    assert_eq!(target(&rows_p), target(&rows_b), "target path");
    assert_ne!(pp.last(), pb.last(), "two different laws moved the team");
    // Matched as the paper did (configs/fig3-compare.toml says `[compare] match = true`):
    // measured here from the runs' own trajectories, the mean agent speeds over the first
    // 0.1 s within 5 %, the final radius and angular speed within 1 %.
    let initial_speed = |h: &[String], rows: &[Vec<f64>]| {
        (0..10).map(|k| mean_speed(h, rows, k)).sum::<f64>() / 10.0
    };
    let (sp, sb) = (initial_speed(&hp, &rows_p), initial_speed(&hb, &rows_b));
    assert!((sb - sp).abs() <= 0.05 * sp, "initial speeds {sb} vs {sp}");
    let paper_ring = &rp["summary"]["ring_final"];
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    assert!(
        (f(ring, "radius_mean") - f(paper_ring, "radius_mean")).abs()
            <= 0.01 * f(paper_ring, "radius_mean")
    );
    assert!(
        (f(ring, "angular_speed") - f(paper_ring, "angular_speed")).abs()
            <= 0.01 * f(paper_ring, "angular_speed")
    );
    // The derived gains ran too, and are not the matched ones: their speed is off by more.
    let derived_dir = out.join("encircle-derived");
    let d: toml::Table =
        toml::from_str(&std::fs::read_to_string(derived_dir.join("config.toml")).unwrap()).unwrap();
    assert_eq!(d["law"]["k_radius"].as_float(), Some(1.0));
    assert_ne!(derived["law"]["k_radius"].as_float(), Some(1.0));
    let (hd, rows_d) = trajectory(&derived_dir);
    let sd = initial_speed(&hd, &rows_d);
    assert!((sd - sp).abs() > (sb - sp).abs(), "{sd} {sb} {sp}");
    // The comparison: a table row per run, the matching's runs, the claim under both gains,
    // the series per tick, the plot.
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    for needle in [
        "| `rotating-sampled` | gain 1 1/s, dalpha 0.6 rad | pass |",
        "| `encircle` | k_radius ",
        "| `encircle-derived` | k_radius 1.0000, k_phase 1.0000 1/s",
        "baseline runs (",
        "Against `encircle` (",
        "Against `encircle-derived` (",
    ] {
        assert!(md.contains(needle), "missing {needle:?} in {md}");
    }
    let stdout_runs = stdout.matches("enclose compare: running").count();
    assert!(
        md.contains(&format!("It took {} baseline runs", stdout_runs - 1)),
        "{md}\n{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert!(csv.starts_with("t,rotating-sampled_gamma,rotating-sampled_gamma_minus,encircle_gamma,encircle_gamma_minus,encircle-derived_gamma,encircle-derived_gamma_minus,rotating-sampled_speed,encircle_speed,encircle-derived_speed,target_speed\n"), "{}", &csv[..300]);
    assert_eq!(csv.lines().count(), rows_p.len() + 1);
    // The speed columns are the trajectories' steps.
    let second: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let speed0: f64 = second[7].parse().unwrap();
    let step0 = mean_speed(&hp, &rows_p, 0);
    assert!((speed0 - step0).abs() < 1e-9, "{speed0} vs {step0}");
    assert!(image::open(out.join("compare.png")).is_ok());
}

/// `--derived` runs the derived gains as they are, whatever `[compare]` says: two runs, the
/// baseline in `DIR/encircle` with `k_radius = k_phase = K_c`, and no search; `--match`
/// with two configs is refused before anything runs.
#[test]
fn compare_derived_runs_the_derived_gains_and_match_needs_one_config() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/fig3-compare.toml"))
        .unwrap()
        .replace("steps = 2000", "steps = 1000");
    let config = write_config(dir.path(), "short.toml", &text);
    let out = dir.path().join("cmp");
    let stdout = compare_passing(&[
        config.as_os_str(),
        "--derived".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(
        stdout.matches("enclose compare: running").count(),
        2,
        "{stdout}"
    );
    let base: toml::Table =
        toml::from_str(&std::fs::read_to_string(out.join("encircle/config.toml")).unwrap())
            .unwrap();
    assert_eq!(base["law"]["k_radius"].as_float(), Some(1.0));
    assert!(
        base.get("compare").is_none(),
        "the baseline's config has no [compare]"
    );
    assert!(!out.join("match").exists() && !out.join("encircle-derived").exists());
    let mut cmd = enclose();
    cmd.arg("compare")
        .arg(&config)
        .arg(&config)
        .arg("--match")
        .arg("--out")
        .arg(dir.path().join("two"));
    let o = run_with_timeout(cmd, Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--match tunes"), "{stderr}");
    assert!(
        !dir.path().join("two/rotating-sampled").exists(),
        "nothing was run"
    );
}

#[test]
fn compare_refuses_configs_that_do_not_share_their_start() {
    let dir = tempfile::tempdir().unwrap();
    let a = three_agents("cmp-a", "fixed", 0.0, 10, "", "");
    let b = a
        .replace("[0.1, 0.2], [1.3", "[0.2, 0.2], [1.3")
        .replace("cmp-a", "cmp-b");
    let (pa, pb) = (
        write_config(dir.path(), "a.toml", &a),
        write_config(dir.path(), "b.toml", &b),
    );
    let mut cmd = enclose();
    cmd.arg("compare")
        .arg(&pa)
        .arg(&pb)
        .arg("--out")
        .arg(dir.path().join("out"));
    let o = run_with_timeout(cmd, Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("initial positions"), "{stderr}");
    assert!(!dir.path().join("out/fixed").exists(), "nothing was run");
}

/// Unequal measurement scales without `normalise`: each agent acts with its own gain
/// `K_c r_k`, outside Lemma 5.1-5.2 and Theorem 5.4. The report says so, with the reason,
/// and still checks what holds, under names that say what they are: the one-step
/// predictions with each agent's own gain (`scale-step`, ...), the collisions, the agents'
/// estimates. What the Lemmas claim is measured, not checked: s_o and alpha_o moved.
#[test]
fn an_unequal_gain_run_says_it_is_outside_the_theory() {
    let dir = tempfile::tempdir().unwrap();
    let text = three_agents("unequal", "fixed", 0.0, 200, "", "scales = [1.0, 2.0, 0.5]");
    let config = write_config(dir.path(), "unequal.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "unequal");
    let p = &r["law_preconditions"][0];
    assert_eq!(
        (&p["name"], &p["holds"]),
        (&"equal-gains".into(), &false.into()),
        "{r}"
    );
    assert!(p["reason"].as_str().unwrap().contains("normalise"), "{p}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("outside the theory of law `fixed`"), "{md}");
    for name in [
        "scale-step",
        "angle-step",
        "centroid-step",
        "agent-collisions",
        "agreement-scale",
    ] {
        assert_eq!(invariant(&r, name)["status"], "holds", "{name}");
    }
    let names: Vec<&str> = r["invariants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["name"].as_str().unwrap())
        .collect();
    for claimed in ["formation", "scale", "angle", "centroid"] {
        assert!(
            !names.contains(&claimed),
            "{claimed} is the theory's, which needs one gain: {names:?}"
        );
    }
    // Lemma 5.1 as a measurement: s_o moved, as trajectory.csv says, and the report says by
    // how much and why the Lemma does not apply.
    let (header, rows) = trajectory(&out);
    let c = column(&header, "s_o");
    let s: Vec<f64> = rows.iter().map(|row| row[c]).collect();
    let moved = s.iter().map(|x| (x / s[0] - 1.0).abs()).fold(0.0, f64::max);
    let lemma = r["claims"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "lemma-5.1")
        .unwrap();
    assert_eq!(lemma["applies"], false, "{lemma}");
    let measured = lemma["measured"].as_f64().unwrap();
    assert!(
        moved > 1e-3 && (measured - moved).abs() < 1e-12,
        "{measured} vs {moved}"
    );
    let sentence = lemma["sentence"].as_str().unwrap();
    assert!(
        sentence.starts_with("s_o moved ")
            && sentence.ends_with("(Lemma 5.1 does not apply: unequal effective gains)"),
        "{sentence}"
    );
    assert!(md.contains(sentence), "{md}");
    assert!(!md.contains("s_o constant"), "{md}");
    // The same config with normalising is inside the theory again.
    let inside = text.replace("[swarm]", "[swarm]\nnormalise = [0, 1]");
    let config = write_config(dir.path(), "inside.toml", &inside);
    let r = run_passing(&config, &dir.path().join("inside"), "unequal-inside");
    assert_eq!(r["law_preconditions"][0]["holds"], true);
}
