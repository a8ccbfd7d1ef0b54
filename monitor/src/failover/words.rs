//! report.md's "Failover": whom the agents excluded, when and why, how long each failure
//! took to find, and the survivors' checks after each exclusion.

use std::fmt::Write;

use enclose_core::contracts::failover::{FailoverReport, SegmentReport};

use crate::words::num;

fn ids(v: &[usize]) -> String {
    v.iter()
        .map(|k| k.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The section, appended to `md`.
pub(crate) fn section(md: &mut String, f: &FailoverReport, dt: f64) {
    let _ = writeln!(md, "\n## Failover\n");
    if f.exclusions.is_empty() {
        let _ = writeln!(md, "No agent excluded anyone.\n");
    }
    for e in &f.exclusions {
        let agreed = match e.agreed_tick {
            Some(t) if e.spread_ticks == 0 => format!("by every survivor on tick {t}"),
            Some(t) => format!(
                "by every survivor, on ticks {}..{} (agreed from {t})",
                e.first_tick, e.last_tick
            ),
            None => format!("by agents {} only; not by {}", ids(&e.by), ids(&e.not_by)),
        };
        let why = match e.fault {
            Some(i) => format!("declared fault `faults[{i}]`"),
            None => "no declared fault: a false exclusion".to_string(),
        };
        let _ = writeln!(md, "- Agent {} excluded {agreed} ({why}).", e.agent);
    }
    for d in &f.failures {
        let _ = match d.delay_ticks {
            Some(ticks) => writeln!(
                md,
                "- `faults[{}]` ({} of agent {} from tick {}): found {ticks} ticks ({:.3} s) later.",
                d.fault,
                d.kind,
                d.agent,
                d.start_tick,
                ticks as f64 * dt
            ),
            None => writeln!(
                md,
                "- `faults[{}]` ({} of agent {} from tick {}): never found.",
                d.fault, d.kind, d.agent, d.start_tick
            ),
        };
    }
    if let Some(t) = f.closest_to_excluded_tick {
        let _ = writeln!(
            md,
            "- Closest a survivor came to an excluded robot: {} at tick {t}.",
            num(f.closest_to_excluded)
        );
    }
    let _ = writeln!(md);
    crate::table::table(md, &f.checks);
    for s in &f.segments {
        segment(md, s);
    }
}

fn segment(md: &mut String, s: &SegmentReport) {
    let until = s
        .until_tick
        .map_or("the end".to_string(), |t| format!("tick {t}"));
    let _ = writeln!(
        md,
        "\n### Survivors {} from tick {} to {until}: {}\n\nThe theory's invariants for the survivors under their reduced pattern, checked as a run of their own (agents numbered 0.. in id order). gamma_minus {} at tick {}, {} at tick {}.{}\n",
        ids(&s.survivors),
        s.from_tick,
        s.verdict.shout(),
        num(s.gamma_minus_start),
        s.from_tick,
        num(s.gamma_minus_end),
        s.end_tick,
        if s.clearance_ticks > 0 {
            format!(
                " On {} ticks a survivor was within twice the clearance of an excluded robot and steered clear of it: those steps are outside the theory and not checked.",
                s.clearance_ticks
            )
        } else {
            String::new()
        } + &s
            .not_checked
            .as_ref()
            .map_or(String::new(), |n| format!(" Passed {}.", n.phrase()))
    );
    crate::table::table(md, &s.invariants);
}
