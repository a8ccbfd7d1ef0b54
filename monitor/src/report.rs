//! What the monitor says about a run: the live JSON status, `report.json`, and `report.md`
//! (the same in words).

use std::fmt::Write;

use serde_json::{json, Value};

use crate::analysis::Analyzer;
use crate::check::{InvariantReport, Status};

/// The verdict over everything so far: pass only for a complete run where every invariant
/// holds, or is `unknown` only because a declared fault lasted to the end.
pub fn verdict(analyzer: &Analyzer, invariants: &[InvariantReport]) -> bool {
    analyzer.complete
        && invariants
            .iter()
            .all(|i| i.holds || (i.status == Status::Unknown && i.excused > 0))
}

/// The live status, published about 10 times a second (documented in the README).
pub fn status(analyzer: &Analyzer, swarm: &str, elapsed_secs: f64) -> Value {
    let invariants = analyzer.invariants(false);
    let last = analyzer.last();
    json!({
        "swarm": swarm,
        "tick": last.map(|r| r.tick),
        "steps": analyzer.config().clock.steps,
        "t": last.map(|r| r.t),
        "ticks_seen": analyzer.ticks,
        "ticks_per_sec": analyzer.ticks as f64 / elapsed_secs.max(1e-9),
        "complete": analyzer.complete,
        "all_hold": invariants.iter().all(|i| i.status != Status::Violated),
        "s_o": last.map(|r| r.s_o),
        "alpha_o": last.map(|r| r.alpha_o),
        "gamma": last.map(|r| r.gamma),
        "gamma_minus": last.map(|r| r.gamma_minus),
        "centroid_distance": last.map(|r| r.centroid_distance),
        "invariants": invariants.iter().map(|i| json!({
            "name": i.name,
            "status": i.status,
            "current": i.current,
            "measured": i.measured,
            "tolerance": i.tolerance,
            "min_margin": i.min_margin,
            "first_violation_tick": i.first_violation_tick,
        })).collect::<Vec<_>>(),
        "faults": analyzer.faults().iter().map(|f| json!({
            "index": f.index,
            "kind": f.kind,
            "active": last.is_some_and(|r| r.tick >= f.start_tick && r.tick < f.end_tick),
            "recovered_tick": f.recovered_tick,
            "reconvergence_secs": f.reconvergence_secs,
        })).collect::<Vec<_>>(),
        "agents": analyzer.health.agents.iter().map(|a| json!({
            "id": a.id,
            "alive": a.alive,
            "telemetry": a.telemetry,
            "missed_commands": a.missed_commands,
            "rejected_observations": a.rejected_observations,
            "max_command_age": a.max_command_age,
        })).collect::<Vec<_>>(),
    })
}

/// `report.json`.
pub fn report_json(analyzer: &Analyzer, swarm: &str, config_toml: &str, wall_secs: f64) -> Value {
    let invariants = analyzer.invariants(true);
    let dt = analyzer.config().clock.dt_secs;
    let with_times: Vec<Value> = invariants
        .iter()
        .map(|i| {
            let mut v = serde_json::to_value(i).unwrap_or(Value::Null);
            v["first_violation_t"] = json!(i.first_violation_tick.map(|k| k as f64 * dt));
            v
        })
        .collect();
    let pass = verdict(analyzer, &invariants);
    let cfg = analyzer.config();
    json!({
        "verdict": if pass { "pass" } else { "fail" },
        "name": cfg.name,
        "swarm": swarm,
        "law": cfg.controller.law().name(),
        "mode": format!("{:?}", cfg.clock.mode).to_lowercase(),
        "n_agents": cfg.n_agents(),
        "ticks": analyzer.ticks,
        "complete": analyzer.complete,
        "invariants": with_times,
        "summary": analyzer.summary(),
        "faults": analyzer.faults(),
        "transport": {
            "missed_per_agent": analyzer.health.agents.iter().map(|a| a.missed_commands).collect::<Vec<_>>(),
            "ticks_with_missed": analyzer.health.ticks_with_missed,
            "rejected_commands": analyzer.health.world_rejected_commands,
            "rejected_by_monitor": analyzer.health.rejected_by_monitor,
            "rejected_by_monitor_per_topic": analyzer.health.monitor_rejected,
            "telemetry_per_agent": analyzer.health.agents.iter().map(|a| a.telemetry).collect::<Vec<_>>(),
            "rejected_observations_per_agent": analyzer.health.agents.iter().map(|a| a.rejected_observations).collect::<Vec<_>>(),
            "telemetry_unmatched": analyzer.health.telemetry_unmatched,
            "ticks_missing": analyzer.ticks_missing,
            "agents": analyzer.health.agents,
        },
        "wall_secs": wall_secs,
        "seed": cfg.sensing.seed,
        "config": config_toml,
    })
}

