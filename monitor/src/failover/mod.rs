//! The monitor's view of a run's failover (`[swarm.failover]`; ARCHITECTURE.md,
//! "Failover"). The agents decide alone; each says in its telemetry whom it excluded and on
//! which tick. The monitor gathers those lists and, once every survivor has excluded the same
//! robots, starts a [`segment::Segment`] at the latest of their ticks: from there the
//! survivors are checked under their reduced pattern exactly as a run of their own, while
//! the full team's motion checks stop ([`crate::analysis::Analyzer::supersede`]) and its
//! collision check goes on over every pair, stopped robots included.
//!
//! Its own checks, against the declared faults:
//! - `failover-agreement`: every survivor excluded the same robots (in noise-free lockstep,
//!   on the same tick);
//! - `failover-false-exclusions`: no robot was excluded without a declared fault on it;
//! - `failover-detection`: every declared failure that lasted past the detection horizon
//!   was excluded (the delays are in `failures`).

pub mod segment;
pub(crate) mod words;

use std::collections::{BTreeSet, VecDeque};

use enclose_core::config::{ClockMode, Config};
use enclose_core::contracts::failover::{ExclusionReport, FailoverReport, FailureReport};
use enclose_core::contracts::report::{InvariantReport, Reading};
use enclose_core::failover::Settings;
use enclose_core::faults::{Channel, Fault, FaultKind};
use enclose_core::wire::{Exclusion, NodeId, State, Telemetry};

use crate::track_record::{Bound, Measured, TrackRecord};
use segment::Segment;

/// Ticks of truth and telemetry kept to start a segment from an agreed tick already seen.
const KEPT_TICKS: u64 = 256;

/// The run's failover as the monitor follows it.
#[derive(Debug)]
pub struct Failover {
    run: Config,
    settings: Settings,
    /// Each agent's exclusions, as its newest telemetry lists them.
    lists: Vec<Vec<Exclusion>>,
    /// The newest ticks of truth and telemetry, to start a segment from.
    states: VecDeque<State>,
    telemetry: VecDeque<Telemetry>,
    /// Every robot excluded by agreement so far, increasing.
    excluded: Vec<usize>,
    segments: Vec<Segment>,
    /// A segment that could not be formed, and why (a team the rule cannot place).
    unformed: Option<String>,
    /// The closest a survivor came to a robot excluded before that tick.
    closest: Option<(f64, u64)>,
    last_tick: Option<u64>,
}

impl Failover {
    /// The failover of `run`, if it has one.
    pub fn of(run: &Config) -> Option<Self> {
        let settings = run.failover?;
        Some(Self {
            settings,
            lists: vec![Vec::new(); run.n_agents()],
            states: VecDeque::new(),
            telemetry: VecDeque::new(),
            excluded: Vec::new(),
            segments: Vec::new(),
            unformed: None,
            closest: None,
            last_tick: None,
            run: run.clone(),
        })
    }

    /// The first agreed exclusion's tick: the full team's motion is not checked from it on.
    pub fn first_agreed(&self) -> Option<u64> {
        self.segments.first().map(|s| s.from_tick)
    }

    /// The segment in force, if any.
    pub fn current(&self) -> Option<&Segment> {
        self.segments.last()
    }

    /// Every segment, in order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// One tick of truth (already validated).
    pub fn state(&mut self, state: &State) {
        let tick = state.header.tick;
        self.last_tick = Some(tick);
        self.note_closest(state);
        for s in &mut self.segments {
            s.state(state);
        }
        self.states.push_back(state.clone());
        while self
            .states
            .front()
            .is_some_and(|s| s.header.tick + KEPT_TICKS < tick)
        {
            self.states.pop_front();
        }
    }

    /// One agent's telemetry (already validated).
    pub fn telemetry(&mut self, t: &Telemetry) {
        let NodeId::Agent(k) = t.header.sender else {
            return;
        };
        let Some(list) = self.lists.get_mut(k as usize) else {
            return;
        };
        // A list only grows; an older telemetry arriving late says less.
        if t.exclusions.len() > list.len() {
            *list = t.exclusions.clone();
        }
        for s in &mut self.segments {
            s.telemetry(t);
        }
        let newest = self.last_tick.unwrap_or(0);
        self.telemetry.push_back(t.clone());
        while self
            .telemetry
            .front()
            .is_some_and(|t| t.header.tick + KEPT_TICKS < newest)
        {
            self.telemetry.pop_front();
        }
        self.agree();
    }

    /// The run is over for the monitor.
    pub fn mark_ended(&mut self) {
        for s in &mut self.segments {
            s.mark_ended();
        }
    }

