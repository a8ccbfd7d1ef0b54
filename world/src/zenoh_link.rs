//! The world's Zenoh side, [`WorldLink`]: one publisher per agent's observation key, the
//! state publisher, the manifest queryable, the command subscriber and the liveliness
//! watchers. Everything that arrives becomes an [`Event`] on one channel, so the loops wait
//! on one thing; they reach it only through the [`Link`] trait.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use enclose_core::config::ClockMode;
use enclose_core::keys::{Keys, Role, Topic};
use enclose_core::wire::{self, Header, Limits, Manifest, NodeId, RunKey};
use enclose_core::Vec2;
use enclose_node::intake::Rejections;
use enclose_node::session::wire_encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::query::Queryable;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::intake::{CommandIntake, Dropped};
use crate::link::{Event, Link, LinkError, Probe, RouterId};
use crate::mailbox::Mailbox;
use crate::recent::RecentStates;

/// How the world publishes: nothing may be dropped in lockstep; in realtime the newest
/// observation is the only one that matters.
#[derive(Debug, Clone, Copy)]
pub struct Qos {
    /// Congestion control for observations and state.
    pub congestion: CongestionControl,
    /// Priority of observations.
    pub priority: Priority,
    /// Whether observations are express (each sent in a batch of its own at once) rather
    /// than batched with whatever else waits for the same link. The state always is.
    pub express_observations: bool,
}

impl Qos {
    /// Lockstep: block, above the default priority, observations batched; realtime: drop,
    /// at `RealTime`, express.
    ///
    /// Batched lockstep observations: through a router the world's n observations of a
    /// tick share one link, and as express messages each took one of its transmit queue's
    /// 2 batches, so the world's put blocked until the last-but-one was written out. Batched,
    /// they go out in a few writes, faster through a router and no slower peer to peer
    /// (BENCHMARKS.md, "Numbers behind the code").
    pub fn of(mode: ClockMode) -> Self {
        match mode {
            ClockMode::Lockstep => Self {
                congestion: CongestionControl::Block,
                priority: Priority::DataHigh,
                express_observations: false,
            },
            ClockMode::Realtime => Self {
                congestion: CongestionControl::Drop,
                priority: Priority::RealTime,
                express_observations: true,
            },
        }
    }
}

/// A Zenoh error, with what the world was doing.
fn zenoh_error(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> LinkError {
    let what = what.into();
    move |e| LinkError::Zenoh {
        what,
        detail: e.to_string(),
    }
}

/// The world's open Zenoh declarations.
pub struct WorldLink {
    session: Session,
    keys: Keys,
    key: RunKey,
    obs: Vec<Publisher<'static>>,
    obs_keys: Vec<String>,
    state_key: String,
    intake: Arc<CommandIntake>,
    state: Publisher<'static>,
    events: Arc<Mailbox>,
    tick: Arc<AtomicU64>,
    _manifest: Queryable<()>,
    recent: Arc<Mutex<RecentStates>>,
    _recent: Queryable<()>,
    _commands: Subscriber<()>,
    _watchers: [Subscriber<()>; 3],
    _target: Option<Subscriber<()>>,
    external: Arc<ExternalTarget>,
    _token: LivelinessToken,
    buf: Vec<u8>,
}

/// Every token of `role` coming and going, as events on `tx`.
fn liveliness_watcher(
    session: &Session,
    keys: &Keys,
    role: Role,
    tx: Arc<Mailbox>,
) -> Result<Subscriber<()>, LinkError> {
    session
        .liveliness()
        .declare_subscriber(keys.alive_role(role))
        .history(true)
        .callback(move |sample| {
            if let Some(id) = Keys::trailing_id(sample.key_expr().as_str()) {
                let present = sample.kind() == SampleKind::Put;
                tx.push(Event::Liveliness { role, id, present });
            }
        })
        .wait()
        .map_err(zenoh_error(format!(
            "declaring the liveliness subscriber for {}",
            keys.alive_role(role)
        )))
}

/// A publisher of our postcard messages on `key` (`what` names it in an error).
fn publisher(
    session: &Session,
    key: String,
    qos: Qos,
    express: bool,
    what: String,
) -> Result<Publisher<'static>, LinkError> {
    session
        .declare_publisher(key)
        .encoding(wire_encoding())
        .congestion_control(qos.congestion)
        .priority(qos.priority)
        .express(express)
        .wait()
        .map_err(zenoh_error(what))
}

