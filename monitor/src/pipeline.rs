//! One team's analysis, with no I/O, as a one-way pipeline: each tick's truth becomes its
//! [`Facts`] once; the two deciding observers say what the tick is (the declared faults,
//! [`crate::faults`]: disturbed or not; the predictor, [`crate::predict`]: the step against
//! the law); then every other observer reads the facts and those decisions
//! ([`crate::observer`]) and keeps its own state: transport health, saturation, the plotted
//! series, the invariants ([`crate::invariant`], each tracked by a [`crate::track_record::TrackRecord`]),
//! the claims, the agents off the law, the summary's extremes. The agents' telemetry is
//! matched with the truth of its tick ([`crate::estimates`]) and measured by the invariants
//! of the estimates. Nothing downstream writes back; the pipeline only passes data on.
//!
//! It has two phases: before the first tick it knows only the config; from the first tick
//! on it knows the tolerances (they depend on the first tick's `s_o` and gain ratio), the
//! run's invariants and Theorem 5.5's preconditions, and what to predict from. A monitor that
//! joins a run late starts from the first tick it sees.
//!
//! The whole run's analysis ([`crate::analysis::Analyzer`]) is the pipeline of the whole
//! team plus, with `[swarm.failover]`, one pipeline of the survivors after each agreed
//! exclusion ([`crate::failover`]).

use enclose_core::config::Config;
use enclose_core::contracts::partial_view::PartialViewReport;
use enclose_core::contracts::report::{
    ClaimReport, FaultReport, InvariantReport, Preconditions, Summary, Tolerances,
};
use enclose_core::wire::{State, Telemetry};

use crate::claims::Claims;
use crate::estimates::Estimates;
use crate::facts::{gamma_minus_scale, Facts};
use crate::faults::{self, Faults};
use crate::health::Health;
use crate::invariant::{self, Invariants, RunView};
use crate::observer::{Decided, Observer};
use crate::off_law::OffLawAgents;
use crate::partial_view::PartialView;
use crate::predict::{Past, Predictor};
use crate::saturation::Saturation;
use crate::series::Series;
use crate::summary::{self, Extremes};
use crate::tick::TickRecord;
use crate::tolerance;
use crate::views::Views;

/// What the analysis knows from the first tick on.
#[derive(Debug)]
struct Tracking {
    tol: Tolerances,
    /// Theorem 5.5 at the first tick (none for a degenerate start).
    preconditions: Option<Preconditions>,
    predictor: Predictor,
    invariants: Invariants,
    /// What the law's theory claims of the run, measured.
    claims: Claims,
    off_law: OffLawAgents,
    extremes: Extremes,
    /// With a partial view: what each agent saw.
    views: Option<Views>,
    /// With a partial view: what the run did where the theory makes no claim.
    partial: Option<PartialView>,
}

impl Tracking {
    /// Everything that follows from the first tick: its tolerances, the run's invariants,
    /// Theorem 5.5's preconditions.
    fn start(config: &Config, first: &Facts) -> Self {
        let record = &first.record;
        let tol = tolerance::for_run(config, record.s_o, first.gain_ratio);
        Self {
            invariants: invariant::for_run(config, &tol, record),
            claims: Claims::for_run(config, &tol),
            off_law: OffLawAgents::new(config.n_agents(), &tol, config.clock.dt_secs),
            preconditions: summary::preconditions(config, record),
            predictor: Predictor::new(config),
            extremes: Extremes::start(record),
            views: Views::of(config),
            partial: PartialView::of(config),
            tol,
        }
    }

    /// When the faults were first followed, for their re-convergence.
    fn fault_start(&self) -> faults::Start {
        faults::Start {
            first_tick: self.extremes.first.tick,
            converged_error: self.tol.converged_error,
        }
    }
}

/// One team's running analysis.
#[derive(Debug)]
pub struct Pipeline {
    config: Config,
    /// `sum_ij |c_i - c_j|^2` over agent pairs, the scale of gamma_minus.
    gm_scale: f64,
    /// From the first tick on.
    tracking: Option<Box<Tracking>>,
    /// The declared faults, followed.
    faults: Faults,
    estimates: Estimates,
    /// Whether the run is over for the monitor (last tick seen, or the world gone).
    ended: bool,
    /// Transport health.
    pub health: Health,
    /// The time series for the plots.
    pub series: Series,
    /// Ticks seen.
    pub ticks: u64,
    /// Whether the last tick of the run was seen.
    pub complete: bool,
    /// Unicycle runs: when the robots' limits were active.
    pub saturation: Option<Saturation>,
    /// The tick from which another analysis checks the team's motion (an agreed exclusion).
    superseded_from: Option<u64>,
    /// The first tick a step was taken outside the law by what the config says
    /// ([`Pipeline::push_with`]): the formation's fate at the end is not the theory's.
    off_law_from: Option<u64>,
}

