//! The world's side of fault injection, with no I/O: which observation goes out to whom
//! (dropped, delayed, duplicated, reordered, corrupted by a noise burst or an outlier), which
//! command is applied (dropped, delayed, frozen), and where the target is (a jump).
//!
//! Every random choice comes from one stream seeded from the run's seed, drawn only when a
//! fault hits and always in agent order, so a lockstep run with faults is as reproducible as
//! one without, and the ticks before the first fault are bit-identical to a fault-free run.
//!
//! Both clock modes ask the plan the same three questions, every tick:
//!
//! - [`FaultPlan::outgoing`]: what goes out to each agent, given what it senses;
//! - [`FaultPlan::deliver`]: which of the commands that came in reach the world, and when;
//! - [`FaultPlan::apply`]: which command is applied to each agent, given the one the world
//!   holds for it.
//!
//! The observations' half is in `observations`, the commands' in `commands`.
//!
//! Lockstep delays are a sensing or actuation latency of whole ticks: at tick k the agent
//! is sent what it would have sensed at tick k - d, stamped k so that it answers tick k (or
//! the command of tick k - d is applied at tick k). Either way the command applied at tick k
//! answers an observation `d` ticks old: that age goes into the state, and the monitor
//! predicts from it. In lockstep every command fault acts in `apply`, in agent order (never
//! in arrival order, which the seeded stream must not depend on), so `deliver` lets every
//! command through. Realtime delays hold real messages back, in wall time: an observation
//! goes out on the first tick at or after its due time; a command is lost, doubled or held
//! back in `deliver` and becomes usable at its arrival plus the delay; `apply` only freezes.

use std::collections::VecDeque;
use std::time::Instant;

use enclose_core::config::{ClockMode, Config};
use enclose_core::faults::{Actor, Fault, FaultKind, MAX_DELAY_TICKS};
use enclose_core::input::Input;
use enclose_core::wire::Observation;
use enclose_core::Vec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

pub use enclose_core::contracts::world::FaultTally;

mod commands;
mod observations;

const FAULT_STREAM: u64 = 0x6661_756c_7473; // "faults"

/// What goes out to one agent at one tick.
#[derive(Debug, Clone, Default)]
pub struct Outgoing {
    /// Messages to publish, in order.
    pub messages: Vec<Observation>,
    /// Lockstep: whether an answer for this tick can come (not if the observation was
    /// dropped or held back).
    pub answer_expected: bool,
    /// Lockstep: how old the content is, ticks (a delayed observation is stamped now).
    pub age: u64,
}

/// A command as it reached the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    pub agent_id: usize,
    /// The tick it answers.
    pub tick: u64,
    /// What it asks of the robot, typed by the run's model.
    pub input: Input,
    /// When it reached the world (one a delay held back: when the delay let it through).
    pub at: Instant,
}

/// The command the world holds for one agent at one tick, before the faults of
/// [`FaultPlan::apply`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answer {
    /// What it asks of the robot.
    pub input: Input,
    /// Age of the observation it answers, ticks.
    pub age: u64,
}

/// The commands applied at one tick, after faults.
#[derive(Debug, Clone)]
pub struct Applied {
    /// Each agent's input, `None` where none is applied.
    pub commands: Vec<Option<Input>>,
    /// Age of the observation each applied command answers, ticks.
    pub ages: Vec<u64>,
    /// Commands that arrived but a fault suppressed (dropped, frozen, delayed out).
    pub suppressed: Vec<bool>,
    /// Simulated duplicate deliveries this tick.
    pub duplicates: u64,
}

/// The world's fault state for one run.
#[derive(Debug)]
pub struct FaultPlan {
    faults: Vec<Fault>,
    tallies: Vec<FaultTally>,
    rng: ChaCha8Rng,
    mode: ClockMode,
    dt_secs: f64,
    base_noise: f64,
    n: usize,
    /// Lockstep: recent observations per agent, newest last, for delays.
    sent: Vec<VecDeque<Observation>>,
    /// Lockstep: recent answers per agent, newest last, for delays.
    answered: Vec<VecDeque<Option<Answer>>>,
    /// Reorder: an observation held back to go out after the next one.
    held: Vec<Option<Observation>>,
    /// Realtime: observations waiting for their due tick.
    queued: Vec<(u64, usize, Observation)>,
    /// Realtime: commands a delay holds back, per agent, stamped with their due time.
    in_transit: Vec<Vec<Received>>,
}

impl FaultPlan {
    /// The world-side faults of `config` (the others are applied by the launcher or the
    /// injector).
    pub fn new(config: &Config) -> Self {
        let faults: Vec<Fault> = config
            .faults
            .iter()
            .filter(|f| f.kind.actor() == Actor::World)
            .cloned()
            .collect();
        let n = config.n_agents();
        let tallies = faults
            .iter()
            .map(|f| FaultTally {
                index: f.index,
                kind: f.kind.kind(),
                ticks: (f.start_tick, f.end_tick),
                acted: 0,
            })
            .collect();
        Self {
            faults,
            tallies,
            rng: ChaCha8Rng::seed_from_u64(config.sensing.seed ^ FAULT_STREAM),
            mode: config.clock.mode,
            dt_secs: config.clock.dt_secs,
            base_noise: config.sensing.noise_std,
            n,
            sent: vec![VecDeque::new(); n],
            answered: vec![VecDeque::new(); n],
            held: vec![None; n],
            queued: Vec::new(),
            in_transit: vec![Vec::new(); n],
        }
    }

    /// Whether any world-side fault is declared.
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// How often each fault acted.
    pub fn tallies(&self) -> &[FaultTally] {
        &self.tallies
    }

    /// Where the target is displaced to at `tick` (world frame).
    pub fn target_offset(&self, tick: u64) -> Vec2 {
        self.faults
            .iter()
            .filter(|f| f.active(tick))
            .filter_map(|f| match f.kind {
                FaultKind::TargetJump { offset } => Some(Vec2::new(offset[0], offset[1])),
                _ => None,
            })
            .sum()
    }

    /// Ticks a delay of `delay + U(0, jitter)` in the config's unit stands for.
    fn delay_ticks(&mut self, delay: f64, jitter: f64) -> u64 {
        let d = delay
            + if jitter > 0.0 {
                self.rng.random_range(0.0..=jitter)
            } else {
                0.0
            };
        match self.mode {
            ClockMode::Lockstep => (d.round() as u64).min(MAX_DELAY_TICKS),
            ClockMode::Realtime => (d / (1000.0 * self.dt_secs)).ceil() as u64,
        }
    }

    fn bernoulli(&mut self, p: f64) -> bool {
        p >= 1.0 || (p > 0.0 && self.rng.random_bool(p))
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }
}

/// What the tests of both halves share.
#[cfg(test)]
mod test_support {
    use enclose_core::config::Config;
    use enclose_core::wire::{Header, NodeId, Observation};

    pub(super) fn config(faults: &str) -> Config {
        let base = enclose_core::config::fixture::three_agents("f", 100);
        Config::from_toml_str(&format!("{base}{faults}")).unwrap()
    }

    pub(super) fn obs(tick: u64) -> Vec<Observation> {
        (0..3)
            .map(|k| Observation {
                seen: None,
                header: Header::new(NodeId::World, tick, tick),
                agents: vec![[tick as f64, k as f64]; 3],
                target: [0.0, 0.0],
                last: false,
            })
            .collect()
    }
}
