//! The verdict over one team's checks, and what a passing run left unchecked and why: the
//! same for the whole team ([`crate::report`]) and for the survivors after an exclusion
//! ([`crate::failover::segment`]), so it reads a [`Pipeline`] and never the whole run's
//! analysis.

use enclose_core::contracts::failover::FailoverReport;
use enclose_core::contracts::report::{
    FaultReport, InvariantReport, InvariantStatus, NotChecked, Verdict,
};

use crate::pipeline::Pipeline;

/// The verdict over one team's checks so far: pass only for a complete run where every
/// invariant holds, or is `unknown` only because a declared fault lasted to the end; with
/// the run's failover (reported), where every failover check holds and the survivors pass
/// after each exclusion.
pub fn verdict_with(
    analyzer: &Pipeline,
    invariants: &[InvariantReport],
    failover: Option<&FailoverReport>,
) -> Verdict {
    Verdict::of(
        analyzer.complete
            && invariants
                .iter()
                .all(|i| i.holds || (i.status == InvariantStatus::Unknown && i.excused > 0))
            && failover.is_none_or(FailoverReport::passes),
    )
}

/// A passing run's invariants that a declared fault left unchecked to the end, and why
/// (none if every invariant was checked to the end).
pub fn not_checked(analyzer: &Pipeline, invariants: &[InvariantReport]) -> Option<NotChecked> {
    let unchecked: Vec<&InvariantReport> = invariants
        .iter()
        .filter(|i| i.status == InvariantStatus::Unknown && i.excused > 0)
        .collect();
    if unchecked.is_empty() {
        return None;
    }
    let unresolved: Vec<&FaultReport> = analyzer.unresolved_faults().collect();
    let first_seen = analyzer.first().map_or(0, |r| r.tick);
    let superseded = analyzer.superseded_at();
    let after_tick = unresolved
        .iter()
        .map(|f| f.start_tick.max(first_seen))
        .chain(superseded)
        .chain(analyzer.off_law_from())
        .min()
        .or_else(|| unchecked.iter().filter_map(|i| i.unchecked_from_tick).min())?;
    let mut reasons: Vec<String> = unresolved.iter().map(|f| fault_phrase(f)).collect();
    if let Some(tick) = superseded {
        reasons.push(format!(
            "from tick {tick} the survivors are checked on their own (failover)"
        ));
    }
    if let Some(tick) = analyzer.off_law_from() {
        reasons.push(format!(
            "from tick {tick} survivors steered clear of an excluded robot (outside the theory)"
        ));
    }
    let because = if reasons.is_empty() {
        "a declared fault lasted to the end".to_string()
    } else {
        reasons.join("; ")
    };
    Some(NotChecked {
        invariants: unchecked.iter().map(|i| i.name.clone()).collect(),
        after_tick,
        after_secs: after_tick as f64 * analyzer.config().clock.dt_secs,
        because,
    })
}

/// A declared fault in a few words: `crash of agent 2`, `freeze of agents 0, 1`,
/// `router-restart`.
pub fn fault_phrase(f: &FaultReport) -> String {
    let ids = |a: &[usize]| {
        a.iter()
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match f.agents.as_slice() {
        [] => f.kind.clone(),
        [k] => format!("{} of agent {k}", f.kind),
        many => format!("{} of agents {}", f.kind, ids(many)),
    }
}
