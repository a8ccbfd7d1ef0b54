//! Failover in a pure in-process lockstep simulation ([`sim`]): every agent a real `Brain`,
//! no processes and no Zenoh. The end-to-end runs are in the root package's tests.

use crate::sim::*;
use enclose_core::config::Config;

/// Eight agents in a square, random frames, a sinusoidal target (fig2-example1): one agent
/// stops at tick 500 and every other excludes it on one tick, `window` ticks later; the
/// survivors re-form (gamma_minus over the reduced pattern below 1e-6 of its value at the
/// exclusion); a second failure at tick 1500 likewise. (The clearance is off: the survivors
/// then re-form exactly as the theory says; see the next test for it on.)
#[test]
fn every_agent_excludes_a_stopped_robot_on_the_same_tick_and_the_survivors_reform() {
    let config = with_failover(
        &repo_config("fig2-example1.toml"),
        "window = 10\nclearance = 0.0",
        2600,
    );
    let mut sim = Sim::new(config);
    sim.fates = vec![(5, 500, Fate::Killed), (2, 1500, Fate::Killed)];
    for (agent, stop, others) in [
        (5, 500, vec![0, 1, 2, 3, 4, 6, 7]),
        (2, 1500, vec![0, 1, 3, 4, 6, 7]),
    ] {
        sim.run_to(stop + 40);
        let seen = sim.excluded(agent);
        let observers: Vec<usize> = seen.iter().map(|e| e.0).collect();
        assert_eq!(
            observers, others,
            "every survivor excludes agent {agent}, once: {seen:?}"
        );
        assert!(
            seen.iter().all(|e| e.1 == stop + 10),
            "on tick {}: {seen:?}",
            stop + 10
        );
        let g0 = sim.gamma_minus(&others);
        sim.run_to(stop + 800);
        let g = sim.gamma_minus(&others);
        assert!(
            g < 1e-6 * g0,
            "agent {agent}: gamma_minus {g:e} after {g0:e}"
        );
    }
    assert_eq!(
        sim.exclusions.len(),
        7 + 6,
        "no one else: {:?}",
        sim.exclusions
    );
    for (_, _, _, residual) in &sim.exclusions {
        assert!((residual.unwrap() - 1.0).abs() < 1e-9, "{residual:?}");
    }
}

/// A rotating ring (fig2-example1 under the sampled rotating law, as the campaign's
/// `failover-kill` runs it) sweeps through the place where a robot stopped: with
/// the clearance on (three agent radii by default) no survivor comes nearer than it, and no
/// survivor steering clear is taken for a failure, since every agent predicts every teammate
/// with the same rule.
#[test]
fn survivors_steer_clear_of_a_stopped_robot_and_are_not_suspected_for_it() {
    let text = repo_config("fig2-example1.toml").replacen(
        "law = \"fixed\"",
        "law = \"rotating-sampled\"\ndalpha = 0.3",
        1,
    );
    let config = with_failover(&text, "window = 10", 3000);
    let clearance = config.failover.unwrap().clearance_m;
    assert_eq!(clearance, 3.0 * config.safety.agent_radius);
    let mut sim = Sim::new(config);
    let (dead, stop) = (6, 200);
    sim.fates = vec![(dead, stop, Fate::Killed)];
    let mut closest = f64::INFINITY;
    for tick in stop + 20..3000 {
        sim.run_to(tick);
        for j in (0..sim.q.len()).filter(|&j| j != dead) {
            closest = closest.min((sim.q[j] - sim.q[dead]).norm());
        }
    }
    assert!(
        closest < 2.0 * clearance,
        "the ring never came near the stopped robot ({closest}): the rule was not tried"
    );
    assert!(closest >= clearance - 1e-9, "a survivor came to {closest}");
    assert_eq!(
        sim.exclusions.len(),
        sim.q.len() - 1,
        "only the stopped robot, by every survivor: {:?}",
        sim.exclusions
    );
    eprintln!("closest approach to the stopped robot {closest:.4} (clearance {clearance})");
}

/// A robot whose commands are dropped still observes: it finds its own error (every
/// teammate seems to move by minus its motion) and excludes itself on the tick the others
/// exclude it; then it commands zero. With 3 agents (2 teammates, no fit of its own error)
/// the common mode says the same.
#[test]
fn a_robot_whose_commands_are_dropped_excludes_itself_on_the_tick_the_others_exclude_it() {
    for (config, agent, stop) in [
        ("fig2-example1.toml", 4, 600),
        ("fig2-example3.toml", 0, 700),
    ] {
        let mut sim = Sim::new(with_failover(&repo_config(config), "window = 10", 2000));
        sim.fates = vec![(agent, stop, Fate::Dropped)];
        sim.run_to(stop + 100);
        let seen = sim.excluded(agent);
        let n = sim.q.len();
        assert_eq!(
            seen.len(),
            n,
            "{config}: everyone, itself included: {seen:?}"
        );
        assert!(seen.iter().all(|e| e.1 == stop + 10), "{config}: {seen:?}");
        assert_eq!(sim.exclusions.len(), n, "{config}: no one else");
        let me = sim.brains[agent].failover.as_ref().unwrap();
        assert!(me.is_stopped());
        assert_eq!(me.exclusions().len(), 1);
        assert_eq!(
            (me.exclusions()[0].agent, me.exclusions()[0].tick),
            (agent as u32, stop + 10)
        );
    }
}

