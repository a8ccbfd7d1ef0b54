//! `[transport]`: how the run's processes talk over Zenoh, where every process must agree.

use serde::{Deserialize, Serialize};

use super::ConfigError;
use crate::wire::{self, Exclusion, Header, Manifest, NodeId, Point, RunKey, State, Telemetry};

/// `[transport]` of a run's config. The manifest carries the config, so every process that
/// joins learns what the run uses and refuses to join if its own session differs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transport {
    /// Zenoh's low-latency unicast transport on every link of the run (`--lowlatency` on
    /// every process; `enclose run` passes it). Off by default.
    #[serde(default)]
    pub lowlatency: bool,
}

impl Transport {
    /// With the low-latency transport every message must fit in one Zenoh batch
    /// ([`wire::LOWLATENCY_MAX_MESSAGE_BYTES`]): the largest are the manifest, which
    /// carries the config `text`, and the state of `n` agents (observations, commands and
    /// telemetry are smaller). With failover (`failover_steps`, the run's last tick) every
    /// relayed report may carry an exclusion of every agent, and the state must also stay
    /// within what any receiver decodes ([`wire::MAX_MESSAGE_BYTES`]).
    pub(super) fn check_sizes(
        &self,
        text: &str,
        n: usize,
        failover_steps: Option<u64>,
    ) -> Result<(), ConfigError> {
        let state = largest_state_bytes(n, failover_steps);
        if failover_steps.is_some() && state > wire::MAX_MESSAGE_BYTES {
            return Err(ConfigError::Invalid {
                key: "swarm.failover".into(),
                message: format!(
                    "with {n} agents a state relaying every agent's exclusions takes up to {state} bytes, over the {} a message may have: run failover with fewer agents",
                    wire::MAX_MESSAGE_BYTES
                ),
            });
        }
        if !self.lowlatency {
            return Ok(());
        }
        let limit = wire::LOWLATENCY_MAX_MESSAGE_BYTES;
        for (what, bytes) in [
            (
                "the manifest (it carries this config file)",
                manifest_bytes(text),
            ),
            ("the state of every agent", state),
        ] {
            if bytes > limit {
                return Err(ConfigError::Invalid {
                    key: "transport.lowlatency".into(),
                    message: format!(
                        "{what} takes {bytes} bytes, over the {limit} the low-latency transport carries (it does not fragment): leave `lowlatency` off for this run"
                    ),
                });
            }
        }
        Ok(())
    }
}

/// The manifest of a run with this config, encoded.
pub fn manifest_bytes(text: &str) -> usize {
    let m = Manifest {
        header: Header::new(NodeId::World, u64::MAX, u64::MAX),
        swarm: "s".repeat(64),
        n_agents: u32::MAX,
        config_toml: text.to_string(),
        run_key: RunKey([0xff; 16]),
    };
    wire::encode_manifest(&m).map_or(usize::MAX, |b| b.len())
}

/// The largest state of `n` agents, sealed: every agent missed and saturated (unicycles,
/// with headings), relaying as much telemetry as it may, every varint at its widest. With
/// failover (`failover_steps`, the run's last tick) each relayed report excludes every agent
/// (ids below `n`, ticks up to the last).
pub fn largest_state_bytes(n: usize, failover_steps: Option<u64>) -> usize {
    let p: Point = [1.0, 1.0];
    let exclusions = match failover_steps {
        Some(steps) => (0..n)
            .map(|k| Exclusion {
                agent: k as u32,
                tick: steps,
            })
            .collect(),
        None => Vec::new(),
    };
    let relayed = Telemetry {
        header: Header::new(NodeId::Agent(u32::MAX), u64::MAX, u64::MAX),
        alpha_o: 1.0,
        s_o: 1.0,
        rejected: u64::MAX,
        degenerate: u64::MAX,
        exclusions,
    };
    let s = State {
        header: Header::new(NodeId::World, u64::MAX, u64::MAX),
        t: 1.0,
        target: p,
        agents: vec![p; n],
        velocities: vec![p; n],
        scales: vec![1.0; n],
        frames: vec![1.0; n],
        missed: vec![u32::MAX; n],
        command_age: vec![u64::MAX; n],
        rejected: u64::MAX,
        headings: vec![1.0; n],
        saturated: vec![u32::MAX; n],
        telemetry: vec![relayed; wire::RELAYED_PER_AGENT * n],
        last: true,
    };
    wire::encode(&s, &RunKey([0xff; 16]), &"k".repeat(128)).map_or(usize::MAX, |b| b.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring of `n` agents with every coordinate written to full precision.
    fn ring_config(n: usize, lowlatency: bool) -> String {
        let ring = |r: f64| {
            (0..n)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64 + 0.1;
                    format!("[{:?}, {:?}]", r * a.cos(), r * a.sin())
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "name = \"big\"\n[swarm]\nlaw = \"fixed\"\ngain = 1.0\npattern = [{}]\ninitial = [{}]\n[target]\nmotion = \"static\"\nstart = [0.0, 0.0]\n[transport]\nlowlatency = {lowlatency}\n",
            ring(1.0),
            ring(40.0)
        )
    }

    #[test]
    fn two_hundred_and_fifty_six_agents_fit_the_low_latency_batch() {
        let text = ring_config(256, true);
        let manifest = manifest_bytes(&text);
        let state = largest_state_bytes(256, None);
        assert!(manifest < wire::LOWLATENCY_MAX_MESSAGE_BYTES, "{manifest}");
        assert!(state < wire::LOWLATENCY_MAX_MESSAGE_BYTES, "{state}");
        eprintln!("256 agents: manifest {manifest} B, largest state {state} B");
        let config = crate::config::Config::from_toml_str(&text).unwrap();
        assert!(config.transport.lowlatency);
    }

    #[test]
    fn a_run_too_big_for_one_batch_names_the_key() {
        let err = crate::config::Config::from_toml_str(&ring_config(2048, true)).unwrap_err();
        assert!(err.to_string().contains("transport.lowlatency"), "{err}");
        assert!(crate::config::Config::from_toml_str(&ring_config(2048, false)).is_ok());
    }
}
