//! A fake [`Link`] for driving the world's loops in-process: scripted agents that answer
//! the moment their observation is published (or never, or stop, or vanish), a monitor, an
//! optional router that can be lost, and a virtual clock that moves only when the world
//! waits (a timeout passes at once, a realtime tick's sleep ends at once). Nothing here
//! sleeps or runs a thread, so every test is deterministic.

#![allow(dead_code)]

use std::cell::Cell;
use std::collections::VecDeque;
use std::time::{Duration, Instant};

use enclose_core::config::Config;
use enclose_core::keys::Role;
use enclose_core::wire::{Command, Header, NodeId, Observation, Report, State};
use enclose_core::Vec2;
use enclose_world::{Event, Link, LinkError, Probe, RouterId};

/// How a fake agent behaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agent {
    /// Answers every observation at once.
    Answers,
    /// Its token is there, it never answers.
    Silent,
    /// Answers the observations of ticks before this one, then stays silent (its token
    /// stays: a paused process).
    PausesAt(u64),
    /// Answers until this tick; on its observation its token vanishes (a crash).
    VanishesAt(u64),
    /// On this tick's observation its token vanishes and the router still holds it (a
    /// flapping token); it answers every observation.
    FlapsAt(u64),
    /// Never comes.
    Absent,
    /// Answers every observation, but its first command of this tick is lost on the way
    /// (a router's full queue): it answers the world's asking again (a higher `seq`).
    LosesFirstAt(u64),
}

/// The command a fake agent sends for `obs`: velocity `[tick answered, agent id]`, so the
/// state says which observation every applied command answered.
pub fn velocity_for(tick: u64, agent_id: usize) -> [f64; 2] {
    [tick as f64, agent_id as f64]
}

/// What agent `agent_id` reports with its answer to `tick`.
pub fn report_for(tick: u64, agent_id: usize) -> Report {
    Report {
        alpha_o: 0.25 * agent_id as f64,
        s_o: 1.0 + tick as f64,
        rejected: 0,
        degenerate: agent_id as u64,
        // Relayed as they come: a failover agent's list, here one of itself.
        exclusions: vec![enclose_core::wire::Exclusion {
            agent: agent_id as u32,
            tick,
        }],
    }
}

/// The `(agent, tick)` of each telemetry entry `state` relays, in its order.
pub fn relayed(state: &State) -> Vec<(usize, u64)> {
    state
        .telemetry
        .iter()
        .map(|t| match t.header.sender {
            NodeId::Agent(k) => {
                let r = report_for(t.header.tick, k as usize);
                assert_eq!(
                    (t.alpha_o, t.s_o, t.degenerate),
                    (r.alpha_o, r.s_o, r.degenerate)
                );
                (k as usize, t.header.tick)
            }
            other => panic!("relayed from {other}"),
        })
        .collect()
}

/// A router between the world and the swarm.
#[derive(Debug, Clone)]
pub struct Router {
    /// Its id byte (a restarted router gets the next).
    pub id: u8,
    /// Lost on this tick, when the observation of this agent is published (it and the
    /// agents after it do not get their observation).
    pub lost_at: Option<(u64, usize)>,
    /// Back this long after the loss (`None`: never).
    pub back_after: Option<Duration>,
    /// The session still lists the lost router this long.
    pub listed_for: Duration,
    /// Lost since (virtual time), while it is down.
    down_since: Option<Duration>,
}

impl Router {
    /// A router that is lost on `tick` at agent `agent_id`'s observation, back after `back_after`.
    pub fn losing(tick: u64, agent_id: usize, back_after: Option<Duration>) -> Self {
        Self {
            id: 1,
            lost_at: Some((tick, agent_id)),
            back_after,
            listed_for: Duration::from_millis(300),
            down_since: None,
        }
    }

    /// A router that stays.
    pub fn steady() -> Self {
        Self {
            id: 1,
            lost_at: None,
            back_after: None,
            listed_for: Duration::ZERO,
            down_since: None,
        }
    }
}

