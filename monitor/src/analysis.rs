//! The monitor's analysis, with no I/O: feed it each tick's truth and each agent's
//! telemetry; it computes the optimal similarity (eq. 9, 11), the costs (eq. 14, 15) and
//! the distances, predicts each step from the law ([`crate::predict`]), follows the
//! declared faults ([`crate::outcome`]), and hands every tick and every agent estimate to
//! the run's invariants ([`crate::invariant`]), each tracked over time by a
//! [`crate::check::Check`].
//!
//! It has two phases: before the first tick it knows only the config; from the first tick
//! on it knows the tolerances (they depend on the first tick's `s_o` and gain ratio), the
//! run's invariants and Theorem 5.5's preconditions, and what to predict from. A monitor that
//! joins a run late starts from the first tick it sees.

use crate::saturation::Saturation;
use enclose_core::collision::safety_condition;
use enclose_core::config::Config;
use enclose_core::contracts::report::{
    ClaimReport, Closest, FaultReport, InvariantReport, OffLaw, Preconditions, RingSummary,
    Summary, Tolerances,
};
use enclose_core::faults::FaultKind;
use enclose_core::ring::Ring;
use enclose_core::wire::{NodeId, State, Telemetry};

use crate::claims::Claims;
use crate::facts::{gamma_minus_scale, Facts};
use crate::failover::Failover;
use crate::health::Health;
use crate::invariant::{self, EstimateView, Invariants, RunView, TickView};
use crate::outcome::{FaultOutcome, FaultView};
use crate::predict::{Past, Predictor};
use crate::series::{Sample, Series};
use crate::step::Step;
use crate::tick::TickRecord;
use crate::tolerance;

/// The analysis's two phases.
#[derive(Debug)]
enum Phase {
    /// No tick seen yet.
    Waiting,
    /// From the first tick seen on.
    Tracking(Box<Tracking>),
}

/// What the analysis knows from the first tick on.
#[derive(Debug)]
struct Tracking {
    tol: Tolerances,
    invariants: Invariants,
    /// What the law's theory claims of the run, measured.
    claims: Claims,
    /// Theorem 5.5 at the first tick (none for a degenerate start).
    preconditions: Option<Preconditions>,
    first: TickRecord,
    last: TickRecord,
    predictor: Predictor,
    extremes: Extremes,
    /// The team as a ring around the target at the newest tick (every law).
    ring: Option<Ring>,
}

/// The run's extremes, for the summary.
#[derive(Debug, Default)]
struct Extremes {
    closest_agents: Option<Closest>,
    closest_target: Option<Closest>,
    max_centroid_distance: f64,
    max_target_speed: f64,
}

impl Tracking {
    /// Everything that follows from the first tick: its tolerances, the run's invariants,
    /// Theorem 5.5's preconditions.
    fn start(config: &Config, first: &TickRecord, gain_ratio: f64) -> Self {
        let tol = tolerance::for_run(config, first.s_o, gain_ratio);
        let (r, r_t) = (config.safety.agent_radius, config.safety.target_radius);
        // Theorem 5.5 is the paper's, for its gain K_c.
        let preconditions = config
            .law
            .controller()
            .and_then(|c| {
                safety_condition(
                    &config.pattern,
                    &first.agents,
                    first.target,
                    c.gain_per_sec(),
                    r,
                    r_t,
                )
                .ok()
            })
            .map(|c| Preconditions {
                tick: first.tick,
                initial_holds: c.initial_holds(),
                min_margin: c.min_margin(),
                failing_pairs: c.failing_pairs().map(|p| (p.i, p.j, p.margin)).collect(),
                target_speed_bound: c.target_speed_bound,
            });
        Self {
            invariants: invariant::for_run(config, &tol, first),
            claims: Claims::for_run(config, &tol),
            tol,
            preconditions,
            first: first.clone(),
            last: first.clone(),
            predictor: Predictor::new(config),
            extremes: Extremes::default(),
            ring: None,
        }
    }
}

