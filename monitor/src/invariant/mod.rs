//! The invariants of a run, one type each: a name, the sentence of what the theory predicts
//! (report.md prints it), a bound, and `measure`, which reads one view and says what it
//! found. [`crate::track_record::TrackRecord`] keeps each one's record over time (worst value, margins,
//! violation intervals, status). The shape is tokio-console's `Warn<T>` (a small trait, one
//! rule a dozen lines, a wrapper that tracks it).
//!
//! An invariant looks at one of three views:
//!
//! - [`TickView`], every tick of truth: the motion against the law's prediction of the step
//!   into it ([`motion`]), the distances ([`safety`]);
//! - [`EstimateView`], every agent telemetry matched with the truth of its tick: the agents'
//!   own estimates ([`agreement`]);
//! - [`RunView`], the run so far, judged whenever a report is made: what is only known over
//!   the whole run ([`liveness`], and the formation's decay).
//!
//! Which invariants a run has is chosen from its config ([`for_run`]): what its law promises
//! ([`promises`]), then what every run promises (no collisions; every command and every tick
//! arrives). A new law adds its invariants as one type each and a line in [`promises`]; a law
//! that promises nothing is still checked for collisions and liveness, and its gamma and
//! gamma_minus are still measured (trajectory.csv, the summary, the plots).

pub mod agreement;
pub mod encircle;
pub mod liveness;
pub mod motion;
pub mod safety;
pub mod switch;

use enclose_core::config::Config;
use enclose_core::contracts::report::{Closest, InvariantReport, Reading, Tolerances};
use enclose_core::law::Promise;
use enclose_core::Vec2;
use nalgebra::Complex;

use crate::facts::Facts;
use crate::observer::{Decided, Observer};
pub use crate::step::{Prediction, RuledStep, Step};
use crate::tick::TickRecord;
use crate::track_record::TrackRecord;
pub use crate::track_record::{Bound, Measured};

/// One invariant of the theory, measured on views of type `V`.
pub trait Invariant<V>: std::fmt::Debug + Send {
    /// Short name, as in report.json (`scale`, `agent-collisions`, ...).
    fn name(&self) -> &'static str;
    /// What the theory predicts, one sentence.
    fn prediction(&self) -> String;
    /// What the measured value must stay within.
    fn bound(&self) -> Bound;
    /// What the measured value is: by default what the bound says (an error at most it, a
    /// distance at least it); a count says so.
    fn reading(&self) -> Reading {
        self.bound().reading()
    }
    /// What this view shows.
    fn measure(&self, view: &V) -> Measured;
}

/// One tick of truth, as the invariants see it.
#[derive(Debug, Clone, Copy)]
pub struct TickView<'a> {
    /// The tick.
    pub tick: u64,
    /// What the monitor derived from it (positions, `s_o`, `alpha_o`, gamma, gamma_minus).
    pub record: &'a TickRecord,
    /// `z = P + i P_perp` (eq. 8), `|z| = s_o c_s` (eq. 11).
    pub z: Complex<f64>,
    /// The agents' centroid.
    pub centroid: Vec2,
    /// The two agents closest to each other (none with fewer than two agents).
    pub closest_agents: Option<Closest>,
    /// The agent closest to the target.
    pub closest_target: Option<Closest>,
    /// The step into this tick, against the law.
    pub step: &'a Step,
}

impl<'a> TickView<'a> {
    /// The view of one tick's facts, with the step into it.
    pub fn of(facts: &'a Facts, step: &'a Step) -> Self {
        Self {
            tick: facts.tick(),
            record: &facts.record,
            z: facts.z,
            centroid: facts.centroid,
            closest_agents: facts.closest_agents,
            closest_target: facts.closest_target,
            step,
        }
    }
}

/// One agent's own estimate of the optimal similarity (its telemetry), with the truth of
/// the tick it was computed at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateView {
    /// The tick of the estimate.
    pub tick: u64,
    /// The agent's `s_o`, in its own scale.
    pub s_o: f64,
    /// The agent's `alpha_o`, in its own frame, rad.
    pub alpha_o: f64,
    /// The truth's `s_o` at that tick; with a partial view, that of the agent's own view
    /// (the sums of eq. 11 over the teammates it saw, [`crate::views`]).
    pub true_s_o: f64,
    /// The truth's `alpha_o` at that tick, rad; with a partial view, that of the agent's
    /// own view (eq. 9 over the teammates it saw).
    pub true_alpha_o: f64,
    /// The agent's effective measurement scale at that tick (after any normalising).
    pub agent_scale: f64,
    /// The agent's frame rotation `theta_k`, rad.
    pub frame_rad: f64,
    /// A declared fault took the motion outside the theory at that tick.
    pub disturbed: bool,
}

