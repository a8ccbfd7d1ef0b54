//! A lockstep run through a Zenoh router: telling an agent's loss from the router's, and
//! riding out the router's.
//!
//! When the router goes, the world's session drops its router face first and only then
//! reports every token it knew through it as gone; `session.info().routers_zid()` still
//! lists the dead router for a while after that (its transport is removed last). So a
//! vanished token alone does not say who was lost, and neither does `routers_zid()`. The
//! world asks: a liveliness query through the session ([`Link::probe`]). With no
//! router face it is answered at once by the session alone, which knows only its own token;
//! through a live router it is answered by the router, authoritatively, with every token of
//! the swarm it holds. An agent counts as lost only when the router answered and did not
//! list it. Anything else is a router outage: the world waits until the router and every
//! agent are back (`World::ride_out`) and then sends the tick's observations again.
//!
//! All of it goes through the [`Link`] trait, so the decisions can be driven in-process.

use std::collections::VecDeque;
use std::time::Duration;

use enclose_core::keys::Role;

use crate::link::{Event, Link, Probe, RouterId};
use crate::world::World;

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

/// The world's view of its router in a lockstep run through one.
#[derive(Debug, Clone)]
pub(crate) struct RouterWatch {
    /// The routers of the session when the swarm was last whole.
    routers: Vec<RouterId>,
    /// How long a liveliness query may take.
    probe_timeout: Duration,
    /// Wait for a monitor after an outage.
    with_monitor: bool,
    /// How long to wait for the router and every agent after an outage.
    reconnect_timeout: Duration,
}

impl RouterWatch {
    /// Watch the router `link` is connected to now.
    pub(crate) fn new(
        link: &impl Link,
        with_monitor: bool,
        probe_timeout: Duration,
        reconnect_timeout: Duration,
    ) -> Self {
        Self {
            routers: link.routers(),
            probe_timeout,
            with_monitor,
            reconnect_timeout,
        }
    }

    /// Whether the session lists a router at all (a cheap first check; it lags a loss).
    pub(crate) fn listed(&self, link: &impl Link) -> bool {
        !link.routers().is_empty()
    }

    /// Whether `probe` is the answer of the router we know: finished, with a token only a
    /// router can have given, and the same router still there.
    fn router_answered(&self, probe: &Probe) -> bool {
        probe.finished && !probe.others.is_empty() && probe.routers == self.routers
    }

    /// Agent `agent`'s token vanished: ask the router whether the agent or the router is
    /// gone.
    pub(crate) fn agent_vanished(&self, link: &impl Link, agent: usize) -> Verdict {
        let probe = link.probe(self.probe_timeout);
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
    pub(crate) fn router_answers(&self, link: &impl Link) -> bool {
        let probe = link.probe(self.probe_timeout);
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
    fn whole(&self, link: &impl Link, n: usize) -> Option<bool> {
        let probe = link.probe(self.probe_timeout);
        (probe.finished && !probe.others.is_empty()).then(|| {
            (0..n).all(|k| probe.has(Role::Agent, k))
                && (!self.with_monitor || probe.others.iter().any(|t| t.0 == Role::Monitor))
        })
    }
}

impl<L: Link> World<L> {
    /// The router is gone: wait until it answers again with every agent (and the monitor,
    /// if we wait for one) and every route is back, so that no tick runs on a broken
    /// swarm. Liveliness changes meanwhile go into who is there; commands that arrive are
    /// returned for the tick to take. If the router answers but some agents do not come
    /// back within the reconnect timeout, the run goes on without them (they count as
    /// gone); if the router itself does not, the run cannot go on.
    pub(crate) fn ride_out(&mut self, tick: u64) -> Result<VecDeque<Event>, RouterGone> {
        let mut held = VecDeque::new();
        let Some(router) = self.router.as_mut() else {
            return Ok(held);
        };
        let lost = self.link.now();
        tracing::warn!(
            tick,
            "lost the Zenoh router: waiting up to {:?} for it and for every agent",
            router.reconnect_timeout
        );
        let deadline = lost + router.reconnect_timeout;
        let n = self.presence.agents.len();
        let mut next_probe = lost;
        loop {
            let presence = &self.presence;
            let looks_whole = presence.missing_agents().is_empty()
                && (!router.with_monitor || !presence.monitors.is_empty());
            let now = self.link.now();
            if (looks_whole && now >= next_probe) || now >= deadline {
                let whole = router.whole(&self.link, n);
                if whole == Some(true) {
                    break;
                }
                if now >= deadline {
                    // Long after a loss the session's list of routers is accurate: it
                    // tells a router that answers with nobody else from no router.
                    if whole.is_none() && !router.listed(&self.link) {
                        return Err(RouterGone {
                            tick,
                            waited: router.reconnect_timeout,
                        });
                    }
                    tracing::warn!(
                        tick,
                        missing_agents = ?presence.missing_agents(),
                        monitor = !presence.monitors.is_empty(),
                        "the router is back but not the whole swarm after {:?}: going on without the missing",
                        router.reconnect_timeout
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
            match self.link.next_event(wake) {
                Some(Event::Liveliness { role, id, present }) => {
                    (self.presence).note(&mut self.summary, tick, role, id, present)
                }
                Some(command @ Event::Command { .. }) => held.push_back(command),
                None => {}
            }
        }
        // Tokens come back before routes may: every observation and the state must reach
        // their subscribers again before the tick goes on.
        match self.link.wait_matching(router.with_monitor, deadline) {
            Ok(unmatched) if unmatched.is_empty() => {}
            Ok(unmatched) => tracing::warn!(
                ?unmatched,
                "after the outage these agents have no route for their observations yet"
            ),
            Err(e) => tracing::warn!("after the outage: {e}"),
        }
        router.routers = self.link.routers();
        let secs = self.link.now().duration_since(lost).as_secs_f64();
        tracing::info!(tick, "the swarm is whole again after {secs:.3} s");
        self.summary.router_outages.push((tick, secs));
        Ok(held)
    }
}
