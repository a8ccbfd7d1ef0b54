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
use enclose_core::wire::{self, Command, State};
use enclose_node::session::{DefaultRole, ZenohArgs};
use enclose_node::ZenohError;
use zenoh::pubsub::Subscriber;
use zenoh::Wait;

/// What the probe heard.
#[derive(Debug, Default)]
pub struct Heard {
    /// Per state: (tick, arrival, agents whose applied command missed its deadline).
    pub states: Vec<(u64, Instant, u32)>,
    /// Per command: (agent, tick answered, arrival).
    pub commands: Vec<(u32, u64, Instant)>,
    /// Messages that did not decode (or were heard before the probe could join).
    pub undecodable: u64,
}

/// A message as it arrived, decoded once the run's key is known.
struct Raw {
    key_expr: String,
    bytes: Vec<u8>,
    at: Instant,
    is_state: bool,
}

/// An open probe.
pub struct Probe {
    session: zenoh::Session,
    raw: Arc<Mutex<Vec<Raw>>>,
    joined: std::thread::JoinHandle<Result<enclose_node::join::Joined>>,
    realtime: bool,
    _subs: Vec<Subscriber<()>>,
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
    /// Messages are noted raw as they arrive (the probe subscribes before the world is up)
    /// and decoded, with the key of the run it joins meanwhile, when the probe finishes.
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
        let capacity = (expect_ticks + 1) * (1 + if commands { n_agents.min(4) } else { 0 });
        let raw = Arc::new(Mutex::new(Vec::with_capacity(capacity)));
        let note = |key: String, is_state: bool| {
            let raw = raw.clone();
            session
                .declare_subscriber(key)
                .callback(move |sample| {
                    let at = Instant::now();
                    let r = Raw {
                        key_expr: sample.key_expr().to_string(),
                        bytes: sample.payload().to_bytes().into_owned(),
                        at,
                        is_state,
                    };
                    raw.lock().expect("probe lock").push(r);
                })
                .wait()
                .map_err(ZenohError::from)
        };
        let mut subs = vec![note(keys.state(), true)?];
        // The world forwards every command the probe subscribes to, one express message
        // each: in realtime at 1 kHz with 16 agents, all of them would add a third to the
        // world's sends. A sample of agents (the first and last the world publishes to,
        // and two between) keeps the probe's share small.
        if commands {
            for k in latency_sample(n_agents) {
                subs.push(note(keys.cmd(k), false)?);
            }
        }
        let joiner = session.clone();
        let lowlatency = zenoh.lowlatency;
        let joined = std::thread::spawn(move || {
            let deadline = Instant::now() + Duration::from_secs(60);
            enclose_node::join::join_run(&joiner, &keys, deadline, lowlatency)
                .map_err(|e| anyhow!("the probe could not join the run: {e}"))
        });
        Ok(Self {
            session,
            raw,
            joined,
            realtime,
            _subs: subs,
        })
    }

    /// Close the session and hand over what was heard, decoded.
    pub fn finish(self) -> Result<Heard> {
        let Probe {
            session,
            raw,
            joined,
            realtime,
            _subs,
        } = self;
        drop(_subs);
        let joined = joined
            .join()
            .map_err(|_| anyhow!("the probe's join thread panicked"))??;
        if let Err(e) = session.close().wait() {
            tracing::debug!("closing the probe: {e}");
        }
        let (key, limits) = (joined.run_key(), joined.limits());
        let raw = std::mem::take(&mut *raw.lock().expect("probe lock"));
        let mut heard = Heard::default();
        for r in raw {
            if r.is_state {
                match wire::decode::<State>(&r.bytes, &key, &r.key_expr, &limits) {
                    Ok(s) => heard
                        .states
                        .push((s.header.tick, r.at, late_agents(&s, realtime))),
                    Err(_) => heard.undecodable += 1,
                }
            } else {
                match wire::decode::<Command>(&r.bytes, &key, &r.key_expr, &limits) {
                    Ok(c) => {
                        let k = match c.header.sender {
                            wire::NodeId::Agent(k) => k,
                            _ => u32::MAX,
                        };
                        heard.commands.push((k, c.header.tick, r.at))
                    }
                    Err(_) => heard.undecodable += 1,
                }
            }
        }
        Ok(heard)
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

/// Realtime observation-to-command latencies, µs, for ticks from 1 on, of the agents `of`
/// picks (among those the probe times).
pub fn latencies(heard: &Heard, of: impl Fn(usize) -> bool) -> Vec<f64> {
    let max_tick = heard.states.iter().map(|s| s.0).max().unwrap_or(0) as usize;
    let mut state_at: Vec<Option<Instant>> = vec![None; max_tick + 1];
    for &(t, at, _) in &heard.states {
        state_at[t as usize] = Some(at);
    }
    heard
        .commands
        .iter()
        .filter(|c| c.1 >= 1 && of(c.0 as usize))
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