/// A healthy run of each paper config with failover on never excludes anyone; noise-free,
/// the healthy residual floor is rounding. fig2-example2 (noise 0.005 at dt 0.01, unknown
/// time-varying scales, normalised) over 50 seeds with the settings ARCHITECTURE.md gives.
#[test]
fn a_healthy_run_of_every_paper_config_never_excludes() {
    for config in [
        "fig2-example1.toml",
        "fig2-example3.toml",
        "fig3-circle.toml",
    ] {
        let mut sim = Sim::new(with_failover(&repo_config(config), "window = 10", 2000));
        sim.run_to(2000);
        assert!(sim.exclusions.is_empty(), "{config}: {:?}", sim.exclusions);
        assert!(
            sim.peak < 1e-10,
            "{config}: healthy residual floor {:e}",
            sim.peak
        );
        assert_eq!(
            sim.judging,
            Some(1),
            "{config}: metric, judging from the first step"
        );
    }
    let text = repo_config("fig2-example2.toml");
    let mut peak: f64 = 0.0;
    for seed in 0..50 {
        let mut sim = Sim::new(with_failover(&regex_seed(&text, seed), NOISY, 2000));
        sim.run_to(2000);
        assert!(
            sim.exclusions.is_empty(),
            "seed {seed}: {:?}",
            sim.exclusions
        );
        assert!(
            sim.judging.is_some_and(|t| t <= 160),
            "seed {seed}: {:?}",
            sim.judging
        );
        peak = peak.max(sim.peak);
    }
    assert!(
        peak < 0.5,
        "the healthy residual stays below the threshold: {peak}"
    );
}

/// The settings for fig2-example2's noise (ARCHITECTURE.md, "Failover").
const NOISY: &str = "window = 20\naverage = 150";

/// With noise a failure is still excluded by every survivor, within `window + average`
/// ticks, the ticks spread by the noise.
#[test]
fn with_noise_every_survivor_excludes_a_stopped_robot_within_window_and_average() {
    let text = repo_config("fig2-example2.toml");
    for (seed, agent) in [(2, 3), (5, 1)] {
        let mut sim = Sim::new(with_failover(&regex_seed(&text, seed), NOISY, 2000));
        sim.fates = vec![(agent, 800, Fate::Killed)];
        sim.run_to(1200);
        let seen = sim.excluded(agent);
        assert_eq!(seen.len(), 5, "seed {seed}: every survivor: {seen:?}");
        assert!(
            seen.iter().all(|e| e.1 > 800 && e.1 <= 800 + 20 + 150),
            "{seen:?}"
        );
        assert_eq!(sim.exclusions.len(), 5, "no one else: {:?}", sim.exclusions);
    }
}

/// With failover on and no failure the team moves exactly as without it: the agent's own
/// command is the one the plain law gives, bit for bit.
#[test]
fn failover_changes_nothing_until_it_excludes() {
    for config in [
        "fig2-example1.toml",
        "fig2-example2.toml",
        "fig3-circle.toml",
    ] {
        let text = repo_config(config);
        let mut with = Sim::new(with_failover(&text, "window = 10\naverage = 50", 600));
        let mut without = Sim::new(Config::from_toml_str(&text).unwrap());
        with.run_to(600);
        without.run_to(600);
        assert!(with.exclusions.is_empty(), "{config}");
        assert_eq!(with.q, without.q, "{config}");
    }
}

/// A liar: a teammate with valid credentials that lies about nothing but moves by another
/// law (Controller 2 with dalpha 0.05 in a Controller 1 team), or at a constant velocity,
/// from its fault's start: every other agent excludes it, on one tick. Its lie is a small
/// part of its motion while the target moves (its relative residual 0.06 to 0.3 here), so
/// the threshold is the noise-free one of configs/failover-liar.toml, 0.05 (the healthy
/// residuals are rounding, 1e-12).
#[test]
fn a_liar_is_excluded_by_every_other_agent() {
    let base = repo_config("fig2-example1.toml")
        .replace(
            "[target]",
            "[swarm.failover]\nwindow = 10\nthreshold = 0.05\n\n[target]",
        )
        .replace("steps = 2000", "steps = 1500");
    for (fault, from) in [
        (
            "kind = \"wrong-law\"\nstart = 5.0\nagents = [3]\nlaw = \"rotating\"\ndalpha = 0.05",
            500,
        ),
        (
            "kind = \"wrong-law\"\nstart = 5.0\nagents = [3]\nvelocity = [0.05, 0.0]",
            500,
        ),
    ] {
        let mut sim = Sim::new(with_fault(&base, fault));
        sim.run_to(1500);
        let seen = sim.excluded(3);
        eprintln!("{fault}: {seen:?}, all {:?}", sim.exclusions);
        let others: Vec<usize> = seen.iter().map(|e| e.0).filter(|&k| k != 3).collect();
        assert_eq!(others, vec![0, 1, 2, 4, 5, 6, 7], "{fault}: {seen:?}");
        let tick = seen[0].1;
        assert!(
            seen.iter().all(|e| e.1 == tick),
            "{fault}: one tick: {seen:?}"
        );
        assert!(tick > from && tick <= from + 100, "{fault}: {seen:?}");
        assert!(
            sim.exclusions.iter().all(|e| e.2 == 3),
            "no one else: {:?}",
            sim.exclusions
        );
    }
}