    /// The tick `agent` lists `j` as excluded at.
    fn listed(&self, agent: usize, j: usize) -> Option<u64> {
        self.lists[agent]
            .iter()
            .find(|e| e.agent as usize == j)
            .map(|e| e.tick)
    }

    /// Start a segment when every survivor has excluded the same new robots.
    fn agree(&mut self) {
        let n = self.run.n_agents();
        let members: Vec<usize> = (0..n).filter(|j| !self.excluded.contains(j)).collect();
        let candidates: BTreeSet<usize> = members
            .iter()
            .flat_map(|&i| self.lists[i].iter().map(|e| e.agent as usize))
            .filter(|j| !self.excluded.contains(j))
            .collect();
        let voters: Vec<usize> = members
            .iter()
            .copied()
            .filter(|i| !candidates.contains(i))
            .collect();
        if candidates.is_empty() || voters.is_empty() {
            return;
        }
        let mut tick = 0;
        for &i in &voters {
            for &j in &candidates {
                match self.listed(i, j) {
                    Some(t) => tick = tick.max(t),
                    None => return,
                }
            }
        }
        // A tick older than what is kept starts from the oldest kept.
        let oldest = self.states.front().map_or(tick, |s| s.header.tick);
        let from = tick.max(oldest);
        let mut excluded = self.excluded.clone();
        excluded.extend(candidates);
        excluded.sort_unstable();
        match Segment::start(&self.run, self.settings.rule, excluded.clone(), from) {
            Ok(mut segment) => {
                if let Some(previous) = self.segments.last_mut() {
                    previous.hand_over(from);
                }
                for s in &self.states {
                    segment.state(s);
                }
                for t in &self.telemetry {
                    segment.telemetry(t);
                }
                tracing::info!(
                    "failover: agents {:?} excluded by every survivor from tick {from}",
                    excluded
                );
                self.segments.push(segment);
            }
            Err(e) => {
                tracing::warn!("failover: the survivors of {excluded:?} cannot be checked: {e}");
                self.unformed = Some(e.to_string());
            }
        }
        self.excluded = excluded;
    }

    fn note_closest(&mut self, state: &State) {
        let tick = state.header.tick;
        let p = |k: usize| enclose_core::Vec2::new(state.agents[k][0], state.agents[k][1]);
        for &j in &self.excluded {
            for i in (0..state.agents.len()).filter(|i| !self.excluded.contains(i)) {
                let d = (p(i) - p(j)).norm();
                if self.closest.is_none_or(|(c, _)| d < c) {
                    self.closest = Some((d, tick));
                }
            }
        }
    }

    /// Ticks after a failure by which the agents must have excluded it: the residual's sum
    /// and the window, twice over (noise can hold a residual under the threshold for a
    /// while), plus the lag of a command.
    fn horizon(&self) -> u64 {
        2 * (self.settings.window_ticks + self.settings.average_ticks) + 2
    }

    /// Noise-free lockstep: every agent computes the same numbers, so every survivor must
    /// decide on the same tick.
    fn exact(&self) -> bool {
        self.run.clock.mode == ClockMode::Lockstep && self.run.sensing.noise_std == 0.0
    }

    /// What became of the failover so far; `complete`: the last tick was seen.
    pub fn report(&self, complete: bool) -> FailoverReport {
        let last = self.last_tick.unwrap_or(0);
        let exclusions = self.exclusions();
        let failures = self.failures(&exclusions, last);
        let dt = self.run.clock.dt_secs;
        let failures: Vec<FailureReport> = failures
            .into_iter()
            .map(|mut f| {
                f.delay_ticks = f.excluded_tick.map(|t| t.saturating_sub(f.start_tick));
                f.delay_secs = f.delay_ticks.map(|d| d as f64 * dt);
                f
            })
            .collect();
        let checks = self.checks(&exclusions, &failures, last);
        FailoverReport {
            checks,
            segments: self.segments.iter().map(|s| s.report(complete)).collect(),
            exclusions,
            failures,
            closest_to_excluded: self.closest.map_or(f64::NAN, |c| c.0),
            closest_to_excluded_tick: self.closest.map(|c| c.1),
        }
    }