/// The monitor's running analysis of one run.
#[derive(Debug)]
pub struct Analyzer {
    config: Config,
    phase: Phase,
    /// Telemetry whose tick has not been seen yet.
    pending_telemetry: Vec<Telemetry>,
    /// The declared faults, followed.
    faults: Vec<FaultOutcome>,
    /// Commands not applied at ticks no declared fault explains.
    missed_undeclared: u64,
    /// The agents whose commands did not match the law.
    off_law: Vec<OffLaw>,
    /// `sum_ij |c_i - c_j|^2` over agent pairs, the scale of gamma_minus.
    gm_scale: f64,
    /// Whether the run is over for the monitor (last tick seen, or the world gone).
    ended: bool,
    /// Transport health.
    pub health: Health,
    /// The time series for the plots.
    pub series: Series,
    /// Ticks seen.
    pub ticks: u64,
    /// Ticks the monitor expected but did not see (gaps in the tick sequence).
    pub ticks_missing: u64,
    /// Ticks not seen while a declared router restart cut the monitor off.
    pub ticks_missing_excused: u64,
    /// Ticks whose prediction needed a tick older than the history kept (not checked).
    pub ticks_unchecked: u64,
    /// Whether the last tick of the run was seen.
    pub complete: bool,
    /// Unicycle runs: when the robots' limits were active.
    pub saturation: Option<Saturation>,
    /// Runs with `[swarm.failover]`: the exclusions and the survivors' own checks.
    failover: Option<Box<Failover>>,
    /// The tick from which another analysis checks the team's motion (an agreed exclusion).
    superseded_from: Option<u64>,
    /// The first tick a step was taken outside the law by what the config says
    /// ([`Analyzer::push_with`]): the formation's fate at the end is not the theory's.
    off_law_from: Option<u64>,
}