fn intervals(i: &InvariantReport) -> String {
    let shown: Vec<String> = i
        .violation_intervals
        .iter()
        .take(5)
        .map(|(a, b)| {
            if a == b {
                format!("{a}")
            } else {
                format!("{a}-{b}")
            }
        })
        .collect();
    let more = i.violation_intervals.len().saturating_sub(5);
    format!(
        "{}{}",
        shown.join(", "),
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        }
    )
}

/// `report.md`: what held and what did not, in words.
pub fn report_markdown(analyzer: &Analyzer, swarm: &str) -> String {
    let invariants = analyzer.invariants(false);
    let pass = verdict(analyzer, &invariants);
    let cfg = analyzer.config();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Run `{}`: {}\n",
        cfg.name,
        if pass { "PASS" } else { "FAIL" }
    );
    let _ = writeln!(
        md,
        "{} agents, law `{}` (gain {} 1/s, dalpha {} rad), {:?} clock, dt {} s, swarm `{swarm}`. The monitor saw {} ticks{}.\n",
        cfg.n_agents(),
        cfg.controller.law(),
        cfg.controller.gain_per_sec(),
        cfg.controller.dalpha_rad(),
        cfg.clock.mode,
        cfg.clock.dt_secs,
        analyzer.ticks,
        match (analyzer.first(), analyzer.complete) {
            (Some(f), true) if f.tick > 0 => format!(" (it joined at tick {}) up to the last", f.tick),
            (_, true) => " up to the last".to_string(),
            _ => "; the run ended before its last tick".to_string(),
        }
    );
    if let (Some(f), Some(l)) = (analyzer.first(), analyzer.last()) {
        let _ = writeln!(
            md,
            "The optimal scale went from {:.6} to {:.6} and the optimal angle from {:.6} to {:.6} rad; gamma_minus went from {:.3e} to {:.3e}; the centroid ended {:.3e} from the target.\n",
            f.s_o, l.s_o, f.alpha_o, l.alpha_o, f.gamma_minus, l.gamma_minus, l.centroid_distance
        );
    }
    let _ = writeln!(
        md,
        "| invariant | status | worst | tolerance | smallest margin | violated at |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for i in &invariants {
        let _ = writeln!(
            md,
            "| {} | {:?} | {:.3e} | {:.3e} | {:.3e} | {} |",
            i.name,
            i.status,
            i.measured,
            i.tolerance,
            i.min_margin,
            if i.violation_intervals.is_empty() {
                "-".to_string()
            } else {
                intervals(i)
            }
        );
    }
    let _ = writeln!(md);
    for i in &invariants {
        let what = match i.status {
            Status::Holds => format!(
                "held: {} (worst {:.3e} against {:.3e}).",
                i.prediction, i.measured, i.tolerance
            ),
            Status::Violated => format!(
                "did NOT hold: {}; first violated at tick {}, {} ticks in all (ticks {}).",
                i.prediction,
                i.first_violation_tick.map_or("?".into(), |t| t.to_string()),
                i.violations,
                intervals(i)
            ),
            Status::Unknown => format!("was not checked: {}.", i.prediction),
        };
        let _ = writeln!(md, "- `{}` {what}", i.name);
    }
    let dt = cfg.clock.dt_secs;
    if !analyzer.faults().is_empty() {
        let _ = writeln!(md, "\nDeclared faults (liveness checks are `unknown` while a fault that takes the swarm outside the theory lasts, and until every command is applied again; safety is checked throughout):\n");
        for f in analyzer.faults() {
            let secs = |t: u64| format!("{:.2} s", t as f64 * dt);
            if f.before_monitor {
                let _ = writeln!(
                    md,
                    "- faults[{}] `{}`, {} to {}: over before this monitor joined; not seen.",
                    f.index,
                    f.kind,
                    secs(f.start_tick),
                    secs(f.end_tick)
                );
                continue;
            }
            let _ = writeln!(
                md,
                "- faults[{}] `{}` on agents {:?}, {} to {}{}: {}; {}; {} commands not applied{}; peak formation error {:.3e}.",
                f.index,
                f.kind,
                f.agents,
                secs(f.start_tick),
                secs(f.end_tick),
                if f.suspends_checks { "" } else { " (checks not suspended: the invariants must hold through it)" },
                match f.recovered_tick {
                    Some(t) => format!("every command applied again at {}", secs(t)),
                    None => "commands never all applied again".to_string(),
                },
                match (f.reconverged_tick, f.reconvergence_secs) {
                    (Some(t), Some(r)) => format!("re-converged at {} ({r:.2} s after the fault ended)", secs(t)),
                    _ => "did not re-converge before the end".to_string(),
                },
                f.commands_lost,
                match f.ticks_not_seen {
                    0 => String::new(),
                    t => format!(" in the ticks this monitor saw, and {t} of its ticks never reached the monitor (their commands are counted only by the world: world.json `missed`)"),
                },
                f.peak_formation_error,
            );
        }
    }
    let h = &analyzer.health;
    let _ = writeln!(md, "\nTransport: {} missed commands over {} ticks, {} commands rejected by the world, {} messages rejected by the monitor, {} ticks the monitor never saw.", h.missed_total(), h.ticks_with_missed, h.world_rejected_commands, h.rejected_by_monitor, analyzer.ticks_missing);
    for a in &h.agents {
        if a.missed_commands > 0
            || a.rejected_observations > 0
            || a.seq_gaps > 0
            || a.liveliness.iter().any(|e| !e.present)
        {
            let gone: Vec<String> = a
                .liveliness
                .iter()
                .filter(|e| !e.present)
                .map(|e| {
                    format!(
                        "{:.2} s (tick {})",
                        e.at_secs,
                        e.tick.map_or("?".into(), |t| t.to_string())
                    )
                })
                .collect();
            let _ = writeln!(
                md,
                "- agent {}: {} missed commands, {} rejected observations, {} telemetry gaps{}",
                a.id,
                a.missed_commands,
                a.rejected_observations,
                a.seq_gaps,
                if gone.is_empty() {
                    String::new()
                } else {
                    format!(", gone at {}", gone.join(", "))
                }
            );
        }
    }
    md
}

/// Write `report.json`, `report.md` and `plots.png` into `out`; returns the verdict.
pub fn write_outputs(
    analyzer: &Analyzer,
    swarm: &str,
    config_toml: &str,
    out: &std::path::Path,
    wall_secs: f64,
    monitor: Option<Value>,
) -> anyhow::Result<bool> {
    use anyhow::Context;
    let cfg = analyzer.config();
    let title = format!(
        "{}: law {}, {} agents",
        cfg.name,
        cfg.controller.law(),
        cfg.n_agents()
    );
    let plots_note = match crate::plots::draw(&analyzer.series, &title, &out.join("plots.png")) {
        Ok(()) => "plots.png".to_string(),
        Err(e) => {
            tracing::warn!("no plots: {e}");
            format!("not drawn: {e}")
        }
    };
    let mut report = report_json(analyzer, swarm, config_toml, wall_secs);
    report["plots"] = Value::String(plots_note);
    if let Some(m) = monitor {
        report["monitor"] = m;
    }
    let path = out.join("report.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", path.display()))?;
    std::fs::write(out.join("report.md"), report_markdown(analyzer, swarm))
        .context("writing report.md")?;
    Ok(verdict(analyzer, &analyzer.invariants(false)))
}
