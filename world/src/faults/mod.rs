//! The world's side of fault injection, with no I/O: which observation goes out to whom
//! (dropped, delayed, duplicated, reordered, corrupted by a noise burst or an outlier), which
//! command is applied (dropped, delayed, frozen), and where the target is (a jump).
//!
//! Every random choice comes from one stream seeded from the run's seed, drawn only when a
//! fault hits and always in agent order, so a lockstep run with faults is as reproducible as
//! one without, and the ticks before the first fault are bit-identical to a fault-free run.
//!
//! Lockstep delays are a sensing or actuation latency of whole ticks: at tick k the agent
//! is sent what it would have sensed at tick k - d, stamped k so that it answers tick k (or
//! the command of tick k - d is applied at tick k). Either way the command applied at tick k
//! answers an observation `d` ticks old: that age goes into the state, and the monitor
//! predicts from it. Realtime delays hold real messages back: an observation goes out on the
//! first tick at or after its due time, a command becomes usable at its arrival plus the delay.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use enclose_core::config::{ClockMode, Config};
use enclose_core::faults::{Actor, Fault, FaultKind, MAX_DELAY_TICKS};
use enclose_core::wire::Observation;
use enclose_core::Vec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

const FAULT_STREAM: u64 = 0x6661_756c_7473; // "faults"

/// How often a fault acted, for `world.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FaultTally {
    /// Index in `[[faults]]`.
    pub index: usize,
    /// Kind.
    pub kind: &'static str,
    /// Window, ticks `[start, end)`.
    pub ticks: (u64, u64),
    /// Messages (or ticks, for freeze) it acted on.
    pub acted: u64,
}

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

/// A command's fate on arrival (realtime).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arrival {
    /// Use it.
    Accept,
    /// Lost.
    Drop,
    /// Usable only after this long.
    Delay(Duration),
    /// Delivered twice: used once, the copy counts as a duplicate.
    Duplicate,
}

/// The commands applied at one tick, after faults.
#[derive(Debug, Clone)]
pub struct Applied {
    /// Velocity in each agent's frame, `None` where none is applied.
    pub commands: Vec<Option<Vec2>>,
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
    /// Lockstep: recent (command, age) per agent, newest last, for delays.
    answered: Vec<VecDeque<Option<(Vec2, u64)>>>,
    /// Reorder: an observation held back to go out after the next one.
    held: Vec<Option<Observation>>,
    /// Realtime: observations waiting for their due tick.
    queued: Vec<(u64, usize, Observation)>,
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
                kind: f.kind.name(),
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

