//! The agent's process loop: join, then observation in, command out, until the world goes.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::ClockMode;
use enclose_core::control::Controller;
use enclose_core::keys::{Keys, Role};
use enclose_core::session::{join_run, watch_world, wire_encoding, DefaultRole, Joined};
use enclose_core::wire::{self, Command, Header, Limits, NodeId, Observation, Telemetry};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use crate::respond::Brain;
use crate::AgentArgs;

/// What the agent did over its life.
#[derive(Debug, Clone, Default)]
pub struct AgentSummary {
    /// Commands published.
    pub commands: u64,
    /// Observations rejected (undecodable, invalid, stale).
    pub rejected: u64,
    /// Observations with no command (degenerate configuration).
    pub degenerate: u64,
    /// Realtime: observations skipped because a newer one was already waiting.
    pub skipped: u64,
}

enum Event {
    Obs(Vec<u8>),
    World(bool),
}

fn z(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Run one agent until the world leaves.
pub fn run_agent(args: &AgentArgs) -> Result<AgentSummary> {
    let keys = Keys::new(&args.swarm)?;
    let k = args.id;
    let wait = Duration::from_secs_f64(args.wait_world.max(0.1));
    let deadline = Instant::now() + wait;
    let session = args
        .zenoh
        .open(DefaultRole::Connector, wait)
        .context("opening the agent's Zenoh session")?;

    let (tx, rx) = mpsc::channel();
    let world_tx = tx.clone();
    let _world_watch = watch_world(&session, &keys, move |present| {
        let _ = world_tx.send(Event::World(present));
    })
    .map_err(z)?;
    let Joined { config, .. } = join_run(&session, &keys, deadline)?;
    let n = config.n_agents();
    if k >= n {
        bail!(
            "--id {k} is out of range: this run has {n} agents (ids 0..{})",
            n - 1
        );
    }
    let base = config.controller;
    let controller = Controller::new(
        args.law.unwrap_or(base.law()),
        args.gain.unwrap_or(base.gain_per_sec()),
        args.dalpha.unwrap_or(base.dalpha_rad()),
        base.dt_secs(),
    )
    .context("the law, gain or dalpha given on the command line")?;
    if controller != base {
        tracing::warn!(agent_id = k, law = %controller.law(), gain = controller.gain_per_sec(), dalpha = controller.dalpha_rad(), "running with overrides, unlike the manifest");
    }
    let brain = Brain {
        agent_id: k,
        pattern: config.pattern.clone(),
        controller,
        normalise: config.normalise,
    };
    let realtime = config.clock.mode == ClockMode::Realtime;
    let (congestion, priority) = if realtime {
        (CongestionControl::Drop, Priority::RealTime)
    } else {
        (CongestionControl::Block, Priority::DataHigh)
    };
    let cmd_pub = session
        .declare_publisher(keys.cmd(k))
        .encoding(wire_encoding())
        .congestion_control(congestion)
        .priority(priority)
        .express(true)
        .wait()
        .map_err(z)?;
    let telemetry_pub = session
        .declare_publisher(keys.telemetry(k))
        .encoding(wire_encoding())
        .congestion_control(CongestionControl::Drop)
        .wait()
        .map_err(z)?;
    let obs_tx = tx;
    let _obs_sub = session
        .declare_subscriber(keys.obs(k))
        .callback(move |s| {
            let _ = obs_tx.send(Event::Obs(s.payload().to_bytes().into_owned()));
        })
        .wait()
        .map_err(z)?;
    let _token = session
        .liveliness()
        .declare_token(keys.alive(Role::Agent, k))
        .wait()
        .map_err(z)?;
    tracing::info!(agent_id = k, swarm = %args.swarm, law = %controller.law(), "agent joined");

    let limits = Limits { n_agents: n };
    let mut summary = AgentSummary::default();
    let mut last_tick: Option<u64> = None;
    let mut seq = 0u64;
    let mut scratch = Vec::with_capacity(n);
    let mut buf = Vec::with_capacity(64);
    // Across a declared router restart the world's token vanishes for a while: wait for it
    // that long before leaving (unless the run's last tick was answered).
    let grace = Duration::from_secs_f64(enclose_core::faults::world_grace_secs(
        &config.faults,
        config.clock.dt_secs,
    ));
    let mut world_gone: Option<Instant> = None;
    let mut answered_last = false;
    'run: loop {
        let first = match world_gone {
            Some(since) => {
                match rx.recv_timeout((since + grace).saturating_duration_since(Instant::now())) {
                    Ok(e) => e,
                    Err(_) => {
                        tracing::warn!(
                            agent_id = k,
                            "the world did not come back within {grace:?}: leaving"
                        );
                        break 'run;
                    }
                }
            }
            None => match rx.recv() {
                Ok(e) => e,
                Err(_) => break 'run,
            },
        };
        // Take everything that has arrived and answer only the newest observation: in
        // realtime the older ones are superseded; in lockstep several are only queued
        // after a stall (a paused process) or a reorder or duplicate. Every message is
        // decoded, so every bad or stale one is counted.
        let mut batch = vec![first];
        batch.extend(rx.try_iter());
        let mut best: Option<Observation> = None;
        for event in batch {
            let bytes = match event {
                Event::World(false) if answered_last || grace.is_zero() => break 'run,
                Event::World(false) => {
                    tracing::warn!(
                        agent_id = k,
                        "the world's token is gone: waiting up to {grace:?} for it"
                    );
                    world_gone = Some(Instant::now());
                    continue;
                }
                Event::World(true) => {
                    if world_gone.take().is_some() {
                        tracing::info!(agent_id = k, "the world is back");
                    }
                    continue;
                }
                Event::Obs(bytes) => bytes,
            };
            let obs: Observation = match wire::decode(&bytes, &limits) {
                Ok(o) => o,
                Err(e) => {
                    summary.rejected += 1;
                    if summary.rejected <= 5 || summary.rejected % 100 == 0 {
                        tracing::warn!(
                            agent_id = k,
                            rejected = summary.rejected,
                            "dropped an observation: {e}"
                        );
                    }
                    continue;
                }
            };
            let tick = obs.header.tick;
            if last_tick.is_some_and(|t| tick <= t)
                || best.as_ref().is_some_and(|b| b.header.tick == tick)
            {
                summary.rejected += 1;
                if summary.rejected <= 5 || summary.rejected % 100 == 0 {
                    tracing::warn!(
                        agent_id = k,
                        tick,
                        rejected = summary.rejected,
                        "dropped an observation not newer than one already answered (a replay, duplicate or reordered message)"
                    );
                }
                continue;
            }
            match &best {
                Some(b) if b.header.tick > tick => summary.skipped += 1,
                Some(_) => {
                    summary.skipped += 1;
                    best = Some(obs);
                }
                None => best = Some(obs),
            }
        }
        let Some(obs) = best else { continue };
        last_tick = Some(obs.header.tick);
        answered_last |= obs.last;
        let response = match brain.respond(&obs, &mut scratch) {
            Ok(r) => r,
            Err(e) => {
                summary.degenerate += 1;
                tracing::warn!(
                    agent_id = k,
                    tick = obs.header.tick,
                    "no command this tick: {e}"
                );
                continue;
            }
        };
        let command = Command {
            header: Header::new(NodeId::Agent(k as u32), obs.header.tick, seq),
            velocity: [response.velocity.x, response.velocity.y],
        };
        wire::encode_into(&command, &mut buf)?;
        cmd_pub
            .put(buf.as_slice())
            .wait()
            .map_err(z)
            .context("publishing a command")?;
        let telemetry = Telemetry {
            header: Header::new(NodeId::Agent(k as u32), obs.header.tick, seq),
            alpha_o: response.alpha_o,
            s_o: response.s_o,
            rejected: summary.rejected,
            degenerate: summary.degenerate,
        };
        wire::encode_into(&telemetry, &mut buf)?;
        telemetry_pub
            .put(buf.as_slice())
            .wait()
            .map_err(z)
            .context("publishing telemetry")?;
        seq += 1;
        summary.commands += 1;
    }
    if let Err(e) = session.close().wait() {
        tracing::debug!("closing the session: {e}");
    }
    Ok(summary)
}
