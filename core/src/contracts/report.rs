//! `report.json`: the monitor's account of a run, written by `enclose-monitor` at the end
//! of a run and by `enclose replay`, read by the campaign, the benchmark and the tests.
//!
//! JSON has no NaN and no infinity: serde_json writes a non-finite `f64` as `null`, and
//! these types read every `null` `f64` back as NaN ([`nan_if_null`]). A report read back
//! therefore equals the one written except that every non-finite number is NaN (an
//! invariant never checked has `measured` and `min_margin` of infinity when written).
//! Fields that are `Option` are `null` when there is nothing to say (no tick seen yet).
//! Readers ignore keys they do not know.

use serde::{Deserialize, Serialize};

pub use super::claims::{ClaimReport, NotChecked};
pub use super::invariant::{
    InvariantReport, InvariantStatus, MarginSeries, Reading, Verdict, AGENT_COLLISIONS,
    SAFETY_INVARIANTS, TARGET_COLLISIONS,
};
pub use super::json::nan_if_null;
use super::json::{nan, triples_nan_if_null};
pub use super::transport::{AgentHealth, LivelinessEvent, Rejected, Transport};
use crate::config::ClockMode;

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// `pass` only for a complete run where every invariant holds (or is `unknown` only
    /// because a declared fault lasted to the end).
    pub verdict: Verdict,
    /// The run's name (`name` in the config).
    pub name: String,
    /// The swarm name: every key is under `enclose/<swarm>/`.
    pub swarm: String,
    /// The control law's registered name (`swarm.law`).
    pub law: String,
    /// The clock mode.
    pub mode: ClockMode,
    /// Number of agents.
    pub n_agents: usize,
    /// Ticks the monitor saw.
    pub ticks: u64,
    /// Whether it saw the last tick of the run.
    pub complete: bool,
    /// Every invariant of the run, in the order the monitor checks them.
    pub invariants: Vec<InvariantReport>,
    /// The run's numbers: first and last values, extremes, preconditions, tolerances.
    pub summary: Summary,
    /// The law's preconditions for this run: one that does not hold puts the run outside
    /// the law's theory (the reason says why); what still holds is checked.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub law_preconditions: Vec<LawPrecondition>,
    /// What the law's theory claims of the run (Lemma 5.1, 5.2; outside its theory, the
    /// `encircle` ring's convergence), measured over the run and not checked: the verdict
    /// does not depend on them. Outside the theory they say how far the run was from it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub claims: Vec<ClaimReport>,
    /// A passing run in which some invariants were not checked to the end, because a
    /// declared fault never recovered (none otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_checked: Option<NotChecked>,
    /// The declared faults, as the monitor followed them.
    pub faults: Vec<FaultReport>,
    /// Transport health.
    pub transport: Transport,
    /// The monitor's wall time over the run, s (0 for a replay).
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_secs: f64,
    /// The run's seed (`sensing.seed`).
    pub seed: u64,
    /// The config as the world served it, verbatim TOML.
    pub config: String,
    /// `plots.png`, or why the plots were not drawn (`not drawn: ...`).
    pub plots: String,
    /// What watching cost the monitor (live runs only; absent from a replay's report).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monitor: Option<MonitorCost>,
    /// Unicycle runs: how long the robots' limits were active.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation: Option<SaturationReport>,
    /// Runs with `[swarm.failover]`: the exclusions and the survivors' checks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failover: Option<super::failover::FailoverReport>,
    /// A report written by a monitor that took over from one that died: the ticks it
    /// recovered from the world and those no monitor checked (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub takeover: Option<Takeover>,
    /// A run with a partial view (`[sensing] range`, `k_nearest`, `fov_deg`): what it did
    /// where the theory makes no claim (absent under full visibility).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partial_view: Option<super::partial_view::PartialViewReport>,
}

