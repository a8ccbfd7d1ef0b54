//! A lockstep run through a Zenoh router: telling an agent's loss from the router's.
//!
//! When the router goes, the world's session drops its router face first and only then
//! reports every token it knew through it as gone; `session.info().routers_zid()` still
//! lists the dead router for a while after that (its transport is removed last). So a
//! vanished token alone does not say who was lost, and neither does `routers_zid()`. The
//! world asks: a liveliness query through the session ([`Link::probe`]). With no
//! router face it is answered at once by the session alone, which knows only its own token;
//! through a live router it is answered by the router, authoritatively, with every token of
//! the swarm it holds. An agent counts as lost only when the router answered and did not
//! list it. Anything else is a router outage, ridden out by [`crate::outage`].
//!
//! All of it goes through the [`Link`] trait, so the decisions can be driven in-process.

use std::time::Duration;

use enclose_core::keys::Role;

use crate::link::{Link, Probe, RouterId};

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
    pub(crate) routers: Vec<RouterId>,
    /// How long a liveliness query may take.
    probe_timeout: Duration,
    /// Wait for a monitor after an outage.
    pub(crate) with_monitor: bool,
    /// How long to wait for the router and every agent after an outage.
    pub(crate) reconnect_timeout: Duration,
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
    pub(crate) fn whole(&self, link: &impl Link, n: usize) -> Option<bool> {
        let probe = link.probe(self.probe_timeout);
        (probe.finished && !probe.others.is_empty()).then(|| {
            (0..n).all(|k| probe.has(Role::Agent, k))
                && (!self.with_monitor || probe.others.iter().any(|t| t.0 == Role::Monitor))
        })
    }
}
