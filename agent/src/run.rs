//! The agent's process loop: join, then observation in, command out, until the world goes.

use std::sync::{mpsc, Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::ClockMode;
use enclose_core::keys::{Keys, Role};
use enclose_core::wire::{self, Command, Header, NodeId, Observation, Report, RunKey};
use enclose_node::join::{join_run, Joined};
use enclose_node::liveliness::{watch_world, WorldAbsence};
use enclose_node::session::{wire_encoding, DefaultRole};
use enclose_node::ZenohError;
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use crate::intake::{Admitted, ObservationIntake};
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
    /// Commands put once more because the world asked again for their tick (lockstep: its
    /// first may have been dropped on the way; see [`crate::intake`]).
    pub resent: u64,
}

/// What reaches the main thread (observations do not: they are answered in Zenoh's
/// callback, see [`Responder`]).
enum Event {
    /// The world's token appeared or went.
    World(bool),
    /// The run's last observation was answered.
    AnsweredLast,
    /// Publishing a command failed: the agent stops (the error is in the responder).
    Failed,
}

/// Everything one observation needs, with buffers reused from tick to tick.
///
/// It answers in Zenoh's subscriber callback, in both clock modes, on the agent's one Zenoh
/// worker (`crate::ZENOH_RUNTIME`): the observation is received, answered and its command
/// handed to the transmit task without waking another thread. The put never blocks
/// (`CongestionControl::Drop`, [`publishers`]): a blocking put on the only worker would wait
/// for ever for the transmit task that needs that worker (after such a stall Zenoh closes
/// the transport: the pause test in tests/faults.rs).
///
/// A droppable command can be lost on the way: a router forwards every agent's command
/// into its one queue to the world, and drops what finds that queue full for 1 ms. A
/// lockstep world that waited a while asks again ([`crate::intake`]); the responder then
/// puts the same bytes once more ([`Responder::again`]), so the world gets the command
/// it would have got, only later.
struct Responder {
    agent_id: usize,
    brain: Brain,
    key: RunKey,
    cmd_key: String,
    intake: ObservationIntake,
    cmd_pub: Publisher<'static>,
    summary: AgentSummary,
    seq: u64,
    scratch: Vec<enclose_core::Vec2>,
    /// The last command put, sealed.
    buf: Vec<u8>,
    /// The tick the command in `buf` answers.
    sent: Option<u64>,
    /// The run's last observation was answered: the agent may leave with the world.
    answered_last: bool,
    /// When the last genuine observation came: a sign of life of the world whatever its
    /// token says.
    last_heard: Instant,
    /// Why answering stopped, if it did.
    failure: Option<anyhow::Error>,
    /// The main thread's events.
    events: mpsc::Sender<Event>,
}

impl Responder {
    /// An observation heard on our key: let it in or count it rejected ([`ObservationIntake`]),
    /// answer it, and tell the main thread only what it waits for (the last tick, a failure).
    fn on_bytes(&mut self, bytes: &[u8]) {
        let Some(admitted) = self.intake.admit(bytes) else {
            return;
        };
        self.last_heard = Instant::now();
        if self.failure.is_some() {
            return;
        }
        let was_last = self.answered_last;
        let outcome = match &admitted {
            Admitted::New(obs) => self.answer(obs),
            Admitted::Again(obs) => self.again(obs.header.tick),
        };
        match outcome {
            Ok(()) if self.answered_last && !was_last => {
                let _ = self.events.send(Event::AnsweredLast);
            }
            Ok(()) => {}
            Err(e) => {
                self.failure = Some(e);
                let _ = self.events.send(Event::Failed);
            }
        }
    }