    /// Corrupt agent k's observation by the noise bursts and outliers that hit it.
    fn corrupt(&mut self, tick: u64, k: usize, obs: &mut Observation) {
        for i in 0..self.faults.len() {
            if !self.faults[i].hits(tick, k) {
                continue;
            }
            match self.faults[i].kind.clone() {
                FaultKind::NoiseBurst { noise_std } => {
                    // Extra noise so that the total has std `noise_std`.
                    let extra = (noise_std * noise_std - self.base_noise * self.base_noise)
                        .max(0.0)
                        .sqrt();
                    for (j, p) in obs.agents.iter_mut().enumerate() {
                        if j != k {
                            p[0] += extra * self.normal();
                            p[1] += extra * self.normal();
                        }
                    }
                    obs.target[0] += extra * self.normal();
                    obs.target[1] += extra * self.normal();
                    self.tallies[i].acted += 1;
                }
                FaultKind::Outlier {
                    probability,
                    magnitude,
                } if self.bernoulli(probability) => {
                    {
                        // One measurement of the n others plus the target.
                        let mut j = self.rng.random_range(0..self.n);
                        let phi = self.rng.random_range(0.0..std::f64::consts::TAU);
                        let e = [magnitude * phi.cos(), magnitude * phi.sin()];
                        if j == k {
                            j = self.n; // the target stands in for our own entry
                        }
                        let p = if j == self.n {
                            &mut obs.target
                        } else {
                            &mut obs.agents[j]
                        };
                        p[0] += e[0];
                        p[1] += e[1];
                        self.tallies[i].acted += 1;
                    }
                }
                _ => {}
            }
        }
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// What goes out to every agent at `tick`, given what each senses (`observations`,
    /// agent by agent). In realtime, delayed observations of earlier ticks that are due now
    /// go out too, after the fresh ones.
    pub fn outgoing(&mut self, tick: u64, observations: Vec<Observation>) -> Vec<Outgoing> {
        if self.faults.is_empty() {
            // No fault declared: no history to keep, nothing to draw.
            return observations
                .into_iter()
                .map(|obs| Outgoing {
                    messages: vec![obs],
                    answer_expected: true,
                    age: 0,
                })
                .collect();
        }
        let mut out = Vec::with_capacity(self.n);
        for (k, mut obs) in observations.into_iter().enumerate() {
            self.corrupt(tick, k, &mut obs);
            let mut o = Outgoing {
                messages: Vec::with_capacity(1),
                answer_expected: true,
                age: 0,
            };
            if self.mode == ClockMode::Lockstep {
                let history = &mut self.sent[k];
                if history.len() > MAX_DELAY_TICKS as usize {
                    history.pop_front();
                }
                history.push_back(obs.clone());
            }
            let mut msg = Some(obs);
            let mut release = self.held[k].take();
            for i in 0..self.faults.len() {
                if !self.faults[i].hits(tick, k) {
                    continue;
                }
                match self.faults[i].kind.clone() {
                    // (Nothing to delay once an earlier fault has dropped it.)
                    FaultKind::Delay { on, delay, jitter } if on.obs() && msg.is_some() => {
                        let d = self.delay_ticks(delay, jitter);
                        if d == 0 {
                            continue;
                        }
                        self.tallies[i].acted += 1;
                        match self.mode {
                            ClockMode::Lockstep => {
                                // Content of tick - d, stamped now: it answers this tick.
                                let h = &self.sent[k];
                                let back = (d as usize).min(h.len() - 1);
                                let mut old = h[h.len() - 1 - back].clone();
                                if let Some(now) = &msg {
                                    o.age = tick - old.header.tick;
                                    old.header = now.header;
                                    old.last = now.last;
                                }
                                msg = Some(old);
                            }
                            ClockMode::Realtime => {
                                if let Some(m) = msg.take() {
                                    self.queued.push((tick + d, k, m));
                                }
                            }
                        }
                    }
                    // Hold this one back (unless one is being released now, or it is the
                    // last, which must arrive).
                    FaultKind::Reorder { probability }
                        if release.is_none()
                            && msg.as_ref().is_some_and(|m| !m.last)
                            && self.bernoulli(probability) =>
                    {
                        self.held[k] = msg.take();
                        self.tallies[i].acted += 1;
                    }
                    FaultKind::Drop { on, probability }
                        if on.obs()
                            && msg.as_ref().is_some_and(|m| !m.last)
                            && self.bernoulli(probability) =>
                    {
                        msg = None;
                        release = None;
                        self.tallies[i].acted += 1;
                    }
                    FaultKind::Duplicate { on, probability }
                        if on.obs() && msg.is_some() && self.bernoulli(probability) =>
                    {
                        o.messages.extend(msg.clone());
                        self.tallies[i].acted += 1;
                    }
                    _ => {}
                }
            }
            o.answer_expected = msg.is_some();
            o.messages.extend(msg);
            o.messages.extend(release);
            out.push(o);
        }
        if self.mode == ClockMode::Realtime && !self.queued.is_empty() {
            let (due, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.queued)
                .into_iter()
                .partition(|(at, ..)| *at <= tick);
            self.queued = later;
            for (_, k, m) in due {
                out[k].messages.push(m);
            }
        }
        out
    }

    /// Lockstep: the commands applied at `tick`, from each agent's answer (velocity, and the
    /// age of the observation it answered), after command faults.
    pub fn apply(&mut self, tick: u64, answers: Vec<Option<(Vec2, u64)>>) -> Applied {
        let mut applied = Applied {
            commands: vec![None; self.n],
            ages: vec![0; self.n],
            suppressed: vec![false; self.n],
            duplicates: 0,
        };
        if self.faults.is_empty() {
            for (k, answer) in answers.into_iter().enumerate() {
                if let Some((u, age)) = answer {
                    applied.commands[k] = Some(u);
                    applied.ages[k] = age;
                }
            }
            return applied;
        }
        for (k, answer) in answers.into_iter().enumerate() {
            let history = &mut self.answered[k];
            if history.len() > MAX_DELAY_TICKS as usize {
                history.pop_front();
            }
            history.push_back(answer);
            let mut c = answer;
            for i in 0..self.faults.len() {
                if !self.faults[i].hits(tick, k) {
                    continue;
                }
                match self.faults[i].kind.clone() {
                    FaultKind::Delay { on, delay, jitter } if on.cmd() => {
                        let d = self.delay_ticks(delay, jitter) as usize;
                        if d == 0 {
                            continue;
                        }
                        self.tallies[i].acted += 1;
                        let h = &self.answered[k];
                        c = if d < h.len() {
                            h[h.len() - 1 - d].map(|(u, age)| (u, age + d as u64))
                        } else {
                            None
                        };
                    }
                    FaultKind::Drop { on, probability }
                        if on.cmd() && c.is_some() && self.bernoulli(probability) =>
                    {
                        c = None;
                        self.tallies[i].acted += 1;
                    }
                    FaultKind::Duplicate { on, probability }
                        if on.cmd() && c.is_some() && self.bernoulli(probability) =>
                    {
                        applied.duplicates += 1;
                        self.tallies[i].acted += 1;
                    }
                    FaultKind::Freeze => {
                        c = None;
                        self.tallies[i].acted += 1;
                    }
                    _ => {}
                }
            }
            applied.suppressed[k] = answer.is_some() && c.is_none();
            if let Some((u, age)) = c {
                applied.commands[k] = Some(u);
                applied.ages[k] = age;
            }
        }
        applied
    }

    /// Realtime: the fate of agent k's command arriving at `tick`.
    pub fn arrival(&mut self, tick: u64, k: usize) -> Arrival {
        let mut fate = Arrival::Accept;
        for i in 0..self.faults.len() {
            if !self.faults[i].hits(tick, k) {
                continue;
            }
            match self.faults[i].kind.clone() {
                FaultKind::Drop { on, probability } if on.cmd() && self.bernoulli(probability) => {
                    self.tallies[i].acted += 1;
                    return Arrival::Drop;
                }
                FaultKind::Delay { on, delay, jitter } if on.cmd() => {
                    let ms = delay
                        + if jitter > 0.0 {
                            self.rng.random_range(0.0..=jitter)
                        } else {
                            0.0
                        };
                    self.tallies[i].acted += 1;
                    fate = Arrival::Delay(Duration::from_secs_f64(ms / 1000.0));
                }
                FaultKind::Duplicate { on, probability }
                    if on.cmd() && fate == Arrival::Accept && self.bernoulli(probability) =>
                {
                    self.tallies[i].acted += 1;
                    fate = Arrival::Duplicate;
                }
                _ => {}
            }
        }
        fate
    }

    /// Realtime: whether agent k is frozen at `tick` (its command is not applied).
    pub fn frozen(&mut self, tick: u64, k: usize) -> bool {
        let mut frozen = false;
        for i in 0..self.faults.len() {
            if matches!(self.faults[i].kind, FaultKind::Freeze) && self.faults[i].hits(tick, k) {
                self.tallies[i].acted += 1;
                frozen = true;
            }
        }
        frozen
    }
}

/// A realtime command held back by a delay fault: usable from `due`.
#[derive(Debug, Clone, Copy)]
pub struct Pending {
    /// When it becomes usable.
    pub due: Instant,
    /// The tick it answers.
    pub tick: u64,
    /// Velocity, agent frame.
    pub velocity: Vec2,
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{Header, NodeId};