impl Analyzer {
    /// A fresh analysis for a validated config.
    pub fn new(config: Config) -> Self {
        let n = config.n_agents();
        let gm_scale = gamma_minus_scale(&config.pattern, n);
        let dt = config.clock.dt_secs;
        let fault_windows = config
            .faults
            .iter()
            .map(|f| (f.start_tick as f64 * dt, f.end_tick as f64 * dt))
            .collect();
        Self {
            phase: Phase::Waiting,
            pending_telemetry: Vec::new(),
            faults: config.faults.iter().map(FaultOutcome::new).collect(),
            missed_undeclared: 0,
            off_law: Vec::new(),
            gm_scale,
            ended: false,
            health: Health::new(n),
            series: Series {
                fault_windows,
                ..Series::new(config.clock.steps, n)
            },
            ticks: 0,
            ticks_missing: 0,
            ticks_missing_excused: 0,
            ticks_unchecked: 0,
            complete: false,
            saturation: Saturation::of(&config),
            failover: Failover::of(&config).map(Box::new),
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
        self.faults.iter().map(FaultOutcome::report)
    }

    /// The declared faults that suspend the checks and have not recovered (seen by this
    /// monitor): at the end, those that never did.
    pub fn unresolved_faults(&self) -> impl Iterator<Item = &FaultReport> {
        self.faults()
            .filter(|f| f.suspends_checks && !f.before_monitor && f.recovered_tick.is_none())
    }

    /// The run is over (the world left): checks decided at the end are decided now.
    pub fn mark_ended(&mut self) {
        self.ended = true;
        if let Some(f) = &mut self.failover {
            f.mark_ended();
        }
    }

    /// From `tick` on another analysis checks the team's motion (the survivors of an agreed
    /// exclusion, [`crate::failover`]): this one checks only what stays true of every robot
    /// (collisions, the transport), and leaves the formation's fate to the other.
    pub fn supersede(&mut self, tick: u64) {
        self.superseded_from = Some(self.superseded_from.map_or(tick, |t| t.min(tick)));
    }

    /// The tick from which another analysis checks the team's motion, if any.
    pub fn superseded_at(&self) -> Option<u64> {
        let agreed = self.failover.as_ref().and_then(|f| f.first_agreed());
        match (self.superseded_from, agreed) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// Whether a declared fault (or a hand-over) took the motion outside the theory at the
    /// newest tick.
    pub fn disturbed_now(&self) -> bool {
        self.tracking()
            .and_then(|t| t.predictor.newest())
            .is_some_and(|p| p.disturbed)
    }

    /// The first tick a step was taken outside the law by what the config says (a survivor
    /// steering clear of an excluded robot), if any.
    pub fn off_law_from(&self) -> Option<u64> {
        self.off_law_from
    }

    /// The run's failover as followed so far (runs with `[swarm.failover]`).
    pub fn failover(&self) -> Option<&Failover> {
        self.failover.as_deref()
    }

    fn finished(&self) -> bool {
        self.complete || self.ended
    }

    fn tracking(&self) -> Option<&Tracking> {
        match &self.phase {
            Phase::Waiting => None,
            Phase::Tracking(t) => Some(t.as_ref()),
        }
    }

    /// The tolerances (known from the first tick).
    pub fn tolerances(&self) -> Option<&Tolerances> {
        self.tracking().map(|t| &t.tol)
    }

    /// The first tick's record.
    pub fn first(&self) -> Option<&TickRecord> {
        self.tracking().map(|t| &t.first)
    }

    /// The newest tick's record.
    pub fn last(&self) -> Option<&TickRecord> {
        self.tracking().map(|t| &t.last)
    }

    /// One agent's telemetry (already validated): counted now, checked against the truth of
    /// its tick once that tick has been seen.
    pub fn telemetry(&mut self, t: &Telemetry) {
        self.health.telemetry(t);
        if let Some(f) = &mut self.failover {
            f.telemetry(t);
        }
        self.pending_telemetry.push(t.clone());
        self.match_telemetry();
    }

    /// Check waiting telemetry whose tick has been seen: eq. (36), (37), (40).
    fn match_telemetry(&mut self) {
        let Phase::Tracking(tracking) = &mut self.phase else {
            return;
        };
        let tracking: &mut Tracking = tracking;
        let Some(newest) = tracking.predictor.newest().map(|p| p.tick) else {
            return;
        };
        let oldest = tracking.predictor.oldest().map_or(newest, |p| p.tick);
        for t in std::mem::take(&mut self.pending_telemetry) {
            let tick = t.header.tick;
            if tick > newest {
                self.pending_telemetry.push(t);
                continue;
            }
            let (Some(past), NodeId::Agent(k)) = (tracking.predictor.find(tick), t.header.sender)
            else {
                if tick < oldest {
                    self.health.telemetry_unmatched += 1;
                }
                continue;
            };
            let k = k as usize;
            tracking.invariants.estimate(&EstimateView {
                tick,
                s_o: t.s_o,
                alpha_o: t.alpha_o,
                true_s_o: past.s_o,
                true_alpha_o: past.alpha_o,
                agent_scale: past.agent_scales[k],
                frame_rad: past.frames[k],
                disturbed: past.disturbed,
            });
            if !past.disturbed {
                self.series.push_estimate(
                    k,
                    tick,
                    past.t,
                    t.alpha_o - past.frames[k],
                    t.s_o / past.agent_scales[k],
                );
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
        let previous = self.tracking().map(|t| &t.last);
        let facts = Facts::of(&self.config, self.gm_scale, state, previous);
        let previous_centroid = previous.map(|r| r.centroid_distance);
        let mut tracking = self.take_tracking(&facts);
        let record = &facts.record;
        let tick = record.tick;
        self.health.state(state);
        if let Some(s) = &mut self.saturation {
            s.push(state);
        }
        tracking.extremes.max_centroid_distance = tracking
            .extremes
            .max_centroid_distance
            .max(record.centroid_distance);
        if off_law {
            self.off_law_from.get_or_insert(record.tick);
        }
        let disturbed = self.follow_faults(&tracking, &facts, previous_centroid) || off_law;
        self.count_gap(tick, tracking.predictor.newest().map(|p| p.tick));
        tracking.ring = Some(facts.ring);
        let (step, gamma_minus_predicted) =
            tracking.predictor.step(tick, facts.z, record.gamma_minus);
        self.attribute(&tracking, tick, disturbed);
        match &step {
            Step::Unpredicted => self.ticks_unchecked += 1,
            // A predicted (or free) step follows the tick seen before.
            Step::Predicted(_) | Step::Free => {
                if let Some(speed) = facts.target_speed {
                    tracking.extremes.max_target_speed =
                        tracking.extremes.max_target_speed.max(speed);
                }
            }
            Step::Anchored | Step::Disturbed => {}
        }
        let view = TickView {
            tick,
            record,
            z: facts.z,
            centroid: facts.centroid,
            closest_agents: facts.closest_agents,
            closest_target: facts.closest_target,
            step: &step,
        };
        tracking.invariants.tick(&view);
        tracking.claims.tick(&view);
        tracking
            .extremes
            .closer(facts.closest_agents, facts.closest_target);
        self.sample(&facts);
        tracking
            .predictor
            .remember(Past::of(&facts, gamma_minus_predicted, disturbed));
        tracking.last = facts.record.clone();
        self.phase = Phase::Tracking(tracking);
        self.match_telemetry();
        if let Some(f) = &mut self.failover {
            f.state(state);
        }
        self.ticks += 1;
        if state.last {
            self.complete = true;
        }
        facts.record
    }

    /// What the analysis knows before this tick, taken out of its phase to be updated (on the
    /// first tick, started from it).
    fn take_tracking(&mut self, facts: &Facts) -> Box<Tracking> {
        match std::mem::replace(&mut self.phase, Phase::Waiting) {
            Phase::Waiting => Box::new(Tracking::start(
                &self.config,
                &facts.record,
                facts.gain_ratio,
            )),
            Phase::Tracking(tracking) => tracking,
        }
    }

    /// One tick's sample of the plotted series.
    fn sample(&mut self, facts: &Facts) {
        let record = &facts.record;
        self.series.push(Sample {
            tick: record.tick,
            t: record.t,
            agents: &record.agents,
            target: record.target,
            velocities: &facts.velocities,
            gamma: record.gamma,
            gamma_minus: record.gamma_minus,
            alpha_o: record.alpha_o,
            s_o: record.s_o,
            centroid_distance: record.centroid_distance,
            gain: self
                .config
                .law
                .controller()
                .map_or(f64::NAN, |c| c.gain_per_sec() * facts.gain_ratio),
            headings: &record.headings,
        });
    }

    /// Follow the declared faults over one tick; whether one takes the motion outside the
    /// theory at it. Commands lost at a tick no fault explains count against `commands`.
    fn follow_faults(
        &mut self,
        t: &Tracking,
        facts: &Facts,
        previous_centroid: Option<f64>,
    ) -> bool {
        let record = &facts.record;
        let view = FaultView {
            formation_error: facts.formation_error,
            converged_error: t.tol.converged_error,
            centroid: record.centroid_distance,
            previous_centroid,
            dt_secs: self.config.clock.dt_secs,
            first_tick: t.first.tick,
        };
        let lost = facts.commands_lost;
        let mut disturbed = false;
        for f in &mut self.faults {
            disturbed |= f.follow(record.tick, lost, view);
        }
        // Superseded: the survivors' own analysis counts their commands.
        disturbed |= self.superseded_at().is_some_and(|t| record.tick >= t);
        if !disturbed {
            self.missed_undeclared += lost;
        }
        disturbed
    }

    /// Name the agents whose applied commands depart from the law's (an override, a bug)
    /// beyond what the noise explains: `n` times the centroid's one-tick tolerance per `dt`.
    fn attribute(&mut self, t: &Tracking, tick: u64, disturbed: bool) {
        if disturbed {
            return;
        }
        let n = self.config.n_agents() as f64;
        let bound = n * t.tol.centroid / self.config.clock.dt_secs;
        for (k, d) in t.predictor.departures().iter().enumerate() {
            // NaN departs too.
            let Some(d) = d.filter(|d| d.is_nan() || *d > bound) else {
                continue;
            };
            match self.off_law.iter_mut().find(|o| o.agent == k) {
                Some(o) => {
                    o.ticks += 1;
                    o.worst = o.worst.max(d);
                }
                None => self.off_law.push(OffLaw {
                    agent: k,
                    first_tick: tick,
                    ticks: 1,
                    worst: d,
                    bound,
                }),
            }
        }
    }

    /// Count the ticks between the newest seen before and `tick` that never came.
    fn count_gap(&mut self, tick: u64, newest: Option<u64>) {
        let Some(newest) = newest.filter(|&p| tick > p + 1) else {
            return;
        };
        // A gap that opens inside a declared router restart is the restart's.
        let restart = self.config.faults.iter().any(|f| {
            matches!(f.kind, FaultKind::RouterRestart)
                && (f.start_tick..=f.end_tick).contains(&(newest + 1))
        });
        if restart {
            self.ticks_missing_excused += tick - newest - 1;
        } else {
            self.ticks_missing += tick - newest - 1;
        }
        for f in &mut self.faults {
            f.unseen(newest + 1, tick - 1);
        }
    }

    /// The outcome of every invariant so far; with `series`, each check's margin series.
    pub fn invariants(&self, series: bool) -> Vec<InvariantReport> {
        match (self.tracking(), self.run_view()) {
            (Some(t), Some(run)) => t.invariants.reports(&run, series),
            _ => Vec::new(),
        }
    }

    /// What the law's theory claims, as measured so far.
    pub fn claims(&self) -> Vec<ClaimReport> {
        match (self.tracking(), self.run_view()) {
            (Some(t), Some(run)) => t.claims.reports(&run),
            _ => Vec::new(),
        }
    }

    /// The run so far, for what is judged over the whole run (none before the first tick).
    fn run_view(&self) -> Option<RunView> {
        let t = self.tracking()?;
        // A fault still unresolved at the end leaves the formation's fate unknown.
        let unresolved_from_tick = self
            .unresolved_faults()
            .map(|f| f.start_tick)
            .chain(self.superseded_at())
            .chain(self.off_law_from)
            .min()
            .map(|start| start.max(t.first.tick));
        let run = RunView {
            last_tick: t.last.tick,
            last_gamma_minus: t.last.gamma_minus,
            finished: self.finished(),
            complete: self.complete,
            unresolved_fault: unresolved_from_tick.is_some(),
            unresolved_from_tick,
            commands_missed: self.missed_undeclared,
            ticks_missing: self.ticks_missing,
            last_ring: t.ring,
        };
        Some(run)
    }

    /// The summary numbers of the report.
    pub fn summary(&self) -> Summary {
        let t = self.tracking();
        let (f, l) = (t.map(|t| &t.first), t.map(|t| &t.last));
        Summary {
            first_tick: f.map(|r| r.tick),
            last_tick: l.map(|r| r.tick),
            s_o_initial: f.map(|r| r.s_o),
            s_o_final: l.map(|r| r.s_o),
            alpha_o_initial: f.map(|r| r.alpha_o),
            alpha_o_final: l.map(|r| r.alpha_o),
            gamma_initial: f.map(|r| r.gamma),
            gamma_final: l.map(|r| r.gamma),
            gamma_minus_initial: f.map(|r| r.gamma_minus),
            gamma_minus_final: l.map(|r| r.gamma_minus),
            centroid_distance_final: l.map(|r| r.centroid_distance),
            centroid_distance_max: t.map_or(0.0, |t| t.extremes.max_centroid_distance),
            closest_agents: t.and_then(|t| t.extremes.closest_agents),
            closest_target: t.and_then(|t| t.extremes.closest_target),
            max_target_speed: t.map_or(0.0, |t| t.extremes.max_target_speed),
            preconditions: t.and_then(|t| t.preconditions.clone()),
            tolerances: t.map(|t| t.tol),
            off_law: self.off_law.clone(),
            ring_final: t.and_then(|t| t.ring).map(|r| RingSummary {
                radius_mean: r.radius_mean,
                radius_min: r.radius_min,
                radius_max: r.radius_max,
                gap_error_max: r.gap_error_max,
                angular_speed: r.angular_speed,
            }),
            ticks_unchecked: self.ticks_unchecked,
            ticks_missing_in_router_restarts: self.ticks_missing_excused,
        }
    }
}

impl Extremes {
    /// Keep the closer of what was closest and what is closest now.
    fn closer(&mut self, agents: Option<Closest>, target: Option<Closest>) {
        if let Some(c) = agents {
            if self.closest_agents.is_none_or(|o| c.distance < o.distance) {
                self.closest_agents = Some(c);
            }
        }
        if let Some(c) = target {
            if self.closest_target.is_none_or(|o| c.distance < o.distance) {
                self.closest_target = Some(c);
            }
        }
    }
}

#[cfg(test)]
#[path = "analysis_tests.rs"]
mod tests;