/// What a monitor that took over from one that died recovered of the ticks before it joined
/// (`report.json` `takeover`). Its predecessor's analysis died with it, so this report is
/// the run's only one: it covers every tick from `recovered.first` (the states the world
/// still kept) and every tick heard live after `recovered.last`. Ticks before the oldest
/// the world kept are `lost`, declared here and in report.md, and fail the verdict: a run
/// not checked whole does not pass.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Takeover {
    /// `[monitor] recovery_ticks`, its default filled in: how many states the world keeps.
    pub ring_ticks: u64,
    /// The states recovered from the world's ring (`enclose/<swarm>/recent/state`), none
    /// if the ring was empty or did not answer.
    pub recovered: Option<TickSpan>,
    /// The ticks before the first the monitor checked: no monitor of this report saw them
    /// (the outage outlasted the ring, or the world did not answer); none when the report
    /// covers the run from its tick 0.
    pub lost: Option<TickSpan>,
}

/// Consecutive ticks, both ends included.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TickSpan {
    /// The first.
    pub first: u64,
    /// The last.
    pub last: u64,
}

impl TickSpan {
    /// How many ticks it spans.
    pub fn ticks(&self) -> u64 {
        self.last - self.first + 1
    }

    /// `a..b` as people read it (`7` for one tick).
    pub fn words(&self) -> String {
        if self.first == self.last {
            self.first.to_string()
        } else {
            format!("{}..{}", self.first, self.last)
        }
    }
}

impl Report {
    /// The verdict as the report's first line says it: `PASS`, `FAIL`; a run outside its
    /// law's theory says so (`PASS, outside the theory of law `fixed` (equal-gains fails)`),
    /// and a pass whose checks a fault left unchecked says which (`PASS, with scale, angle
    /// not checked after 3.00 s: crash of agent 2`).
    pub fn headline(&self) -> String {
        let mut line = self.verdict.shout().to_string();
        let failing: Vec<&str> = self
            .law_preconditions
            .iter()
            .filter(|p| !p.holds)
            .map(|p| p.name.as_str())
            .collect();
        if !failing.is_empty() {
            line += &format!(
                ", outside the theory of law `{}` ({} {})",
                self.law,
                failing.join(", "),
                if failing.len() == 1 { "fails" } else { "fail" }
            );
        }
        if let (Verdict::Pass, Some(n)) = (self.verdict, &self.not_checked) {
            line += &format!(", {}", n.phrase());
        }
        if let Some(lost) = self.takeover.as_ref().and_then(|t| t.lost) {
            line += &format!(
                ", ticks {} not checked: the monitor was down longer than the world kept states",
                lost.words()
            );
        }
        line
    }
}

/// How long the unicycles' limits (`unicycle.v_max`, `unicycle.omega_max`) were active: while
/// none is, the offset points are exact single integrators and the theory holds for them;
/// the invariants' worst errors include what saturation cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SaturationReport {
    /// `unicycle.v_max`, m/s.
    pub v_max: f64,
    /// `unicycle.omega_max`, rad/s.
    pub omega_max: f64,
    /// Ticks on which any robot's inputs were clamped.
    pub ticks: u64,
    /// The same, s.
    pub secs: f64,
    /// The first and the last of them.
    pub first_tick: Option<u64>,
    /// The last.
    pub last_tick: Option<u64>,
    /// Ticks each robot was clamped.
    pub per_agent: Vec<u64>,
}