/// The run so far, for what is judged over the whole run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunView {
    /// The newest tick seen.
    pub last_tick: u64,
    /// gamma_minus at the newest tick.
    pub last_gamma_minus: f64,
    /// The run is over for the monitor (the last tick seen, or the world gone).
    pub finished: bool,
    /// The last tick of the run was seen.
    pub complete: bool,
    /// A declared fault that suspends the checks never recovered.
    pub unresolved_fault: bool,
    /// The tick the earliest of those began at.
    pub unresolved_from_tick: Option<u64>,
    /// Commands not applied at ticks no declared fault explains.
    pub commands_missed: u64,
    /// Ticks the monitor expected but did not see.
    pub ticks_missing: u64,
    /// The team as a ring around the target at the newest tick (its angular speed over the
    /// step into it).
    pub last_ring: Option<enclose_core::ring::Ring>,
}

/// A fresh record for `rule`.
fn record_of<V>(rule: &(impl Invariant<V> + ?Sized)) -> TrackRecord {
    TrackRecord::new(rule.name(), rule.prediction(), rule.bound()).read_as(rule.reading())
}

/// A rule measured every tick.
type TickRule = Box<dyn for<'v> Invariant<TickView<'v>>>;

/// One invariant of the run with its record.
#[derive(Debug)]
enum Entry {
    /// Measured every tick.
    Tick(TickRule, TrackRecord),
    /// Measured on every agent estimate.
    Estimate(Box<dyn Invariant<EstimateView>>, TrackRecord),
    /// Judged over the run whenever a report is made.
    Run(Box<dyn Invariant<RunView>>),
}

/// The invariants of one run, in the order they are reported.
#[derive(Debug, Default)]
pub struct Invariants {
    entries: Vec<Entry>,
}

impl Invariants {
    /// Add a rule measured every tick.
    pub fn every_tick(mut self, rule: impl for<'v> Invariant<TickView<'v>> + 'static) -> Self {
        let check = record_of(&rule);
        self.entries.push(Entry::Tick(Box::new(rule), check));
        self
    }

    /// Add a rule measured on every agent estimate.
    pub fn every_estimate(mut self, rule: impl Invariant<EstimateView> + 'static) -> Self {
        let check = record_of(&rule);
        self.entries.push(Entry::Estimate(Box::new(rule), check));
        self
    }

    /// Add a rule judged over the run.
    pub fn over_the_run(mut self, rule: impl Invariant<RunView> + 'static) -> Self {
        self.entries.push(Entry::Run(Box::new(rule)));
        self
    }

    /// These, then `more`.
    pub fn then(mut self, more: Invariants) -> Self {
        self.entries.extend(more.entries);
        self
    }

    /// Measure one tick.
    pub fn tick(&mut self, view: &TickView<'_>) {
        for e in &mut self.entries {
            if let Entry::Tick(rule, check) = e {
                check.track(view.tick, rule.measure(view));
            }
        }
    }

    /// Measure one agent's estimate.
    pub fn estimate(&mut self, view: &EstimateView) {
        for e in &mut self.entries {
            if let Entry::Estimate(rule, check) = e {
                check.track(view.tick, rule.measure(view));
            }
        }
    }

    /// Every invariant's report; with `series`, the margin over time of those measured
    /// tick by tick (those judged over the run have none).
    pub fn reports(&self, run: &RunView, series: bool) -> Vec<InvariantReport> {
        self.entries
            .iter()
            .map(|e| match e {
                Entry::Tick(_, check) | Entry::Estimate(_, check) => check.report(series),
                Entry::Run(rule) => {
                    let mut check = record_of(rule.as_ref());
                    let measured = rule.measure(run);
                    // Excused by a fault that never recovered: not checked since it began.
                    let tick = match measured {
                        Measured::Excused => run.unresolved_from_tick.unwrap_or(run.last_tick),
                        _ => run.last_tick,
                    };
                    check.track(tick, measured);
                    check.report(false)
                }
            })
            .collect()
    }
}

impl Observer for Invariants {
    fn name(&self) -> &'static str {
        "invariants"
    }

    /// Measure one tick with every rule measured tick by tick.
    fn on_tick(&mut self, facts: &Facts, decided: &Decided<'_>) {
        self.tick(&TickView::of(facts, decided.step));
    }
}