/// The manifest, served with the tick the world is at.
fn manifest_queryable(
    session: &Session,
    keys: &Keys,
    manifest: Manifest,
    tick: Arc<AtomicU64>,
) -> Result<Queryable<()>, LinkError> {
    let manifest_key = keys.manifest();
    session
        .declare_queryable(keys.manifest())
        .callback(move |query| {
            let mut m = manifest.clone();
            m.header = Header::new(NodeId::World, tick.load(Ordering::Relaxed), 0);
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
        .map_err(zenoh_error("declaring the manifest queryable"))
}

/// The ring of recent states, served one reply per state, oldest first.
fn recent_queryable(
    session: &Session,
    keys: &Keys,
    recent: Arc<Mutex<RecentStates>>,
) -> Result<Queryable<()>, LinkError> {
    let key = keys.recent_states();
    session
        .declare_queryable(keys.recent_states())
        .callback(move |query| {
            // Copied out, so that the world's next state never waits for the replies.
            let states = recent.lock().unwrap_or_else(|e| e.into_inner()).copies();
            tracing::info!(
                states = states.len(),
                "a monitor asked for the recent states"
            );
            for bytes in states {
                if let Err(e) = query
                    .reply(key.clone(), bytes)
                    .encoding(wire_encoding())
                    .wait()
                {
                    tracing::warn!("could not answer a query for the recent states: {e}");
                    return;
                }
            }
        })
        .wait()
        .map_err(zenoh_error("declaring the recent states' queryable"))
}

/// Every command key, through `intake` (in Zenoh's callback), as events on `tx`.
fn command_subscriber(
    session: &Session,
    keys: &Keys,
    intake: Arc<CommandIntake>,
    tx: Arc<Mailbox>,
) -> Result<Subscriber<()>, LinkError> {
    session
        .declare_subscriber(keys.cmd_all())
        .callback(move |sample| {
            let received = Instant::now();
            let payload = sample.payload().to_bytes();
            if let Some((agent_id, command)) = intake.admit(sample.key_expr().as_str(), &payload) {
                tx.push(Event::Command {
                    agent_id,
                    command,
                    received,
                });
            }
        })
        .wait()
        .map_err(zenoh_error("declaring the command subscriber"))
}

/// The newest position an outside program published for an `external` target.
#[derive(Debug, Default)]
struct ExternalTarget {
    newest: Mutex<Option<Vec2>>,
    rejected: Rejections,
}

impl ExternalTarget {
    /// Take a JSON `[x, y]` or `{"x": .., "y": ..}` of finite numbers; count anything else.
    fn offer(&self, bytes: &[u8]) {
        match enclose_core::target::parse_external(bytes) {
            Some(p) => *self.newest.lock().unwrap_or_else(|e| e.into_inner()) = Some(p),
            None => {
                if let Some(n) = self.rejected.count() {
                    tracing::warn!(rejected = n, "rejected an external target position: expected JSON [x, y] or {{\"x\": .., \"y\": ..}} of finite numbers");
                }
            }
        }
    }

    /// Listen on the target key.
    fn subscribe(
        self: &Arc<Self>,
        session: &Session,
        keys: &Keys,
    ) -> Result<Subscriber<()>, LinkError> {
        let sink = self.clone();
        session
            .declare_subscriber(keys.target())
            .callback(move |sample| sink.offer(&sample.payload().to_bytes()))
            .wait()
            .map_err(zenoh_error("declaring the external target's subscriber"))
    }
}

impl WorldLink {
    /// Declare everything. The liveliness token comes last, so that whoever sees it can
    /// already query the manifest and reach our subscribers. Every message is sealed with
    /// the manifest's run key; `limits` bounds what the command keys let in; the last
    /// `recent` states are kept for a monitor that takes over ([`RecentStates`]).
    pub fn open(
        session: &Session,
        keys: &Keys,
        manifest: Manifest,
        qos: Qos,
        external_target: bool,
        limits: Limits,
        recent: usize,
    ) -> Result<Self, LinkError> {
        let n = manifest.n_agents as usize;
        let key = manifest.run_key;
        let events = Arc::new(Mailbox::default());
        let tx = events.clone();
        let obs = (0..n)
            .map(|k| {
                publisher(
                    session,
                    keys.obs(k),
                    qos,
                    qos.express_observations,
                    format!("declaring publisher {}", keys.obs(k)),
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        // Above the default priority, like the observations: a flood of messages at the
        // default priority shares no queue with the truth.
        let state = publisher(
            session,
            keys.state(),
            qos,
            true,
            "declaring the state publisher".into(),
        )?;
        let tick = Arc::new(AtomicU64::new(0));
        let manifest = manifest_queryable(session, keys, manifest, tick.clone())?;
        let recent = Arc::new(Mutex::new(RecentStates::new(recent)));
        let recent_answers = recent_queryable(session, keys, recent.clone())?;
        let intake = Arc::new(CommandIntake::new(key, limits));
        let commands = command_subscriber(session, keys, intake.clone(), tx.clone())?;
        let external = Arc::new(ExternalTarget::default());
        let target = if external_target {
            Some(external.subscribe(session, keys)?)
        } else {
            None
        };
        let watchers = [
            liveliness_watcher(session, keys, Role::Agent, tx.clone())?,
            liveliness_watcher(session, keys, Role::Monitor, tx.clone())?,
            liveliness_watcher(session, keys, Role::Injector, tx)?,
        ];
        let token = session
            .liveliness()
            .declare_token(keys.alive(Role::World, 0))
            .wait()
            .map_err(zenoh_error("declaring the world's liveliness token"))?;
        Ok(Self {
            session: session.clone(),
            keys: keys.clone(),
            key,
            obs_keys: (0..n).map(|k| keys.obs(k)).collect(),
            state_key: keys.state(),
            intake,
            obs,
            state,
            events,
            tick,
            _manifest: manifest,
            recent,
            _recent: recent_answers,
            _commands: commands,
            _watchers: watchers,
            _target: target,
            external,
            _token: token,
            buf: Vec::with_capacity(256),
        })
    }
}

impl Link for WorldLink {
    fn set_tick(&self, tick: u64) {
        self.tick.store(tick, Ordering::Relaxed);
    }

    fn publish_observation(
        &mut self,
        agent_id: usize,
        obs: &wire::Observation,
    ) -> Result<(), LinkError> {
        wire::encode_into(obs, &self.key, &self.obs_keys[agent_id], &mut self.buf)?;
        self.obs[agent_id]
            .put(self.buf.as_slice())
            .wait()
            .map_err(zenoh_error(format!(
                "publishing the observation of agent {agent_id}"
            )))
    }

    fn publish_state(&mut self, state: &wire::State) -> Result<(), LinkError> {
        wire::encode_into(state, &self.key, &self.state_key, &mut self.buf)?;
        self.recent
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .keep(&self.buf);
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
                .map_err(zenoh_error("publishing the last state"));
        }
        self.state
            .put(self.buf.as_slice())
            .wait()
            .map_err(zenoh_error("publishing the state"))
    }

    fn next_event(&mut self, deadline: Instant) -> Option<Event> {
        self.events.next(deadline, 1)
    }

    fn next_event_for(&mut self, deadline: Instant, commands: usize) -> Option<Event> {
        self.events.next(deadline, commands)
    }

    fn wait_matching(
        &mut self,
        with_state: bool,
        deadline: Instant,
    ) -> Result<Vec<usize>, LinkError> {
        let matching = "waiting for the subscribers of the observations and the state";
        let mut unmatched = Vec::new();
        for (k, p) in self.obs.iter().enumerate() {
            if !wait_publisher_matched(p, deadline).map_err(zenoh_error(matching))? {
                unmatched.push(k);
            }
        }
        if with_state
            && !wait_publisher_matched(&self.state, deadline).map_err(zenoh_error(matching))?
        {
            return Err(LinkError::NoStateSubscriber);
        }
        Ok(unmatched)
    }

    fn external_target(&self) -> (Option<Vec2>, u64) {
        let newest = *self
            .external
            .newest
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        (newest, self.external.rejected.get())
    }

    fn dropped(&self) -> Dropped {
        self.intake.dropped()
    }

    fn routers(&self) -> Vec<RouterId> {
        let mut r: Vec<RouterId> = self
            .session
            .info()
            .routers_zid()
            .wait()
            .map(|id| RouterId(id.to_le_bytes()))
            .collect();
        r.sort();
        r
    }

    fn probe(&self, timeout: Duration) -> Probe {
        let replies = match self
            .session
            .liveliness()
            .get(self.keys.alive_all())
            .timeout(timeout)
            .wait()
        {
            Ok(r) => r,
            Err(e) => {
                tracing::warn!("could not ask the router who is there: {e}");
                return Probe::default();
            }
        };
        let mut probe = Probe {
            finished: true,
            ..Probe::default()
        };
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => match self.keys.topic(sample.key_expr().as_str()) {
                    Some(Topic::Alive(Role::World, _)) => {}
                    Some(Topic::Alive(role, id)) => probe.others.push((role, id)),
                    _ => {}
                },
                // The only error a liveliness query reports is its timeout.
                Err(_) => probe.finished = false,
            }
        }
        probe.routers = self.routers();
        probe
    }
}

/// Wait until `p` has a matching subscriber (true) or `deadline` passes (false).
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
