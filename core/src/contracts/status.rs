//! The monitor's live status, JSON on `enclose/<swarm>/monitor/status` about 10 times a
//! second and once more at the end (never dropped), and in `recording.mcap`. Written by
//! `enclose-monitor`; read by `enclose watch`, the launcher's terminal view and any Zenoh
//! client (the Python interop test follows it). It is advisory: the verdict is `report.json`
//! and the monitor's exit code.
//!
//! Numbers follow [`report`](super::report): a non-finite `f64` is written as `null` and
//! read back as NaN; `Option` fields are `null` before the first tick.

use serde::{Deserialize, Serialize};

use super::claims::ClaimReport;
use super::invariant::{InvariantStatus, Reading};
use super::json::nan_if_null;

/// The largest status a reader takes, bytes: a status of 256 agents is about 40 KiB.
pub const MAX_STATUS_BYTES: usize = 1 << 20;

/// Why bytes heard on `monitor/status` are not a status.
#[derive(Debug, thiserror::Error)]
pub enum StatusError {
    /// Longer than [`MAX_STATUS_BYTES`]: not parsed at all.
    #[error("a status of {0} bytes, more than the {MAX_STATUS_BYTES} a reader takes")]
    TooLarge(usize),
    /// Not the JSON of a status.
    #[error("not a monitor status: {0}")]
    Json(#[from] serde_json::Error),
}

impl Status {
    /// Read a status off the wire: bounded in size, then parsed as JSON. Anyone on the
    /// network may publish on the key, so a reader treats what this accepts as advisory.
    pub fn decode(bytes: &[u8]) -> Result<Status, StatusError> {
        if bytes.len() > MAX_STATUS_BYTES {
            return Err(StatusError::TooLarge(bytes.len()));
        }
        Ok(serde_json::from_slice(bytes)?)
    }
}

/// One live status.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Status {
    /// The swarm name.
    pub swarm: String,
    /// The newest tick seen.
    pub tick: Option<u64>,
    /// The run's last tick (`clock.steps`).
    pub steps: u64,
    /// Its time, s.
    pub t: Option<f64>,
    /// Ticks seen so far.
    pub ticks_seen: u64,
    /// Ticks seen per second of the monitor's wall time since the first tick it saw.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub ticks_per_sec: f64,
    /// Whether the last tick has been seen.
    pub complete: bool,
    /// No invariant is violated so far (`unknown` ones count as holding).
    pub all_hold: bool,
    /// `s_o` of the newest tick (eq. 11).
    pub s_o: Option<f64>,
    /// `alpha_o` of the newest tick (eq. 9), rad.
    pub alpha_o: Option<f64>,
    /// gamma (eq. 14).
    pub gamma: Option<f64>,
    /// gamma_minus (eq. 15).
    pub gamma_minus: Option<f64>,
    /// Distance from the agents' centroid to the target.
    pub centroid_distance: Option<f64>,
    /// Why the run is outside its law's theory: the reason of each precondition that does
    /// not hold (none inside it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outside_theory: Vec<String>,
    /// What the law's theory claims of the run, measured so far (`report.json` `claims`):
    /// outside the theory, how far the run is from it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub claims: Vec<ClaimReport>,
    /// Every invariant so far, in the order of `report.json`.
    pub invariants: Vec<InvariantNow>,
    /// The declared faults.
    pub faults: Vec<FaultNow>,
    /// Per agent.
    pub agents: Vec<AgentNow>,
}

/// One invariant, live.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct InvariantNow {
    /// Short name.
    pub name: String,
    /// `holds`, `violated` or `unknown`.
    pub status: InvariantStatus,
    /// The newest value.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub current: f64,
    /// The worst value so far.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub measured: f64,
    /// The tolerance (for distances: the smallest allowed distance).
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub tolerance: f64,
    /// Smallest margin so far.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub min_margin: f64,
    /// First tick at which it was violated.
    pub first_violation_tick: Option<u64>,
    /// What `measured` is: an error, a distance or a count (none from monitors before it
    /// was said).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<Reading>,
}

impl InvariantNow {
    /// Whether its margin tells how close it came to its bound: not for a count (commands
    /// missed, ticks lost), whose margin is the count again; from a monitor that does not
    /// say, a zero tolerance is taken for a count.
    pub fn has_margin(&self) -> bool {
        match self.reading {
            Some(r) => r != Reading::Count,
            None => self.tolerance != 0.0,
        }
    }
}

/// One declared fault, live.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct FaultNow {
    /// Index in `[[faults]]`.
    pub index: usize,
    /// Kind, as in the config.
    pub kind: String,
    /// Whether the newest tick is inside its declared window.
    pub active: bool,
    /// First tick at which every command was applied again after it.
    pub recovered_tick: Option<u64>,
    /// Re-convergence time after it ended, s.
    pub reconvergence_secs: Option<f64>,
}

/// One agent, live.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct AgentNow {
    /// Agent id.
    pub id: usize,
    /// Whether its liveliness token is there (none: never seen).
    pub alive: Option<bool>,
    /// Telemetry messages received.
    pub telemetry: u64,
    /// Ticks the world reported its command missing.
    pub missed_commands: u64,
    /// Observations it rejected (its newest count).
    pub rejected_observations: u64,
    /// Largest age of its applied command, ticks.
    pub max_command_age: u64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    /// A status as the monitor published (and recorded) it before these types existed, in a
    /// run with a declared freeze going on: some invariants `unknown`, a margin `null`.
    const PUBLISHED: &str = include_str!("testdata/status.json");

    #[test]
    fn a_status_too_large_is_not_parsed() {
        let mut big = PUBLISHED.as_bytes().to_vec();
        big.resize(MAX_STATUS_BYTES + 1, b' ');
        assert!(matches!(
            Status::decode(&big),
            Err(StatusError::TooLarge(_))
        ));
        assert!(Status::decode(PUBLISHED.as_bytes()).is_ok());
        assert!(matches!(
            Status::decode(b"{\"swarm\": 1}"),
            Err(StatusError::Json(_))
        ));
    }

    #[test]
    fn a_published_status_reads_back_and_writes_the_same_json() {
        let before: Value = serde_json::from_str(PUBLISHED).unwrap();
        let status: Status = serde_json::from_str(PUBLISHED).unwrap();
        assert_eq!(serde_json::to_value(&status).unwrap(), before);
        // Unknown while the fault lasts, but nothing violated.
        assert!(status.faults[0].active && status.all_hold);
        let ticks = status
            .invariants
            .iter()
            .find(|i| i.name == "ticks")
            .unwrap();
        assert!(ticks.min_margin.is_nan() && ticks.status == InvariantStatus::Unknown);
    }
}
