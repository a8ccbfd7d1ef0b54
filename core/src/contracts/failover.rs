//! `report.json`'s `failover` (runs with `[swarm.failover]`; ARCHITECTURE.md, "Failover"):
//! whom the agents excluded and when, whether they agreed, whether each exclusion had a
//! declared failure behind it, and the theory's invariants for the survivors under their
//! reduced pattern, one segment per agreed exclusion.

use serde::{Deserialize, Serialize};

use super::claims::NotChecked;
use super::invariant::{InvariantReport, Verdict};
use super::json::nan_if_null;

/// What the monitor made of the run's failover.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailoverReport {
    /// The failover's own checks: `failover-agreement`, `failover-false-exclusions`,
    /// `failover-detection`.
    pub checks: Vec<InvariantReport>,
    /// Every robot some agent excluded, in the order of the first agent to do so.
    pub exclusions: Vec<ExclusionReport>,
    /// Every declared failure the agents were due to find, found or not.
    pub failures: Vec<FailureReport>,
    /// From each agreed exclusion on, the survivors under their reduced pattern.
    pub segments: Vec<SegmentReport>,
    /// The closest a survivor came to a robot excluded before that tick (none before the
    /// first exclusion), m; the agents' collision check covers every pair.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub closest_to_excluded: f64,
    /// The tick of that closest approach.
    pub closest_to_excluded_tick: Option<u64>,
}

/// One robot that some agent excluded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExclusionReport {
    /// The robot.
    pub agent: usize,
    /// The earliest tick another agent excluded it at (its own, if no other did).
    pub first_tick: u64,
    /// The latest tick another agent that excluded it did so at.
    pub last_tick: u64,
    /// `last_tick - first_tick`: 0 when every agent decided on the same tick.
    pub spread_ticks: u64,
    /// The agents that excluded it (itself, if it excluded itself).
    pub by: Vec<usize>,
    /// The team members that had not excluded it by the end (empty when all did).
    pub not_by: Vec<usize>,
    /// The tick from which every survivor had excluded it (none if they never all did).
    pub agreed_tick: Option<u64>,
    /// The declared fault behind it (`faults[i]`), none for a false exclusion.
    pub fault: Option<usize>,
}

/// A declared failure of one robot the agents had to find: one that stopped it or made it
/// move against the law for longer than the detection horizon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureReport {
    /// `faults[i]`.
    pub fault: usize,
    /// Its kind (`crash`, `pause`, `freeze`, `wrong-law`, `drop`).
    pub kind: String,
    /// The robot.
    pub agent: usize,
    /// The fault's first tick.
    pub start_tick: u64,
    /// The agreed exclusion tick, none if it was not excluded.
    pub excluded_tick: Option<u64>,
    /// `excluded_tick - start_tick`.
    pub delay_ticks: Option<u64>,
    /// The same in run time, s.
    pub delay_secs: Option<f64>,
}

/// The survivors from one agreed exclusion on, checked as a run of their own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentReport {
    /// The tick the survivors' checks start at (the agreed exclusion tick).
    pub from_tick: u64,
    /// The tick the next segment took over at (none for the last).
    pub until_tick: Option<u64>,
    /// Every robot excluded by then.
    pub excluded: Vec<usize>,
    /// The survivors, by id; the segment's invariants number them 0.. in this order.
    pub survivors: Vec<usize>,
    /// The segment's own verdict over its ticks.
    pub verdict: Verdict,
    /// gamma_minus of the reduced pattern at `from_tick`.
    #[serde(deserialize_with = "nan_if_null")]
    pub gamma_minus_start: f64,
    /// gamma_minus of the reduced pattern at the segment's last tick that no declared fault
    /// (nor the next exclusion) disturbed.
    #[serde(deserialize_with = "nan_if_null")]
    pub gamma_minus_end: f64,
    /// The tick of `gamma_minus_end`.
    pub end_tick: u64,
    /// Ticks a survivor was near enough an excluded robot for the clearance rule to steer
    /// it (`[swarm.failover] clearance`): outside the theory, their steps are not checked.
    #[serde(default)]
    pub clearance_ticks: u64,
    /// The theory's invariants for the survivors.
    pub invariants: Vec<InvariantReport>,
    /// Those a declared fault (or the next exclusion) left unchecked to the end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_checked: Option<NotChecked>,
}

impl FailoverReport {
    /// Whether every failover check held and every segment passed.
    pub fn passes(&self) -> bool {
        self.checks.iter().all(|c| c.holds)
            && self.segments.iter().all(|s| s.verdict == Verdict::Pass)
    }
}
