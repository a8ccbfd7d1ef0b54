//! A declared fault as the monitor follows it, tick by tick: from its start until every
//! command is applied again (the liveness checks are suspended meanwhile, for the kinds
//! that take the swarm outside the theory), then until the formation has re-converged;
//! what was lost on the way, and what the monitor never saw of it.

use enclose_core::contracts::report::FaultReport;
use enclose_core::Vec2;

/// A declared fault as the monitor follows it: its report (when the motion was back inside
/// the theory, when the formation or the tracking had re-converged) and what following it
/// needs.
#[derive(Debug, Clone)]
pub struct FaultOutcome {
    report: FaultReport,
    /// A target jump's offset, `|offset|`.
    jump: Option<f64>,
    /// The centroid-target distance just before the fault.
    pre_centroid: Option<f64>,
}

impl FaultOutcome {
    pub(crate) fn new(f: &enclose_core::faults::Fault) -> Self {
        let report = FaultReport {
            index: f.index,
            kind: f.kind.name().to_string(),
            agents: f.agents.clone(),
            start_tick: f.start_tick,
            end_tick: f.end_tick,
            suspends_checks: f.kind.disturbs_motion(),
            recovered_tick: None,
            reconverged_tick: None,
            reconvergence_secs: None,
            peak_formation_error: 0.0,
            commands_lost: 0,
            ticks_not_seen: 0,
            before_monitor: false,
        };
        Self {
            report,
            jump: match f.kind {
                enclose_core::faults::FaultKind::TargetJump { offset } => {
                    Some(Vec2::new(offset[0], offset[1]).norm())
                }
                _ => None,
            },
            pre_centroid: None,
        }
    }

    /// What became of it so far.
    pub(crate) fn report(&self) -> &FaultReport {
        &self.report
    }

    /// Ticks `from..=to` never reached the monitor: count those inside the fault, from its
    /// start until recovery.
    pub(crate) fn unseen(&mut self, from: u64, to: u64) {
        if self.report.before_monitor {
            return;
        }
        let end = self.report.recovered_tick.unwrap_or(u64::MAX);
        let (lo, hi) = (
            from.max(self.report.start_tick),
            to.min(end.saturating_sub(1)),
        );
        if lo <= hi {
            self.report.ticks_not_seen += hi - lo + 1;
        }
    }

    /// Follow one tick; returns whether the fault disturbs the motion at this tick.
    pub(crate) fn follow(&mut self, tick: u64, lost: u64, view: FaultView) -> bool {
        let r = &mut self.report;
        if tick < r.start_tick || r.reconverged_tick.is_some() || r.before_monitor {
            return false;
        }
        if self.pre_centroid.is_none() && view.first_tick > r.start_tick {
            // Joined after the fault began: what came before is not ours to judge.
            if view.first_tick >= r.end_tick {
                r.before_monitor = true;
                return false;
            }
        }
        if self.pre_centroid.is_none() {
            self.pre_centroid = Some(view.previous_centroid.unwrap_or(view.centroid));
        }
        // A jump is an event: the chase starts at once, however long the offset stays.
        let end = if self.jump.is_some() {
            r.start_tick + 1
        } else {
            r.end_tick
        };
        let inside = tick < end;
        if r.recovered_tick.is_none() {
            if !inside && lost == 0 {
                r.recovered_tick = Some(tick);
            } else {
                r.commands_lost += lost;
            }
        }
        r.peak_formation_error = r.peak_formation_error.max(view.formation_error);
        if let Some(recovered) = r.recovered_tick {
            let back = match self.jump {
                Some(jump) => view.centroid <= self.pre_centroid.unwrap_or(0.0).max(0.01 * jump),
                None => view.formation_error <= view.converged_error,
            };
            if back && tick >= recovered {
                r.reconverged_tick = Some(tick);
                r.reconvergence_secs = Some(tick.saturating_sub(end) as f64 * view.dt_secs);
            }
        }
        r.suspends_checks && r.recovered_tick.is_none()
    }
}

/// What a fault's follower needs of one tick.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FaultView {
    pub(crate) formation_error: f64,
    pub(crate) converged_error: f64,
    pub(crate) centroid: f64,
    pub(crate) previous_centroid: Option<f64>,
    pub(crate) dt_secs: f64,
    /// The first tick the monitor saw.
    pub(crate) first_tick: u64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::config::Config;

    fn router_restart() -> FaultOutcome {
        let config = Config::from_toml_str(
            "name = \"t\"\n[swarm]\nlaw = \"fixed\"\ngain = 1.0\n\
             pattern = [[0.0, 0.0], [2.0, 0.0], [1.0, 2.0]]\n\
             initial = [[0.1, 0.2], [2.3, -0.1], [0.9, 2.2]]\n\
             [target]\nmotion = \"static\"\nstart = [1.0, 0.7]\n[clock]\nsteps = 100\n\
             [[faults]]\nkind = \"router-restart\"\nstart = 0.2\nduration = 0.1\n",
        )
        .unwrap();
        FaultOutcome::new(&config.faults[0])
    }

    /// Ticks the monitor never saw count from the fault's start until its recovery.
    #[test]
    fn unseen_ticks_count_inside_the_fault_only() {
        let mut f = router_restart();
        assert_eq!((f.report.start_tick, f.report.end_tick), (20, 30));
        f.unseen(10, 12);
        assert_eq!(f.report.ticks_not_seen, 0);
        f.unseen(18, 21);
        assert_eq!(f.report.ticks_not_seen, 2);
        f.unseen(25, 25);
        assert_eq!(f.report.ticks_not_seen, 3);
        f.report.recovered_tick = Some(32);
        f.unseen(31, 40);
        assert_eq!(f.report.ticks_not_seen, 4);
        f.unseen(33, 40);
        assert_eq!(f.report.ticks_not_seen, 4);
    }
}
