//! The bench's own view of a run, from outside: a Zenoh client of the run that subscribes
//! to the truth (`state`) and, in realtime, to the commands of up to 4 agents
//! ([`latency_sample`]), and notes when each arrives.
//!
//! Lockstep tick time = the time between consecutive states (the world publishes tick k's
//! state once it has every command of tick k). Realtime observation-to-command latency =
//! arrival of agent k's command answering tick t minus arrival of state t: the world
//! publishes state t immediately before the observations of tick t, and both reach this
//! client through the world, so the one-way legs to the probe cancel.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use enclose_core::keys::Keys;
use enclose_core::session::{DefaultRole, ZenohArgs};
use enclose_core::wire::{self, Command, Limits, State};
use zenoh::pubsub::Subscriber;
use zenoh::Wait;

/// What the probe heard.
#[derive(Debug, Default)]
pub struct Heard {
    /// Per state: (tick, arrival, agents whose applied command missed its deadline).
    pub states: Vec<(u64, Instant, u32)>,
    /// Per command: (agent, tick answered, arrival).
    pub commands: Vec<(u32, u64, Instant)>,
    /// Messages that did not decode.
    pub undecodable: u64,
}

/// An open probe.
pub struct Probe {
    session: zenoh::Session,
    heard: Arc<Mutex<Heard>>,
    _subs: Vec<Subscriber<()>>,
}

fn z(e: zenoh::Error) -> anyhow::Error {
    anyhow!("{e}")
}

/// Agents whose applied command at this tick missed its deadline: in realtime the command
/// applied at tick t should answer tick t-1 (age 1); an older one or none is a miss.
fn late_agents(state: &State, realtime: bool) -> u32 {
    if !realtime || state.header.tick == 0 {
        return state.missed.len() as u32;
    }
    let late = state.command_age.iter().filter(|&&age| age > 1).count();
    (late + state.missed.len()) as u32
}

impl Probe {
    /// Connect to the run at `zenoh` and subscribe. `commands`: also time every command.
    pub fn open(
        zenoh: &ZenohArgs,
        swarm: &str,
        n_agents: usize,
        realtime: bool,
        commands: bool,
        expect_ticks: usize,
    ) -> Result<Self> {
        let keys = Keys::new(swarm)?;
        let session = zenoh
            .open(DefaultRole::Connector, Duration::from_secs(30))
            .map_err(|e| anyhow!("opening the probe's session: {e}"))?;
        let heard = Arc::new(Mutex::new(Heard {
            states: Vec::with_capacity(expect_ticks + 1),
            commands: Vec::with_capacity(if commands {
                (expect_ticks + 1) * n_agents
            } else {
                0
            }),
            undecodable: 0,
        }));
        let limits = Limits { n_agents };
        let h = heard.clone();
        let mut subs = vec![session
            .declare_subscriber(keys.state())
            .callback(move |sample| {
                let at = Instant::now();
                let decoded = wire::decode::<State>(&sample.payload().to_bytes(), &limits);
                let mut heard = h.lock().expect("probe lock");
                match decoded {
                    Ok(s) => heard
                        .states
                        .push((s.header.tick, at, late_agents(&s, realtime))),
                    Err(_) => heard.undecodable += 1,
                }
            })
            .wait()
            .map_err(z)?];
        // The world forwards every command the probe subscribes to, one express message
        // each: in realtime at 1 kHz with 16 agents, all of them would add a third to the
        // world's sends. A sample of agents (the first and last the world publishes to,
        // and two between) keeps the probe's share small.
        for k in if commands {
            latency_sample(n_agents)
        } else {
            Vec::new()
        } {
            let h = heard.clone();
            subs.push(
                session
                    .declare_subscriber(keys.cmd(k))
                    .callback(move |sample| {
                        let at = Instant::now();
                        let decoded =
                            wire::decode::<Command>(&sample.payload().to_bytes(), &limits);
                        let mut heard = h.lock().expect("probe lock");
                        match decoded {
                            Ok(c) => {
                                let k = match c.header.sender {
                                    wire::NodeId::Agent(k) => k,
                                    _ => u32::MAX,
                                };
                                heard.commands.push((k, c.header.tick, at))
                            }
                            Err(_) => heard.undecodable += 1,
                        }
                    })
                    .wait()
                    .map_err(z)?,
            );
        }
        Ok(Self {
            session,
            heard,
            _subs: subs,
        })
    }

    /// Close the session and hand over what was heard.
    pub fn finish(self) -> Heard {
        let Probe {
            session,
            heard,
            _subs,
        } = self;
        drop(_subs);
        if let Err(e) = session.close().wait() {
            tracing::debug!("closing the probe: {e}");
        }
        let heard = std::mem::take(&mut *heard.lock().expect("probe lock"));
        heard
    }
}

/// The agents whose commands the probe times: at most 4, the first and the last included.
pub fn latency_sample(n_agents: usize) -> Vec<usize> {
    let mut v: Vec<usize> = [
        0,
        n_agents / 3,
        2 * n_agents / 3,
        n_agents.saturating_sub(1),
    ]
    .into_iter()
    .filter(|&k| k < n_agents)
    .collect();
    v.dedup();
    v
}

/// Lockstep tick times, µs: gaps between consecutive states, after `skip` warm-up ticks.
pub fn tick_times(heard: &Heard, skip: u64) -> Vec<f64> {
    heard
        .states
        .windows(2)
        .filter(|w| w[0].0 >= skip && w[1].0 == w[0].0 + 1)
        .map(|w| (w[1].1 - w[0].1).as_secs_f64() * 1e6)
        .collect()
}

/// Realtime observation-to-command latencies, µs, for ticks from 1 on.
pub fn latencies(heard: &Heard) -> Vec<f64> {
    let max_tick = heard.states.iter().map(|s| s.0).max().unwrap_or(0) as usize;
    let mut state_at: Vec<Option<Instant>> = vec![None; max_tick + 1];
    for &(t, at, _) in &heard.states {
        state_at[t as usize] = Some(at);
    }
    heard
        .commands
        .iter()
        .filter(|c| c.1 >= 1)
        .filter_map(|&(_, t, at)| {
            let s = (*state_at.get(t as usize)?)?;
            Some(at.saturating_duration_since(s).as_secs_f64() * 1e6)
        })
        .collect()
}

/// (late commands, command slots) over the ticks from 1 on.
pub fn deadlines(heard: &Heard, n_agents: usize) -> (u64, u64) {
    let ticks = heard.states.iter().filter(|s| s.0 >= 1);
    let (late, count) = ticks.fold((0u64, 0u64), |(l, c), s| (l + s.2 as u64, c + 1));
    (late, count * n_agents as u64)
}
