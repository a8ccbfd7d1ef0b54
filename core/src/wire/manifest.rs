//! The run's manifest, served by the world on a queryable: enough for a process that joins
//! (an agent, a monitor, a late or restarted one) to know the run.

use serde::{Deserialize, Serialize};

use super::{check_world_sender, Header, RunKey, WireError};

/// The run as the world runs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Manifest {
    /// Sender is the world; `tick` is the tick the world is at.
    pub header: Header,
    /// The swarm name (the key prefix is `enclose/<swarm>`).
    pub swarm: String,
    /// Number of agents.
    pub n_agents: u32,
    /// The run's configuration file, verbatim: every process parses and validates it with
    /// the same code, so that pattern, law, gain, dalpha and dt cannot disagree.
    pub config_toml: String,
    /// The key that seals every other message of the run ([`super::seal`]): whoever joins
    /// learns it here. Not a secret from anyone who can query the manifest; see
    /// ARCHITECTURE.md, "Threat model".
    pub run_key: RunKey,
}

impl Manifest {
    /// Name for errors and logs.
    pub const KIND: &'static str = "manifest";

    /// The manifest comes from the world.
    pub fn ensure_from_world(&self) -> Result<(), WireError> {
        check_world_sender(&self.header)
    }
}
