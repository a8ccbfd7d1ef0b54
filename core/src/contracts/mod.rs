//! The JSON contracts between processes: what one process writes and another reads, as
//! serde types both use (never `v["key"]`). No I/O here: writers serialise, readers
//! deserialise, with `serde_json`.
//!
//! - [`world`]: `world.json`, the world's account of a run (written by `enclose-world`,
//!   read by the launcher's campaign and the benchmark).
//! - [`status`]: the monitor's live status on `enclose/<swarm>/monitor/status` (written by
//!   `enclose-monitor`, read by `enclose watch`, the launcher's terminal view and any Zenoh
//!   client).
//! - [`report`]: `report.json` (written by `enclose-monitor` and `enclose replay`, read by
//!   the campaign and the benchmark).
//! - [`claims`]: `report.json`'s and the status's `claims` and `not_checked`; [`transport`]:
//!   its `transport`.
//! - [`partial_view`]: `report.json`'s `partial_view`, what a run outside the theory by a
//!   partial view measured instead of the Lemmas' claims.
//! - [`failover`]: `report.json`'s `failover`, what the agents excluded and the survivors'
//!   checks.
//! - [`invariant`]: the words of a verdict (`Verdict`, `InvariantReport`), shared by the
//!   report, its `failover` and the status.
//! - [`faults`]: `faults.json`, what the launcher did to the processes of a run (written by
//!   `enclose run`, read by the campaign).
//! - [`inject`]: `inject.json`, what the wire-level injector sent (written by `enclose
//!   inject`, read by the campaign).

pub mod claims;
pub mod failover;
pub mod faults;
pub mod inject;
pub mod invariant;
mod json;
pub mod partial_view;
pub mod report;
pub mod status;
pub mod transport;
pub mod world;
