//! How time advances in a run.

use serde::{Deserialize, Serialize};

/// How time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClockMode {
    /// The world waits for every command of tick k before stepping: deterministic.
    Lockstep,
    /// The world steps on the wall clock at 1/dt with the newest command of each agent.
    Realtime,
}
