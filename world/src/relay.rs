//! The agents' telemetry, relayed: every command the world admitted carries its agent's
//! report ([`enclose_core::wire::Report`]); the world keeps it, with the command's header,
//! until its next state carries it to the monitor ([`State::telemetry`]). What is relayed
//! is what the world admitted, before any fault on commands: a command the fault plan drops
//! or delays still told the monitor what its agent made of its observation.
//!
//! [`State::telemetry`]: enclose_core::wire::State::telemetry

use enclose_core::wire::{Command, NodeId, Telemetry, RELAYED_PER_AGENT};

use enclose_node::intake::worth_logging;

/// The telemetry waiting for the next state, in arrival order, at most
/// [`RELAYED_PER_AGENT`] per agent (each agent's newest).
#[derive(Debug, Clone, Default)]
pub(crate) struct Relay {
    pending: Vec<Telemetry>,
    per_agent: Vec<usize>,
    /// Entries pushed out by a newer one of the same agent before a state carried them.
    dropped: u64,
}

impl Relay {
    /// For `n` agents.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            pending: Vec::with_capacity(n),
            per_agent: vec![0; n],
            dropped: 0,
        }
    }

    /// An admitted command: keep its telemetry, if it has a report.
    pub(crate) fn admit(&mut self, command: &Command) {
        let Some(t) = Telemetry::relayed(command) else {
            return;
        };
        let NodeId::Agent(k) = t.header.sender else {
            return;
        };
        let Some(count) = self.per_agent.get_mut(k as usize) else {
            return;
        };
        if *count < RELAYED_PER_AGENT {
            *count += 1;
        } else if let Some(i) = self
            .pending
            .iter()
            .position(|p| p.header.sender == t.header.sender)
        {
            self.pending.remove(i);
            self.dropped += 1;
            if worth_logging(self.dropped) {
                tracing::warn!(
                    agent_id = k,
                    dropped = self.dropped,
                    "more than {RELAYED_PER_AGENT} commands of one agent between two states: its oldest telemetry is not relayed"
                );
            }
        }
        self.pending.push(t);
    }

    /// What the next state carries; the relay starts empty again.
    pub(crate) fn take(&mut self) -> Vec<Telemetry> {
        self.per_agent.fill(0);
        std::mem::take(&mut self.pending)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{Header, Report};

    fn command(k: u32, tick: u64, report: bool) -> Command {
        Command {
            header: Header::new(NodeId::Agent(k), tick, tick),
            velocity: [0.0, 0.0],
            report: report.then_some(Report {
                alpha_o: tick as f64,
                s_o: 1.0,
                rejected: 0,
                degenerate: 0,
                exclusions: Vec::new(),
            }),
        }
    }

    fn ticks(v: &[Telemetry]) -> Vec<(NodeId, u64)> {
        v.iter().map(|t| (t.header.sender, t.header.tick)).collect()
    }

    #[test]
    fn relays_in_arrival_order_each_agents_newest_two_then_starts_empty() {
        let mut r = Relay::new(2);
        for c in [
            command(1, 3, true),
            command(0, 3, false),
            command(0, 4, true),
            command(1, 4, true),
            command(1, 5, true),
            command(7, 5, true),
        ] {
            r.admit(&c);
        }
        let a = |k| NodeId::Agent(k);
        assert_eq!(ticks(&r.take()), [(a(0), 4), (a(1), 4), (a(1), 5)]);
        assert_eq!(r.dropped, 1);
        assert!(r.take().is_empty());
        r.admit(&command(1, 6, true));
        r.admit(&command(1, 7, true));
        assert_eq!(ticks(&r.take()), [(a(1), 6), (a(1), 7)]);
    }
}
