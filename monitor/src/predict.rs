//! The law's prediction of each step, from the truth of the ticks the agents acted on.
//!
//! [`enclose_core::closed_loop::law_step`] gives the change of `z = P + i P_perp` (eq. 8)
//! and of the centroid over one tick, from the truth of the tick each agent's command
//! answered (its age; 0 in lockstep) and the common gain ratio `r` of that tick. The
//! difference between the measured and the predicted `z` is summed from the tick the
//! predictions were anchored at (the first tick seen, or the first after a gap); gamma_minus
//! (eq. 15) is predicted to shrink by `(1 - K_c dt r)^2` per tick from there. In lockstep this
//! reproduces the closed forms of DESIGN.md; a missed command is predicted as if the agent
//! had acted, so a fault shows as a violation.
//!
//! With a steering agent (Remark 5, `[swarm.steer]`) its term is part of each step's
//! prediction, and `s_o` is also predicted from the anchor on, without looking at the truth
//! again: `s_o(k+1) = f s_o(k) + dt k_s (s_star - s_o(k))`, `f` the law's own factor at the
//! tick's gain ratio; with one gain ratio throughout this is the closed form
//! `enclose_core::steer::Steer::scale_after`.

use std::collections::VecDeque;

use enclose_core::closed_loop::{law_command, law_step, TickView as Source};
use enclose_core::config::Config;
use enclose_core::control::Controller;
use enclose_core::pattern::Pattern;
use enclose_core::schedule::{Rule, Schedule};
use enclose_core::steer::Steer;
use enclose_core::Vec2;
use nalgebra::Complex;

use crate::facts::Facts;
use crate::step::{Prediction, RuledStep, Step};
use crate::views::TickViews;

/// How many past ticks are kept for commands that answer old observations and for
/// telemetry that arrives late.
pub const HISTORY: usize = 64;

/// A recent tick, to predict later ones from and to check agents' estimates against.
#[derive(Debug, Clone)]
pub struct Past {
    pub tick: u64,
    /// Time, s.
    pub t: f64,
    /// World-frame agent positions.
    pub agents: Vec<Vec2>,
    /// The target.
    pub target: Vec2,
    /// The agents' centroid.
    pub centroid: Vec2,
    /// `z = P + i P_perp`.
    pub z: Complex<f64>,
    /// The truth's optimal scale.
    pub s_o: f64,
    /// The truth's optimal rotation, rad.
    pub alpha_o: f64,
    /// The common gain ratio the theory assumes at this tick.
    pub gain_ratio: f64,
    /// Each agent's effective measurement scale at this tick (after any normalising).
    pub agent_scales: Vec<f64>,
    /// Each agent's frame rotation, rad.
    pub frames: Vec<f64>,
    /// Age of each agent's command applied over this tick (0 for a missed one: the theory
    /// assumes every agent acted on this tick).
    pub ages: Vec<u64>,
    /// gamma_minus as predicted for this tick.
    pub gamma_minus_predicted: f64,
    /// The velocity applied to each agent over this tick, world frame; `None` for an agent
    /// whose command was not applied (missed).
    pub applied: Vec<Option<Vec2>>,
    /// A declared fault took the motion outside the theory at this tick.
    pub disturbed: bool,
    /// With a partial view, each agent's own fit `(alpha_o, s_o)` in world terms
    /// ([`crate::views`]): what it commanded from and what its estimate is checked
    /// against. None under full visibility, where every agent's is the truth's.
    pub views: Option<Vec<(f64, f64)>>,
}

