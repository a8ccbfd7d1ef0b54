//! Numbers for the report and for choosing failover's settings, from the in-process
//! simulation: `cargo test -p enclose-agent --test simulated failover_probe -- --ignored --nocapture`
//! with `PROBE`, `FAILOVER`, `SEEDS`, `KILL`, `FAULT` or `CONFIG` set (see each probe).

use crate::sim::*;
use enclose_core::config::Config;

/// Numbers for the report and for choosing the settings (run with `--ignored --nocapture`).
#[test]
#[ignore]
fn probe() {
    let which = std::env::var("PROBE").unwrap_or_else(|_| "fig2-example2.toml".into());
    let failover = std::env::var("FAILOVER").unwrap_or_else(|_| "window = 10".into());
    let seeds: u64 = std::env::var("SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let kill: Option<(usize, u64)> = std::env::var("KILL").ok().map(|s| {
        let (a, t) = s.split_once('@').unwrap();
        (a.parse().unwrap(), t.parse().unwrap())
    });
    let text = repo_config(&which);
    for seed in 0..seeds {
        let seeded = regex_seed(&text, seed);
        let mut sim = Sim::new(with_failover(&seeded, &failover, 2000));
        if let Some((a, t)) = kill {
            sim.fates = vec![(a, t, Fate::Killed)];
        }
        sim.run_to(2000);
        let ticks: Vec<u64> = sim.exclusions.iter().map(|e| e.1).collect();
        let units: Vec<String> = sim
            .brains
            .iter()
            .filter_map(|b| b.failover.as_ref().map(|f| format!("{:.3?}", f.unit())))
            .collect();
        eprintln!(
            "{which} seed {seed}: units {units:?} judging from tick {:?}, peak residual {:.3e} at {:?}, {} exclusions {:?} ticks {:?}..{:?}",
            sim.judging,
            sim.peak,
            sim.peak_at,
            sim.exclusions.len(),
            sim.exclusions.iter().map(|e| (e.0, e.2)).take(8).collect::<Vec<_>>(),
            ticks.iter().min(),
            ticks.iter().max()
        );
    }
}

#[test]
#[ignore]
fn probe_liar() {
    let fault = std::env::var("FAULT").unwrap();
    let which = std::env::var("PROBE").unwrap_or_else(|_| "fig2-example1.toml".into());
    let failover = std::env::var("FAILOVER").unwrap_or_else(|_| "window = 10".into());
    let base = repo_config(&which)
        .replace(
            "[target]",
            &format!("[swarm.failover]\n{failover}\n\n[target]"),
        )
        .replace("steps = 2000", "steps = 3000");
    let mut sim = Sim::new(with_fault(&base, &fault));
    for t in (0..3000).step_by(100) {
        sim.run_to(t);
        let r: Vec<String> = (0..2)
            .map(|o| {
                format!(
                    "{:.3?}",
                    sim.brains[o].failover.as_ref().unwrap().residuals()[3]
                )
            })
            .collect();
        eprintln!(
            "tick {t}: residual of 3 seen by 0, 1: {r:?}; exclusions {}",
            sim.exclusions.len()
        );
    }
}

/// A shipped config in the simulation, its process faults (`crash`) as kills: who excluded
/// whom when, and the closest any survivor came to a stopped robot, or to another agent.
#[test]
#[ignore]
fn probe_config() {
    use enclose_core::faults::FaultKind;
    let which = std::env::var("CONFIG").unwrap_or_else(|_| "failover-kill.toml".into());
    let config = Config::from_toml_str(&repo_config(&which)).unwrap();
    let steps = config.clock.steps;
    let mut sim = Sim::new(config.clone());
    sim.fates = config
        .faults
        .iter()
        .filter(|f| matches!(f.kind, FaultKind::Crash { .. }))
        .flat_map(|f| {
            f.agents
                .iter()
                .map(|&k| (k, f.start_tick, Fate::Killed))
                .collect::<Vec<_>>()
        })
        .collect();
    let (mut to_stopped, mut between): (f64, f64) = (f64::INFINITY, f64::INFINITY);
    while sim.tick <= steps {
        sim.step();
        let stopped: Vec<usize> = sim
            .fates
            .iter()
            .filter(|f| sim.tick > f.1)
            .map(|f| f.0)
            .collect();
        for i in 0..sim.q.len() {
            for j in (i + 1)..sim.q.len() {
                let d = (sim.q[i] - sim.q[j]).norm();
                match (stopped.contains(&i), stopped.contains(&j)) {
                    (false, false) => between = between.min(d),
                    (true, true) => {}
                    _ => to_stopped = to_stopped.min(d),
                }
            }
        }
    }
    let ticks: Vec<(usize, u64, usize)> = sim.exclusions.iter().map(|e| (e.0, e.1, e.2)).collect();
    eprintln!("{which}: exclusions (observer, tick, excluded) {ticks:?}");
    eprintln!("{which}: closest approach to a stopped robot {to_stopped:.4}, between moving agents {between:.4}; errors {:?}", sim.errors);
}