impl Pipeline {
    /// A fresh analysis for a validated config.
    pub fn new(config: Config) -> Self {
        let n = config.n_agents();
        let dt = config.clock.dt_secs;
        let fault_windows = config
            .faults
            .iter()
            .map(|f| (f.start_tick as f64 * dt, f.end_tick as f64 * dt))
            .collect();
        Self {
            gm_scale: gamma_minus_scale(&config.pattern, n),
            tracking: None,
            faults: Faults::of(&config),
            estimates: Estimates::default(),
            ended: false,
            health: Health::new(n),
            series: Series {
                fault_windows,
                gain_per_sec: config.law.controller().map(|c| c.gain_per_sec()),
                ..Series::new(config.clock.steps, n)
            },
            ticks: 0,
            complete: false,
            saturation: Saturation::of(&config),
            superseded_from: None,
            off_law_from: None,
            config,
        }
    }

    /// The config.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The declared faults as followed so far.
    pub fn faults(&self) -> impl Iterator<Item = &FaultReport> {
        self.faults.reports()
    }

    /// The declared faults that suspend the checks and have not recovered (seen by this
    /// monitor): at the end, those that never did.
    pub fn unresolved_faults(&self) -> impl Iterator<Item = &FaultReport> {
        self.faults()
            .filter(|f| f.suspends_checks && !f.before_monitor && f.recovered_tick.is_none())
    }

    /// Ticks the monitor expected but did not see (gaps in the tick sequence).
    pub fn ticks_missing(&self) -> u64 {
        self.faults.ticks_missing()
    }

    /// The run is over (the world left): checks decided at the end are decided now.
    pub fn mark_ended(&mut self) {
        self.ended = true;
    }

    /// From `tick` on another analysis checks the team's motion (the survivors of an agreed
    /// exclusion, [`crate::failover`]): this one checks only what stays true of every robot
    /// (collisions, the transport), and leaves the formation's fate to the other.
    pub fn supersede(&mut self, tick: u64) {
        self.superseded_from = Some(self.superseded_from.map_or(tick, |t| t.min(tick)));
    }

    /// The tick from which another analysis checks the team's motion, if any.
    pub fn superseded_at(&self) -> Option<u64> {
        self.superseded_from
    }

    /// Whether a declared fault (or a hand-over) took the motion outside the theory at the
    /// newest tick.
    pub fn disturbed_now(&self) -> bool {
        self.tracking
            .as_ref()
            .and_then(|t| t.predictor.newest())
            .is_some_and(|p| p.disturbed)
    }

    /// The first tick a step was taken outside the law by what the config says (a survivor
    /// steering clear of an excluded robot), if any.
    pub fn off_law_from(&self) -> Option<u64> {
        self.off_law_from
    }

    fn finished(&self) -> bool {
        self.complete || self.ended
    }

    /// The tolerances (known from the first tick).
    pub fn tolerances(&self) -> Option<&Tolerances> {
        self.tracking.as_ref().map(|t| &t.tol)
    }

    /// The first tick's record.
    pub fn first(&self) -> Option<&TickRecord> {
        self.tracking.as_ref().map(|t| &t.extremes.first)
    }

    /// The newest tick's record.
    pub fn last(&self) -> Option<&TickRecord> {
        self.tracking.as_ref().map(|t| &t.extremes.last)
    }

    /// One agent's telemetry (already validated): counted now, checked against the truth of
    /// its tick once that tick has been seen.
    pub fn telemetry(&mut self, t: &Telemetry) {
        self.health.telemetry(t);
        self.estimates.telemetry(t);
        self.match_estimates();
    }

    /// Measure the waiting estimates whose tick has been seen: eq. (36), (37), (40).
    fn match_estimates(&mut self) {
        let Some(tracking) = &mut self.tracking else {
            return;
        };
        let (matched, unmatched) = self.estimates.matched(&tracking.predictor);
        self.health.telemetry_unmatched += unmatched;
        for m in matched {
            tracking.invariants.estimate(&m.view);
            if !m.view.disturbed {
                let tick = m.view.tick;
                self.series
                    .push_estimate(m.agent, tick, m.t, m.alpha_world, m.s_world);
            }
        }
    }