    /// Every robot some agent excluded, with who did and the fault behind it.
    fn exclusions(&self) -> Vec<ExclusionReport> {
        let n = self.run.n_agents();
        let mut robots: Vec<(u64, usize)> = Vec::new();
        for list in &self.lists {
            for e in list {
                let j = e.agent as usize;
                match robots.iter_mut().find(|(_, k)| *k == j) {
                    Some(r) => r.0 = r.0.min(e.tick),
                    None => robots.push((e.tick, j)),
                }
            }
        }
        robots.sort_unstable();
        robots
            .into_iter()
            .map(|(first_tick, j)| {
                let by: Vec<usize> = (0..n).filter(|&i| self.listed(i, j).is_some()).collect();
                // The agreement is the others': a robot that excludes itself (on finding a
                // gap in its own observations, once it hears again) is not one of them.
                let first_tick = by
                    .iter()
                    .filter(|&&i| i != j)
                    .filter_map(|&i| self.listed(i, j))
                    .min()
                    .unwrap_or(first_tick);
                let last_tick = by
                    .iter()
                    .filter(|&&i| i != j)
                    .filter_map(|&i| self.listed(i, j))
                    .max();
                let not_by = (0..n)
                    .filter(|i| !self.excluded.contains(i) && !by.contains(i) && *i != j)
                    .collect();
                ExclusionReport {
                    agent: j,
                    first_tick,
                    last_tick: last_tick.unwrap_or(first_tick),
                    spread_ticks: last_tick.unwrap_or(first_tick) - first_tick,
                    by,
                    not_by,
                    agreed_tick: self
                        .segments
                        .iter()
                        .find(|s| s.excluded.contains(&j))
                        .map(|s| s.from_tick),
                    fault: self
                        .run
                        .faults
                        .iter()
                        .find(|f| explains(f, j, first_tick))
                        .map(|f| f.index),
                }
            })
            .collect()
    }

    /// The declared failures of single robots the agents were due to find by `last`.
    fn failures(&self, exclusions: &[ExclusionReport], last: u64) -> Vec<FailureReport> {
        let n = self.run.n_agents();
        let mut out = Vec::new();
        for f in self.run.faults.iter().filter(|f| f.agents.len() < n) {
            if !is_failure(&f.kind) || f.end_tick.min(last + 1) < f.start_tick + self.horizon() {
                continue;
            }
            for &agent in &f.agents {
                out.push(FailureReport {
                    fault: f.index,
                    kind: f.kind.name().to_string(),
                    agent,
                    start_tick: f.start_tick,
                    excluded_tick: exclusions
                        .iter()
                        .find(|e| e.agent == agent)
                        .and_then(|e| e.agreed_tick),
                    delay_ticks: None,
                    delay_secs: None,
                });
            }
        }
        out
    }

    fn checks(
        &self,
        exclusions: &[ExclusionReport],
        failures: &[FailureReport],
        last: u64,
    ) -> Vec<InvariantReport> {
        let seen = self.last_tick.is_some();
        let count = |name: &'static str, prediction: String, value: usize| {
            let mut c =
                TrackRecord::new(name, prediction, Bound::AtMost(0.0)).read_as(Reading::Count);
            if seen {
                c.track(last, Measured::Value(value as f64));
            }
            c.report(false)
        };
        let due = |e: &&ExclusionReport| e.first_tick + self.horizon() <= last;
        let disagreed = exclusions
            .iter()
            .filter(|e| (e.agreed_tick.is_none() && due(e)) || (self.exact() && e.spread_ticks > 0))
            .count()
            + usize::from(self.unformed.is_some());
        vec![
            count(
                "failover-agreement",
                if self.exact() {
                    "every survivor excludes the same robots, on the same tick (noise-free lockstep: the same numbers)".into()
                } else {
                    format!(
                        "every survivor excludes the same robots within {} ticks of the first",
                        self.horizon()
                    )
                },
                disagreed,
            ),
            count(
                "failover-false-exclusions",
                "no robot is excluded without a declared fault on it".into(),
                exclusions.iter().filter(|e| e.fault.is_none()).count(),
            ),
            count(
                "failover-detection",
                format!(
                    "every declared failure of a robot is excluded within {} ticks",
                    self.horizon()
                ),
                failures
                    .iter()
                    .filter(|f| f.excluded_tick.is_none())
                    .count(),
            ),
        ]
    }
}

/// Whether the declared fault `f` explains excluding robot `j` at `tick`: it hits `j`, takes
/// its motion off the law, and began by then.
fn explains(f: &Fault, j: usize, tick: u64) -> bool {
    f.agents.contains(&j) && f.kind.disturbs_motion() && f.start_tick <= tick
}

/// Whether `kind` stops a robot or makes it move against the law for as long as it lasts:
/// a kill, a pause, frozen actuators, another law, a link cut for good.
fn is_failure(kind: &FaultKind) -> bool {
    match kind {
        FaultKind::Crash { .. } | FaultKind::Pause | FaultKind::Freeze | FaultKind::WrongLaw(_) => {
            true
        }
        FaultKind::Drop { on, probability } => {
            *probability >= 1.0 && matches!(on, Channel::Cmd | Channel::Obs | Channel::Both)
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests;