impl Past {
    /// What the predictor keeps of a tick's facts: the commands applied (a missed one is
    /// none), the ages of the ticks acted on, the similarity and the gains; with the
    /// gamma_minus predicted for it, whether a declared fault disturbed it, and with a
    /// partial view what each agent saw.
    pub fn of(
        facts: &Facts,
        gamma_minus_predicted: f64,
        disturbed: bool,
        views: Option<&TickViews>,
    ) -> Self {
        let r = &facts.record;
        Self {
            tick: r.tick,
            t: r.t,
            agents: r.agents.clone(),
            target: r.target,
            centroid: facts.centroid,
            z: facts.z,
            s_o: r.s_o,
            alpha_o: r.alpha_o,
            gain_ratio: facts.gain_ratio,
            agent_scales: facts.agent_scales.clone(),
            frames: facts.frames.clone(),
            ages: facts.acted_on_age.clone(),
            gamma_minus_predicted,
            applied: facts.applied.clone(),
            disturbed,
            views: views.map(|v| v.world.clone()),
        }
    }

    /// Agent k's `(alpha_o, s_o)` at this tick in world terms: its own view's fit with a
    /// partial view, the truth's otherwise.
    pub fn similarity_of(&self, k: usize) -> (f64, f64) {
        self.views
            .as_ref()
            .and_then(|v| v.get(k).copied())
            .unwrap_or((self.alpha_o, self.s_o))
    }

    /// What agent k commanded from, as `z` (eq. 8): the team's, or with a partial view
    /// its own view's, `s_k c_s e^{i alpha_k}`.
    fn z_of(&self, k: usize, c_s: f64) -> Complex<f64> {
        match self.views.as_ref().and_then(|v| v.get(k)) {
            Some(&(alpha, s)) => Complex::from_polar(s * c_s, alpha),
            None => self.z,
        }
    }
}

/// The recent ticks and the drift of `z` from its prediction since the anchor.
#[derive(Debug)]
pub struct Predictor {
    /// The paper's controller, for the laws that predict each step; none for the others.
    controller: Option<Controller>,
    pattern: Pattern,
    /// `K_c dt`.
    gain_dt: f64,
    history: VecDeque<Past>,
    z_drift: Complex<f64>,
    /// `|u_k - u_law|` of each agent over the last predicted step (world velocity), where
    /// its command was applied.
    departures: Vec<Option<f64>>,
    /// The agent steering the scale, if any (Remark 5).
    steer: Option<Steer>,
    /// `s_o` as the steering's closed form predicts it from the anchor.
    steered_s_o: f64,
    /// The laws the team switches to, if any (Remark 5).
    schedule: Option<Schedule>,
    /// The rule the agents switch by, if any (Remark 5).
    rule: Option<Rule>,
}

impl Predictor {
    /// For a run's law and pattern.
    pub fn new(config: &Config) -> Self {
        Self {
            controller: config.law.controller(),
            pattern: config.pattern.clone(),
            gain_dt: config
                .law
                .controller()
                .map_or(0.0, |c| c.gain_per_sec() * config.clock.dt_secs),
            history: VecDeque::with_capacity(HISTORY),
            z_drift: Complex::new(0.0, 0.0),
            departures: Vec::new(),
            steer: config.steer,
            steered_s_o: 0.0,
            schedule: config.schedule.clone(),
            rule: config.rule,
        }
    }

    /// The law in force for an observation of `tick`: the run's, or its schedule's.
    fn controller_at(&self, tick: u64, run: Controller) -> Controller {
        self.schedule
            .as_ref()
            .map_or(run, |s| s.controller_at(tick))
    }

    /// How far each agent's applied command was from the law's over the last predicted step
    /// (none for an agent whose command was not applied, all none off a predicted step).
    pub fn departures(&self) -> &[Option<f64>] {
        &self.departures
    }

    /// The newest tick kept.
    pub fn newest(&self) -> Option<&Past> {
        self.history.back()
    }

    /// The oldest tick kept.
    pub fn oldest(&self) -> Option<&Past> {
        self.history.front()
    }

    /// Tick `tick`, if kept.
    pub fn find(&self, tick: u64) -> Option<&Past> {
        self.history.iter().find(|p| p.tick == tick)
    }

