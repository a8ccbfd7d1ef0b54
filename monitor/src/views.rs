//! What each agent saw, worked out again from the truth. With a partial view (`[sensing]
//! range`, `k_nearest`, `fov_deg`) the world shows each agent only the teammates it sees
//! ([`enclose_core::visibility`]) and the agent fits the pattern to those
//! ([`enclose_core::view_fit`]): the sums of eq. (8), (9) and (11) over that subset, held
//! when it sees no one. The monitor applies the same visibility to the truth and makes the
//! same fit in each agent's own frame and scale, so that:
//!
//! - the law's prediction of each step ([`crate::predict`]) uses the similarity each agent
//!   commanded from (`z_k = s_k c_s e^{i alpha_k}` in place of the team's `z` in eq. 17's
//!   reference), and the step checks stay exact outside the theory;
//! - each agent's estimate (its telemetry) is checked against its own view's fit;
//! - the sensing graph (who sees whom) and the spread of the agents' fits are measured
//!   ([`crate::partial_view`]).
//!
//! Under full visibility there is nothing to work out: [`Views::of`] is none and every
//! agent's similarity is the team's (`z`, eq. 8, 9, 11).

use enclose_core::config::Config;
use enclose_core::pattern::Pattern;
use enclose_core::view_fit::ViewFit;
use enclose_core::visibility::Visibility;
use enclose_core::{rotate, Vec2};

use crate::facts::Facts;

/// The running fits of every agent's partial views.
#[derive(Debug, Clone)]
pub struct Views {
    visibility: Visibility,
    pattern: Pattern,
    fits: Vec<ViewFit>,
    seen: Vec<usize>,
    local: Vec<Vec2>,
}

/// What every agent saw at one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct TickViews {
    /// Each agent's fit `(alpha_o, s_o)` taken back to the world frame and scale: the
    /// agent's own `alpha_o` less its frame rotation, its `s_o` over its scale (eq. 36, 37).
    pub world: Vec<(f64, f64)>,
    /// Whether each agent saw at least one teammate (else its fit is held or the default).
    pub fitted: Vec<bool>,
    /// Teammates each agent saw.
    pub degree: Vec<usize>,
    /// Every agent reaches every other by following who sees whom.
    pub strongly_connected: bool,
}

impl Views {
    /// The views of a run with a partial view; none under full visibility.
    pub fn of(config: &Config) -> Option<Self> {
        let visibility = config.sensing.visibility;
        (!visibility.is_full()).then(|| Self {
            visibility,
            pattern: config.pattern.clone(),
            fits: vec![ViewFit::default(); config.n_agents()],
            seen: Vec::new(),
            local: Vec::new(),
        })
    }

    /// What every agent saw at the tick of `facts` (the ticks in the order the agents saw
    /// them: an agent that sees no one holds its last fit).
    pub fn see(&mut self, facts: &Facts) -> TickViews {
        let agents = &facts.record.agents;
        let n = agents.len();
        let mut out = TickViews {
            world: Vec::with_capacity(n),
            fitted: Vec::with_capacity(n),
            degree: Vec::with_capacity(n),
            strongly_connected: false,
        };
        let mut sees = vec![Vec::new(); n];
        for k in 0..n {
            let theta = facts.frames.get(k).copied().unwrap_or(0.0);
            let scale = facts.agent_scales.get(k).copied().unwrap_or(1.0);
            // The field of view's axis, as the world has it: a unicycle's heading, else
            // the agent's own x axis.
            let axis = facts.record.headings.get(k).copied().unwrap_or(-theta);
            self.visibility.seen_by(k, agents, axis, &mut self.seen);
            self.local.clear();
            self.local.extend(
                self.seen
                    .iter()
                    .map(|&j| rotate(agents[j] - agents[k], theta) * scale),
            );
            let fit = self.fits[k].fit(&self.pattern, &self.seen, &self.local);
            let (alpha, s) = fit.map_or((f64::NAN, f64::NAN), |f| (f.alpha_o, f.s_o));
            out.world.push((alpha - theta, s / scale));
            out.fitted.push(self.seen.len() > 1);
            out.degree.push(self.seen.len() - 1);
            sees[k] = self.seen.iter().copied().filter(|&j| j != k).collect();
        }
        out.strongly_connected = strongly_connected(&sees);
        out
    }
}

