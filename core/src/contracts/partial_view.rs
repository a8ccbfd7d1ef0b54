//! `report.json`'s `partial_view`: a run in which agents see only some teammates (`[sensing]
//! range`, `k_nearest`, `fov_deg`) is outside the paper's theory, which assumes every agent
//! sees every other one (section 3). What Lemma 5.1, 5.2 and Theorem 5.4 would claim is
//! measured here instead, with the sensing graph that put the run outside them.

use serde::{Deserialize, Serialize};

use super::json::nan_if_null;

/// What a partial-view run did where the theory makes no claim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct PartialViewReport {
    /// Why the theory does not apply: the reason of the precondition `full-visibility`.
    pub reason: String,
    /// Ticks measured (every tick seen).
    pub ticks: u64,
    /// Time from the first tick measured to the last, s.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub secs: f64,
    /// `s_o` (eq. 11) at the last tick over the first, minus 1: 0 where Lemma 5.1 would
    /// hold.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub s_o_drift_rel: f64,
    /// That drift over `secs`, 1/s.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub s_o_drift_rel_per_sec: f64,
    /// How far `alpha_o` (eq. 9) turned from the first tick to the last, unwrapped, rad: 0
    /// where Lemma 5.2 (Controller 1) would hold.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub alpha_o_drift_rad: f64,
    /// That turn over `secs`, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub alpha_o_drift_rad_per_sec: f64,
    /// The tick from which gamma_minus (eq. 15) stays below 1 % of its first value to the
    /// end; none if it never settles there (or the first value is 0).
    pub gamma_minus_settled_tick: Option<u64>,
    /// The same as a time from the first tick measured, s.
    pub gamma_minus_settled_secs: Option<f64>,
    /// The spread of the agents' own estimates of `s_o`, taken to world scale (each agent's
    /// fit of what it saw, eq. 11 over that subset; agents that saw no teammate left out):
    /// `(max - min) / median` at the tick it was largest.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub s_o_spread_max: f64,
    /// The same at the last tick.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub s_o_spread_final: f64,
    /// The spread of their estimates of `alpha_o`, taken to the world frame: the largest
    /// difference between two agents' (wrapped), rad, at the tick it was largest.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub alpha_o_spread_max_rad: f64,
    /// The same at the last tick, rad.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub alpha_o_spread_final_rad: f64,
    /// The sensing graph (agent i -> j when i sees j) over time.
    pub graph: SensingGraph,
}

/// Who saw whom over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct SensingGraph {
    /// Ticks at which the graph was strongly connected: every agent reached every other by
    /// following who sees whom.
    pub connected_ticks: u64,
    /// The tick from which it stayed strongly connected to the end; none if it was not at
    /// the last tick.
    pub connected_from_tick: Option<u64>,
    /// The first tick at which it was not strongly connected; none if it always was.
    pub first_disconnected_tick: Option<u64>,
    /// The fewest teammates an agent saw at any tick.
    pub min_degree: usize,
    /// Teammates seen per agent, averaged over agents and ticks.
    #[serde(deserialize_with = "nan_if_null")]
    #[cfg_attr(feature = "schema", schemars(with = "Option<f64>"))]
    pub mean_degree: f64,
    /// Agent-ticks at which an agent saw no teammate (and held its last fit).
    pub alone_agent_ticks: u64,
}
