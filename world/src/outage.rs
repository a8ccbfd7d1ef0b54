//! A lockstep run through a Zenoh router: telling an agent's loss from the router's, and
//! riding out the router's.
//!
//! When the router goes, the world's session drops its router face first and only then
//! reports every token it knew through it as gone; `session.info().routers_zid()` still
//! lists the dead router for a while after that (its transport is removed last). So a
//! vanished token alone does not say who was lost, and neither does `routers_zid()`. The
//! world asks: a liveliness query through the session ([`RouterWatch::probe`]). With no
//! router face it is answered at once by the session alone, which knows only its own token;
//! through a live router it is answered by the router, authoritatively, with every token of
//! the swarm it holds. An agent counts as lost only when the router answered and did not
//! list it. Anything else is a router outage: the world waits until the router and every
//! agent are back ([`RouterWatch::ride_out`]) and then sends the tick's observations again.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use enclose_core::keys::{Keys, Role, Topic};
use zenoh::session::ZenohId;
use zenoh::{Session, Wait};

use crate::link::{Event, WorldLink};
use crate::summary::{Presence, WorldSummary};

/// How long to wait before asking the router again while the swarm looks whole but the
/// router has not yet answered for every agent.
const REPROBE: Duration = Duration::from_millis(50);

/// The router did not come back.
#[derive(Debug, thiserror::Error)]
#[error("lost the Zenoh router at tick {tick} and it did not answer again within {waited:?}: the lockstep run cannot go on")]
pub struct RouterGone {
    /// The tick the world was at.
    pub tick: u64,
    /// How long the world waited.
    pub waited: Duration,
}

/// What the router said of a vanished agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// The router answered without the agent's token: the agent is gone.
    AgentGone,
    /// The router still holds the agent's token.
    AgentThere,
    /// The router did not answer: it is gone (or restarted under us).
    RouterLost,
}

/// One liveliness query through the session: who answered, and whose tokens came back.
#[derive(Debug, Default)]
struct Probe {
    /// The query was finished (not cut by its timeout).
    finished: bool,
    /// Tokens in the answer, other than the world's own.
    others: Vec<(Role, usize)>,
    /// The routers the session is connected to, read after the answer.
    routers: Vec<ZenohId>,
}

impl Probe {
    fn has(&self, role: Role, id: usize) -> bool {
        self.others.contains(&(role, id))
    }
}

/// The world's view of its router in a lockstep run through one.
pub(crate) struct RouterWatch {
    session: Session,
    keys: Keys,
    /// The routers of the session when the swarm was last whole.
    routers: Vec<ZenohId>,
    /// How long a liveliness query may take.
    probe_timeout: Duration,
    /// Wait for a monitor after an outage.
    with_monitor: bool,
    /// How long to wait for the router and every agent after an outage.
    reconnect_timeout: Duration,
}

impl RouterWatch {
    /// Watch the router of `session` (connected now).
    pub(crate) fn new(
        session: &Session,
        keys: &Keys,
        with_monitor: bool,
        probe_timeout: Duration,
        reconnect_timeout: Duration,
    ) -> Self {
        let mut watch = Self {
            session: session.clone(),
            keys: keys.clone(),
            routers: Vec::new(),
            probe_timeout,
            with_monitor,
            reconnect_timeout,
        };
        watch.routers = watch.current_routers();
        watch
    }

    fn current_routers(&self) -> Vec<ZenohId> {
        let mut r: Vec<ZenohId> = self.session.info().routers_zid().wait().collect();
        r.sort();
        r
    }

    /// Whether the session lists a router at all (a cheap first check; it lags a loss).
    pub(crate) fn listed(&self) -> bool {
        self.session.info().routers_zid().wait().next().is_some()
    }

    /// Ask through the session for every token of the swarm.
    fn probe(&self) -> Probe {
        let replies = match self
            .session
            .liveliness()
            .get(self.keys.alive_all())
            .timeout(self.probe_timeout)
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
        probe.routers = self.current_routers();
        probe
    }

    /// Whether `probe` is the answer of the router we know: finished, with a token only a
    /// router can have given, and the same router still there.
    fn router_answered(&self, probe: &Probe) -> bool {
        probe.finished && !probe.others.is_empty() && probe.routers == self.routers
    }

