//! The world's Zenoh side: one publisher per agent's observation key, the state publisher,
//! the manifest queryable, the command subscriber and the liveliness watchers. Everything
//! that arrives becomes an [`Event`] on one channel, so the loops wait on one thing.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use enclose_core::keys::{Keys, Role};
use enclose_core::session::wire_encoding;
use enclose_core::wire::{self, Command, Header, Limits, Manifest, NodeId, RunKey};
use enclose_core::Vec2;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::query::Queryable;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::intake::{CommandIntake, Dropped};

/// Something the world heard. Bad and replayed commands never become events: the
/// [`CommandIntake`] counts and drops them in Zenoh's callback.
#[derive(Debug)]
pub enum Event {
    /// A sealed command on `cmd/<agent_id>` from that agent, newer than any it sent before.
    Command {
        /// The key's (and sender's) agent id.
        agent_id: usize,
        /// The command.
        command: Command,
        /// When it arrived.
        received: Instant,
    },
    /// A liveliness token appeared (`present`) or vanished.
    Liveliness {
        /// Whose.
        role: Role,
        /// Id within the role.
        id: usize,
        /// Appeared or vanished.
        present: bool,
    },
}

/// How the world publishes: nothing may be dropped in lockstep; in realtime the newest
/// observation is the only one that matters.
#[derive(Debug, Clone, Copy)]
pub struct Qos {
    /// Congestion control for observations and state.
    pub congestion: CongestionControl,
    /// Priority of observations.
    pub priority: Priority,
}

/// The world's open Zenoh declarations.
pub struct WorldLink {
    session: Session,
    key: RunKey,
    obs: Vec<Publisher<'static>>,
    obs_keys: Vec<String>,
    state_key: String,
    intake: Arc<CommandIntake>,
    state: Publisher<'static>,
    events: Receiver<Event>,
    tick: Arc<AtomicU64>,
    _manifest: Queryable<()>,
    _commands: Subscriber<()>,
    _agents: Subscriber<()>,
    _monitors: Subscriber<()>,
    _injectors: Subscriber<()>,
    _target: Option<Subscriber<()>>,
    external: Arc<ExternalTarget>,
    _token: LivelinessToken,
    buf: Vec<u8>,
}