    fn config(faults: &str) -> Config {
        Config::from_toml_str(&format!(
            r#"
name = "f"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[target]
motion = "static"
start = [0.5, 0.3]
[clock]
steps = 100
{faults}"#
        ))
        .unwrap()
    }

    fn obs(tick: u64) -> Vec<Observation> {
        (0..3)
            .map(|k| Observation {
                header: Header::new(NodeId::World, tick, tick),
                agents: vec![[tick as f64, k as f64]; 3],
                target: [0.0, 0.0],
                last: false,
            })
            .collect()
    }

    #[test]
    fn a_dropped_observation_is_not_waited_for() {
        let mut plan = FaultPlan::new(&config(
            "[[faults]]\nkind = \"drop\"\nstart = 0.1\nduration = 0.1\nagents = [1]\non = \"obs\"",
        ));
        let before = plan.outgoing(9, obs(9));
        assert!(before
            .iter()
            .all(|o| o.answer_expected && o.messages.len() == 1));
        let during = plan.outgoing(10, obs(10));
        assert!(during[1].messages.is_empty() && !during[1].answer_expected);
        assert!(during[0].answer_expected && during[2].answer_expected);
        assert_eq!(plan.tallies()[0].acted, 1);
        assert!(plan.outgoing(20, obs(20))[1].answer_expected);
    }

