//! The agent's process loop: join, then observation in, command out, until the world goes.

use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::ClockMode;
use enclose_core::control::Controller;
use enclose_core::keys::{Keys, Role};
use enclose_core::session::{join_run, watch_world, wire_encoding, DefaultRole, Joined};
use enclose_core::wire::{self, Command, Header, Limits, NodeId, Observation, Telemetry};
use zenoh::pubsub::Publisher;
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
    /// Realtime: an observation for the main thread.
    Obs(Vec<u8>),
    World(bool),
    Failed(anyhow::Error),
}

fn z(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Everything one observation needs, with buffers reused from tick to tick. In lockstep the
/// observation subscriber's callback answers on the thread that received it (no hand-over
/// to another thread, no allocation per tick); in realtime the main thread does, after
/// skipping to the newest observation waiting, so that an agent that fell behind does not
/// work through a backlog of stale ones.
struct Responder {
    agent_id: usize,
    brain: Brain,
    limits: Limits,
    cmd_pub: Publisher<'static>,
    telemetry_pub: Publisher<'static>,
    summary: AgentSummary,
    last_tick: Option<u64>,
    seq: u64,
    scratch: Vec<enclose_core::Vec2>,
    buf: Vec<u8>,
}

impl Responder {
    /// Answer one observation: decode, check it is newer than the last one answered, fit,
    /// publish the command and the telemetry. Only a failure to publish is an error.
    fn on_observation(&mut self, bytes: &[u8]) -> Result<()> {
        let k = self.agent_id;
        let obs: Observation = match wire::decode(bytes, &self.limits) {
            Ok(o) => o,
            Err(e) => {
                self.summary.rejected += 1;
                tracing::warn!(
                    agent_id = k,
                    rejected = self.summary.rejected,
                    "dropped an observation: {e}"
                );
                return Ok(());
            }
        };
        if self.last_tick.is_some_and(|t| obs.header.tick <= t) {
            self.summary.rejected += 1;
            tracing::warn!(
                agent_id = k,
                tick = obs.header.tick,
                "dropped an observation older than one already answered"
            );
            return Ok(());
        }
        self.last_tick = Some(obs.header.tick);
        let response = match self.brain.respond(&obs, &mut self.scratch) {
            Ok(r) => r,
            Err(e) => {
                self.summary.degenerate += 1;
                tracing::warn!(
                    agent_id = k,
                    tick = obs.header.tick,
                    "no command this tick: {e}"
                );
                return Ok(());
            }
        };
        let command = Command {
            header: Header::new(NodeId::Agent(k as u32), obs.header.tick, self.seq),
            velocity: [response.velocity.x, response.velocity.y],
        };
        wire::encode_into(&command, &mut self.buf)?;
        self.cmd_pub
            .put(self.buf.as_slice())
            .wait()
            .map_err(z)
            .context("publishing a command")?;
        let telemetry = Telemetry {
            header: Header::new(NodeId::Agent(k as u32), obs.header.tick, self.seq),
            alpha_o: response.alpha_o,
            s_o: response.s_o,
            rejected: self.summary.rejected,
            degenerate: self.summary.degenerate,
        };
        wire::encode_into(&telemetry, &mut self.buf)?;
        self.telemetry_pub
            .put(self.buf.as_slice())
            .wait()
            .map_err(z)
            .context("publishing telemetry")?;
        self.seq += 1;
        self.summary.commands += 1;
        Ok(())
    }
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
    let responder = Arc::new(Mutex::new(Responder {
        agent_id: k,
        brain,
        limits: Limits { n_agents: n },
        cmd_pub,
        telemetry_pub,
        summary: AgentSummary::default(),
        last_tick: None,
        seq: 0,
        scratch: Vec::with_capacity(n),
        buf: Vec::with_capacity(64),
    }));
    let in_callback = responder.clone();
    let obs_tx = tx;
    let _obs_sub = session
        .declare_subscriber(keys.obs(k))
        .callback(move |s| {
            if realtime {
                let _ = obs_tx.send(Event::Obs(s.payload().to_bytes().into_owned()));
                return;
            }
            let mut r = in_callback.lock().unwrap_or_else(|p| p.into_inner());
            if let Err(e) = r.on_observation(&s.payload().to_bytes()) {
                let _ = obs_tx.send(Event::Failed(e));
            }
        })
        .wait()
        .map_err(z)?;
    let _token = session
        .liveliness()
        .declare_token(keys.alive(Role::Agent, k))
        .wait()
        .map_err(z)?;
    tracing::info!(agent_id = k, swarm = %args.swarm, law = %controller.law(), "agent joined");

    let mut failure = None;
    while let Ok(mut event) = rx.recv() {
        // Realtime: only the newest observation matters, skip to it.
        let mut skipped = 0;
        while matches!(event, Event::Obs(_)) {
            match rx.try_recv() {
                Ok(newer) => {
                    if matches!(newer, Event::Obs(_)) {
                        skipped += 1;
                    }
                    event = newer;
                }
                Err(_) => break,
            }
        }
        match event {
            Event::Obs(bytes) => {
                let mut r = responder.lock().unwrap_or_else(|p| p.into_inner());
                r.summary.skipped += skipped;
                if let Err(e) = r.on_observation(&bytes) {
                    failure = Some(e);
                    break;
                }
            }
            Event::World(false) => break,
            Event::World(true) => {}
            Event::Failed(e) => {
                failure = Some(e);
                break;
            }
        }
    }
    drop(_obs_sub);
    if let Err(e) = session.close().wait() {
        tracing::debug!("closing the session: {e}");
    }
    if let Some(e) = failure {
        return Err(e);
    }
    let summary = responder
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .summary
        .clone();
    Ok(summary)
}