    /// Fit, command, publish.
    fn answer(&mut self, obs: &Observation) -> Result<()> {
        let k = self.agent_id;
        self.intake.answered(&obs.header);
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
        if let Some(f) = &self.brain.failover {
            let worst = f
                .residuals()
                .iter()
                .zip(0..)
                .filter(|(e, j)| e.is_some() && f.team().contains(*j))
                .map(|(e, _)| e.unwrap_or(0.0))
                .fold(None, |w: Option<f64>, e| Some(w.map_or(e, |w| w.max(e))));
            tracing::debug!(agent_id = k, tick = obs.header.tick, worst = ?worst, "failover: the largest relative residual in the team");
        }
        for e in &response.excluded {
            tracing::info!(
                agent_id = k,
                tick = obs.header.tick,
                excluded = e.agent_id,
                residual = ?e.residual,
                "failover: excluded agent {} (its residual {})",
                e.agent_id,
                e.residual.map_or("undefined: a gap in this agent's own observations".into(), |r| format!("{r:.3}"))
            );
        }
        // The agent's own fit is the monitor's yardstick for every law (the world relays it
        // in the state); a law that commands from a degenerate configuration has none.
        let report = response.fit.map(|(alpha_o, s_o)| Report {
            alpha_o,
            s_o,
            rejected: self.summary.rejected,
            degenerate: self.summary.degenerate,
            exclusions: self.brain.exclusions().to_vec(),
        });
        let command = Command {
            header: Header::new(NodeId::Agent(k as u32), obs.header.tick, self.seq),
            velocity: response.input.to_wire(),
            report,
        };
        wire::encode_into(&command, &self.key, &self.cmd_key, &mut self.buf)?;
        self.cmd_pub
            .put(self.buf.as_slice())
            .wait()
            .map_err(ZenohError::from)
            .context("publishing a command")?;
        self.sent = Some(obs.header.tick);
        self.seq += 1;
        self.summary.commands += 1;
        Ok(())
    }

    /// The world asks again for `tick`: put the command that answered it once more (none
    /// if that observation gave no command, a degenerate configuration).
    fn again(&mut self, tick: u64) -> Result<()> {
        if self.sent != Some(tick) {
            return Ok(());
        }
        tracing::debug!(
            agent_id = self.agent_id,
            tick,
            "the world asks again: the same command once more"
        );
        self.cmd_pub
            .put(self.buf.as_slice())
            .wait()
            .map_err(ZenohError::from)
            .context("publishing a command again")?;
        self.summary.resent += 1;
        Ok(())
    }
}

/// The responder, shared by Zenoh's callback (which answers) and the main thread (which
/// watches the world's token and reads the summary at the end).
type Shared = Arc<Mutex<Responder>>;

fn lock(shared: &Shared) -> MutexGuard<'_, Responder> {
    shared.lock().unwrap_or_else(|p| p.into_inner())
}

/// Wait until the run's last tick is answered and the world leaves, or the world has gone
/// ([`WorldAbsence`]: its token is gone and nothing genuine came from it for the grace).
/// Across a declared router restart the token vanishes for a while: a genuine observation
/// restarts the grace, whatever the liveliness says.
fn serve(shared: &Shared, rx: &mpsc::Receiver<Event>, mut world: WorldAbsence) -> Result<()> {
    loop {
        if world.is_missing() {
            world.heard(lock(shared).last_heard);
        }
        let event = match world.until() {
            None => match rx.recv() {
                Ok(e) => e,
                Err(_) => return Ok(()),
            },
            Some(until) => {
                let now = Instant::now();
                if world.expire(now) {
                    tracing::warn!(
                        agent_id = lock(shared).agent_id,
                        "the world's token is gone and nothing came from it for {:?}: leaving",
                        world.grace()
                    );
                    return Ok(());
                }
                match rx.recv_timeout(until - now) {
                    Ok(e) => e,
                    // Look again: an observation may have come meanwhile.
                    Err(mpsc::RecvTimeoutError::Timeout) => continue,
                    Err(mpsc::RecvTimeoutError::Disconnected) => return Ok(()),
                }
            }
        };
        let mut r = lock(shared);
        match event {
            Event::Failed => {
                return Err(r
                    .failure
                    .take()
                    .unwrap_or_else(|| anyhow::anyhow!("answering failed")))
            }
            Event::AnsweredLast if world.is_missing() => return Ok(()),
            Event::AnsweredLast => {}
            Event::World(false) if r.answered_last => return Ok(()),
            // Our last command may have been lost with the router: a lockstep world asks
            // again for that tick once it is back.
            Event::World(present) => world.token(present),
        }
    }
}

