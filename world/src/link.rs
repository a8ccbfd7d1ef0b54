//! What the world's loops need from outside, as one small trait: publish an observation and
//! the state, wait for the next event until a deadline, ask the router who is there, and
//! read the wall clock. [`crate::zenoh_link::WorldLink`] implements it over Zenoh; tests
//! drive the loops in-process through a fake (`world/tests/fake/mod.rs`).

use std::time::{Duration, Instant};

use enclose_core::keys::Role;
use enclose_core::wire::{Command, Observation, State, WireError};
use enclose_core::Vec2;

use crate::intake::Dropped;

/// Something the world heard. Bad and replayed commands never become events: the
/// [`crate::intake::CommandIntake`] counts and drops them before they are queued.
#[derive(Debug, Clone, PartialEq)]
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
        role: Role,
        /// Id within the role.
        id: usize,
        /// Appeared or vanished.
        present: bool,
    },
}

/// A Zenoh router, by its id (only compared for equality).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RouterId(pub [u8; 16]);

/// One liveliness query through the session: who answered, and whose tokens came back.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Probe {
    /// The query was finished (not cut by its timeout).
    pub finished: bool,
    /// Tokens in the answer, other than the world's own.
    pub others: Vec<(Role, usize)>,
    /// The routers the session is connected to, read after the answer, sorted.
    pub routers: Vec<RouterId>,
}

impl Probe {
    /// Whether the answer holds the token of `id` in `role`.
    pub fn has(&self, role: Role, id: usize) -> bool {
        self.others.contains(&(role, id))
    }
}

/// The link could not do what it was asked.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// Zenoh refused (a declaration, a put, a matching status).
    #[error("{what}: {detail}")]
    Zenoh {
        /// What the world was doing.
        what: String,
        /// Zenoh's message.
        detail: String,
    },
    /// A message could not be encoded.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// Nobody subscribed to the state before the deadline.
    #[error("no subscriber on the state key before the start-up deadline")]
    NoStateSubscriber,
}

/// Everything the world's loops need from outside: the network and, for the realtime
/// clock, the wall clock. Nothing else of Zenoh reaches the loops.
pub trait Link {
    /// The world is at `tick` (the manifest served to whoever joins says so).
    fn set_tick(&self, tick: u64);

    /// Publish agent `agent_id`'s observation.
    fn publish_observation(&mut self, agent_id: usize, obs: &Observation) -> Result<(), LinkError>;

    /// Publish the truth (the last state is never dropped).
    fn publish_state(&mut self, state: &State) -> Result<(), LinkError>;

    /// The next event, or `None` once `deadline` has passed (an event already waiting if
    /// `deadline` is now or past).
    fn next_event(&mut self, deadline: Instant) -> Option<Event>;

    /// Like [`Link::next_event`], for a waiter that needs `commands` more commands: the link
    /// may hold commands back until that many are in (or anything else comes, or the
    /// deadline passes), so that a lockstep tick wakes the world once rather than once per
    /// agent ([`crate::mailbox`]).
    fn next_event_for(&mut self, deadline: Instant, commands: usize) -> Option<Event> {
        let _ = commands;
        self.next_event(deadline)
    }

    /// Wait until every observation publisher, and the state publisher if `with_state`,
    /// has a matching subscriber, or `deadline`. Returns the agents still unmatched.
    fn wait_matching(
        &mut self,
        with_state: bool,
        deadline: Instant,
    ) -> Result<Vec<usize>, LinkError>;

    /// The newest position published for an `external` target, and how many were rejected.
    fn external_target(&self) -> (Option<Vec2>, u64) {
        (None, 0)
    }

    /// The bad, replayed and duplicated commands dropped before they became events.
    fn dropped(&self) -> Dropped {
        Dropped::default()
    }

    /// The routers the session is connected to now, sorted (empty: no router). The list
    /// lags a router's loss (the world's `router` module says how it copes).
    fn routers(&self) -> Vec<RouterId>;

    /// Ask through the session for every token of the swarm, waiting at most `timeout`.
    fn probe(&self, timeout: Duration) -> Probe;

    /// The wall clock now.
    fn now(&self) -> Instant {
        Instant::now()
    }

    /// Sleep until `when` (the realtime clock's next tick).
    fn sleep_until(&mut self, when: Instant) {
        std::thread::sleep(when.saturating_duration_since(Instant::now()));
    }
}
