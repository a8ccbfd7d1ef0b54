use super::*;
use enclose_core::contracts::report::InvariantReport;
use enclose_core::wire::{Header, NodeId};
use enclose_core::Vec2;

use crate::fixture::{state, CONFIG};

/// Drive the analyzer with the exact law (agents' telemetry included); then with one
/// agent that moves wrongly and reports a wrong estimate.
fn run(perturb: bool) -> Vec<InvariantReport> {
    let config = Config::from_toml_str(CONFIG).unwrap();
    let pattern = config.pattern.clone();
    let ctrl = config.law.controller().unwrap();
    let mut q = config.initial.clone();
    let target = Vec2::new(1.0, 0.7);
    let mut an = Analyzer::new(config);
    for tick in 0..=3u64 {
        let mut tele = Vec::new();
        let u: Vec<Vec2> = (0..3)
            .map(|k| {
                let rel: Vec<Vec2> = q.iter().map(|p| p - q[k]).collect();
                let f = enclose_core::pattern_fit::fit(&pattern, &rel).unwrap();
                let mut u = ctrl.command(&pattern, k, &f, target - q[k]);
                let mut s_o = f.s_o;
                if perturb && k == 1 {
                    u *= 1.5;
                    s_o *= 1.1;
                }
                tele.push(Telemetry {
                    header: Header::new(NodeId::Agent(k as u32), tick, tick),
                    alpha_o: f.alpha_o,
                    s_o,
                    rejected: 0,
                    degenerate: 0,
                    exclusions: Vec::new(),
                });
                u
            })
            .collect();
        // Telemetry of a tick arrives before its state, as in lockstep.
        for t in &tele {
            an.telemetry(t);
        }
        an.push(&state(tick, &q, &u, tick == 3));
        for (p, u) in q.iter_mut().zip(&u) {
            *p += u * 0.01;
        }
    }
    an.invariants(true)
}

/// A declared freeze: the liveness checks are `unknown` while the frozen agent's
/// commands are not applied, and hold again (re-anchored) once they are.
#[test]
fn a_declared_fault_makes_liveness_unknown_then_checked_again() {
    let text = CONFIG.replace("steps = 3", "steps = 6")
        + "[[faults]]\nkind = \"freeze\"\nstart = 0.01\nduration = 0.02\nagents = [0]\n";
    let config = Config::from_toml_str(&text).unwrap();
    let pattern = config.pattern.clone();
    let ctrl = config.law.controller().unwrap();
    let mut q = config.initial.clone();
    let target = Vec2::new(1.0, 0.7);
    let mut an = Analyzer::new(config);
    let mut statuses = Vec::new();
    for tick in 0..=6u64 {
        let frozen = (1..3).contains(&tick);
        let u: Vec<Vec2> = (0..3)
            .map(|k| {
                let rel: Vec<Vec2> = q.iter().map(|p| p - q[k]).collect();
                let f = enclose_core::pattern_fit::fit(&pattern, &rel).unwrap();
                if frozen && k == 0 {
                    Vec2::zeros()
                } else {
                    ctrl.command(&pattern, k, &f, target - q[k])
                }
            })
            .collect();
        let mut st = state(tick, &q, &u, tick == 6);
        if frozen {
            st.missed = vec![0];
        }
        an.push(&st);
        let scale = an
            .invariants(false)
            .into_iter()
            .find(|i| i.name == "scale")
            .unwrap();
        statuses.push(scale.status);
        for (p, u) in q.iter_mut().zip(&u) {
            *p += u * 0.01;
        }
    }
    use enclose_core::contracts::report::InvariantStatus::{Holds, Unknown};
    // Tick 0: nothing to compare yet; ticks 2, 3: the steps out of frozen ticks 1, 2.
    assert_eq!(
        statuses,
        vec![Unknown, Holds, Unknown, Unknown, Holds, Holds, Holds]
    );
    let f = an.faults().next().unwrap();
    assert_eq!((f.recovered_tick, f.commands_lost), (Some(3), 2));
}

