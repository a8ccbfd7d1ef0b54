//! An observer reads each tick's [`Facts`] and what the two deciding observers made of it
//! ([`Decided`]), and keeps its own state; it never writes back, and never sees another
//! observer. One team's analysis ([`crate::pipeline::Pipeline`]) calls them in order (the
//! shape of rerun's store subscribers and of tokio-console's lints).
//!
//! Three observers do not take this shape, because later ones read what they decide: the
//! declared faults ([`crate::outcome::Faults`]) say whether a tick is disturbed, with a
//! partial view [`crate::views::Views`] works out what each agent saw, and the predictor
//! ([`crate::predict::Predictor`]) needs both to predict the step. Each has a
//! method of its own that returns its decision, which the pipeline hands on as [`Decided`].
//! The agents' estimates come with their own event, an agent's telemetry, and are matched
//! with the truth of their tick by [`crate::estimates::Estimates`].

use crate::facts::Facts;
use crate::step::Step;
use crate::views::TickViews;

/// What the deciding observers made of one tick, for the others.
#[derive(Debug, Clone, Copy)]
pub struct Decided<'a> {
    /// The step into this tick, against the law ([`crate::predict::Predictor::step`]).
    pub step: &'a Step,
    /// A declared fault (or a hand-over, or a step the config takes off the law) took the
    /// motion outside the theory at this tick.
    pub disturbed: bool,
    /// How far each agent's applied command was from the law's over this step (none for a
    /// command not applied; all none off a predicted step).
    pub departures: &'a [Option<f64>],
    /// With a partial view, what each agent saw at this tick ([`crate::views::Views`]).
    pub views: Option<&'a TickViews>,
}

/// One independent view of a run, fed tick by tick.
pub trait Observer: std::fmt::Debug {
    /// What it observes, for diagnostics.
    fn name(&self) -> &'static str;
    /// Take one tick.
    fn on_tick(&mut self, facts: &Facts, decided: &Decided<'_>);
}
