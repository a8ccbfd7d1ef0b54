//! What the law's prediction says of the step from the previous tick into this one
//! ([`crate::predict::Predictor::step`]): the value the predictor hands on to the
//! observers that check the motion ([`crate::invariant`], [`crate::claims`]) and to the
//! summary. It imports no observer, so that the predictor and the checks do not import
//! each other.

use enclose_core::Vec2;
use nalgebra::Complex;

/// The step from the previous tick into this one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// The first tick seen, or the first after a gap: the predictions start again here.
    Anchored,
    /// A declared fault took the previous tick outside the theory: no prediction.
    Disturbed,
    /// A command answered a tick older than the history kept: not predicted.
    Unpredicted,
    /// The law's prediction, from the truth of the ticks each agent acted on.
    Predicted(Prediction),
    /// The law predicts no single step (it is not one of the paper's).
    Free,
}

/// What the law predicts of one step (`enclose_core::closed_loop::law_step`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// `z` minus its prediction, summed over the steps since the predictions were anchored:
    /// its part along `z` is the relative error of `s_o`, its part across `z` the error of
    /// `alpha_o` (Lemma 5.1, 5.2).
    pub z_drift: Complex<f64>,
    /// The centroid at the previous tick.
    pub previous_centroid: Vec2,
    /// The target at the previous tick.
    pub previous_target: Vec2,
    /// The law's change of the centroid over the step (Theorem 5.4).
    pub dcentroid: Vec2,
    /// gamma_minus as the law predicts it, `(1 - K_c dt r)^2` per tick from the anchor.
    pub gamma_minus: f64,
    /// With a steering agent (Remark 5), `s_o` as its closed form predicts it from the
    /// anchor.
    pub steered_s_o: Option<f64>,
    /// The law's own change of `s_o` and `alpha_o` over the step, from the law in force at
    /// the previous tick (`Controller::step_prediction`; the schedule's, if any).
    pub own_step: enclose_core::control::StepPrediction,
    /// The turn of `alpha_o` over the step as Lemma 5.2 states it for the law in force, at
    /// the previous tick's common gain ratio (`Controller::lemma_turn_rad`).
    pub lemma_turn_rad: f64,
    /// `(s_o, alpha_o)` at the previous tick.
    pub previous_similarity: (f64, f64),
    /// Under a rule (`[swarm.rule]`), which law the agents ran over the step.
    pub ruled: Option<RuledStep>,
}

/// How the agents chose under a rule over one step (Remark 5), as their applied commands
/// show.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RuledStep {
    /// Agents that ran the rule's law.
    pub below: usize,
    pub agents: usize,
    /// The law most of them ran.
    pub majority: enclose_core::control::Controller,
    /// The rule's decision on the truth (the target's true speed).
    pub truth_below: bool,
}