    /// Analyse one tick of truth (already validated against the run's limits).
    pub fn push(&mut self, state: &State) -> TickRecord {
        self.push_with(state, false)
    }

    /// The same, where something the config says (a survivor steering clear of an excluded
    /// robot) takes the step from this tick outside the law when `off_law`.
    pub fn push_with(&mut self, state: &State, off_law: bool) -> TickRecord {
        let previous = self.last();
        let facts = Facts::of(&self.config, self.gm_scale, state, previous);
        let tick = facts.tick();
        let config = &self.config;
        let tracking = self
            .tracking
            .get_or_insert_with(|| Box::new(Tracking::start(config, &facts)));
        if off_law {
            self.off_law_from.get_or_insert(tick);
        }
        let superseded = self.superseded_from.is_some_and(|t| tick >= t);
        let disturbed = self
            .faults
            .on_tick(&facts, tracking.fault_start(), superseded)
            || off_law;
        let views = tracking.views.as_mut().map(|v| v.see(&facts));
        let (step, gamma_minus_predicted) =
            tracking
                .predictor
                .step(tick, facts.z, facts.record.gamma_minus);
        let decided = Decided {
            step: &step,
            disturbed,
            departures: tracking.predictor.departures(),
            views: views.as_ref(),
        };
        let mut observers: Vec<&mut dyn Observer> = vec![
            &mut self.health,
            &mut tracking.off_law,
            &mut tracking.extremes,
            &mut tracking.invariants,
            &mut tracking.claims,
            &mut self.series,
        ];
        if let Some(s) = &mut self.saturation {
            observers.push(s);
        }
        if let Some(p) = &mut tracking.partial {
            observers.push(p);
        }
        for o in observers {
            o.on_tick(&facts, &decided);
        }
        tracking.predictor.remember(Past::of(
            &facts,
            gamma_minus_predicted,
            disturbed,
            views.as_ref(),
        ));
        self.match_estimates();
        self.ticks += 1;
        if state.last {
            self.complete = true;
        }
        facts.record
    }

    /// The outcome of every invariant so far; with `series`, each check's margin series.
    pub fn invariants(&self, series: bool) -> Vec<InvariantReport> {
        match (&self.tracking, self.run_view()) {
            (Some(t), Some(run)) => t.invariants.reports(&run, series),
            _ => Vec::new(),
        }
    }

    /// What the law's theory claims, as measured so far.
    pub fn claims(&self) -> Vec<ClaimReport> {
        match (&self.tracking, self.run_view()) {
            (Some(t), Some(run)) => t.claims.reports(&run),
            _ => Vec::new(),
        }
    }

    /// The run so far, for what is judged over the whole run (none before the first tick).
    fn run_view(&self) -> Option<RunView> {
        let t = self.tracking.as_ref()?;
        let (first, last) = (&t.extremes.first, &t.extremes.last);
        // A fault still unresolved at the end leaves the formation's fate unknown.
        let unresolved_from_tick = self
            .unresolved_faults()
            .map(|f| f.start_tick)
            .chain(self.superseded_at())
            .chain(self.off_law_from)
            .min()
            .map(|start| start.max(first.tick));
        Some(RunView {
            last_tick: last.tick,
            last_gamma_minus: last.gamma_minus,
            finished: self.finished(),
            complete: self.complete,
            unresolved_fault: unresolved_from_tick.is_some(),
            unresolved_from_tick,
            commands_missed: self.faults.commands_missed(),
            ticks_missing: self.faults.ticks_missing(),
            last_ring: t.extremes.ring,
        })
    }

    /// What a partial-view run did where the theory makes no claim (none under full
    /// visibility, or before the first tick).
    pub fn partial_view(&self) -> Option<PartialViewReport> {
        self.tracking.as_ref()?.partial.as_ref()?.report()
    }

    /// The summary numbers of the report.
    pub fn summary(&self) -> Summary {
        let seen = self.tracking.as_ref().map(|t| {
            let others = summary::Others {
                tol: &t.tol,
                preconditions: t.preconditions.as_ref(),
                off_law: t.off_law.agents(),
            };
            (&t.extremes, others)
        });
        summary::summary(seen, self.faults.ticks_missing_excused())
    }
}