/// The run's numbers (`report.json` `summary`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The first tick the monitor saw (0 unless it joined late).
    pub first_tick: Option<u64>,
    /// The last tick it saw.
    pub last_tick: Option<u64>,
    /// `s_o` at the first tick seen (eq. 11).
    pub s_o_initial: Option<f64>,
    /// `s_o` at the last tick seen.
    pub s_o_final: Option<f64>,
    /// `alpha_o` at the first tick seen (eq. 9), rad.
    pub alpha_o_initial: Option<f64>,
    /// `alpha_o` at the last tick seen, rad.
    pub alpha_o_final: Option<f64>,
    /// gamma (eq. 14) at the first tick seen.
    pub gamma_initial: Option<f64>,
    /// gamma at the last tick seen.
    pub gamma_final: Option<f64>,
    /// gamma_minus (eq. 15) at the first tick seen.
    pub gamma_minus_initial: Option<f64>,
    /// gamma_minus at the last tick seen.
    pub gamma_minus_final: Option<f64>,
    /// Distance from the agents' centroid to the target at the last tick seen.
    pub centroid_distance_final: Option<f64>,
    /// Its largest value over the run.
    #[serde(deserialize_with = "nan_if_null")]
    pub centroid_distance_max: f64,
    /// The closest two agents came.
    pub closest_agents: Option<Closest>,
    /// The closest an agent came to the target (`j` is then `n_agents`).
    pub closest_target: Option<Closest>,
    /// The target's largest speed over one tick.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_target_speed: f64,
    /// Theorem 5.5's condition at the first tick seen (none for a degenerate start).
    pub preconditions: Option<Preconditions>,
    /// The tolerances of the run's checks (known from the first tick).
    pub tolerances: Option<Tolerances>,
    /// Ticks whose prediction needed a tick older than the history kept (not checked).
    pub ticks_unchecked: u64,
    /// Ticks not seen while a declared router restart cut the monitor off.
    pub ticks_missing_in_router_restarts: u64,
    /// The agents whose applied commands departed from the law's (from the truth of the
    /// tick each answered, with its own gain) beyond the noise: an override, a bug. Not a
    /// precondition: the invariants they break fail. Only the paper's laws are predicted.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub off_law: Vec<OffLaw>,
    /// The team as a ring around the target at the last tick seen (every law).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ring_final: Option<RingSummary>,
}

/// The team as a ring around the target at one tick (`enclose_core::ring`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RingSummary {
    /// Mean distance from the target.
    #[serde(deserialize_with = "nan_if_null")]
    pub radius_mean: f64,
    /// Smallest distance from the target.
    #[serde(deserialize_with = "nan_if_null")]
    pub radius_min: f64,
    /// Largest distance from the target.
    #[serde(deserialize_with = "nan_if_null")]
    pub radius_max: f64,
    /// Largest `|gap - 2 pi / N|` of the angular gaps, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub gap_error_max: f64,
    /// Mean angular speed around the target over the last tick, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub angular_speed: f64,
}

/// An agent whose commands did not match the law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OffLaw {
    /// The agent.
    pub agent: usize,
    /// The first tick its command departed.
    pub first_tick: u64,
    /// Ticks on which it departed.
    pub ticks: u64,
    /// The largest departure, `|u - u_law|` (world velocity units).
    #[serde(deserialize_with = "nan_if_null")]
    pub worst: f64,
    /// What the noise explains.
    #[serde(deserialize_with = "nan_if_null")]
    pub bound: f64,
}

/// One condition of the law's theory, judged for this run (`Law::preconditions`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LawPrecondition {
    /// Short name, e.g. `equal-gains`.
    pub name: String,
    /// Whether the run meets it; if not, the run is outside the law's theory.
    pub holds: bool,
    /// Why, one sentence.
    pub reason: String,
}

/// The closest approach of two things over the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Closest {
    /// Distance.
    #[serde(deserialize_with = "nan_if_null")]
    pub distance: f64,
    /// Tick.
    pub tick: u64,
    /// First element (agent id).
    pub i: usize,
    /// Second element (agent id, or `n_agents` for the target).
    pub j: usize,
}

/// Theorem 5.5 evaluated on the first tick seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Preconditions {
    /// The tick it was evaluated at (0 unless the monitor joined late).
    pub tick: u64,
    /// Whether every pair starts inside its safety circle.
    pub initial_holds: bool,
    /// Smallest margin over pairs.
    #[serde(deserialize_with = "nan_if_null")]
    pub min_margin: f64,
    /// Pairs that fail, `(i, j, margin)`, the target as index `n_agents`.
    #[serde(deserialize_with = "triples_nan_if_null")]
    pub failing_pairs: Vec<(usize, usize, f64)>,
    /// `K_c (s_o min |c_iN| - (r + r_t))`.
    #[serde(deserialize_with = "nan_if_null")]
    pub target_speed_bound: f64,
}