    /// The step into `tick`, where `z` and gamma_minus are as measured; with the
    /// gamma_minus predicted for it. Without the previous tick (the first tick seen, or a
    /// gap) the predictions are anchored again here.
    pub fn step(&mut self, tick: u64, z: Complex<f64>, gamma_minus: f64) -> (Step, f64) {
        self.departures.clear();
        let s_o = z.norm() / self.pattern.c_s();
        let Some(prev) = self.history.back().filter(|p| p.tick + 1 == tick) else {
            self.history.clear();
            self.z_drift = Complex::new(0.0, 0.0);
            self.steered_s_o = s_o;
            return (Step::Anchored, gamma_minus);
        };
        let Some(run_law) = self.controller else {
            return (Step::Free, gamma_minus);
        };
        if prev.disturbed {
            // A declared fault moved the swarm outside the theory: no prediction; the next
            // one starts from what we see now.
            self.steered_s_o = s_o;
            return (Step::Disturbed, gamma_minus);
        }
        let gm_pred = prev.gamma_minus_predicted * (1.0 - self.gain_dt * prev.gain_ratio).powi(2);
        let sources: Option<Vec<Source>> = (0..prev.ages.len())
            .map(|i| {
                let j = prev.tick.checked_sub(prev.ages[i])?;
                let src = self.history.iter().find(|h| h.tick == j)?;
                Some(Source {
                    agents: &src.agents,
                    target: src.target,
                    z: src.z_of(i, self.pattern.c_s()),
                    // Each agent's own effective gain `K_c r_k`: exact whether or not the
                    // agents' gains are equal (the theory assumes they are).
                    gain_ratio: src.agent_scales[i],
                    controller: self.controller_at(j, run_law),
                })
            })
            .collect();
        let Some(mut sources) = sources else {
            self.steered_s_o = s_o;
            return (Step::Unpredicted, gm_pred);
        };
        let ruled = self.rule.map(|rule| {
            let speed = |tick: u64| {
                let (now, before) = (self.find(tick)?, self.find(tick.checked_sub(1)?)?);
                Some((now.target - before.target).norm() / (now.t - before.t))
            };
            let truth = rule.controller_for(speed(prev.tick));
            ruled_laws(&rule, &self.pattern, &mut sources, &prev.applied, truth)
        });
        let steer = self.steer.as_ref();
        let step = law_step(&self.pattern, steer, &sources);
        self.departures = sources
            .iter()
            .enumerate()
            .map(|(i, src)| {
                let u = law_command(&self.pattern, steer, i, src);
                prev.applied[i].map(|a| (a - Vec2::new(u.re, u.im)).norm())
            })
            .collect();
        self.z_drift += z - (prev.z + step.dz);
        // The law's own step from `prev`, as if every agent answered it (lockstep).
        let in_force = ruled.map_or(self.controller_at(prev.tick, run_law), |r| r.majority);
        let own = in_force.step_prediction(prev.gain_ratio);
        let steered_s_o = steer.map(|s| {
            let f = own.scale_factor;
            self.steered_s_o = s.next_scale(self.steered_s_o, f);
            self.steered_s_o
        });
        let prediction = Prediction {
            steered_s_o,
            own_step: own,
            lemma_turn_rad: in_force.lemma_turn_rad(prev.gain_ratio),
            ruled,
            previous_similarity: (prev.s_o, prev.alpha_o),
            z_drift: self.z_drift,
            previous_centroid: prev.centroid,
            previous_target: prev.target,
            dcentroid: step.dcentroid,
            gamma_minus: gm_pred,
        };
        (Step::Predicted(prediction), gm_pred)
    }

    /// Keep `past`, forgetting the oldest tick beyond [`HISTORY`].
    pub fn remember(&mut self, past: Past) {
        if self.history.len() == HISTORY {
            self.history.pop_front();
        }
        self.history.push_back(past);
    }
}

