//! The agents whose applied commands departed from the law's (an override, a bug) beyond
//! what the noise explains, named with the first tick, how many ticks and the worst
//! departure (report.json `summary.off_law`). It reads the predictor's departures of each
//! predicted step; a disturbed tick (a declared fault, a hand-over) is not the law's to
//! judge.

use enclose_core::contracts::report::{OffLaw, Tolerances};

use crate::facts::Facts;
use crate::observer::{Decided, Observer};

/// The agents found off the law so far.
#[derive(Debug, Clone)]
pub struct OffLawAgents {
    /// `|u_k - u_law|` beyond which a command is off the law: `n` times the centroid's
    /// one-tick tolerance per `dt` (the centroid moves by the mean of the commands).
    bound: f64,
    agents: Vec<OffLaw>,
}

impl OffLawAgents {
    /// For `n` agents, under the run's tolerances, at `dt_secs` a tick.
    pub fn new(n: usize, tol: &Tolerances, dt_secs: f64) -> Self {
        Self {
            bound: n as f64 * tol.centroid / dt_secs,
            agents: Vec::new(),
        }
    }

    /// Every agent found off the law, in the order found.
    pub fn agents(&self) -> &[OffLaw] {
        &self.agents
    }
}

impl Observer for OffLawAgents {
    fn name(&self) -> &'static str {
        "off-law"
    }

    fn on_tick(&mut self, f: &Facts, decided: &Decided<'_>) {
        if decided.disturbed {
            return;
        }
        let bound = self.bound;
        for (k, d) in decided.departures.iter().enumerate() {
            // NaN departs too.
            let Some(d) = d.filter(|d| d.is_nan() || *d > bound) else {
                continue;
            };
            match self.agents.iter_mut().find(|o| o.agent == k) {
                Some(o) => {
                    o.ticks += 1;
                    o.worst = o.worst.max(d);
                }
                None => self.agents.push(OffLaw {
                    agent: k,
                    first_tick: f.tick(),
                    ticks: 1,
                    worst: d,
                    bound,
                }),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{config, facts_at};
    use crate::step::Step;

    fn observe(o: &mut OffLawAgents, tick: u64, departures: &[Option<f64>], disturbed: bool) {
        let decided = Decided {
            step: &Step::Free,
            disturbed,
            departures,
            views: None,
        };
        o.on_tick(&facts_at(tick), &decided);
    }

    #[test]
    fn an_agent_beyond_the_bound_is_named_with_its_first_tick_and_worst() {
        let tol = crate::tolerance::for_run(&config(), 1.0, 1.0);
        let mut o = OffLawAgents::new(3, &tol, 0.01);
        let bound = 3.0 * tol.centroid / 0.01;
        observe(&mut o, 4, &[Some(0.0), Some(2.0 * bound), None], false);
        observe(
            &mut o,
            5,
            &[Some(0.0), Some(3.0 * bound), Some(f64::NAN)],
            false,
        );
        // A disturbed tick is not judged.
        observe(&mut o, 6, &[Some(9.0 * bound); 3], true);
        let found = o.agents();
        assert_eq!(found.len(), 2);
        assert_eq!(
            (found[0].agent, found[0].first_tick, found[0].ticks),
            (1, 4, 2)
        );
        assert_eq!(found[0].worst, 3.0 * bound);
        assert_eq!((found[1].agent, found[1].first_tick), (2, 5));
        assert!(found[1].worst.is_nan());
    }
}
