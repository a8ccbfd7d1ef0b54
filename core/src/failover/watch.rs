//! One agent's failover from tick to tick: the step between two observations, the windowed
//! residuals and their persistence, the exclusions, and the reduced team's law.
//!
//! At tick k, in this order: a gap in the agent's own observations longer than the window
//! excludes the agent itself (it cannot know what the team did meanwhile); the step from
//! k-1 to k is compared with the commands predicted for it (in lockstep those of tick k-1;
//! in realtime, where a command is applied about one tick after its observation, those of
//! k-2); the windowed residuals are fitted ([`super::robust`]); an agent whose residual has
//! been above the threshold for `window` consecutive ticks is excluded, never leaving fewer
//! than 2 (in id order); the survivors re-form, and every member's command is predicted for
//! the next step, the agent's own being its command. An agent that excluded itself commands
//! zero from then on: a failed robot stays where it is.

use std::collections::VecDeque;

use super::clear::Clearance;
use super::predict::team_commands;
use super::robust::{self, Teammate, Verdict};
use super::team::Team;
use super::units::{Coordinates, Unit};
use super::window::Window;
use super::{Settings, TeamLaw};
use crate::clock::ClockMode;
use crate::law::{Law, LawConfigError, LawError};
use crate::pattern::Pattern;
use crate::pattern_fit::{fit, PatternFit};
use crate::wire::Exclusion;
use crate::Vec2;

/// Windowed predicted motion, relative to the team's size (its RMS radius times `s_o`), below
/// which a residual is undefined: rounding, not motion.
const MOTION_FLOOR: f64 = 1e-6;

/// Windowed predicted motion below which the agent's own measurement noise alone (standard
/// deviation sigma per axis, at the window's two ends) could cross the threshold: the
/// residual is undefined below `NOISE_FLOOR * sigma / threshold`.
const NOISE_FLOOR: f64 = 5.0;

/// An agent excluded at this tick, and why: its relative residual, or (`None`, only the
/// agent itself) a gap in its own observations longer than the window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excluded {
    /// The agent excluded.
    pub agent_id: usize,
    /// Its relative residual at this tick.
    pub residual: Option<f64>,
}

/// What the failover makes of one observation.
#[derive(Debug, Clone, PartialEq)]
pub struct Answer {
    /// The agent's command (zero once it excluded itself).
    pub command: Vec2,
    /// The team's fit the command came from (once the agent excluded itself, of the team it
    /// counted on then), for its report; none when degenerate.
    pub fit: Option<PatternFit>,
    /// The agents excluded at this tick.
    pub excluded: Vec<Excluded>,
}

/// What a [`Failover`] is built from.
#[derive(Debug, Clone)]
pub struct Setup<'a> {
    /// The agent.
    pub agent_id: usize,
    /// `[swarm.failover]`.
    pub settings: Settings,
    /// The run's pattern.
    pub pattern: &'a Pattern,
    /// The run's law.
    pub law: TeamLaw,
    /// The tick, s.
    pub dt_secs: f64,
    /// Lockstep or realtime.
    pub mode: ClockMode,
    /// The measurement noise, standard deviation (measurement units).
    pub noise_std: f64,
    /// The coordinates failures are detected in.
    pub coordinates: Coordinates,
    /// The unit of motion in them.
    pub unit: Unit,
    /// Metres per unit of the agent's measurements (before any normalising), for the
    /// clearance from excluded robots; unused when `settings.clearance_m` is 0.
    pub metres_per_measurement: f64,
}

/// One agent's failover state.
#[derive(Debug)]
pub struct Failover {
    agent_id: usize,
    settings: Settings,
    dt_secs: f64,
    /// Ticks between an observation and the step its command moves the agent over.
    lag: u64,
    noise_std: f64,
    coordinates: Coordinates,
    full: Pattern,
    team_law: TeamLaw,
    team: Team,
    law: Box<dyn Law>,
    /// The team pattern's RMS radius.
    rms: f64,
    unit: Unit,
    /// Scene coordinates: the growth of `s_o` since the start, and of the last tick.
    growth: f64,
    next_growth: f64,
    window: Window,
    /// Each agent's predicted command (by id) of the last `lag + 1` ticks.
    predicted: VecDeque<(u64, Vec<Vec2>)>,
    /// The last tick's detection coordinates, by id.
    last_y: Option<Vec<Vec2>>,
    last_tick: Option<u64>,
    /// Ticks in a row each agent's residual was above the threshold, and its last value.
    above: Vec<u64>,
    residual: Vec<Option<f64>>,
    exclusions: Vec<Exclusion>,
    stopped: bool,
    positions: Vec<Vec2>,
    scratch: Vec<Vec2>,
    commands: Vec<Vec2>,
    metres_per_measurement: f64,
    /// The excluded robots' positions, this tick.
    obstacles: Vec<Vec2>,
}