/// The fake link, and everything the world did through it.
pub struct Fake {
    base: Instant,
    elapsed: Duration,
    queue: VecDeque<Event>,
    agents: Vec<Agent>,
    /// Whose token is there, as the swarm (or the router) holds it.
    present: Vec<bool>,
    monitor: bool,
    router: Option<Router>,
    /// Every observation published, `(agent, observation)`, in order.
    pub observations: Vec<(usize, Observation)>,
    /// Every state published, in order.
    pub states: Vec<State>,
    /// Observations lost with the router, `(agent, tick)`.
    pub lost: Vec<(usize, u64)>,
    /// The tick the manifest would say.
    pub manifest_tick: Cell<u64>,
    /// Agents with no route for their observations.
    pub unmatched: Vec<usize>,
    /// An external target that a client moves by 0.01 in x every time the world reads it
    /// (`None`: no client publishes one): how often it was read.
    external_reads: Option<Cell<u64>>,
}

impl Fake {
    /// Agents behaving as `agents`, a monitor, no router; everyone's token is announced.
    pub fn new(agents: &[Agent]) -> Self {
        let mut fake = Self {
            base: Instant::now(),
            elapsed: Duration::ZERO,
            queue: VecDeque::new(),
            agents: agents.to_vec(),
            present: agents.iter().map(|a| *a != Agent::Absent).collect(),
            monitor: true,
            router: None,
            observations: Vec::new(),
            states: Vec::new(),
            lost: Vec::new(),
            manifest_tick: Cell::new(0),
            unmatched: Vec::new(),
            external_reads: None,
        };
        for k in 0..agents.len() {
            if fake.present[k] {
                fake.announce(Role::Agent, k, true);
            }
        }
        fake.announce(Role::Monitor, 0, true);
        fake
    }

    /// The same, through `router`.
    pub fn through(agents: &[Agent], router: Router) -> Self {
        Self {
            router: Some(router),
            ..Self::new(agents)
        }
    }

    /// The same, with an external target that moves by 0.01 in x each time it is read.
    pub fn with_moving_external_target(self) -> Self {
        Self {
            external_reads: Some(Cell::new(0)),
            ..self
        }
    }

    /// Virtual time since the fake was made.
    pub fn elapsed(&self) -> Duration {
        self.elapsed
    }

    fn announce(&mut self, role: Role, id: usize, present: bool) {
        self.queue
            .push_back(Event::Liveliness { role, id, present });
    }

    fn answer(&mut self, agent_id: usize, tick: u64) {
        let command = Command {
            header: Header::new(NodeId::Agent(agent_id as u32), tick, tick),
            velocity: velocity_for(tick, agent_id),
            report: Some(report_for(tick, agent_id)),
        };
        let received = self.now();
        self.queue.push_back(Event::Command {
            agent_id,
            command,
            received,
        });
    }

    fn router_down(&self) -> bool {
        self.router.as_ref().is_some_and(|r| r.down_since.is_some())
    }

    /// The router goes: every token the world knew through it vanishes.
    fn lose_router(&mut self) {
        if let Some(r) = &mut self.router {
            r.down_since = Some(self.elapsed);
        }
        for k in 0..self.agents.len() {
            if self.present[k] {
                self.announce(Role::Agent, k, false);
            }
        }
        self.announce(Role::Monitor, 0, false);
    }

    /// Move the virtual clock to `to`, or to the moment the router comes back if that is
    /// earlier (then its tokens are announced again).
    fn advance(&mut self, to: Duration) {
        let back = self
            .router
            .as_ref()
            .and_then(|r| match (r.down_since, r.back_after) {
                (Some(since), Some(after)) => Some(since + after),
                _ => None,
            });
        match back {
            Some(back) if back <= to => {
                self.elapsed = self.elapsed.max(back);
                if let Some(r) = &mut self.router {
                    r.down_since = None;
                    r.id += 1;
                }
                for k in 0..self.agents.len() {
                    if self.present[k] {
                        self.announce(Role::Agent, k, true);
                    }
                }
                self.announce(Role::Monitor, 0, true);
            }
            _ => self.elapsed = self.elapsed.max(to),
        }
    }
}

impl Link for Fake {
    fn set_tick(&self, tick: u64) {
        self.manifest_tick.set(tick);
    }