    /// Agent `agent`'s token vanished: ask the router whether the agent or the router is
    /// gone.
    pub(crate) fn agent_vanished(&self, agent: usize) -> Verdict {
        let probe = self.probe();
        let verdict = if !self.router_answered(&probe) {
            Verdict::RouterLost
        } else if probe.has(Role::Agent, agent) {
            Verdict::AgentThere
        } else {
            Verdict::AgentGone
        };
        tracing::debug!(
            agent_id = agent,
            ?verdict,
            tokens = probe.others.len(),
            finished = probe.finished,
            "asked the router about a vanished agent"
        );
        verdict
    }

    /// A live agent's command did not come in time: whether the router still answers (the
    /// miss is real) or not (an outage, to be ridden out).
    pub(crate) fn router_answers(&self) -> bool {
        let probe = self.probe();
        let answered = self.router_answered(&probe);
        if !answered {
            tracing::warn!(
                finished = probe.finished,
                tokens = probe.others.len(),
                "a command timed out and the router does not answer"
            );
        }
        answered
    }

    /// Whether the router answers and holds every agent's token (and a monitor's, if we
    /// wait for one): the swarm is whole again. `None` when the router does not answer.
    fn whole(&self, n: usize) -> Option<bool> {
        let probe = self.probe();
        (probe.finished && !probe.others.is_empty()).then(|| {
            (0..n).all(|k| probe.has(Role::Agent, k))
                && (!self.with_monitor || probe.others.iter().any(|t| t.0 == Role::Monitor))
        })
    }

    /// The router is gone: wait until it answers again with every agent (and the monitor,
    /// if we wait for one) and every route is back, so that no tick runs on a broken
    /// swarm. Liveliness changes meanwhile go into `presence`; commands that arrive are
    /// returned for the tick to take. If the router answers but some agents do not come
    /// back within the reconnect timeout, the run goes on without them (they count as
    /// gone); if the router itself does not, the run cannot go on.
    pub(crate) fn ride_out(
        &mut self,
        link: &mut WorldLink,
        presence: &mut Presence,
        summary: &mut WorldSummary,
        tick: u64,
    ) -> Result<VecDeque<Event>, RouterGone> {
        let lost = Instant::now();
        tracing::warn!(
            tick,
            "lost the Zenoh router: waiting up to {:?} for it and for every agent",
            self.reconnect_timeout
        );
        let deadline = lost + self.reconnect_timeout;
        let n = presence.agents.len();
        let mut held = VecDeque::new();
        let mut next_probe = lost;
        loop {
            let looks_whole = presence.missing_agents().is_empty()
                && (!self.with_monitor || !presence.monitors.is_empty());
            let now = Instant::now();
            if (looks_whole && now >= next_probe) || now >= deadline {
                let whole = self.whole(n);
                if whole == Some(true) {
                    break;
                }
                if now >= deadline {
                    // Long after a loss the session's list of routers is accurate: it
                    // tells a router that answers with nobody else from no router.
                    if whole.is_none() && !self.listed() {
                        return Err(RouterGone {
                            tick,
                            waited: self.reconnect_timeout,
                        });
                    }
                    tracing::warn!(
                        tick,
                        missing_agents = ?presence.missing_agents(),
                        monitor = !presence.monitors.is_empty(),
                        "the router is back but not the whole swarm after {:?}: going on without the missing",
                        self.reconnect_timeout
                    );
                    break;
                }
                next_probe = now + REPROBE;
            }
            let wake = if looks_whole {
                next_probe.min(deadline)
            } else {
                deadline
            };
            match link.next_event(wake) {
                Some(Event::Liveliness { role, id, present }) => {
                    summary.note_liveliness(presence, tick, role, id, present)
                }
                Some(command @ Event::Command { .. }) => held.push_back(command),
                None => {}
            }
        }
        // Tokens come back before routes may: every observation and the state must reach
        // their subscribers again before the tick goes on.
        match link.wait_matching(self.with_monitor, deadline) {
            Ok(unmatched) if unmatched.is_empty() => {}
            Ok(unmatched) => tracing::warn!(
                ?unmatched,
                "after the outage these agents have no route for their observations yet"
            ),
            Err(e) => tracing::warn!("after the outage: {e:#}"),
        }
        self.routers = self.current_routers();
        let secs = lost.elapsed().as_secs_f64();
        tracing::info!(tick, "the swarm is whole again after {secs:.3} s");
        summary.router_outages.push((tick, secs));
        Ok(held)
    }
}
