//! `report.md`: `report.json` in words. What held and what did not, since when, what the
//! declared faults cost, and the transport's health.

use std::fmt::Write;

use enclose_core::config::{ClockMode, Config};
use enclose_core::Vec2;

use crate::table::intervals;
use crate::words::num;
use enclose_core::contracts::report::{
    FaultReport, InvariantReport, InvariantStatus, Reading, Report, SaturationReport, Takeover,
};

/// `report.md` of `report`, for the run of `config`.
pub fn markdown(report: &Report, config: &Config) -> String {
    let mut md = String::new();
    heading(&mut md, report, config);
    preconditions(&mut md, report);
    claims(&mut md, report);
    if let Some(p) = &report.partial_view {
        let _ = writeln!(md, "{}", crate::partial_view::words(p));
    }
    crate::table::table(&mut md, &report.invariants);
    let _ = writeln!(md);
    for i in &report.invariants {
        let _ = writeln!(md, "- `{}` {}", i.name, sentence(i, config.clock.dt_secs));
    }
    let _ = writeln!(
        md,
        "\nIn the predictions K_c is the gain and dt the tick; in `K_c dt r`, r is the agents' common gain ratio (section 6.1: 1 with metric sensing; with `normalise`, the common scale the agents' normalisation gives their measurements); in the distances, r is the agents' radius and r_t the target's."
    );
    if !report.faults.is_empty() {
        let _ = writeln!(md, "\nDeclared faults (liveness checks are `unknown` while a fault that takes the swarm outside the theory lasts, and until every command is applied again; safety is checked throughout):\n");
        for f in &report.faults {
            let _ = writeln!(md, "{}", fault(f, config.clock.dt_secs));
        }
    }
    if let Some(f) = &report.failover {
        crate::failover::words::section(&mut md, f, config.clock.dt_secs);
    }
    transport(&mut md, report);
    md
}

/// A successor monitor's outage in words: what it recovered, what no monitor saw.
fn takeover_words(t: &Takeover) -> String {
    let mut line =
        String::from("**The monitor died during the run and this one took its place.** ");
    line += &match t.recovered {
        Some(r) => format!(
            "Ticks {} ({} states) were recovered from the world's ring of its last {} states, \
             the bytes it published; the rest was heard live.",
            r.words(),
            r.ticks(),
            t.ring_ticks
        ),
        None => format!(
            "Nothing was recovered from the world's ring of its last {} states (it was empty \
             or did not answer).",
            t.ring_ticks
        ),
    };
    if let Some(lost) = t.lost {
        line += &format!(
            " **Ticks {} ({} ticks) were checked by no monitor**: the outage outlasted the \
             ring (`[monitor] recovery_ticks`), so the run was not checked whole and does not \
             pass.",
            lost.words(),
            lost.ticks()
        );
    } else {
        line += " Every tick from 0 was checked.";
    }
    line
}

/// The title, the run in one sentence, and how the optimal similarity and the costs went.
fn heading(md: &mut String, report: &Report, cfg: &Config) {
    let s = &report.summary;
    let _ = writeln!(md, "# Run `{}`: {}\n", report.name, report.headline());
    let _ = writeln!(
        md,
        "{} agents, law `{}` ({}), {} clock, dt {} s, swarm `{}`. The monitor saw {} ticks{}.\n",
        report.n_agents,
        report.law,
        cfg.law.parameters(),
        match report.mode {
            ClockMode::Lockstep => "lockstep",
            ClockMode::Realtime => "realtime",
        },
        cfg.clock.dt_secs,
        report.swarm,
        report.ticks,
        match (s.first_tick, report.complete) {
            (Some(f), true) if f > 0 => format!(" (it joined at tick {f}) up to the last"),
            (_, true) => " up to the last".to_string(),
            _ => "; the run ended before its last tick".to_string(),
        }
    );
    if let Some(t) = &report.takeover {
        let _ = writeln!(md, "{}\n", takeover_words(t));
    }
    if s.first_tick.is_some() {
        let x = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "The optimal scale went from {:.6} to {:.6} and the optimal angle from {:.6} to {:.6} rad; gamma_minus went from {:.3e} to {:.3e}; the centroid ended {:.3e} from the target.\n",
            x(s.s_o_initial),
            x(s.s_o_final),
            x(s.alpha_o_initial),
            x(s.alpha_o_final),
            x(s.gamma_minus_initial),
            x(s.gamma_minus_final),
            x(s.centroid_distance_final),
        );
    }
    // A ring summary says something of a team meant to be a ring; of a square it would
    // read as a failure to be one.
    if let Some(r) = s.ring_final.as_ref().filter(|_| ring_shaped(cfg)) {
        let _ = writeln!(
            md,
            "As a ring around the target at the end: radius {:.4} (from {:.4} to {:.4}), largest gap error {:.3e} rad, angular speed {:.4} rad/s.\n",
            r.radius_mean, r.radius_min, r.radius_max, r.gap_error_max, r.angular_speed
        );
    }
}

