//! A declared fault as the monitor follows it, tick by tick: from its start until every
//! command is applied again (the liveness checks are suspended meanwhile, for the kinds
//! that take the swarm outside the theory), then until the formation has re-converged;
//! what was lost on the way, and what the monitor never saw of it.

use enclose_core::Vec2;
use serde::Serialize;

/// A declared fault as the monitor follows it: when the motion was back inside the theory
/// and when the formation (or, after a target jump, the tracking) had re-converged.
#[derive(Debug, Clone, Serialize)]
pub struct FaultOutcome {
    /// Index in `[[faults]]`.
    pub index: usize,
    /// Kind.
    pub kind: &'static str,
    /// Agents hit.
    pub agents: Vec<usize>,
    /// Declared window, ticks `[start, end)`.
    pub start_tick: u64,
    /// End of the declared window.
    pub end_tick: u64,
    /// Whether the liveness checks are suspended while it lasts.
    pub suspends_checks: bool,
    /// First tick at or after the end at which every agent's command was applied again
    /// (the checks resume from the next step).
    pub recovered_tick: Option<u64>,
    /// First tick at or after recovery at which the relative formation error was back
    /// under `converged_error` (target jump: the centroid back near the target).
    pub reconverged_tick: Option<u64>,
    /// `(reconverged_tick - end_tick) dt`: re-convergence time after the fault ended (after
    /// the jump, for a target jump), s.
    pub reconvergence_secs: Option<f64>,
    /// Largest relative formation error `sqrt(gamma_minus / (s_o^2 sum_ij |c_i - c_j|^2))`
    /// from the start until re-convergence.
    pub peak_formation_error: f64,
    /// Commands not applied (missed, dropped, frozen) from the start until recovery, in
    /// the ticks the monitor saw.
    pub commands_lost: u64,
    /// Ticks from the start until recovery that never reached the monitor (a router
    /// outage cut it off): their commands are not in `commands_lost` (the world counts
    /// them, `world.json`).
    pub ticks_not_seen: u64,
    /// The fault was over before the monitor's first tick (it joined late): nothing of it
    /// was seen.
    pub before_monitor: bool,
    #[serde(skip)]
    jump: Option<f64>,
    #[serde(skip)]
    pre_centroid: Option<f64>,
}

impl FaultOutcome {
    pub(crate) fn new(f: &enclose_core::faults::Fault) -> Self {
        Self {
            index: f.index,
            kind: f.kind.name(),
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
            jump: match f.kind {
                enclose_core::faults::FaultKind::TargetJump { offset } => {
                    Some(Vec2::new(offset[0], offset[1]).norm())
                }
                _ => None,
            },
            pre_centroid: None,
        }
    }

    /// Ticks `from..=to` never reached the monitor: count those inside the fault, from its
    /// start until recovery.
    pub(crate) fn unseen(&mut self, from: u64, to: u64) {
        if self.before_monitor {
            return;
        }
        let end = self.recovered_tick.unwrap_or(u64::MAX);
        let (lo, hi) = (from.max(self.start_tick), to.min(end.saturating_sub(1)));
        if lo <= hi {
            self.ticks_not_seen += hi - lo + 1;
        }
    }

    /// Follow one tick; returns whether the fault disturbs the motion at this tick.
    pub(crate) fn follow(&mut self, tick: u64, lost: u64, view: FaultView) -> bool {
        if tick < self.start_tick || self.reconverged_tick.is_some() || self.before_monitor {
            return false;
        }
        if self.pre_centroid.is_none() && view.first_tick > self.start_tick {
            // Joined after the fault began: what came before is not ours to judge.
            if view.first_tick >= self.end_tick {
                self.before_monitor = true;
                return false;
            }
        }
        if self.pre_centroid.is_none() {
            self.pre_centroid = Some(view.previous_centroid.unwrap_or(view.centroid));
        }
        // A jump is an event: the chase starts at once, however long the offset stays.
        let end = if self.jump.is_some() {
            self.start_tick + 1
        } else {
            self.end_tick
        };
        let inside = tick < end;
        if self.recovered_tick.is_none() {
            if !inside && lost == 0 {
                self.recovered_tick = Some(tick);
            } else {
                self.commands_lost += lost;
            }
        }
        self.peak_formation_error = self.peak_formation_error.max(view.formation_error);
        if let Some(r) = self.recovered_tick {
            let back = match self.jump {
                Some(jump) => view.centroid <= self.pre_centroid.unwrap_or(0.0).max(0.01 * jump),
                None => view.formation_error <= view.converged_error,
            };
            if back && tick >= r {
                self.reconverged_tick = Some(tick);
                self.reconvergence_secs = Some(tick.saturating_sub(end) as f64 * view.dt_secs);
            }
        }
        self.suspends_checks && self.recovered_tick.is_none()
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
        assert_eq!((f.start_tick, f.end_tick), (20, 30));
        f.unseen(10, 12);
        assert_eq!(f.ticks_not_seen, 0);
        f.unseen(18, 21);
        assert_eq!(f.ticks_not_seen, 2);
        f.unseen(25, 25);
        assert_eq!(f.ticks_not_seen, 3);
        f.recovered_tick = Some(32);
        f.unseen(31, 40);
        assert_eq!(f.ticks_not_seen, 4);
        f.unseen(33, 40);
        assert_eq!(f.ticks_not_seen, 4);
    }
}
