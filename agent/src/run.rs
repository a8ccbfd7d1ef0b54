//! The agent's process loop: join, then observation in, command out, until the world goes.

use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::ClockMode;
use enclose_core::keys::{Keys, Role};
use enclose_core::session::{join_run, watch_world, wire_encoding, DefaultRole, Joined};
use enclose_core::wire::{self, Command, Header, NodeId, Observation, Report, RunKey};
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use crate::intake::ObservationIntake;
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
    /// A genuine observation the intake let in, for the main thread.
    Obs(Observation),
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
    key: RunKey,
    cmd_key: String,
    intake: Arc<ObservationIntake>,
    cmd_pub: Publisher<'static>,
    summary: AgentSummary,
    seq: u64,
    scratch: Vec<enclose_core::Vec2>,
    buf: Vec<u8>,
    /// The run's last observation was answered: the agent may leave with the world.
    answered_last: bool,
}

impl Responder {
    /// Answer the world's observations until the run's last tick is answered and the world
    /// leaves, or the world's token is gone and nothing genuine came from it for `grace`.
    /// Across a declared router restart the token vanishes for a while: a genuine
    /// observation restarts the grace, whatever the liveliness says.
    fn serve(&mut self, rx: &mpsc::Receiver<Event>, grace: Duration) -> Result<()> {
        let mut world_gone: Option<Instant> = None;
        'run: loop {
            let first = match world_gone {
                Some(since) => {
                    match rx.recv_timeout((since + grace).saturating_duration_since(Instant::now()))
                    {
                        Ok(e) => e,
                        Err(_) => {
                            tracing::warn!(
                                agent_id = self.agent_id,
                                "the world's token is gone and nothing came from it for {grace:?}: leaving"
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
                    Event::Obs(obs) => {
                        // A genuine observation while the token is gone: the world is alive,
                        // whatever the liveliness says; wait the grace from this sign of life.
                        if let Some(since) = world_gone.as_mut() {
                            *since = Instant::now();
                        }
                        batch.push(obs);
                        next = rx.try_recv().ok();
                    }
                    Event::World(present) => {
                        if !present && self.answered_last {
                            break 'run;
                        }
                        if !present {
                            tracing::warn!(
                                agent_id = self.agent_id,
                                "the world's token is gone: waiting up to {grace:?} for it"
                            );
                            world_gone = Some(Instant::now());
                            // Our last command may have been lost with the router: a lockstep
                            // world sends that tick's observation again once it is back.
                            self.intake.reopen_last();
                        } else if world_gone.take().is_some() {
                            tracing::info!(agent_id = self.agent_id, "the world is back");
                        }
                    }
                }
            }
            if !batch.is_empty() {
                self.on_batch(batch)?;
                if self.answered_last && world_gone.is_some() {
                    break 'run;
                }
            }
        }
        Ok(())
    }

    /// Answer only the newest fresh observation of a batch the intake let in; older ones
    /// are skipped (realtime, or a paused agent catching up), and one that an answer
    /// overtook meanwhile is rejected as stale.
    fn on_batch(&mut self, batch: Vec<Observation>) -> Result<()> {
        let mut best: Option<Observation> = None;
        for obs in batch {
            match &best {
                Some(b) if b.header.tick == obs.header.tick => {
                    self.intake
                        .reject::<()>(Some(obs.header.tick), "dropped a duplicate observation");
                }
                Some(b) if b.header.tick > obs.header.tick => self.summary.skipped += 1,
                Some(_) => {
                    self.summary.skipped += 1;
                    best = Some(obs);
                }
                None => best = Some(obs),
            }
        }
        match best {
            Some(obs) if self.intake.is_fresh(obs.header.tick) => self.answer(&obs),
            Some(obs) => {
                self.intake.reject::<()>(
                    Some(obs.header.tick),
                    "dropped an observation not newer than one already answered",
                );
                Ok(())
            }
            None => Ok(()),
        }
    }

    /// Fit, command, publish.
    fn answer(&mut self, obs: &Observation) -> Result<()> {
        let k = self.agent_id;
        self.intake.answered(obs.header.tick);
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
        self.summary.rejected = self.intake.rejected();
        // The agent's own fit is the monitor's yardstick for every law (the world relays it
        // in the state); a law that commands from a degenerate configuration has none.
        let report = response.fit.map(|(alpha_o, s_o)| Report {
            alpha_o,
            s_o,
            rejected: self.summary.rejected,
            degenerate: self.summary.degenerate,
        });
        let command = Command {
            header: Header::new(NodeId::Agent(k as u32), obs.header.tick, self.seq),
            velocity: [response.velocity.x, response.velocity.y],
            report,
        };
        wire::encode_into(&command, &self.key, &self.cmd_key, &mut self.buf)?;
        self.cmd_pub
            .put(self.buf.as_slice())
            .wait()
            .map_err(z)
            .context("publishing a command")?;
        self.seq += 1;
        self.summary.commands += 1;
        Ok(())
    }
}

/// The shortest wait for a vanished world token before an agent that has not answered the
/// run's last tick leaves: a genuine observation in the meantime proves the world is
/// still there (a liveliness token is not authenticated, see ARCHITECTURE.md).
const MIN_WORLD_GRACE: Duration = Duration::from_secs(1);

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
    let joined = join_run(&session, &keys, deadline, args.zenoh.lowlatency)?;
    let (key, limits) = (joined.run_key(), joined.limits());
    let Joined { config, .. } = joined;
    let n = config.n_agents();
    if k >= n {
        bail!(
            "--id {k} is out of range: this run has {n} agents (ids 0..{})",
            n - 1
        );
    }
    let (brain, law_name) = brain(args, &config, k)?;
    let cmd_pub = publishers(&session, &keys, k, config.clock.mode == ClockMode::Realtime)?;
    let intake = Arc::new(ObservationIntake::new(k, key, keys.obs(k), limits));
    let mut responder = Responder {
        agent_id: k,
        brain,
        key,
        cmd_key: keys.cmd(k),
        intake: intake.clone(),
        cmd_pub,
        summary: AgentSummary::default(),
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
            if let Some(obs) = intake.admit(&s.payload().to_bytes()) {
                let _ = obs_tx.send(Event::Obs(obs));
            }
        })
        .wait()
        .map_err(z)?;
    let _token = session
        .liveliness()
        .declare_token(keys.alive(Role::Agent, k))
        .wait()
        .map_err(z)?;
    tracing::info!(agent_id = k, swarm = %args.swarm, law = law_name, "agent joined");