fn rms_radius(pattern: &Pattern) -> f64 {
    let sum: f64 = pattern.offsets().iter().map(|c| c.norm_squared()).sum();
    (sum / pattern.n_agents() as f64).sqrt()
}

impl Failover {
    /// A failover for one agent of a fresh team.
    pub fn new(setup: Setup<'_>) -> Result<Self, LawConfigError> {
        let n = setup.pattern.n_agents();
        let team = Team::full(setup.pattern);
        Ok(Self {
            agent_id: setup.agent_id,
            settings: setup.settings,
            dt_secs: setup.dt_secs,
            lag: match setup.mode {
                ClockMode::Lockstep => 0,
                ClockMode::Realtime => 1,
            },
            noise_std: setup.noise_std,
            coordinates: setup.coordinates,
            full: setup.pattern.clone(),
            law: setup.law.build(setup.pattern)?,
            team_law: setup.law,
            rms: rms_radius(team.pattern()),
            team,
            unit: setup.unit,
            growth: 1.0,
            next_growth: 1.0,
            window: Window::new(setup.settings.average_ticks.max(1) as usize),
            predicted: VecDeque::new(),
            last_y: None,
            last_tick: None,
            above: vec![0; n],
            residual: vec![None; n],
            exclusions: Vec::new(),
            stopped: false,
            positions: Vec::with_capacity(n),
            scratch: Vec::with_capacity(n),
            commands: Vec::with_capacity(n),
            metres_per_measurement: setup.metres_per_measurement,
            obstacles: Vec::new(),
        })
    }

    /// The agents this one excluded (itself included) and on which tick, sorted by agent.
    pub fn exclusions(&self) -> &[Exclusion] {
        &self.exclusions
    }

    /// The team it still counts on.
    pub fn team(&self) -> &Team {
        &self.team
    }

    /// Each agent's relative residual at the last tick judged, by id (the agent's own at its
    /// own id; `None`: undefined, not judged yet, or out of the team).
    pub fn residuals(&self) -> &[Option<f64>] {
        &self.residual
    }

    /// The unit between a command's numbers and the motion it causes in the detection
    /// coordinates, once known.
    pub fn unit(&self) -> Option<f64> {
        self.unit.value()
    }

    /// Whether it excluded itself (it commands zero).
    pub fn is_stopped(&self) -> bool {
        self.stopped
    }

    /// The agent's answer to the observation of `tick`: every agent's position and the
    /// target relative to it, in its own frame and the law's units (after any normalising),
    /// which are `unit_factor` law units per measurement unit.
    pub fn respond(
        &mut self,
        tick: u64,
        agents: &[Vec2],
        target: Vec2,
        unit_factor: f64,
    ) -> Result<Answer, LawError> {
        let mut answer = Answer {
            command: Vec2::zeros(),
            fit: None,
            excluded: Vec::new(),
        };
        if self.stopped {
            answer.fit = self.team_fit(agents).ok();
            return Ok(answer);
        }
        let elapsed = self.last_tick.map(|last| tick.saturating_sub(last));
        if let Some(elapsed) = elapsed {
            if elapsed > self.settings.window_ticks {
                self.exclude(tick, &[(self.agent_id, None)], &mut answer)?;
                answer.fit = self.team_fit(agents).ok();
                return Ok(answer);
            }
            self.growth *= self.next_growth.powi(elapsed as i32);
        }
        self.last_tick = Some(tick);
        let f = self.team_fit(agents).inspect_err(|_| self.last_y = None)?;
        let kappa = self.kappa(&f, unit_factor);
        let mut y: Vec<Vec2> = agents.iter().map(|p| p * kappa).collect();
        if elapsed == Some(1) {
            self.record_step(tick, &y);
        } else {
            self.window.clear();
        }
        let sigma = self.noise_std * kappa * unit_factor;
        let size = f.s_o * kappa * self.rms;
        let verdict = self.judge(sigma, size);
        self.learn_unit(verdict.as_ref(), sigma, size);
        let out = self.candidates();
        let mut f = f;
        if !out.is_empty() {
            self.exclude(tick, &out, &mut answer)?;
            if self.stopped {
                answer.fit = Some(f);
                return Ok(answer);
            }
            f = self.team_fit(agents)?;
            let rho = self.kappa(&f, unit_factor) / kappa;
            self.window.rescale(rho);
            self.unit.rescale(rho);
            y.iter_mut().for_each(|v| *v *= rho);
        }
        answer.command = self.predict(tick, (agents, target), &f, unit_factor)?;
        answer.fit = Some(f);
        self.last_y = Some(y);
        Ok(answer)
    }

