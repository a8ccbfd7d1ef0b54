//! `report.json`'s `transport`: the transport's health over a run, per topic and per agent.

use serde::{Deserialize, Serialize};

use super::json::nan_if_null;

/// Transport health (`report.json` `transport`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transport {
    /// Ticks the world reported each agent's command missing.
    pub missed_per_agent: Vec<u64>,
    /// Ticks with at least one missed command.
    pub ticks_with_missed: u64,
    /// Commands the world rejected (its newest count).
    pub rejected_commands: u64,
    /// Messages the monitor rejected (not sealed by this run, invalid, or not newer than
    /// the last of their kind); 0 in a replay, which hears only what was let in.
    pub rejected_by_monitor: u64,
    /// The same, per topic.
    pub rejected_by_monitor_per_topic: Rejected,
    /// Telemetry received from each agent (the entries the states relayed).
    pub telemetry_per_agent: Vec<u64>,
    /// Observations each agent itself rejected (its newest count).
    pub rejected_observations_per_agent: Vec<u64>,
    /// Telemetry that could not be matched with the truth of its tick (too old).
    pub telemetry_unmatched: u64,
    /// Ticks the monitor expected but did not see (gaps in the tick sequence).
    pub ticks_missing: u64,
    /// Per agent.
    pub agents: Vec<AgentHealth>,
}

/// Messages rejected by the monitor, per topic.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rejected {
    /// On `state`.
    pub state: u64,
    /// Relayed telemetry entries not newer than their agent's last (the channel
    /// `telemetry/<k>` of the recording; the wire has no telemetry key since schema 4).
    pub telemetry: u64,
    /// On `obs/<k>` (heard for the recording).
    pub obs: u64,
    /// On `cmd/<k>` (heard for the recording).
    pub cmd: u64,
    /// Waiting for the run's key when the buffer was full.
    pub before_join: u64,
}

impl Rejected {
    /// All of them.
    pub fn total(&self) -> u64 {
        self.state + self.telemetry + self.obs + self.cmd + self.before_join
    }
}

/// One agent's transport health.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentHealth {
    /// Agent id.
    pub id: usize,
    /// Whether its liveliness token is there now (None: never seen).
    pub alive: Option<bool>,
    /// Telemetry received (entries the states relayed).
    pub telemetry: u64,
    /// Telemetry sequence numbers skipped (the command's: commands lost on the way, or
    /// telemetry the world could not relay).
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
    #[serde(deserialize_with = "nan_if_null")]
    pub mean_command_age: f64,
    /// Liveliness changes.
    pub liveliness: Vec<LivelinessEvent>,
}

/// One appearance or disappearance of a liveliness token.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LivelinessEvent {
    /// Seconds since the monitor started.
    #[serde(deserialize_with = "nan_if_null")]
    pub at_secs: f64,
    /// The newest tick the monitor had seen then.
    pub tick: Option<u64>,
    /// Appeared (true) or vanished.
    pub present: bool,
}
