//! Transport health: per agent, what arrived, what went missing, how old the commands were,
//! and when its liveliness token came and went (report.json `transport`).

use enclose_core::contracts::report::{AgentHealth, LivelinessEvent, Rejected};
use enclose_core::wire::{NodeId, Telemetry};

use crate::facts::Facts;
use crate::observer::{Decided, Observer};

/// What counting one agent's health needs beyond what it reports.
#[derive(Debug, Clone, Copy, Default)]
struct Counters {
    last_seq: Option<u64>,
    age_sum: u64,
    age_count: u64,
}

/// Every agent's health, plus the run-wide counters.
#[derive(Debug, Clone)]
pub struct Health {
    /// Per agent.
    pub agents: Vec<AgentHealth>,
    counters: Vec<Counters>,
    /// Commands the world rejected (its newest count).
    pub world_rejected_commands: u64,
    /// Messages the monitor itself rejected (not sealed by this run, invalid, or not newer
    /// than the last of their kind).
    pub rejected_by_monitor: u64,
    /// The same, per topic.
    pub monitor_rejected: Rejected,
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
            counters: vec![Counters::default(); n],
            world_rejected_commands: 0,
            rejected_by_monitor: 0,
            monitor_rejected: Rejected::default(),
            ticks_with_missed: 0,
            telemetry_unmatched: 0,
        }
    }

    /// Count one (already validated) telemetry message.
    pub fn telemetry(&mut self, t: &Telemetry) {
        let NodeId::Agent(k) = t.header.sender else {
            return;
        };
        let (Some(a), Some(c)) = (
            self.agents.get_mut(k as usize),
            self.counters.get_mut(k as usize),
        ) else {
            return;
        };
        a.telemetry += 1;
        match c.last_seq {
            Some(last) if t.header.seq > last + 1 => a.seq_gaps += t.header.seq - last - 1,
            Some(last) if t.header.seq <= last => a.seq_repeats += 1,
            _ => {}
        }
        c.last_seq = Some(t.header.seq);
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

    /// What the monitor's intake rejected so far.
    pub fn rejected(&mut self, rejected: Rejected) {
        self.rejected_by_monitor = rejected.total();
        self.monitor_rejected = rejected;
    }

    /// Missed commands over all agents.
    pub fn missed_total(&self) -> u64 {
        self.agents.iter().map(|a| a.missed_commands).sum()
    }
}
impl Observer for Health {
    fn name(&self) -> &'static str {
        "health"
    }

    /// Count the commands missed and the ages of those applied at one tick.
    fn on_tick(&mut self, f: &Facts, _: &Decided<'_>) {
        for &k in &f.missed {
            self.agents[k].missed_commands += 1;
        }
        if !f.missed.is_empty() {
            self.ticks_with_missed += 1;
        }
        for ((a, c), &age) in self
            .agents
            .iter_mut()
            .zip(&mut self.counters)
            .zip(&f.command_age)
        {
            a.max_command_age = a.max_command_age.max(age);
            c.age_sum += age;
            c.age_count += 1;
            a.mean_command_age = c.age_sum as f64 / c.age_count as f64;
        }
        self.world_rejected_commands = f.world_rejected_commands;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::facts_at;
    use crate::step::Step;
    use enclose_core::wire::Header;

    #[test]
    fn missed_commands_and_ages_are_counted_per_agent() {
        let mut h = Health::new(3);
        let decided = crate::fixture::quiet(&Step::Anchored);
        let mut f = facts_at(0);
        f.command_age = vec![1, 3, 0];
        f.missed = vec![2];
        f.world_rejected_commands = 4;
        h.on_tick(&f, &decided);
        f.command_age = vec![1, 1, 0];
        f.missed.clear();
        h.on_tick(&f, &decided);
        assert_eq!(h.ticks_with_missed, 1);
        assert_eq!(h.missed_total(), 1);
        assert_eq!(h.agents[1].max_command_age, 3);
        assert_eq!(h.agents[1].mean_command_age, 2.0);
        assert_eq!(h.world_rejected_commands, 4);
    }

    fn tele(k: u32, seq: u64) -> Telemetry {
        Telemetry {
            header: Header::new(NodeId::Agent(k), seq, seq),
            alpha_o: 0.0,
            s_o: 1.0,
            rejected: 2,
            degenerate: 0,
            exclusions: Vec::new(),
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