/// `respread` on a circle: after a kill the three survivors of fig3-circle take three
/// evenly spaced places on the same circle (Controller 2: they keep circling the target) and
/// converge to them.
#[test]
fn respread_survivors_space_themselves_evenly_on_the_circle() {
    let config = with_failover(
        &repo_config("fig3-circle.toml"),
        "window = 10\nrule = \"respread\"",
        2000,
    );
    let mut sim = Sim::new(config);
    sim.fates = vec![(1, 700, Fate::Killed)];
    sim.run_to(710);
    let seen = sim.excluded(1);
    assert_eq!(seen, vec![(0, 710), (2, 710), (3, 710)]);
    let survivors = [0, 2, 3];
    let g0 = sim.gamma_minus(&survivors);
    sim.run_to(1700);
    let g = sim.gamma_minus(&survivors);
    assert!(g < 1e-6 * g0, "gamma_minus {g:e} after {g0:e}");
    // Evenly spaced: every pair of survivors the same distance apart.
    let d = |a: usize, b: usize| (sim.q[a] - sim.q[b]).norm();
    let (d02, d23, d30) = (d(0, 2), d(2, 3), d(3, 0));
    assert!(
        (d02 - d23).abs() < 1e-3 * d02 && (d23 - d30).abs() < 1e-3 * d02,
        "{d02} {d23} {d30}"
    );
}

/// Unknown time-varying scales, normalised, no noise (fig2-example2 without its noise): the
/// detection coordinates are the team's own (divided by its fitted s_o) and the unit is
/// learnt from the transient; a kill is excluded by every survivor on one tick.
#[test]
fn with_unknown_scales_every_survivor_excludes_on_one_tick() {
    let text = repo_config("fig2-example2.toml").replace("noise_std = 0.005", "noise_std = 0.0");
    let mut sim = Sim::new(with_failover(&text, "window = 10", 2000));
    sim.fates = vec![(3, 800, Fate::Killed)];
    sim.run_to(810);
    let seen = sim.excluded(3);
    assert_eq!(seen.len(), 5, "{seen:?}");
    assert!(seen.iter().all(|e| e.1 == 810), "{seen:?}");
    let g0 = sim.gamma_minus(&[0, 1, 2, 4, 5]);
    sim.run_to(1800);
    assert_eq!(sim.exclusions.len(), 5);
    assert!(sim.errors.is_empty(), "{:?}", sim.errors);
    // The effective gain is K_c / |q_0 - q_1| (about 0.8 / s): slower than metric.
    assert!(sim.gamma_minus(&[0, 1, 2, 4, 5]) < 1e-6 * g0);
}

/// Remark 5's switches (configs/remark5-switch.toml: Controller 1, 2, 1, 2 at 3, 6 and 8 s):
/// the schedule is known to every agent, so each predicts its teammates with the law in
/// force at the observation's tick. A healthy run never excludes (the residual floor stays
/// rounding across every switch); a robot stopped while the team turns under Controller 2
/// is excluded by every other agent on one tick, `window` ticks later.
#[test]
fn with_switches_a_healthy_team_is_never_judged_and_a_kill_is_found_on_one_tick() {
    let text = repo_config("remark5-switch.toml");
    let mut healthy = Sim::new(with_failover(&text, "window = 10", 1000));
    healthy.run_to(1000);
    assert!(healthy.exclusions.is_empty(), "{:?}", healthy.exclusions);
    assert!(healthy.peak < 1e-10, "healthy floor {:e}", healthy.peak);
    let mut sim = Sim::new(with_failover(&text, "window = 10", 1000));
    sim.fates = vec![(2, 400, Fate::Killed)];
    sim.run_to(500);
    let seen = sim.excluded(2);
    assert_eq!(
        seen,
        vec![(0, 410), (1, 410), (3, 410), (4, 410)],
        "{:?}",
        sim.exclusions
    );
    assert_eq!(sim.exclusions.len(), 4, "no one else: {:?}", sim.exclusions);
}
