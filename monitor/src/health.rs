//! Transport health: per agent, what arrived, what went missing, how old the commands were,
//! and when its liveliness token came and went.

use serde::Serialize;

use enclose_core::wire::{NodeId, State, Telemetry};

/// One appearance or disappearance of a liveliness token.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LivelinessEvent {
    /// Seconds since the monitor started.
    pub at_secs: f64,
    /// The newest tick the monitor had seen then.
    pub tick: Option<u64>,
    /// Appeared (true) or vanished.
    pub present: bool,
}

/// One agent's health.
#[derive(Debug, Clone, Default, Serialize)]
pub struct AgentHealth {
    /// Agent id.
    pub id: usize,
    /// Whether its liveliness token is there now (None: never seen).
    pub alive: Option<bool>,
    /// Telemetry messages received.
    pub telemetry: u64,
    /// Telemetry sequence numbers skipped (messages lost on the way).
    pub seq_gaps: u64,
    /// Telemetry messages with a sequence number not above the last (duplicates, reordering,
    /// or a restarted agent counting from 0 again).
    pub seq_repeats: u64,
    /// Observations the agent itself rejected (its newest count).
    pub rejected_observations: u64,
    /// Observations it had no command for (degenerate configuration).
    pub degenerate: u64,
    /// Ticks the world reported its command missing.
    pub missed_commands: u64,
    /// Largest age of its applied command, ticks (realtime; 0 in lockstep).
    pub max_command_age: u64,
    /// Mean age of its applied command, ticks.
    pub mean_command_age: f64,
    /// Liveliness changes.
    pub liveliness: Vec<LivelinessEvent>,
    #[serde(skip)]
    last_seq: Option<u64>,
    #[serde(skip)]
    age_sum: u64,
    #[serde(skip)]
    age_count: u64,
}

/// Every agent's health, plus the run-wide counters.
#[derive(Debug, Clone, Serialize)]
pub struct Health {
    /// Per agent.
    pub agents: Vec<AgentHealth>,
    /// Commands the world rejected (its newest count).
    pub world_rejected_commands: u64,
    /// Messages the monitor itself rejected (not sealed by this run, invalid, or not newer
    /// than the last of their kind).
    pub rejected_by_monitor: u64,
    /// The same, per topic.
    pub monitor_rejected: crate::intake::Rejected,
    /// Ticks with at least one missed command.
    pub ticks_with_missed: u64,
    /// Telemetry that could not be matched with the truth of its tick (too old).
    pub telemetry_unmatched: u64,
}

impl Health {
    /// For `n` agents.
    pub fn new(n: usize) -> Self {
        Self {
            agents: (0..n)
                .map(|id| AgentHealth {
                    id,
                    ..Default::default()
                })
                .collect(),
            world_rejected_commands: 0,
            rejected_by_monitor: 0,
            monitor_rejected: Default::default(),
            ticks_with_missed: 0,
            telemetry_unmatched: 0,
        }
    }

    /// Count what one tick's state says.
    pub fn state(&mut self, s: &State) {
        for &k in &s.missed {
            self.agents[k as usize].missed_commands += 1;
        }
        if !s.missed.is_empty() {
            self.ticks_with_missed += 1;
        }
        for (a, &age) in self.agents.iter_mut().zip(&s.command_age) {
            a.max_command_age = a.max_command_age.max(age);
            a.age_sum += age;
            a.age_count += 1;
            a.mean_command_age = a.age_sum as f64 / a.age_count as f64;
        }
        self.world_rejected_commands = s.rejected;
    }

    /// Count one (already validated) telemetry message.
    pub fn telemetry(&mut self, t: &Telemetry) {
        let NodeId::Agent(k) = t.header.sender else {
            return;
        };
        let Some(a) = self.agents.get_mut(k as usize) else {
            return;
        };
        a.telemetry += 1;
        match a.last_seq {
            Some(last) if t.header.seq > last + 1 => a.seq_gaps += t.header.seq - last - 1,
            Some(last) if t.header.seq <= last => a.seq_repeats += 1,
            _ => {}
        }
        a.last_seq = Some(t.header.seq);
        a.rejected_observations = t.rejected;
        a.degenerate = t.degenerate;
    }

    /// An agent's liveliness token appeared or vanished.
    pub fn liveliness(&mut self, id: usize, present: bool, at_secs: f64, tick: Option<u64>) {
        if let Some(a) = self.agents.get_mut(id) {
            if a.alive != Some(present) {
                a.alive = Some(present);
                a.liveliness.push(LivelinessEvent {
                    at_secs,
                    tick,
                    present,
                });
            }
        }
    }

    /// Missed commands over all agents.
    pub fn missed_total(&self) -> u64 {
        self.agents.iter().map(|a| a.missed_commands).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::Header;

    fn tele(k: u32, seq: u64) -> Telemetry {
        Telemetry {
            header: Header::new(NodeId::Agent(k), seq, seq),
            alpha_o: 0.0,
            s_o: 1.0,
            rejected: 2,
            degenerate: 0,
        }
    }

    #[test]
    fn gaps_and_repeats_are_counted() {
        let mut h = Health::new(2);
        for seq in [0, 1, 2, 5, 5, 6] {
            h.telemetry(&tele(1, seq));
        }
        let a = &h.agents[1];
        assert_eq!(
            (
                a.telemetry,
                a.seq_gaps,
                a.seq_repeats,
                a.rejected_observations
            ),
            (6, 2, 1, 2)
        );
        h.liveliness(1, true, 0.0, None);
        h.liveliness(1, true, 0.1, None);
        h.liveliness(1, false, 0.2, Some(9));
        assert_eq!(h.agents[1].liveliness.len(), 2);
        assert_eq!(h.agents[1].alive, Some(false));
    }
}