    /// Every member's predicted command (its own included) keeps clear of the excluded
    /// robots ([`super::clear`]): the same rule in every agent, so a teammate steering clear
    /// is predicted, not suspected.
    fn keep_clear(&mut self, agents: &[Vec2], unit_factor: f64) {
        let clearance_m = self.settings.clearance_m;
        if clearance_m <= 0.0 || self.exclusions.is_empty() {
            return;
        }
        self.obstacles.clear();
        let team = &self.team;
        self.obstacles.extend(
            (0..agents.len())
                .filter(|&j| !team.contains(j))
                .map(|j| agents[j]),
        );
        let rule = Clearance {
            clearance_m,
            metres_per_unit: self.metres_per_measurement / unit_factor,
        };
        for (u, &at) in self.commands.iter_mut().zip(&self.positions) {
            *u = rule.steer(*u, at, &self.obstacles);
        }
    }

    /// The team's positions (team order) into `positions`, and the team's fit.
    fn team_fit(&mut self, agents: &[Vec2]) -> Result<PatternFit, LawError> {
        self.positions.clear();
        self.positions
            .extend(self.team.members().iter().map(|&j| agents[j]));
        fit(self.team.pattern(), &self.positions).map_err(LawError::Fit)
    }

    /// Detection coordinates per law unit.
    fn kappa(&self, f: &PatternFit, unit_factor: f64) -> f64 {
        match self.coordinates {
            Coordinates::Raw => 1.0 / unit_factor,
            Coordinates::Scene => self.growth / f.s_o,
        }
    }

    /// The step from the last tick to `tick`, against the commands predicted for it.
    fn record_step(&mut self, tick: u64, y: &[Vec2]) {
        let (Some(last_y), Some((_, predicted))) = (
            &self.last_y,
            self.predicted
                .iter()
                .find(|(t, _)| t + 1 + self.lag == tick),
        ) else {
            self.window.clear();
            return;
        };
        let dt = self.dt_secs;
        let own = predicted[self.agent_id];
        let members = self.team.members();
        self.window.push(y.len(), |step| {
            for &j in members {
                step.predicted[j] = (predicted[j] - own) * dt;
                step.observed[j] = y[j] - last_y[j];
                step.motion[j] = predicted[j].norm() * dt;
            }
        });
    }

    /// This tick's robust fit of the windowed residuals, once the window is full and the
    /// unit known; each agent's persistence above the threshold follows it.
    fn judge(&mut self, sigma: f64, size: f64) -> Option<(Vec<Teammate>, Verdict)> {
        if !self.window.is_full() {
            return None;
        }
        let c = self.unit.value()?;
        let mates: Vec<Teammate> = self
            .team
            .members()
            .iter()
            .filter(|&&j| j != self.agent_id)
            .map(|&j| {
                let s = self.window.sums(j);
                Teammate {
                    agent_id: j,
                    residual: s.observed - s.predicted * c,
                    motion: s.motion * c,
                }
            })
            .collect();
        let own_motion = self.window.sums(self.agent_id).motion * c;
        let threshold = self.settings.threshold;
        let floor = (MOTION_FLOOR * size).max(NOISE_FLOOR * sigma / threshold);
        let verdict = robust::fit(&mates, own_motion, threshold, floor);
        let judged = mates
            .iter()
            .map(|t| t.agent_id)
            .zip(verdict.relative.iter().copied())
            .chain(std::iter::once((self.agent_id, verdict.own)));
        for (j, e) in judged {
            self.residual[j] = e;
            self.above[j] = match e {
                Some(e) if e > threshold => self.above[j] + 1,
                _ => 0,
            };
        }
        Some((mates, verdict))
    }

