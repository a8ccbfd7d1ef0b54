//! Every sentence the monitor writes is true: for every law and every way its
//! preconditions can hold or fail, real runs whose report.md, held predictions and measured
//! claims never call `s_o` or `alpha_o` constant when the same run's trajectory.csv has it
//! move by more than the tolerance the report itself gives.

use crate::common::*;

/// The sensing of each precondition case, and whether the law's theory holds under it.
struct Case {
    name: &'static str,
    sensing: &'static str,
    normalise: bool,
}

const PAPER_CASES: [Case; 4] = [
    Case {
        name: "metric",
        sensing: "frames = \"random\"\nseed = 2",
        normalise: false,
    },
    Case {
        name: "equal-scales",
        sensing: "frames = \"random\"\nscales = [2.0, 2.0, 2.0]\nseed = 2",
        normalise: false,
    },
    Case {
        name: "normalised",
        sensing: "frames = \"random\"\nscales = [0.6, 1.0, 1.7]\nseed = 2",
        normalise: true,
    },
    Case {
        name: "unequal",
        sensing: "frames = \"random\"\nscales = [0.6, 1.0, 1.7]\nseed = 2",
        normalise: false,
    },
];

const ENCIRCLE_CASES: [Case; 3] = [
    Case {
        name: "metric",
        sensing: "frames = \"random\"\nseed = 2",
        normalise: false,
    },
    Case {
        name: "scaled",
        sensing: "frames = \"random\"\nscales = [1.3, 1.3, 1.3]\nseed = 2",
        normalise: false,
    },
    Case {
        name: "normalised",
        sensing: "frames = \"random\"\nseed = 2",
        normalise: true,
    },
];

/// The largest relative change of `s_o` from its first value, and the largest change of
/// `alpha_o` (unwrapped), over the run's trajectory.csv.
fn moved(dir: &std::path::Path) -> (f64, f64) {
    let (header, rows) = trajectory(dir);
    let (s, a) = (column(&header, "s_o"), column(&header, "alpha_o"));
    let s0 = rows[0][s];
    let mut unwrapped = 0.0f64;
    let mut largest = (0.0f64, 0.0f64);
    for w in rows.windows(2) {
        let d = w[1][a] - w[0][a];
        unwrapped +=
            (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        largest.0 = largest.0.max((w[1][s] / s0 - 1.0).abs());
        largest.1 = largest.1.max(unwrapped.abs());
    }
    largest
}

/// What the monitor asserts of a run: report.md, and in report.json the predictions of the
/// checks that held and the claims' measured sentences (not `claim`, which is the
/// theory's statement, labelled as such).
fn said(dir: &std::path::Path, r: &serde_json::Value) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_to_string(dir.join("report.md"))
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    for i in r["invariants"].as_array().unwrap() {
        if i["status"] == "holds" {
            out.push(i["prediction"].as_str().unwrap().to_string());
        }
    }
    for c in r["claims"].as_array().into_iter().flatten() {
        out.push(c["sentence"].as_str().unwrap().to_string());
    }
    out
}

/// No sentence calls a quantity constant that moved more than the report's tolerance for
/// it; returns how many sentences did call one constant.
fn check_constant_claims(label: &str, dir: &std::path::Path, r: &serde_json::Value) -> usize {
    let tol = &r["summary"]["tolerances"];
    let (scale_tol, angle_tol) = (
        tol["scale_rel"].as_f64().unwrap(),
        tol["angle_rad"].as_f64().unwrap(),
    );
    let (s_moved, a_moved) = moved(dir);
    let mut constant = 0;
    for line in said(dir, r) {
        if line.contains("s_o constant") {
            constant += 1;
            assert!(
                s_moved <= scale_tol,
                "{label}: says {line:?} but s_o moved {s_moved:.3e} (tolerance {scale_tol:.3e})"
            );
        }
        if line.contains("alpha_o constant") {
            constant += 1;
            assert!(
                a_moved <= angle_tol,
                "{label}: says {line:?} but alpha_o moved {a_moved:.3e} (tolerance {angle_tol:.3e})"
            );
        }
    }
    constant
}

fn claim<'a>(r: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    r["claims"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no claim {name} in {}", r["claims"]))
}

