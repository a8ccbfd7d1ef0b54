//! The words of a verdict, shared by `report.json`, its `failover` and the live status: a
//! run's `Verdict`, each invariant's `InvariantReport` (its status, reading and margin
//! series), and the names of the safety checks.

use serde::{Deserialize, Serialize};

use super::json::{nan_if_null, pairs_nan_if_null};

/// The name of the check that no two agents come closer than `2r` (Theorem 5.5).
pub const AGENT_COLLISIONS: &str = "agent-collisions";
/// The name of the check that no agent comes closer than `r + r_t` to the target.
pub const TARGET_COLLISIONS: &str = "target-collisions";
/// The safety checks: what a campaign counts as a collision, and what must hold through
/// every fault (the others are liveness claims a fault may suspend).
pub const SAFETY_INVARIANTS: [&str; 2] = [AGENT_COLLISIONS, TARGET_COLLISIONS];

/// The verdict of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Every invariant held over a complete run.
    Pass,
    /// Something did not hold, or the run ended before its last tick.
    Fail,
}

impl Verdict {
    /// `Pass` when `pass`.
    pub fn of(pass: bool) -> Self {
        if pass {
            Verdict::Pass
        } else {
            Verdict::Fail
        }
    }

    /// `pass` or `fail`, as report.json and campaign.csv write it.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "fail",
        }
    }

    /// `PASS` or `FAIL`, for people.
    pub fn shout(self) -> &'static str {
        match self {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
        }
    }
}

/// Three-way verdict of one invariant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum InvariantStatus {
    /// Checked and within tolerance every time.
    Holds,
    /// Out of tolerance at least once.
    Violated,
    /// Never checked (the run was too short, or every tick was excused), or suspended by a
    /// declared fault right now.
    Unknown,
}

/// What an invariant's number is, and so which way its bound goes and how to read it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum Reading {
    /// An error: its largest value must stay at most the tolerance.
    Error,
    /// A distance: its smallest value must stay at least the tolerance.
    Distance,
    /// A count of events (commands missed, ticks lost, agents off the majority): at most
    /// the tolerance, which is 0; its margin says nothing more than the count.
    Count,
}

impl InvariantStatus {
    /// `holds`, `violated` or `unknown`, as in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            InvariantStatus::Holds => "holds",
            InvariantStatus::Violated => "violated",
            InvariantStatus::Unknown => "unknown",
        }
    }
}

/// One invariant over the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InvariantReport {
    /// Short name (`scale`, `agent-collisions`, ...).
    pub name: String,
    /// `holds`, `violated` or `unknown`.
    pub status: InvariantStatus,
    /// `status == holds`.
    pub holds: bool,
    /// The worst value seen (for distances: the smallest distance).
    #[serde(deserialize_with = "nan_if_null")]
    pub measured: f64,
    /// The tolerance (for distances: the smallest allowed distance).
    #[serde(deserialize_with = "nan_if_null")]
    pub tolerance: f64,
    /// The newest value.
    #[serde(deserialize_with = "nan_if_null")]
    pub current: f64,
    /// Smallest margin (tolerance minus error; for distances, distance minus bound).
    #[serde(deserialize_with = "nan_if_null")]
    pub min_margin: f64,
    /// Tick of the smallest margin.
    pub min_margin_tick: Option<u64>,
    /// What the theory predicts, in words.
    pub prediction: String,
    /// Tick of the worst value.
    pub worst_tick: Option<u64>,
    /// First tick at which it was violated.
    pub first_violation_tick: Option<u64>,
    /// The same in run time, s (`first_violation_tick * dt`; only in `report.json`).
    pub first_violation_t: Option<f64>,
    /// Values out of tolerance (several per tick for per-agent checks).
    pub violations: u64,
    /// Every run of consecutive violated ticks, `[first, last]`.
    pub violation_intervals: Vec<(u64, u64)>,
    /// Values checked.
    pub checked: u64,
    /// Values not checked because a declared fault disturbed the motion.
    pub excused: u64,
    /// The margin over time (only for the invariants checked tick by tick).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_series: Option<MarginSeries>,
    /// What `measured` is: an error (at most `tolerance`), a distance (at least it) or a
    /// count (none in reports written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<Reading>,
    /// Suspended by a declared fault from this tick on; in the report at the end, a fault
    /// that never recovered: it was not checked from this tick to the end (none if it was).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unchecked_from_tick: Option<u64>,
}

/// A margin over time, decimated: each point is the smallest margin of the ticks it covers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MarginSeries {
    /// Ticks per point.
    pub ticks_per_point: u64,
    /// `(first tick covered, smallest margin)`.
    #[serde(deserialize_with = "pairs_nan_if_null")]
    pub points: Vec<(u64, f64)>,
}
