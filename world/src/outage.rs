//! A lockstep run through a Zenoh router, when the router is lost: the world waits until
//! the router answers again with every agent and every route is back, and the tick goes on
//! (its observations sent again to whoever had not answered, by [`crate::lockstep`]). Who
//! was lost is told by [`crate::router`].

use std::collections::VecDeque;
use std::time::Duration;

use crate::error::RouterGone;
use crate::link::{Event, Link};
use crate::world::World;

/// How long to wait before asking the router again while the swarm looks whole but the
/// router has not yet answered for every agent.
const REPROBE: Duration = Duration::from_millis(50);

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
                    self.presence
                        .note(&mut self.summary, tick, role, id, present)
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