/// Whether every node reaches every other along the edges `sees[i] -> j` and back.
fn strongly_connected(sees: &[Vec<usize>]) -> bool {
    let n = sees.len();
    if n < 2 {
        return true;
    }
    let mut seen_by = vec![Vec::new(); n];
    for (i, out) in sees.iter().enumerate() {
        for &j in out {
            seen_by[j].push(i);
        }
    }
    reaches_all(sees) && reaches_all(&seen_by)
}

/// Whether node 0 reaches every node along `edges`.
fn reaches_all(edges: &[Vec<usize>]) -> bool {
    let mut reached = vec![false; edges.len()];
    let mut stack = vec![0];
    reached[0] = true;
    while let Some(i) = stack.pop() {
        for &j in &edges[i] {
            if !reached[j] {
                reached[j] = true;
                stack.push(j);
            }
        }
    }
    reached.iter().all(|&r| r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{facts_of, state, CONFIG};
    use crate::predict::{Past, Predictor};
    use crate::step::Step;

    /// Run the fixture's three agents, each in its own frame, on what `sensing` lets it
    /// see, as agents do (`ViewFit`, then eq. 17 in its frame), agent 1's command scaled
    /// by `wrong`; the largest drift of `z` from the predictions from each agent's view.
    fn largest_drift(sensing: &str, wrong: f64) -> f64 {
        let config = Config::from_toml_str(&format!("{CONFIG}[sensing]\n{sensing}\n")).unwrap();
        let ctrl = config.law.controller().unwrap();
        let frames = [0.3, -1.0, 2.0];
        let target = Vec2::new(1.0, 0.7);
        let mut views = Views::of(&config).expect("a partial view");
        let mut agents_fits = vec![ViewFit::default(); 3];
        let mut predictor = Predictor::new(&config);
        let mut q = config.initial.clone();
        let (mut previous, mut largest, mut seen) = (None, 0.0_f64, Vec::new());
        for tick in 0..40 {
            let u: Vec<Vec2> = (0..3)
                .map(|k| {
                    let local = |v: Vec2| rotate(v, frames[k]);
                    config
                        .sensing
                        .visibility
                        .seen_by(k, &q, -frames[k], &mut seen);
                    let rel: Vec<Vec2> = seen.iter().map(|&j| local(q[j] - q[k])).collect();
                    let f = agents_fits[k].fit(&config.pattern, &seen, &rel).unwrap();
                    let u = ctrl.command(&config.pattern, k, &f, local(target - q[k]));
                    rotate(u, -frames[k]) * if k == 1 { wrong } else { 1.0 }
                })
                .collect();
            let mut truth = state(tick, &q, &u, false);
            truth.frames = frames.to_vec();
            let facts = facts_of(&config, &truth, previous.as_ref());
            let seen_now = views.see(&facts);
            let (step, gm) = predictor.step(tick, facts.z, facts.record.gamma_minus);
            if let Step::Predicted(p) = &step {
                largest = largest.max(p.z_drift.norm());
            }
            predictor.remember(Past::of(&facts, gm, false, Some(&seen_now)));
            for (x, u) in q.iter_mut().zip(&u) {
                *x += u * 0.01;
            }
            previous = Some(facts);
        }
        largest
    }

    #[test]
    fn the_step_from_each_agent_s_own_view_is_predicted_exactly() {
        // One nearest teammate each; none (each holds s = 1, alpha = 0 in its own frame).
        for sensing in ["k_nearest = 1", "k_nearest = 0", "range = 2.2"] {
            let drift = largest_drift(sensing, 1.0);
            assert!(drift < 1e-12, "{sensing}: {drift}");
        }
    }

    #[test]
    fn an_agent_off_the_law_on_its_own_view_shows_as_drift() {
        let drift = largest_drift("k_nearest = 1", 1.2);
        assert!(drift > 1e-4, "{drift}");
    }

    #[test]
    fn a_ring_of_one_way_sight_is_strongly_connected_and_a_broken_one_is_not() {
        assert!(strongly_connected(&[vec![1], vec![2], vec![0]]));
        assert!(!strongly_connected(&[vec![1], vec![2], vec![]]));
        assert!(!strongly_connected(&[vec![1], vec![0], vec![0]]));
        assert!(strongly_connected(&[vec![]]));
    }
}