    fn publish_observation(&mut self, agent_id: usize, obs: &Observation) -> Result<(), LinkError> {
        let tick = obs.header.tick;
        if let Some((lost, first)) = self.router.as_ref().and_then(|r| r.lost_at) {
            if (tick, agent_id) == (lost, first) && !self.router_down() {
                self.router.as_mut().expect("a router").lost_at = None;
                self.lose_router();
            }
        }
        if self.router_down() {
            self.lost.push((agent_id, tick));
            return Ok(());
        }
        self.observations.push((agent_id, obs.clone()));
        match self.agents[agent_id] {
            Agent::Answers => self.answer(agent_id, tick),
            Agent::PausesAt(at) if tick < at => self.answer(agent_id, tick),
            Agent::VanishesAt(at) if tick < at => self.answer(agent_id, tick),
            Agent::VanishesAt(at) if tick == at => {
                self.present[agent_id] = false;
                self.announce(Role::Agent, agent_id, false);
            }
            Agent::LosesFirstAt(at) if tick == at && obs.header.seq == at => {}
            Agent::LosesFirstAt(_) => self.answer(agent_id, tick),
            Agent::FlapsAt(at) => {
                if tick == at {
                    self.announce(Role::Agent, agent_id, false);
                }
                self.answer(agent_id, tick);
            }
            _ => {}
        }
        Ok(())
    }

    fn publish_state(&mut self, state: &State) -> Result<(), LinkError> {
        self.states.push(state.clone());
        if state.last && self.monitor {
            // The monitor writes its report and leaves.
            self.monitor = false;
            self.announce(Role::Monitor, 0, false);
        }
        Ok(())
    }

    fn next_event(&mut self, deadline: Instant) -> Option<Event> {
        if self.queue.is_empty() {
            self.advance(deadline.saturating_duration_since(self.base));
        }
        self.queue.pop_front()
    }

    fn wait_matching(
        &mut self,
        _with_state: bool,
        _deadline: Instant,
    ) -> Result<Vec<usize>, LinkError> {
        Ok(self.unmatched.clone())
    }

    fn routers(&self) -> Vec<RouterId> {
        match &self.router {
            Some(r) => match r.down_since {
                Some(since) if self.elapsed >= since + r.listed_for => Vec::new(),
                _ => vec![RouterId([r.id; 16])],
            },
            None => Vec::new(),
        }
    }

    fn probe(&self, _timeout: Duration) -> Probe {
        let mut probe = Probe {
            finished: true,
            routers: self.routers(),
            ..Probe::default()
        };
        // Down, the session answers alone, with its own token only.
        if !self.router_down() {
            probe.others = (0..self.agents.len())
                .filter(|&k| self.present[k])
                .map(|k| (Role::Agent, k))
                .collect();
            if self.monitor {
                probe.others.push((Role::Monitor, 0));
            }
        }
        probe
    }

    fn external_target(&self) -> (Option<Vec2>, u64) {
        let Some(reads) = &self.external_reads else {
            return (None, 0);
        };
        reads.set(reads.get() + 1);
        (Some(Vec2::new(0.5 + 0.01 * reads.get() as f64, 0.3)), 0)
    }

    fn now(&self) -> Instant {
        self.base + self.elapsed
    }

    fn sleep_until(&mut self, when: Instant) {
        self.advance(when.saturating_duration_since(self.base));
    }
}

/// Three agents on a triangle around a static target, aligned frames, `steps` ticks of
/// 10 ms, `[clock]` keys `clock` (command timeout 100 ms, agent timeout 50 ms, start-up
/// timeout 3 s unless given there), then `faults` (`[[faults]]`).
pub fn config(steps: u64, clock: &str, faults: &str) -> Config {
    config_with_target(
        steps,
        clock,
        faults,
        "motion = \"static\"\nstart = [0.5, 0.3]",
    )
}

/// [`config`] with the `[target]` table's keys `target`.
pub fn config_with_target(steps: u64, clock: &str, faults: &str, target: &str) -> Config {
    let mut clock = clock.to_string();
    for (key, value) in [
        ("command_timeout_ms", "100"),
        ("agent_timeout_ms", "50"),
        ("startup_timeout_s", "3.0"),
    ] {
        if !clock.contains(key) {
            clock.push_str(&format!("\n{key} = {value}"));
        }
    }
    Config::from_toml_str(&format!(
        r#"name = "fake"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[target]
{target}
[clock]
dt = 0.01
steps = {steps}
{clock}
{faults}"#
    ))
    .unwrap()
}