/// Whether the team is meant to be a ring around the target: the `encircle` law, or a
/// pattern whose points are evenly spaced on a circle around its centroid (to a thousandth,
/// so that a circle written with three decimals is one).
fn ring_shaped(cfg: &Config) -> bool {
    if matches!(cfg.law.promise(), enclose_core::law::Promise::Encircle(_)) {
        return true;
    }
    let ring = enclose_core::ring::measure(cfg.pattern.offsets(), Vec2::zeros(), None, 1.0);
    ring.radius_max - ring.radius_min <= 1e-3 * ring.radius_max && ring.gap_error_max <= 1e-3
}

/// The law's preconditions; a run outside its law's theory says so first, with the reason.
/// Then the agents whose commands departed from the law (not outside the theory: a failure).
fn preconditions(md: &mut String, report: &Report) {
    for o in &report.summary.off_law {
        let clamped = report
            .saturation
            .as_ref()
            .is_some_and(|s| s.per_agent.get(o.agent).is_some_and(|&n| n > 0));
        let why = if clamped {
            "its robot's limits clamped its inputs (below), not a condition of the law"
        } else {
            "an override or a bug, not a condition of the theory"
        };
        let _ = writeln!(
            md,
            "**agent {}'s commands do not match law `{}`**: from tick {}, on {} ticks, by up to {:.3e} (the noise explains {:.3e}); {why}.\n",
            o.agent, report.law, o.first_tick, o.ticks, o.worst, o.bound
        );
    }
    let failing: Vec<_> = report
        .law_preconditions
        .iter()
        .filter(|p| !p.holds)
        .collect();
    if !failing.is_empty() {
        let _ = writeln!(
            md,
            "**This run is outside the theory of law `{}`**: its checks below are of what still holds, and what the theory claims is measured, not checked, because:\n",
            report.law
        );
        for p in &failing {
            let _ = writeln!(md, "- `{}`: {}", p.name, p.reason);
        }
        let _ = writeln!(md);
    }
    for p in report.law_preconditions.iter().filter(|p| p.holds) {
        let _ = writeln!(md, "Precondition `{}` holds: {}.\n", p.name, p.reason);
    }
    if let Some(s) = &report.saturation {
        saturation(md, s);
    }
}

/// What the law's theory claims, as measured: not checks, the verdict does not depend on
/// them.
fn claims(md: &mut String, report: &Report) {
    if report.claims.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "What the theory claims, measured over the run (not checks: the verdict does not depend on them):\n"
    );
    for c in &report.claims {
        let _ = writeln!(md, "- {}.", c.sentence);
    }
    let _ = writeln!(md);
}

/// Unicycles: how long their limits were active, and what that means for the checks.
fn saturation(md: &mut String, s: &SaturationReport) {
    let _ = match (s.first_tick, s.last_tick) {
        (Some(first), Some(last)) => writeln!(
            md,
            "**The robots' limits were active on {} ticks ({:.2} s, from tick {first} to {last}; per robot {:?})** (v_max {} m/s, omega_max {} rad/s): on those ticks the offset points were not single integrators, and the invariants' worst errors below include what that cost.\n",
            s.ticks, s.secs, s.per_agent, s.v_max, s.omega_max
        ),
        _ => writeln!(
            md,
            "Unicycles: no limit (v_max {} m/s, omega_max {} rad/s) was hit, so the offset points moved exactly as single integrators and the theory applies to them as it stands.\n",
            s.v_max, s.omega_max
        ),
    };
}

/// The worst value against the bound, in words: `largest 1.01e-15 <= 1.00e-9`.
fn against_bound(i: &InvariantReport) -> String {
    match i.reading {
        Some(Reading::Error) => format!("largest {} <= {}", num(i.measured), num(i.tolerance)),
        Some(Reading::Distance) => format!("closest {} >= {}", num(i.measured), num(i.tolerance)),
        Some(Reading::Count) => format!(
            "counted {}, at most {} allowed",
            num(i.measured),
            num(i.tolerance)
        ),
        None => format!("worst {:.3e} against {:.3e}", i.measured, i.tolerance),
    }
}