fn names(r: &serde_json::Value) -> Vec<String> {
    r["invariants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["name"].as_str().unwrap().to_string())
        .collect()
}

/// The paper's three laws under every precondition case.
#[test]
fn no_report_of_a_paper_law_calls_constant_what_moved() {
    let dir = tempfile::tempdir().unwrap();
    let mut constant = 0;
    for law in ["fixed", "rotating", "rotating-sampled"] {
        for case in &PAPER_CASES {
            let label = format!("{law}-{}", case.name);
            let mut text = three_agents(&label, law, 0.5, 300, "", case.sensing);
            if case.normalise {
                text = text.replace("[swarm]", "[swarm]\nnormalise = [0, 1]");
            }
            let config = write_config(dir.path(), &format!("{label}.toml"), &text);
            let out = dir.path().join(&label);
            let r = run_passing(&config, &out, &label);
            constant += check_constant_claims(&label, &out, &r);
            let inside = r["law_preconditions"][0]["holds"] == true;
            assert_eq!(inside, case.name != "unequal", "{label}");
            let md = std::fs::read_to_string(out.join("report.md")).unwrap();
            let head = format!(
                "# Run `{label}`: PASS, outside the theory of law `{law}` (equal-gains fails)\n"
            );
            assert_eq!(md.starts_with(&head), !inside, "{label}: {md}");
            // Outside the theory the checks say they are of one step with each agent's
            // own gain, and Lemma 5.1 is a measurement that does not apply.
            let n = names(&r);
            for (theory, step) in [("scale", "scale-step"), ("angle", "angle-step")] {
                assert_eq!(n.contains(&theory.to_string()), inside, "{label}: {n:?}");
                assert_eq!(n.contains(&step.to_string()), !inside, "{label}: {n:?}");
            }
            let lemma = claim(&r, "lemma-5.1");
            let applies = inside && law != "rotating";
            assert_eq!(lemma["applies"], applies, "{label}: {lemma}");
            // One stretch, no fault: the measurement is the trajectory's own.
            let measured = lemma["measured"].as_f64().unwrap();
            let (s_moved, _) = moved(&out);
            assert!(
                (measured - s_moved).abs() <= 1e-12 * s_moved.max(1.0),
                "{label}: {measured} vs {s_moved}"
            );
            if !applies {
                assert!(lemma["sentence"]
                    .as_str()
                    .unwrap()
                    .contains("does not apply"));
            }
        }
    }
    // Inside the theory the metric and normalised fixed runs do say so, truly.
    assert!(
        constant >= 4,
        "{constant} sentences called something constant"
    );
}

/// `encircle` under its precondition (metric sensing) and outside it (unknown scales,
/// normalising): inside, its ring is checked; outside, measured and not checked.
#[test]
fn encircle_outside_its_theory_measures_its_ring() {
    let dir = tempfile::tempdir().unwrap();
    for case in &ENCIRCLE_CASES {
        let label = format!("encircle-{}", case.name);
        let text = three_agents(&label, "encircle", 0.0, 1200, "", case.sensing)
            .replace(
                "gain = 1.0\ndalpha = 0\n",
                if case.normalise {
                    "normalise = [0, 1]\n"
                } else {
                    ""
                },
            )
            .replace(
                "velocity = [0.0, 0.0]\namplitude = [0.5, 0.5]",
                "velocity = [0.0, 0.0]\namplitude = [0.1, 0.1]",
            )
            + "[law]\nradius = 1.0\nomega = 0.4\nk_radius = 1.0\nk_phase = 1.0\n";
        let config = write_config(dir.path(), &format!("{label}.toml"), &text);
        let out = dir.path().join(&label);
        let r = run_passing(&config, &out, &label);
        assert_eq!(check_constant_claims(&label, &out, &r), 0, "{label}");
        let inside = case.name == "metric";
        assert_eq!(r["law_preconditions"][0]["holds"], inside, "{label}");
        let n = names(&r);
        for ring in ["radius", "gaps", "angular-speed"] {
            assert_eq!(n.contains(&ring.to_string()), inside, "{label}: {n:?}");
            if !inside {
                let c = claim(&r, ring);
                assert_eq!(c["applies"], false, "{label}: {c}");
                assert!(
                    c["sentence"].as_str().unwrap().contains("does not apply"),
                    "{label}: {c}"
                );
            }
        }
    }
}