    #[test]
    fn a_lockstep_delay_sends_old_content_stamped_now() {
        let mut plan = FaultPlan::new(&config(
            "[[faults]]\nkind = \"delay\"\nstart = 0.05\nagents = [2]\non = \"obs\"\ndelay = 3",
        ));
        for tick in 0..5 {
            plan.outgoing(tick, obs(tick));
        }
        let out = plan.outgoing(5, obs(5));
        let m = &out[2].messages[0];
        assert_eq!(m.header.tick, 5);
        assert_eq!(m.agents[0][0], 2.0, "content of tick 2");
        assert_eq!(out[2].age, 3);
        assert_eq!(out[0].age, 0);
    }

    /// A dropped observation stays dropped when a delay also hits it: nothing old and
    /// unanswerable goes out (the world would wait for an answer that cannot come).
    #[test]
    fn a_delay_does_not_resurrect_a_dropped_observation() {
        let mut plan = FaultPlan::new(&config(
            "[[faults]]\nkind = \"drop\"\nstart = 0.0\nagents = [0]\non = \"obs\"\n\
             [[faults]]\nkind = \"delay\"\nstart = 0.0\nagents = [0]\non = \"obs\"\ndelay = 2",
        ));
        for tick in 0..10 {
            let out = plan.outgoing(tick, obs(tick));
            assert!(
                out[0].messages.is_empty() && !out[0].answer_expected,
                "tick {tick}"
            );
        }
    }

    #[test]
    fn commands_are_frozen_or_delayed() {
        let mut plan = FaultPlan::new(&config(
            "[[faults]]\nkind = \"freeze\"\nstart = 0.0\nagents = [0]\n\
             [[faults]]\nkind = \"delay\"\nstart = 0.0\nagents = [1]\non = \"cmd\"\ndelay = 2",
        ));
        let mut last = None;
        for tick in 0..4u64 {
            let u = Vec2::new(tick as f64, 0.0);
            last = Some(plan.apply(tick, vec![Some((u, 0)); 3]));
        }
        let a = last.unwrap();
        assert_eq!(a.commands[0], None);
        assert!(a.suppressed[0]);
        assert_eq!(a.commands[1], Some(Vec2::new(1.0, 0.0)));
        assert_eq!(a.ages[1], 2);
        assert_eq!(a.commands[2], Some(Vec2::new(3.0, 0.0)));
    }

    #[test]
    fn random_faults_repeat_with_the_seed_and_reorder_holds_one_back() {
        let text = "[[faults]]\nkind = \"reorder\"\nstart = 0.0\nprobability = 0.5";
        let run = || {
            let mut plan = FaultPlan::new(&config(text));
            (0..50)
                .map(|t| {
                    plan.outgoing(t, obs(t))
                        .iter()
                        .map(|o| o.messages.iter().map(|m| m.header.tick).collect::<Vec<_>>())
                        .collect::<Vec<_>>()
                })
                .collect::<Vec<_>>()
        };
        let a = run();
        assert_eq!(a, run());
        // Somewhere an agent got nothing, and on the next tick the new one then the old one.
        let k = (1..50)
            .find(|&t| a[t][0].is_empty())
            .expect("p = 0.5 over 50 ticks holds one back");
        assert_eq!(a[k + 1][0], vec![k as u64 + 1, k as u64]);
    }
}