/// What became of one invariant, in words (`dt` for the times).
fn sentence(i: &InvariantReport, dt: f64) -> String {
    match (i.status, i.unchecked_from_tick) {
        (InvariantStatus::Holds, _) => format!("held: {} ({}).", i.prediction, against_bound(i)),
        (InvariantStatus::Violated, _) => format!(
            "did NOT hold: {}; first violated at tick {}, {} ticks in all (ticks {}).",
            i.prediction,
            i.first_violation_tick.map_or("?".into(), |t| t.to_string()),
            i.violations,
            intervals(i)
        ),
        (InvariantStatus::Unknown, Some(from)) if i.checked > 0 => format!(
            "held up to tick {} ({:.2} s) and was not checked after it, a declared fault that never recovered having suspended it: {} ({} over {} values).",
            from.saturating_sub(1),
            from.saturating_sub(1) as f64 * dt,
            i.prediction,
            against_bound(i),
            i.checked
        ),
        (InvariantStatus::Unknown, _) => format!("was not checked: {}.", i.prediction),
    }
}

/// One declared fault, in words.
fn fault(f: &FaultReport, dt: f64) -> String {
    let secs = |t: u64| format!("{:.2} s", t as f64 * dt);
    if f.before_monitor {
        return format!(
            "- faults[{}] `{}`, {} to {}: over before this monitor joined; not seen.",
            f.index,
            f.kind,
            secs(f.start_tick),
            secs(f.end_tick)
        );
    }
    format!(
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
    )
}

/// The transport's health, and each agent that lost something.
fn transport(md: &mut String, report: &Report) {
    let h = &report.transport;
    let missed: u64 = h.missed_per_agent.iter().sum();
    let _ = writeln!(md, "\nTransport: {} commands missed, in {} of the {} ticks seen; {} commands rejected by the world, {} messages rejected by the monitor, {} ticks the monitor never saw.", missed, h.ticks_with_missed, report.ticks, h.rejected_commands, h.rejected_by_monitor, h.ticks_missing);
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 31-tick lockstep run with a declared freeze, as the monitor wrote its report.
    const WRITTEN: &str = include_str!("../../core/src/contracts/testdata/report.json");

    fn written() -> String {
        let report: Report = serde_json::from_str(WRITTEN).unwrap();
        let config = Config::from_toml_str(&report.config).unwrap();
        markdown(&report, &config)
    }

    /// The words are the JSON's (`holds`, `lockstep`), and the transport line says how
    /// many ticks had a missed command out of how many.
    #[test]
    fn report_md_says_it_in_the_json_words() {
        let md = written();
        assert!(md.contains(" lockstep clock,"), "{md}");
        assert!(md.contains("| scale | holds |"), "{md}");
        assert!(!md.contains("Holds") && !md.contains("Lockstep"), "{md}");
        assert!(
            md.contains("Transport: 5 commands missed, in 5 of the 31 ticks seen;"),
            "{md}"
        );
        assert!(!md.contains("over 0 ticks"), "{md}");
    }

    /// The ring summary is for a team meant to be a ring: points evenly on a circle (written
    /// with three decimals, too), not a triangle or a square of eight.
    #[test]
    fn the_ring_summary_is_for_rings_only() {
        let report: Report = serde_json::from_str(WRITTEN).unwrap();
        let with = |pattern: &str, initial: &str| {
            let text = report
                .config
                .replace("pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]", pattern)
                .replace("initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]", initial);
            let config = Config::from_toml_str(&text).unwrap();
            markdown(&report, &config).contains("As a ring around the target")
        };
        let triangle_start = "initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]";
        assert!(!with(
            "pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]",
            triangle_start
        ));
        assert!(with(
            "pattern = [[1.0, 0.0], [-0.5, 0.866], [-0.5, -0.866]]",
            triangle_start
        ));
        // Fig. 2, example 1's square of eight (four on a circle are a ring, and say so).
        assert!(!with(
            "pattern = [[-1.0, -1.0], [0.0, -1.0], [1.0, -1.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [-1.0, 1.0], [-1.0, 0.0]]",
            "initial = [[-0.7, -2.0], [0.0, -1.1], [1.1, -0.5], [-0.3, 0.3], [-0.6, 0.8], [-1.1, 0.5], [-1.9, -0.3], [-1.0, -1.2]]"
        ));
        assert!(with(
            "pattern = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]",
            "initial = [[-1.3, -0.6], [0.9, -1.4], [1.6, 0.9], [-0.7, 1.2]]"
        ));
    }

    /// Every symbol of the formulas is said: r in `K_c dt r` is the gain ratio, not the
    /// radius of `2r`.
    #[test]
    fn report_md_says_what_r_is() {
        let md = written();
        assert!(md.contains("(1 - K_c dt r)^2"), "{md}");
        assert!(
            md.contains("r is the agents' common gain ratio (section 6.1: 1 with metric sensing"),
            "{md}"
        );
    }
}