    /// Teach an estimated unit this tick's windowed motion of the teammates the fit kept.
    fn learn_unit(&mut self, verdict: Option<&(Vec<Teammate>, Verdict)>, sigma: f64, size: f64) {
        if !self.unit.is_estimated() || !self.window.is_full() {
            return;
        }
        let mut samples = Vec::with_capacity(self.team.len());
        for &j in self.team.members() {
            let kept = match verdict {
                Some((mates, v)) => mates
                    .iter()
                    .zip(&v.inliers)
                    .any(|(t, &kept)| t.agent_id == j && kept),
                None => j != self.agent_id,
            };
            if kept {
                let s = self.window.sums(j);
                samples.push((s.predicted, s.observed));
            }
        }
        let centred = self.team.len() > 3;
        self.unit.add(&samples, centred, sigma, MOTION_FLOOR * size);
    }

    /// The agents above the threshold for `window` ticks, in id order, as many as leave 2.
    fn candidates(&self) -> Vec<(usize, Option<f64>)> {
        let room = self.team.len().saturating_sub(2);
        self.team
            .members()
            .iter()
            .filter(|&&j| self.above[j] >= self.settings.window_ticks)
            .take(room)
            .map(|&j| (j, self.residual[j]))
            .collect()
    }

    /// Exclude `out` at `tick`: record it, and re-form the team (or stop, if the agent is
    /// among them).
    fn exclude(
        &mut self,
        tick: u64,
        out: &[(usize, Option<f64>)],
        answer: &mut Answer,
    ) -> Result<(), LawError> {
        for &(agent_id, residual) in out {
            self.residual[agent_id] = None;
            self.above[agent_id] = 0;
            let e = Exclusion {
                agent: agent_id as u32,
                tick,
            };
            let at = self.exclusions.partition_point(|x| x.agent < e.agent);
            self.exclusions.insert(at, e);
            answer.excluded.push(Excluded { agent_id, residual });
        }
        if out.iter().any(|&(j, _)| j == self.agent_id) {
            self.stopped = true;
            return Ok(());
        }
        let ids: Vec<usize> = out.iter().map(|&(j, _)| j).collect();
        let degenerate = |e: String| LawError::Degenerate(format!("re-forming the team: {e}"));
        self.team = self
            .team
            .without(&self.full, &ids, self.settings.rule)
            .map_err(|e| degenerate(e.to_string()))?;
        self.law = self
            .team_law
            .build(self.team.pattern())
            .map_err(|e| degenerate(e.to_string()))?;
        self.rms = rms_radius(self.team.pattern());
        Ok(())
    }

    /// Every member's command for the next step; the agent's own is its command.
    fn predict(
        &mut self,
        tick: u64,
        (agents, target): (&[Vec2], Vec2),
        f: &PatternFit,
        unit_factor: f64,
    ) -> Result<Vec2, LawError> {
        team_commands(
            self.law.as_mut(),
            tick,
            self.dt_secs,
            &self.positions,
            target,
            &Ok(*f),
            &mut self.scratch,
            &mut self.commands,
        )?;
        self.keep_clear(agents, unit_factor);
        let n = self.above.len();
        let mut by_id = if self.predicted.len() > self.lag as usize {
            self.predicted
                .pop_front()
                .map(|(_, v)| v)
                .unwrap_or_default()
        } else {
            Vec::new()
        };
        by_id.clear();
        by_id.resize(n, Vec2::zeros());
        for (index, &j) in self.team.members().iter().enumerate() {
            by_id[j] = self.commands[index];
        }
        self.predicted.push_back((tick, by_id));
        self.next_growth = match self.coordinates {
            Coordinates::Raw => 1.0,
            Coordinates::Scene => self
                .team_law
                .controller_at(tick)
                .map_or(1.0, |c| c.step_prediction(unit_factor).scale_factor),
        };
        let own = self.team.index_of(self.agent_id).expect("a member");
        Ok(self.commands[own])
    }
}