/// Under a rule (Remark 5), set each source's law to the one its agent ran: of the run's law
/// and the rule's, the one whose command is nearer the velocity applied (for a command not
/// applied, `truth`, the rule's decision on the truth). Returns how the agents chose.
fn ruled_laws(
    rule: &Rule,
    pattern: &Pattern,
    sources: &mut [Source<'_>],
    applied: &[Option<Vec2>],
    truth: Controller,
) -> RuledStep {
    let mut below = 0;
    for (i, src) in sources.iter_mut().enumerate() {
        src.controller = match applied.get(i).copied().flatten() {
            Some(a) => {
                let off = |c: Controller| {
                    let u = law_command(
                        pattern,
                        None,
                        i,
                        &Source {
                            controller: c,
                            ..*src
                        },
                    );
                    (a - Vec2::new(u.re, u.im)).norm()
                };
                if off(rule.below) < off(rule.base) {
                    rule.below
                } else {
                    rule.base
                }
            }
            None => truth,
        };
        below += usize::from(src.controller == rule.below);
    }
    let n = sources.len();
    RuledStep {
        below,
        agents: n,
        majority: if 2 * below > n { rule.below } else { rule.base },
        truth_below: truth == rule.below,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{config, facts_of, state};

    /// Feed the predictor ticks `0..ticks` of the exact law (agent 1's command scaled by
    /// `wrong`); the steps it returned.
    fn run(ticks: u64, wrong: f64, disturbed_at: Option<u64>) -> (Predictor, Vec<Step>) {
        let config = config();
        let ctrl = config.law.controller().unwrap();
        let mut p = Predictor::new(&config);
        let mut q = config.initial.clone();
        let target = Vec2::new(1.0, 0.7);
        let mut previous = None;
        let mut steps = Vec::new();
        for tick in 0..ticks {
            let u: Vec<Vec2> = (0..3)
                .map(|k| {
                    let rel: Vec<Vec2> = q.iter().map(|x| x - q[k]).collect();
                    let f = enclose_core::pattern_fit::fit(&config.pattern, &rel).unwrap();
                    let u = ctrl.command(&config.pattern, k, &f, target - q[k]);
                    if k == 1 {
                        u * wrong
                    } else {
                        u
                    }
                })
                .collect();
            let facts = facts_of(&config, &state(tick, &q, &u, false), previous.as_ref());
            let (step, gm) = p.step(tick, facts.z, facts.record.gamma_minus);
            steps.push(step);
            p.remember(Past::of(&facts, gm, disturbed_at == Some(tick), None));
            for (x, u) in q.iter_mut().zip(&u) {
                *x += u * 0.01;
            }
            previous = Some(facts);
        }
        (p, steps)
    }

    fn drift(step: &Step) -> f64 {
        match step {
            Step::Predicted(p) => p.z_drift.norm(),
            other => panic!("not predicted: {other:?}"),
        }
    }

    #[test]
    fn the_first_tick_anchors_and_the_exact_law_is_predicted_exactly() {
        let (p, steps) = run(4, 1.0, None);
        assert_eq!(steps[0], Step::Anchored);
        for s in &steps[1..] {
            assert!(drift(s) < 1e-12, "{s:?}");
        }
        assert!(p.departures().iter().all(|d| d.unwrap() < 1e-12));
    }

    #[test]
    fn a_command_off_the_law_shows_as_drift_and_as_its_agents_departure() {
        let (p, steps) = run(3, 1.5, None);
        assert!(drift(&steps[2]) > 1e-6);
        let d = p.departures();
        assert!(d[1].unwrap() > 1e-3);
        assert!(d[0].unwrap() < 1e-12 && d[2].unwrap() < 1e-12);
    }

    #[test]
    fn no_prediction_follows_a_disturbed_tick() {
        let (_, steps) = run(4, 1.0, Some(1));
        assert_eq!(steps[2], Step::Disturbed);
        assert!(matches!(steps[3], Step::Predicted(_)));
    }

    #[test]
    fn a_gap_anchors_the_predictions_again_and_forgets_the_history() {
        let (mut p, _) = run(3, 1.0, None);
        let facts = crate::fixture::facts_at(7);
        let (step, gm) = p.step(7, facts.z, facts.record.gamma_minus);
        assert_eq!(step, Step::Anchored);
        assert_eq!(gm, facts.record.gamma_minus);
        assert!(p.find(2).is_none());
    }
}
