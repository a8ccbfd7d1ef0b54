//! The agent's process loop: join, then observation in, command out, until the world goes.

use std::sync::mpsc;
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
    /// An observation for the main thread.
    Obs(Vec<u8>),
    World(bool),
}

fn z(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Everything one observation needs, with buffers reused from tick to tick. The main thread
/// answers, after taking every observation waiting and skipping to the newest, so that an
/// agent that fell behind does not work through a backlog of stale ones.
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
    /// The run's last observation was answered: the agent may leave with the world.
    answered_last: bool,
}

/// How often a stream of rejections is logged: the first few, then every hundredth.
fn worth_logging(count: u64) -> bool {
    count <= 5 || count % 100 == 0
}

impl Responder {
    /// Decode one observation and check it is newer than the last one answered (and than
    /// `newer_than`, one already taken from the same batch); a bad or stale one is counted
    /// as rejected and `None`.
    fn accept(&mut self, bytes: &[u8], newer_than: Option<u64>) -> Option<Observation> {
        let k = self.agent_id;
        let obs: Observation = match wire::decode(bytes, &self.limits) {
            Ok(o) => o,
            Err(e) => {
                self.summary.rejected += 1;
                if worth_logging(self.summary.rejected) {
                    tracing::warn!(
                        agent_id = k,
                        rejected = self.summary.rejected,
                        "dropped an observation: {e}"
                    );
                }
                return None;
            }
        };
        let tick = obs.header.tick;
        if self.last_tick.is_some_and(|t| tick <= t) || newer_than == Some(tick) {
            self.summary.rejected += 1;
            if worth_logging(self.summary.rejected) {
                tracing::warn!(
                    agent_id = k,
                    tick,
                    rejected = self.summary.rejected,
                    "dropped an observation not newer than one already answered (a replay, duplicate or reordered message)"
                );
            }
            return None;
        }
        Some(obs)
    }

    /// Decode every observation waiting (so that every bad or stale one is counted) and
    /// answer only the newest fresh one; older fresh ones are skipped (realtime, or a
    /// paused agent catching up).
    fn on_batch(&mut self, batch: &[Vec<u8>]) -> Result<()> {
        let mut best: Option<Observation> = None;
        for bytes in batch {
            let Some(obs) = self.accept(bytes, best.as_ref().map(|b| b.header.tick)) else {
                continue;
            };
            match &best {
                Some(b) if b.header.tick > obs.header.tick => self.summary.skipped += 1,
                Some(_) => {
                    self.summary.skipped += 1;
                    best = Some(obs);
                }
                None => best = Some(obs),
            }
        }
        match best {
            Some(obs) => self.answer(&obs),
            None => Ok(()),
        }
    }

    /// Fit, command, publish.
    fn answer(&mut self, obs: &Observation) -> Result<()> {
        let k = self.agent_id;
        self.last_tick = Some(obs.header.tick);
        self.answered_last |= obs.last;
        let response = match self.brain.respond(obs, &mut self.scratch) {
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
    let mut responder = Responder {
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
        answered_last: false,
    };
    let obs_tx = tx;
    let _obs_sub = session
        .declare_subscriber(keys.obs(k))
        // Answered on the main thread, never in Zenoh's callback: with the one-worker runtime
        // a blocking put from the callback starves Zenoh's own transmit task, and after a
        // stall (a paused process catching up) Zenoh closes the transport.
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

    // Across a declared router restart the world's token vanishes for a while: wait for it
    // that long before leaving (unless the run's last tick was answered).
    let grace = Duration::from_secs_f64(enclose_core::faults::world_grace_secs(
        &config.faults,
        config.clock.dt_secs,
    ));
    let mut world_gone: Option<Instant> = None;
    let mut failure = None;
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
        // Realtime: take every observation waiting and answer only the newest.
        let mut batch = Vec::new();
        let mut next = Some(first);
        while let Some(event) = next.take() {
            match event {
                Event::Obs(bytes) => {
                    batch.push(bytes);
                    next = rx.try_recv().ok();
                }
                Event::World(present) => {
                    if !present && (responder.answered_last || grace.is_zero()) {
                        break 'run;
                    }
                    if !present {
                        tracing::warn!(
                            agent_id = k,
                            "the world's token is gone: waiting up to {grace:?} for it"
                        );
                        world_gone = Some(Instant::now());
                    } else if world_gone.take().is_some() {
                        tracing::info!(agent_id = k, "the world is back");
                    }
                }
            }
        }
        if !batch.is_empty() {
            if let Err(e) = responder.on_batch(&batch) {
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
    let summary = responder.summary.clone();
    Ok(summary)
}
