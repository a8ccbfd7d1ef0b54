//! The agents' own estimates (their telemetry), matched with the truth of the tick each was
//! computed at: an observer of telemetry rather than of ticks, since an agent's estimate may
//! arrive before or after the truth of its tick. It waits for that tick, then hands each
//! estimate on as an [`EstimateView`] (eq. 36, 37, 40 read it) with the agent's estimate
//! in world terms for the plots. Estimates whose tick is older than the predictor's history
//! are counted as unmatched.

use enclose_core::wire::{NodeId, Telemetry};

use crate::invariant::EstimateView;
use crate::predict::Predictor;

/// Telemetry whose tick has not been seen yet.
#[derive(Debug, Clone, Default)]
pub struct Estimates {
    pending: Vec<Telemetry>,
}

/// One agent's estimate matched with the truth of its tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matched {
    /// The agent, by its place in the run.
    pub agent: usize,
    /// The estimate with the truth.
    pub view: EstimateView,
    /// The tick's time, s.
    pub t: f64,
    /// The agent's `alpha_o` taken back to the world frame, rad.
    pub alpha_world: f64,
    /// The agent's `s_o` taken back to world scale.
    pub s_world: f64,
}

impl Estimates {
    /// One agent's telemetry (already validated), to match once its tick has been seen.
    pub fn telemetry(&mut self, t: &Telemetry) {
        self.pending.push(t.clone());
    }

    /// The waiting estimates whose tick the predictor keeps, matched; with how many were
    /// dropped as older than what it keeps. Those of ticks not seen yet go on waiting.
    pub fn matched(&mut self, history: &Predictor) -> (Vec<Matched>, u64) {
        let mut out = Vec::new();
        let mut unmatched = 0;
        let Some(newest) = history.newest().map(|p| p.tick) else {
            return (out, unmatched);
        };
        let oldest = history.oldest().map_or(newest, |p| p.tick);
        for t in std::mem::take(&mut self.pending) {
            let tick = t.header.tick;
            if tick > newest {
                self.pending.push(t);
                continue;
            }
            let (Some(past), NodeId::Agent(k)) = (history.find(tick), t.header.sender) else {
                if tick < oldest {
                    unmatched += 1;
                }
                continue;
            };
            let k = k as usize;
            let (true_alpha_o, true_s_o) = past.similarity_of(k);
            out.push(Matched {
                agent: k,
                view: EstimateView {
                    tick,
                    s_o: t.s_o,
                    alpha_o: t.alpha_o,
                    true_s_o,
                    true_alpha_o,
                    agent_scale: past.agent_scales[k],
                    frame_rad: past.frames[k],
                    disturbed: past.disturbed,
                },
                t: past.t,
                alpha_world: t.alpha_o - past.frames[k],
                s_world: t.s_o / past.agent_scales[k],
            });
        }
        (out, unmatched)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{config, facts_at};
    use crate::predict::Past;
    use enclose_core::wire::Header;

    fn tele(k: u32, tick: u64, s_o: f64) -> Telemetry {
        Telemetry {
            header: Header::new(NodeId::Agent(k), tick, tick),
            alpha_o: 0.5,
            s_o,
            rejected: 0,
            degenerate: 0,
            exclusions: Vec::new(),
        }
    }

    fn remembered(ticks: std::ops::Range<u64>) -> Predictor {
        let mut p = Predictor::new(&config());
        for tick in ticks {
            p.remember(Past::of(&facts_at(tick), 0.0, tick == 11, None));
        }
        p
    }

    #[test]
    fn an_estimate_waits_for_its_tick_then_meets_its_truth() {
        let mut e = Estimates::default();
        e.telemetry(&tele(2, 12, 2.0));
        e.telemetry(&tele(1, 11, 1.5));
        let history = remembered(10..12);
        let (matched, unmatched) = e.matched(&history);
        assert_eq!(unmatched, 0);
        assert_eq!(matched.len(), 1);
        let m = matched[0];
        assert_eq!((m.agent, m.view.tick, m.view.disturbed), (1, 11, true));
        assert_eq!(m.view.true_s_o, facts_at(11).record.s_o);
        assert_eq!(
            (m.alpha_world, m.s_world),
            (0.5, 1.5),
            "unit scales, zero frames"
        );
        // Tick 12 comes: the waiting estimate is matched now.
        let history = remembered(10..13);
        assert_eq!(e.matched(&history).0[0].view.tick, 12);
        assert!(e.matched(&history).0.is_empty());
    }

    #[test]
    fn an_estimate_older_than_the_history_is_counted_unmatched() {
        let mut e = Estimates::default();
        e.telemetry(&tele(0, 3, 1.0));
        let (matched, unmatched) = e.matched(&remembered(10..12));
        assert!(matched.is_empty());
        assert_eq!(unmatched, 1);
        assert_eq!(e.matched(&remembered(10..12)), (Vec::new(), 0));
    }
}