/// What a law promises beyond what every run promises: the motion of the team (reported
/// first) and the agents' own estimates (reported after safety).
#[derive(Debug, Default)]
pub struct Promises {
    /// Of the team's motion.
    pub motion: Invariants,
    /// Of each agent's estimates.
    pub estimates: Invariants,
}

/// What the run's law promises, given its tolerances and its first tick.
pub fn promises(config: &Config, tol: &Tolerances, first: &TickRecord) -> Promises {
    let partial = !config.sensing.visibility.is_full();
    match config.law.promise() {
        // Aranda et al.: Lemma 5.1, 5.2, Theorem 5.4, the cost's decay; eq. (36), (37), (40).
        Promise::Similarity(controller) => Promises {
            motion: motion::aranda(
                &controller,
                tol,
                first,
                regime(config),
                motion::Remark5 {
                    steer: config.steer,
                    closed_form: lockstep(config),
                    switched: match (&config.schedule, &config.rule) {
                        (Some(_), _) => Some("[[swarm.switch]]"),
                        (None, Some(_)) => Some("[swarm.rule]"),
                        (None, None) => None,
                    },
                },
            )
            .then(
                match config.schedule.as_ref().filter(|_| lockstep(config)) {
                    Some(s) => switch::seamless(s, tol.scale_rel, tol.angle_rad),
                    None => Invariants::default(),
                },
            )
            .then(match config.rule.filter(|_| lockstep(config)) {
                Some(_) => switch::ruled(tol.scale_rel),
                None => Invariants::default(),
            }),
            estimates: agreement::aranda(tol, partial),
        },
        // Franchi et al.: radius, gaps, angular speed; the harness's fits as for every law.
        // Outside its theory (non-metric sensing) the ring's convergence is measured, not
        // checked (`crate::claims`).
        Promise::Encircle(p) => Promises {
            motion: if inside_theory(config) {
                encircle::franchi(&p, config.n_agents(), tol)
            } else {
                Invariants::default()
            },
            estimates: agreement::aranda(tol, partial),
        },
        // The fallback: collisions and liveness (every run), and the agents' own fits
        // against the truth's (eq. 36, 37, 40: the harness computes them for any law).
        Promise::Nothing => Promises {
            motion: Invariants::default(),
            estimates: agreement::aranda(tol, partial),
        },
    }
}

fn lockstep(config: &Config) -> bool {
    config.clock.mode == enclose_core::config::ClockMode::Lockstep
}

/// Whether every precondition of the run's law holds.
pub fn inside_theory(config: &Config) -> bool {
    config.law_preconditions().iter().all(|p| p.holds)
}

/// What the paper's laws' one-step predictions are made from in this run.
pub fn regime(config: &Config) -> motion::Regime {
    use enclose_core::sensing::ScaleSpec;
    if !inside_theory(config) {
        motion::Regime::OwnGains {
            views: !config.sensing.visibility.is_full(),
        }
    } else if !lockstep(config) {
        motion::Regime::Realtime
    } else {
        motion::Regime::Lockstep {
            gain_ratio: match (config.normalise, &config.sensing.scales) {
                (Some(_), _) | (None, ScaleSpec::Unknown { .. }) => None,
                (None, ScaleSpec::Unit) => Some(1.0),
                (None, ScaleSpec::Given(v)) => v.first().copied(),
            },
        }
    }
}

/// Every invariant of a run, in report order.
pub fn for_run(config: &Config, tol: &Tolerances, first: &TickRecord) -> Invariants {
    let Promises { motion, estimates } = promises(config, tol, first);
    motion
        .then(safety::every_run(config))
        .then(estimates)
        .then(liveness::every_run(config))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{config, facts_at, run_view};
    use enclose_core::contracts::report::{InvariantStatus, AGENT_COLLISIONS};

    #[test]
    fn the_observer_measures_every_tick_rule_on_the_facts_and_keeps_its_record() {
        let mut inv = safety::every_run(&config());
        let decided = crate::fixture::quiet(&Step::Anchored);
        inv.on_tick(&facts_at(0), &decided);
        let mut close = facts_at(1);
        close.closest_agents.as_mut().unwrap().distance = 0.0;
        inv.on_tick(&close, &decided);
        let reports = inv.reports(&run_view(1, true), false);
        let apart = reports.iter().find(|r| r.name == AGENT_COLLISIONS).unwrap();
        assert_eq!(apart.status, InvariantStatus::Violated);
        assert_eq!(apart.first_violation_tick, Some(1));
        assert_eq!(apart.checked, 2);
    }
}