/// Run every agent of `args.ids`, each on a thread of its own (one: on this thread), until
/// the world leaves; each agent's outcome, in the order of the ids.
pub fn run_agents(args: &AgentArgs) -> Vec<(usize, Result<AgentSummary>)> {
    if let [k] = args.ids[..] {
        return vec![(k, run_agent(args, k))];
    }
    std::thread::scope(|scope| {
        let running: Vec<_> = args
            .ids
            .iter()
            .map(|&k| (k, scope.spawn(move || run_agent(args, k))))
            .collect();
        running
            .into_iter()
            .map(|(k, h)| {
                let outcome = h
                    .join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("agent {k}'s thread panicked")));
                (k, outcome)
            })
            .collect()
    })
}

/// Run agent `k` until the world leaves.
pub fn run_agent(args: &AgentArgs, k: usize) -> Result<AgentSummary> {
    let keys = Keys::new(&args.swarm)?;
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
    .map_err(ZenohError::from)?;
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
    let intake = ObservationIntake::new(k, key, keys.obs(k), limits);
    let shared: Shared = Arc::new(Mutex::new(Responder {
        agent_id: k,
        brain,
        key,
        cmd_key: keys.cmd(k),
        intake,
        cmd_pub,
        summary: AgentSummary::default(),
        seq: 0,
        scratch: Vec::with_capacity(n),
        buf: Vec::with_capacity(64),
        sent: None,
        answered_last: false,
        last_heard: Instant::now(),
        failure: None,
        events: tx,
    }));
    let responder = shared.clone();
    let _obs_sub = session
        .declare_subscriber(keys.obs(k))
        // Answered right here, in Zenoh's callback (see `Responder`); admitted under the
        // responder's lock, so that two copies are never both taken for new.
        .callback(move |s| lock(&responder).on_bytes(&s.payload().to_bytes()))
        .wait()
        .map_err(ZenohError::from)?;
    let _token = session
        .liveliness()
        .declare_token(keys.alive(Role::Agent, k))
        .wait()
        .map_err(ZenohError::from)?;
    tracing::info!(agent_id = k, swarm = %args.swarm, law = law_name, "agent joined");

    // Across a declared router restart the world's token vanishes for a while: wait for it
    // that long before leaving (unless the run's last tick was answered).
    let world = WorldAbsence::for_run(&config, Some(k));
    let failure = serve(&shared, &rx, world).err();
    drop(_obs_sub);
    enclose_node::shutdown::close(&session);
    if let Some(e) = failure {
        return Err(e);
    }
    let r = lock(&shared);
    let mut summary = r.summary.clone();
    summary.rejected = r.intake.rejected();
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
    let brain = Brain::of(config, k, &spec).context("building the agent's law")?;
    if let Some(liar) = &brain.liar {
        for (from, to) in liar.spans() {
            tracing::warn!(agent_id = k, from_tick = from, to_tick = to, "this agent moves wrong on purpose (a `wrong-law` fault, or --law in a failover run)");
        }
    }
    Ok((brain, spec.name()))
}

/// The agent's publisher of its commands (which carry its telemetry): droppable, in every
/// mode, because it is put from Zenoh's callback on the agent's only worker ([`Responder`]).
/// Lockstep at `DataHigh`, realtime at `RealTime`: above a flood at the default priority.
///
/// Realtime commands are express; lockstep ones are batched. A router forwards every
/// agent's command into its one queue to the world, and an express message takes a batch
/// of that queue to itself: a large team's express commands at once overflowed its 16
/// batches, and the world asked again for a lost command on nearly every tick. Batched,
/// they share batches and none is lost (BENCHMARKS.md, "Numbers behind the code").
fn publishers(
    session: &zenoh::Session,
    keys: &Keys,
    k: usize,
    realtime: bool,
) -> Result<Publisher<'static>> {
    let priority = if realtime {
        Priority::RealTime
    } else {
        Priority::DataHigh
    };
    let cmd_pub = session
        .declare_publisher(keys.cmd(k))
        .encoding(wire_encoding())
        .congestion_control(CongestionControl::Drop)
        .priority(priority)
        .express(realtime)
        .wait()
        .map_err(ZenohError::from)?;
    Ok(cmd_pub)
}