fn liveliness_watcher(
    session: &Session,
    keys: &Keys,
    role: Role,
    tx: Sender<Event>,
) -> Result<Subscriber<()>> {
    session
        .liveliness()
        .declare_subscriber(keys.alive_role(role))
        .history(true)
        .callback(move |sample| {
            if let Some(id) = Keys::trailing_id(sample.key_expr().as_str()) {
                let present = sample.kind() == SampleKind::Put;
                let _ = tx.send(Event::Liveliness { role, id, present });
            }
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| {
            format!(
                "declaring the liveliness subscriber for {}",
                keys.alive_role(role)
            )
        })
}

/// The newest position an outside program published for an `external` target.
#[derive(Debug, Default)]
struct ExternalTarget {
    newest: Mutex<Option<Vec2>>,
    rejected: AtomicU64,
}

impl ExternalTarget {
    /// Take a JSON `[x, y]` or `{"x": .., "y": ..}` of finite numbers; count anything else.
    fn offer(&self, bytes: &[u8]) {
        match enclose_core::target::parse_external(bytes) {
            Some(p) => *self.newest.lock().unwrap_or_else(|e| e.into_inner()) = Some(p),
            None => {
                let n = self.rejected.fetch_add(1, Ordering::Relaxed) + 1;
                if n <= 5 || n % 100 == 0 {
                    tracing::warn!(rejected = n, "rejected an external target position: expected JSON [x, y] or {{\"x\": .., \"y\": ..}} of finite numbers");
                }
            }
        }
    }
}

impl WorldLink {
    /// Declare everything. The liveliness token comes last, so that whoever sees it can
    /// already query the manifest and reach our subscribers. Every message is sealed with
    /// the manifest's run key; `limits` bounds what the command keys let in.
    pub fn open(
        session: &Session,
        keys: &Keys,
        manifest: Manifest,
        qos: Qos,
        external_target: bool,
        limits: Limits,
    ) -> Result<Self> {
        let n = manifest.n_agents as usize;
        let key = manifest.run_key;
        let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
        let (tx, events) = mpsc::channel();
        let mut obs = Vec::with_capacity(n);
        for k in 0..n {
            obs.push(
                session
                    .declare_publisher(keys.obs(k))
                    .encoding(wire_encoding())
                    .congestion_control(qos.congestion)
                    .priority(qos.priority)
                    .express(true)
                    .wait()
                    .map_err(z)
                    .with_context(|| format!("declaring publisher {}", keys.obs(k)))?,
            );
        }
        // Above the default priority, like the observations: a flood of messages at the
        // default priority shares no queue with the truth.
        let state = session
            .declare_publisher(keys.state())
            .encoding(wire_encoding())
            .congestion_control(qos.congestion)
            .priority(qos.priority)
            .express(true)
            .wait()
            .map_err(z)
            .context("declaring the state publisher")?;

        let tick = Arc::new(AtomicU64::new(0));
        let served_tick = tick.clone();
        let manifest_key = keys.manifest();
        let manifest_queryable = session
            .declare_queryable(keys.manifest())
            .callback(move |query| {
                let mut m = manifest.clone();
                m.header = Header::new(NodeId::World, served_tick.load(Ordering::Relaxed), 0);
                match wire::encode_manifest(&m) {
                    Ok(bytes) => {
                        if let Err(e) = query
                            .reply(manifest_key.clone(), bytes)
                            .encoding(wire_encoding())
                            .wait()
                        {
                            tracing::warn!("could not answer a manifest query: {e}");
                        }
                    }
                    Err(e) => tracing::error!("could not encode the manifest: {e}"),
                }
            })
            .wait()
            .map_err(z)
            .context("declaring the manifest queryable")?;

        let intake = Arc::new(CommandIntake::new(key, limits));
        let gate = intake.clone();
        let cmd_tx = tx.clone();
        let commands = session
            .declare_subscriber(keys.cmd_all())
            .callback(move |sample| {
                let received = Instant::now();
                let payload = sample.payload().to_bytes();
                if let Some((agent_id, command)) = gate.admit(sample.key_expr().as_str(), &payload)
                {
                    let _ = cmd_tx.send(Event::Command {
                        agent_id,
                        command,
                        received,
                    });
                }
            })
            .wait()
            .map_err(z)
            .context("declaring the command subscriber")?;
        let external = Arc::new(ExternalTarget::default());
        let target = if external_target {
            let sink = external.clone();
            Some(
                session
                    .declare_subscriber(keys.target())
                    .callback(move |sample| sink.offer(&sample.payload().to_bytes()))
                    .wait()
                    .map_err(z)
                    .context("declaring the external target's subscriber")?,
            )
        } else {
            None
        };
        let agents = liveliness_watcher(session, keys, Role::Agent, tx.clone())?;
        let monitors = liveliness_watcher(session, keys, Role::Monitor, tx.clone())?;
        let injectors = liveliness_watcher(session, keys, Role::Injector, tx)?;
        let token = session
            .liveliness()
            .declare_token(keys.alive(Role::World, 0))
            .wait()
            .map_err(z)
            .context("declaring the world's liveliness token")?;
        Ok(Self {
            session: session.clone(),
            key,
            obs_keys: (0..n).map(|k| keys.obs(k)).collect(),
            state_key: keys.state(),
            intake,
            obs,
            state,
            events,
            tick,
            _manifest: manifest_queryable,
            _commands: commands,
            _agents: agents,
            _monitors: monitors,
            _injectors: injectors,
            _target: target,
            external,
            _token: token,
            buf: Vec::with_capacity(256),
        })
    }

    /// The next event, or `None` once `deadline` has passed.
    pub fn next_event(&self, deadline: Instant) -> Option<Event> {
        let wait = deadline.saturating_duration_since(Instant::now());
        match self.events.recv_timeout(wait) {
            Ok(e) => Some(e),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => None,
        }
    }

    /// An event if one is already waiting.
    pub fn try_event(&self) -> Option<Event> {
        self.events.try_recv().ok()
    }

    /// The newest external target position, and how many were rejected so far.
    pub fn external_target(&self) -> (Option<Vec2>, u64) {
        let newest = *self
            .external
            .newest
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        (newest, self.external.rejected.load(Ordering::Relaxed))
    }

    /// The bad, replayed and duplicated commands the intake dropped so far.
    pub fn dropped(&self) -> Dropped {
        self.intake.dropped()
    }

    /// Whether the session is connected to a Zenoh router now.
    pub fn has_router(&self) -> bool {
        self.session.info().routers_zid().wait().next().is_some()
    }

    /// Tell the manifest queryable which tick we are at.
    pub fn set_tick(&self, tick: u64) {
        self.tick.store(tick, Ordering::Relaxed);
    }

    /// Publish agent k's observation.
    pub fn publish_obs(&mut self, agent_id: usize, obs: &wire::Observation) -> Result<()> {
        wire::encode_into(obs, &self.key, &self.obs_keys[agent_id], &mut self.buf)?;
        self.obs[agent_id]
            .put(self.buf.as_slice())
            .wait()
            .map_err(|e| anyhow::anyhow!("{e}"))
            .with_context(|| format!("publishing the observation of agent {agent_id}"))
    }

    /// Publish the truth.
    pub fn publish_state(&mut self, state: &wire::State) -> Result<()> {
        wire::encode_into(state, &self.key, &self.state_key, &mut self.buf)?;
        if state.last {
            // The last state ends the monitor's watch: it is never dropped, in any mode.
            return self
                .session
                .put(self.state.key_expr().clone(), self.buf.as_slice())
                .encoding(wire_encoding())
                .congestion_control(CongestionControl::Block)
                .priority(self.state.priority())
                .express(true)
                .wait()
                .map_err(|e| anyhow::anyhow!("{e}"))
                .context("publishing the last state");
        }
        self.state
            .put(self.buf.as_slice())
            .wait()
            .map_err(|e| anyhow::anyhow!("{e}"))
            .context("publishing the state")
    }

    /// Wait until every observation publisher and the state publisher (if `with_state`)
    /// has a matching subscriber, or `deadline`. Returns the agent ids still unmatched.
    pub fn wait_matching(&self, with_state: bool, deadline: Instant) -> Result<Vec<usize>> {
        let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
        let mut unmatched = Vec::new();
        for (k, p) in self.obs.iter().enumerate() {
            if !wait_publisher_matched(p, deadline).map_err(z)? {
                unmatched.push(k);
            }
        }
        if with_state && !wait_publisher_matched(&self.state, deadline).map_err(z)? {
            anyhow::bail!("no subscriber on the state key before the start-up deadline");
        }
        Ok(unmatched)
    }
}

fn wait_publisher_matched(p: &Publisher<'static>, deadline: Instant) -> zenoh::Result<bool> {
    if p.matching_status().wait()?.matching() {
        return Ok(true);
    }
    let listener = p.matching_listener().wait()?;
    if p.matching_status().wait()?.matching() {
        return Ok(true);
    }
    loop {
        let wait = deadline.saturating_duration_since(Instant::now());
        if wait.is_zero() {
            return Ok(false);
        }
        match listener.recv_timeout(wait.min(Duration::from_millis(500)))? {
            Some(status) if status.matching() => return Ok(true),
            _ => {}
        }
    }
}