/// The tolerance of each check of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// Relative error of `s_o` against its prediction.
    #[serde(deserialize_with = "nan_if_null")]
    pub scale_rel: f64,
    /// Error of `alpha_o` against its prediction, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub angle_rad: f64,
    /// One-tick centroid residual, length.
    #[serde(deserialize_with = "nan_if_null")]
    pub centroid: f64,
    /// Relative error of `gamma_minus` against `(1 - a r)^(2k)` (exact mode only).
    #[serde(deserialize_with = "nan_if_null")]
    pub formation_rel: f64,
    /// Allowed `gamma_minus(end) / gamma_minus(0)` (decay mode).
    #[serde(deserialize_with = "nan_if_null")]
    pub formation_ratio: f64,
    /// Absolute floor of `gamma_minus` that counts as converged (noise floor).
    #[serde(deserialize_with = "nan_if_null")]
    pub formation_floor: f64,
    /// Whether gamma_minus is checked against its exact law (`fixed`, lockstep, no noise).
    pub formation_exact: bool,
    /// Relative error of an agent's own `s_o` against the truth's times its scale.
    #[serde(deserialize_with = "nan_if_null")]
    pub agreement_rel: f64,
    /// Error of an agent's own `alpha_o` against the truth's plus its frame rotation, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub agreement_rad: f64,
    /// Relative formation error `sqrt(gamma_minus / (s_o^2 sum_ij |c_i - c_j|^2))` under
    /// which the formation counts as re-converged after a fault.
    #[serde(deserialize_with = "nan_if_null")]
    pub converged_error: f64,
    /// `encircle`: every agent's final distance to the target within this fraction of
    /// `law.radius` (NaN in reports written before it was recorded, when it was 0.01).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub radius_rel: f64,
    /// `encircle`: the final gaps within this of `2 pi / N`, rad (likewise, was 0.01).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub gap_rad: f64,
    /// `encircle`: the final angular speed within this fraction of `max(|law.omega|, 0.1
    /// rad/s)` (likewise, was 0.01).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub angular_speed_rel: f64,
}

/// A declared fault as the monitor followed it: when the motion was back inside the theory
/// and when the formation (or, after a target jump, the tracking) had re-converged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultReport {
    /// Index in `[[faults]]`.
    pub index: usize,
    /// Kind, as in the config (`freeze`, `router-restart`, ...).
    pub kind: String,
    /// Agents hit.
    pub agents: Vec<usize>,
    /// Declared window, ticks `[start, end)`.
    pub start_tick: u64,
    /// End of the declared window.
    pub end_tick: u64,
    /// Whether the liveness checks are suspended while it lasts.
    pub suspends_checks: bool,
    /// First tick at or after the end at which every agent's command was applied again
    /// (the checks resume from the next step).
    pub recovered_tick: Option<u64>,
    /// First tick at or after recovery at which the relative formation error was back
    /// under `converged_error` (target jump: the centroid back near the target).
    pub reconverged_tick: Option<u64>,
    /// `(reconverged_tick - end_tick) dt`: re-convergence time after the fault ended (after
    /// the jump, for a target jump), s.
    pub reconvergence_secs: Option<f64>,
    /// Largest relative formation error `sqrt(gamma_minus / (s_o^2 sum_ij |c_i - c_j|^2))`
    /// from the start until re-convergence.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_formation_error: f64,
    /// Commands not applied (missed, dropped, frozen) from the start until recovery, in
    /// the ticks the monitor saw.
    pub commands_lost: u64,
    /// Ticks from the start until recovery that never reached the monitor (a router
    /// outage cut it off): their commands are not in `commands_lost` (the world counts
    /// them, `world.json`).
    pub ticks_not_seen: u64,
    /// The fault was over before the monitor's first tick (it joined late): nothing of it
    /// was seen.
    pub before_monitor: bool,
}

/// What watching cost the monitor (`report.json` `monitor`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MonitorCost {
    /// Live status messages published.
    pub status_published: u64,
    /// The same per second of wall time.
    #[serde(deserialize_with = "nan_if_null")]
    pub status_hz: f64,
    /// CPU time (user + system) the monitor used, s (none if unknown).
    pub cpu_secs: Option<f64>,
    /// `cpu_secs / wall_secs`.
    pub cpu_share: Option<f64>,
    /// Wall time, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_secs: f64,
}

#[cfg(test)]
#[path = "report_tests.rs"]
mod tests;