    // Across a declared router restart the world's token vanishes for a while: wait for it
    // that long before leaving (unless the run's last tick was answered), and never less
    // than MIN_WORLD_GRACE.
    let grace = Duration::from_secs_f64(enclose_core::faults::world_grace_secs(
        &config.faults,
        config.clock.dt_secs,
    ))
    .max(MIN_WORLD_GRACE);
    let failure = responder.serve(&rx, grace).err();
    drop(_obs_sub);
    if let Err(e) = session.close().wait() {
        tracing::debug!("closing the session: {e}");
    }
    if let Some(e) = failure {
        return Err(e);
    }
    let mut summary = responder.summary.clone();
    summary.rejected = responder.intake.rejected();
    Ok(summary)
}

/// The agent's brain: the run's law, or the one the command line overrides it with (named
/// in the log), with the run's pattern and normalising pair.
fn brain(
    args: &AgentArgs,
    config: &enclose_core::config::Config,
    k: usize,
) -> Result<(Brain, &'static str)> {
    let spec = config
        .law
        .with_overrides(args.law.as_deref(), args.gain, args.dalpha)
        .context("the law, gain or dalpha given on the command line")?;
    if spec != config.law {
        tracing::warn!(agent_id = k, law = spec.name(), gain = ?spec.gain(), dalpha = ?spec.dalpha(), "running with overrides, unlike the manifest");
    }
    let brain = Brain {
        agent_id: k,
        pattern: config.pattern.clone(),
        // Remark 5: with a schedule every agent switches laws at its own observations' ticks,
        // with a rule on its own estimate of the target's speed (an override on the command
        // line replaces either).
        law: match config.schedule.clone().filter(|_| spec == config.law) {
            Some(schedule) => Box::new(enclose_core::schedule::Scheduled {
                schedule,
                pattern: config.pattern.clone(),
            }),
            None => match config.rule.filter(|_| spec == config.law) {
                Some(rule) => Box::new(enclose_core::schedule::Ruled {
                    rule,
                    pattern: config.pattern.clone(),
                    estimate: Default::default(),
                }),
                None => spec
                    .build()
                    .context("building the law given on the command line")?,
            },
        },
        normalise: config.normalise,
        dt_secs: config.clock.dt_secs,
        robot: config.model.unicycle().copied(),
        // Remark 5: only the steering agent adds the term, following the law it runs.
        steer: config
            .steer
            .filter(|s| s.agent_id() == k)
            .zip(spec.controller()),
    };
    Ok((brain, spec.name()))
}

/// The agent's publisher of its commands (which carry its telemetry). Lockstep: never
/// dropped (a flood that fills a link would otherwise push them out of Zenoh's queue);
/// realtime: droppable, at the highest priority.
fn publishers(
    session: &zenoh::Session,
    keys: &Keys,
    k: usize,
    realtime: bool,
) -> Result<Publisher<'static>> {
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
    Ok(cmd_pub)
}