/// A lost state is a violation in lockstep, transport health in realtime.
#[test]
fn a_gap_in_the_ticks_counts_by_mode() {
    for (mode, holds) in [("lockstep", false), ("realtime", true)] {
        let config = Config::from_toml_str(
            &CONFIG.replace("steps = 3", &format!("steps = 3\nmode = \"{mode}\"")),
        )
        .unwrap();
        let q = config.initial.clone();
        let zero = vec![Vec2::zeros(); 3];
        let mut an = Analyzer::new(config);
        for tick in [0, 1, 3] {
            an.push(&state(tick, &q, &zero, tick == 3));
        }
        assert_eq!(an.ticks_missing(), 1);
        an.mark_ended();
        let ticks = an
            .invariants(false)
            .into_iter()
            .find(|i| i.name == "ticks")
            .unwrap();
        assert_eq!(ticks.holds, holds, "{mode}");
    }
}

#[test]
fn the_exact_law_passes_and_a_wrong_agent_is_caught() {
    let good = run(false);
    assert!(good.iter().all(|i| i.holds), "{good:#?}");
    assert!(
        good.iter()
            .find(|i| i.name == "agreement-scale")
            .unwrap()
            .checked
            == 12
    );
    let bad = run(true);
    let failed: Vec<&str> = bad
        .iter()
        .filter(|i| !i.holds)
        .map(|i| i.name.as_str())
        .collect();
    assert!(
        failed.contains(&"scale") || failed.contains(&"angle"),
        "{failed:?}"
    );
    assert!(failed.contains(&"centroid"), "{failed:?}");
    assert!(failed.contains(&"agreement-scale"), "{failed:?}");
    let agree = bad.iter().find(|i| i.name == "agreement-scale").unwrap();
    assert_eq!(agree.violation_intervals, vec![(0, 3)]);
}

/// The invariants follow from the config: the law's promises (their sentences by law),
/// the formation tick by tick only where its law is exact, liveness by clock mode.
#[test]
fn the_invariants_are_chosen_from_the_config() {
    let after_one_tick = |text: &str| {
        let config = Config::from_toml_str(text).unwrap();
        let q = config.initial.clone();
        let mut an = Analyzer::new(config);
        assert!(
            an.invariants(true).is_empty(),
            "nothing before the first tick"
        );
        an.push(&state(0, &q, &[Vec2::zeros(); 3], false));
        an.invariants(true)
    };
    let names = |r: &[InvariantReport]| r.iter().map(|i| i.name.clone()).collect::<Vec<_>>();
    let find =
        |r: &[InvariantReport], name: &str| r.iter().find(|i| i.name == name).unwrap().clone();
    let fixed = after_one_tick(CONFIG);
    assert_eq!(
        names(&fixed),
        [
            "scale",
            "angle",
            "centroid",
            "formation",
            "agent-collisions",
            "target-collisions",
            "agreement-scale",
            "agreement-angle",
            "commands",
            "ticks"
        ]
    );
    assert!(find(&fixed, "formation").margin_series.is_some());
    assert_eq!(find(&fixed, "scale").prediction, "s_o constant (Lemma 5.1)");
    let realtime = after_one_tick(&CONFIG.replace("steps = 3", "steps = 3\nmode = \"realtime\""));
    assert_eq!(names(&realtime), names(&fixed));
    let formation = find(&realtime, "formation");
    assert!(formation.margin_series.is_none() && formation.checked == 0);
    assert!(formation
        .prediction
        .starts_with("gamma_minus decays exponentially"));
    assert!(find(&realtime, "ticks").prediction.contains("realtime"));
    let rotating =
        after_one_tick(&CONFIG.replace("law = \"fixed\"", "law = \"rotating\"\ndalpha = 0.3"));
    assert!(find(&rotating, "scale")
        .prediction
        .starts_with("s_o grows by"));
    assert!(find(&rotating, "angle")
        .prediction
        .contains("atan(K_c dt tan(dalpha))"));
}
