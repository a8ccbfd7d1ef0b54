//! `report.json`'s `claims` and `not_checked` (also in the live status): what the law's
//! theory claims of a run, measured, and a pass's checks left unchecked by a fault.

use serde::{Deserialize, Serialize};

use super::json::nan_if_null;

/// A claim of the law's theory, measured over the run: how far the truth departed from
/// what the theory says (the verdict does not depend on it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct ClaimReport {
    /// Short name: `lemma-5.1`, `lemma-5.2`; for `encircle`, `radius`, `gaps`,
    /// `angular-speed`.
    pub name: String,
    /// What the theory claims, in words: `s_o constant (Lemma 5.1)`.
    pub claim: String,
    /// Whether the theory applies to this run (its preconditions hold, and the law as
    /// sampled is the one the theory is about).
    pub applies: bool,
    /// Why it does not apply, when it does not: `unequal effective gains`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub why_not: Option<String>,
    /// The largest departure from the claim measured: relative for `s_o` and the radius, of
    /// `max(|omega|, 0.1 rad/s)` for the angular speed, rad for angles; NaN before anything
    /// was measured.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub measured: f64,
    /// The departure within which the claim counts as borne out: the tolerance of the
    /// check of the same quantity.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub tolerance: f64,
    /// `measured <= tolerance`.
    pub borne_out: bool,
    /// Ticks it was measured over.
    pub ticks: u64,
    /// The measurement in one sentence: `s_o moved 7.7 % over the run (Lemma 5.1 does not
    /// apply: unequal effective gains)`.
    pub sentence: String,
}

/// The invariants of a passing run that were not checked to the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NotChecked {
    /// Their names, in report order.
    pub invariants: Vec<String>,
    /// The tick the earliest fault that never recovered began at.
    pub after_tick: u64,
    /// The same in run time, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub after_secs: f64,
    /// The faults that never recovered: `crash of agent 2`.
    pub because: String,
}

impl NotChecked {
    /// `with scale, angle not checked after 3.00 s: crash of agent 2`.
    pub fn phrase(&self) -> String {
        format!(
            "with {} not checked after {:.2} s: {}",
            self.invariants.join(", "),
            self.after_secs,
            self.because
        )
    }
}
