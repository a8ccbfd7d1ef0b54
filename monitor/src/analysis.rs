//! The monitor's checks, with no I/O: feed it each tick's truth, it computes the optimal
//! similarity, the costs and the distances, compares `s_o`, `alpha_o`, the centroid and
//! `gamma_minus` with what the law predicts in discrete time, and keeps the worst error of
//! each check with the tick it happened at.
//!
//! Predictions come from [`enclose_core::closed_loop::law_step`]: from the truth of the
//! tick each agent acted on (its command's age, 0 in lockstep), with the common gain ratio
//! `r` of that tick (1 for metric sensing, the true `1/|q_i - q_j|` of the agreed pair when
//! agents normalise, the mean of the agents' `r_k(t)` otherwise), the law gives the change of
//! `z = P + i P_perp` and of the centroid over the tick. The error between measured and
//! predicted `z` is accumulated over the run; its part along `z` is the relative error of
//! `s_o`, its part across `z` the error of `alpha_o`. In lockstep this reproduces the closed
//! forms of DESIGN.md: `s_o` constant (or growing by `sqrt(1 + (a tan(da))^2)` per tick for
//! the printed Controller 2), `alpha_o` constant or turning by the law's angle per tick, the
//! centroid obeying `p_k+1 = p_k + a r (q_target(t_k) - p_k)` (Theorem 5.4). A missed
//! command is predicted as if the agent had acted: the theory does not know faults, so a
//! fault shows as a violation. Under `fixed`, `gamma_minus` shrinks by `(1 - a r)^2`.

use std::collections::VecDeque;

use enclose_core::closed_loop::{law_step, z_of, TickView};
use enclose_core::collision::safety_condition;
use enclose_core::config::Config;
use enclose_core::cost::costs;
use enclose_core::wire::{State, Telemetry};
use enclose_core::Vec2;
use serde::Serialize;

use crate::tolerance::Tolerances;

/// One invariant's outcome, as it goes into `report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct InvariantReport {
    /// Short name: `scale`, `angle`, `centroid`, `formation`, `agent-collisions`,
    /// `target-collisions`, `commands`, `ticks`.
    pub name: String,
    /// Whether it held over the whole run.
    pub holds: bool,
    /// The worst error seen (for distances: the smallest distance).
    pub measured: f64,
    /// The tolerance (for distances: the smallest allowed distance).
    pub tolerance: f64,
    /// What the theory predicts, in words.
    pub prediction: String,
    /// Tick of the worst value.
    pub worst_tick: Option<u64>,
    /// First tick at which it was violated.
    pub first_violation_tick: Option<u64>,
    /// Ticks at which it was violated.
    pub violations: u64,
}

/// Tracks the worst error of one check against a tolerance.
#[derive(Debug, Clone)]
struct Check {
    name: &'static str,
    prediction: String,
    tolerance: f64,
    worst: f64,
    worst_tick: Option<u64>,
    first_violation: Option<u64>,
    violations: u64,
}

impl Check {
    fn new(name: &'static str, prediction: String, tolerance: f64) -> Self {
        Self {
            name,
            prediction,
            tolerance,
            worst: 0.0,
            worst_tick: None,
            first_violation: None,
            violations: 0,
        }
    }

    fn observe(&mut self, tick: u64, error: f64) {
        // A NaN error is a violation, never silently the best value.
        let error = if error.is_nan() { f64::INFINITY } else { error };
        if self.worst_tick.is_none() || error > self.worst {
            self.worst = error;
            self.worst_tick = Some(tick);
        }
        if error > self.tolerance {
            self.violations += 1;
            self.first_violation.get_or_insert(tick);
        }
    }

    fn report(&self) -> InvariantReport {
        InvariantReport {
            name: self.name.to_string(),
            holds: self.violations == 0,
            measured: self.worst,
            tolerance: self.tolerance,
            prediction: self.prediction.clone(),
            worst_tick: self.worst_tick,
            first_violation_tick: self.first_violation,
            violations: self.violations,
        }
    }
}

/// The closest approach of two things over the run.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Closest {
    /// Distance.
    pub distance: f64,
    /// Tick.
    pub tick: u64,
    /// First element (agent id).
    pub i: usize,
    /// Second element (agent id, or `n` for the target).
    pub j: usize,
}

/// What the monitor derives from one tick, for `trajectory.csv` and the live view.
#[derive(Debug, Clone, PartialEq)]
pub struct TickRecord {
    /// Tick.
    pub tick: u64,
    /// Time, s.
    pub t: f64,
    /// Target position.
    pub target: Vec2,
    /// Agent positions.
    pub agents: Vec<Vec2>,
    /// Optimal rotation of the truth (NaN if degenerate).
    pub alpha_o: f64,
    /// Optimal scale of the truth (NaN if degenerate).
    pub s_o: f64,
    /// gamma (eq. 14).
    pub gamma: f64,
    /// gamma_minus (eq. 15).
    pub gamma_minus: f64,
    /// Distance from the agents' centroid to the target.
    pub centroid_distance: f64,
}

/// A recent tick, to predict later ones from.
#[derive(Debug, Clone)]
struct Past {
    tick: u64,
    agents: Vec<Vec2>,
    target: Vec2,
    centroid: Vec2,
    z: nalgebra::Complex<f64>,
    gain_ratio: f64,
    /// Age of each agent's command applied over this tick (0 for a missed one: the theory
    /// assumes every agent acted on this tick).
    ages: Vec<u64>,
    gm_pred: f64,
}

/// How many past ticks are kept for commands that answer old observations.
const HISTORY: usize = 64;

/// Theorem 5.5 evaluated on the first tick seen.
#[derive(Debug, Clone, Serialize)]
pub struct Preconditions {
    /// The tick it was evaluated at (0 unless the monitor joined late).
    pub tick: u64,
    /// Whether every pair starts inside its safety circle.
    pub initial_holds: bool,
    /// Smallest margin over pairs.
    pub min_margin: f64,
    /// Pairs that fail, `(i, j, margin)`, the target as index n.
    pub failing_pairs: Vec<(usize, usize, f64)>,
    /// `K_c (s_o min |c_iN| - (r + r_t))`.
    pub target_speed_bound: f64,
}

/// The monitor's running analysis of one run.
#[derive(Debug)]
pub struct Analyzer {
    config: Config,
    tol: Option<Tolerances>,
    history: VecDeque<Past>,
    z_error: nalgebra::Complex<f64>,
    first: Option<TickRecord>,
    last: Option<TickRecord>,
    scale: Option<Check>,
    angle: Option<Check>,
    centroid: Option<Check>,
    formation_exact: Option<Check>,
    gm_first: f64,
    closest_agents: Option<Closest>,
    closest_target: Option<Closest>,
    max_centroid_distance: f64,
    max_target_speed: f64,
    preconditions: Option<Preconditions>,
    /// Ticks seen.
    pub ticks: u64,
    /// Ticks the monitor expected but did not see (gaps in the tick sequence).
    pub ticks_missing: u64,
    /// Ticks whose prediction needed a tick older than the history kept (not checked).
    pub ticks_unchecked: u64,
    /// Missed commands per agent, as the world reported them.
    pub missed: Vec<u64>,
    /// Ticks at which at least one command was missed.
    pub ticks_with_missed: u64,
    /// Commands the world rejected (from the newest state).
    pub world_rejected: u64,
    /// Telemetry messages per agent.
    pub telemetry: Vec<u64>,
    /// Observations each agent reported rejecting (newest telemetry).
    pub agent_rejected: Vec<u64>,
    /// Whether the last tick of the run was seen.
    pub complete: bool,
}

/// The gain ratio the agents act with at this tick, and whether it is common to all.
fn gain_ratio(config: &Config, state: &State, agents: &[Vec2]) -> (f64, bool) {
    if let Some([i, j]) = config.normalise {
        return (1.0 / (agents[i] - agents[j]).norm(), true);
    }
    let n = state.scales.len() as f64;
    let mean = state.scales.iter().sum::<f64>() / n;
    let spread = state
        .scales
        .iter()
        .map(|r| (r - mean).abs())
        .fold(0.0, f64::max);
    (mean, spread <= 1e-12 * mean)
}

fn v(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

impl Analyzer {
    /// A fresh analysis for a validated config.
    pub fn new(config: Config) -> Self {
        let n = config.n_agents();
        Self {
            config,
            tol: None,
            history: VecDeque::with_capacity(HISTORY),
            z_error: nalgebra::Complex::new(0.0, 0.0),
            first: None,
            last: None,
            scale: None,
            angle: None,
            centroid: None,
            formation_exact: None,
            gm_first: 0.0,
            closest_agents: None,
            closest_target: None,
            max_centroid_distance: 0.0,
            max_target_speed: 0.0,
            preconditions: None,
            ticks: 0,
            ticks_missing: 0,
            ticks_unchecked: 0,
            missed: vec![0; n],
            ticks_with_missed: 0,
            world_rejected: 0,
            telemetry: vec![0; n],
            agent_rejected: vec![0; n],
            complete: false,
        }
    }

    /// The config.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The tolerances (known after the first tick).
    pub fn tolerances(&self) -> Option<&Tolerances> {
        self.tol.as_ref()
    }

    /// The newest tick's record.
    pub fn last(&self) -> Option<&TickRecord> {
        self.last.as_ref()
    }

    /// Count one agent's telemetry.
    pub fn telemetry(&mut self, t: &Telemetry) {
        if let enclose_core::wire::NodeId::Agent(k) = t.header.sender {
            let k = k as usize;
            if k < self.telemetry.len() {
                self.telemetry[k] += 1;
                self.agent_rejected[k] = self.agent_rejected[k].max(t.rejected);
            }
        }
    }

    /// Analyse one tick of truth (already validated against the run's limits).
    pub fn push(&mut self, state: &State) -> TickRecord {
        let cfg = &self.config;
        let n = cfg.n_agents();
        let tick = state.header.tick;
        let agents: Vec<Vec2> = state.agents.iter().map(|p| v(*p)).collect();
        let target = v(state.target);
        let centroid = agents.iter().sum::<Vec2>() / n as f64;
        let c = costs(&cfg.pattern, &agents, target).ok();
        let (alpha_o, s_o) = c
            .map(|c| (c.fit.alpha_o, c.fit.s_o))
            .unwrap_or((f64::NAN, f64::NAN));
        let (gamma, gamma_minus) = c
            .map(|c| (c.gamma, c.gamma_minus))
            .unwrap_or((f64::NAN, f64::NAN));
        let record = TickRecord {
            tick,
            t: state.t,
            target,
            agents: agents.clone(),
            alpha_o,
            s_o,
            gamma,
            gamma_minus,
            centroid_distance: (centroid - target).norm(),
        };
        let (ratio, _common) = gain_ratio(cfg, state, &agents);
        let a = cfg.controller.gain_per_sec() * cfg.clock.dt_secs;

        // Distances: every pair, every tick.
        for i in 0..n {
            let d = (agents[i] - target).norm();
            if self.closest_target.is_none_or(|c| d < c.distance) {
                self.closest_target = Some(Closest {
                    distance: d,
                    tick,
                    i,
                    j: n,
                });
            }
            for j in (i + 1)..n {
                let d = (agents[i] - agents[j]).norm();
                if self.closest_agents.is_none_or(|c| d < c.distance) {
                    self.closest_agents = Some(Closest {
                        distance: d,
                        tick,
                        i,
                        j,
                    });
                }
            }
        }
        self.max_centroid_distance = self.max_centroid_distance.max(record.centroid_distance);
        for &k in &state.missed {
            self.missed[k as usize] += 1;
        }
        if !state.missed.is_empty() {
            self.ticks_with_missed += 1;
        }
        self.world_rejected = state.rejected;

        let z = z_of(&cfg.pattern, &agents);
        let mut ages: Vec<u64> = state.command_age.clone();
        for &k in &state.missed {
            ages[k as usize] = 0;
        }
        let prev = self.history.back().filter(|p| p.tick + 1 == tick).cloned();
        if let Some(p) = self.history.back() {
            if tick > p.tick + 1 {
                self.ticks_missing += tick - p.tick - 1;
            }
        }
        let sources: Option<Vec<TickView>> = prev.as_ref().and_then(|p| {
            (0..n)
                .map(|i| {
                    let j = p.tick.checked_sub(p.ages[i])?;
                    let src = self.history.iter().find(|h| h.tick == j)?;
                    Some(TickView {
                        agents: &src.agents,
                        target: src.target,
                        z: src.z,
                        gain_ratio: src.gain_ratio,
                    })
                })
                .collect()
        });
        let gm_pred = match (&prev, sources) {
            (Some(p), Some(sources)) => {
                let step = law_step(&cfg.controller, &cfg.pattern, &sources);
                let gm_pred = p.gm_pred * (1.0 - a * p.gain_ratio).powi(2);
                self.max_target_speed = self
                    .max_target_speed
                    .max((target - p.target).norm() / cfg.clock.dt_secs);
                let tol = self.tol.expect("tolerances are set on the first tick");
                self.z_error += z - (p.z + step.dz);
                let along = self.z_error * z.conj() / z.norm_sqr();
                if let Some(ch) = self.scale.as_mut() {
                    ch.observe(tick, along.re.abs());
                }
                if let Some(ch) = self.angle.as_mut() {
                    ch.observe(tick, along.im.abs());
                }
                if let Some(ch) = self.centroid.as_mut() {
                    ch.observe(tick, (centroid - p.centroid - step.dcentroid).norm());
                }
                if let Some(ch) = self.formation_exact.as_mut() {
                    ch.observe(
                        tick,
                        (gamma_minus - gm_pred).abs() / (gm_pred + tol.formation_floor),
                    );
                }
                gm_pred
            }
            (Some(p), None) => {
                self.ticks_unchecked += 1;
                p.gm_pred * (1.0 - a * p.gain_ratio).powi(2)
            }
            (None, _) => {
                // First tick, or after a gap: (re)anchor the predictions on what we see.
                self.start_checks(&record, state, ratio);
                self.history.clear();
                self.z_error = nalgebra::Complex::new(0.0, 0.0);
                gamma_minus
            }
        };
        if self.history.len() == HISTORY {
            self.history.pop_front();
        }
        self.history.push_back(Past {
            tick,
            agents,
            target,
            centroid,
            z,
            gain_ratio: ratio,
            ages,
            gm_pred,
        });
        self.ticks += 1;
        if state.last {
            self.complete = true;
        }
        self.last = Some(record.clone());
        record
    }

    fn start_checks(&mut self, first: &TickRecord, _state: &State, ratio: f64) {
        if self.first.is_some() {
            return;
        }
        let cfg = &self.config;
        let tol = Tolerances::for_run(cfg, first.s_o, ratio);
        let law = cfg.controller.law();
        let (scale_pred, angle_pred) = match law {
            enclose_core::control::Law::Fixed => (
                "s_o constant (Lemma 5.1)".to_string(),
                "alpha_o constant (Lemma 5.2)".to_string(),
            ),
            enclose_core::control::Law::Rotating => {
                let p = cfg.controller.step_prediction(1.0);
                (
                    format!(
                        "s_o grows by {:.12} per tick (sampled printed Controller 2, DESIGN.md)",
                        p.scale_factor
                    ),
                    format!(
                        "alpha_o turns by atan(a tan(dalpha)) = {:.12e} rad per tick",
                        p.turn_rad
                    ),
                )
            }
            enclose_core::control::Law::RotatingSampled => {
                let p = cfg.controller.step_prediction(1.0);
                (
                    "s_o constant (sampled-exact Controller 2)".to_string(),
                    format!(
                        "alpha_o turns by dt K_c tan(dalpha) = {:.12e} rad per tick",
                        p.turn_rad
                    ),
                )
            }
        };
        self.scale = Some(Check::new("scale", scale_pred, tol.scale_rel));
        self.angle = Some(Check::new("angle", angle_pred, tol.angle_rad));
        self.centroid = Some(Check::new(
            "centroid",
            "p_k+1 = p_k + a r (q_target(t_k) - p_k) (Theorem 5.4)".into(),
            tol.centroid,
        ));
        if tol.formation_exact {
            self.formation_exact = Some(Check::new(
                "formation",
                "gamma_minus shrinks by (1 - a r)^2 per tick".into(),
                tol.formation_rel,
            ));
        }
        self.gm_first = first.gamma_minus;
        if let Ok(c) = safety_condition(
            &cfg.pattern,
            &first.agents,
            first.target,
            cfg.controller.gain_per_sec(),
            cfg.safety.agent_radius,
            cfg.safety.target_radius,
        ) {
            self.preconditions = Some(Preconditions {
                tick: first.tick,
                initial_holds: c.initial_holds(),
                min_margin: c.min_margin(),
                failing_pairs: c.failing_pairs().map(|p| (p.i, p.j, p.margin)).collect(),
                target_speed_bound: c.target_speed_bound,
            });
        }
        self.tol = Some(tol);
        self.first = Some(first.clone());
    }

    /// The outcome of every invariant so far.
    pub fn invariants(&self) -> Vec<InvariantReport> {
        let mut out: Vec<InvariantReport> = [&self.scale, &self.angle, &self.centroid]
            .iter()
            .filter_map(|c| c.as_ref().map(Check::report))
            .collect();
        let cfg = &self.config;
        if let (Some(first), Some(last), Some(tol)) = (&self.first, &self.last, &self.tol) {
            match &self.formation_exact {
                Some(ch) => out.push(ch.report()),
                None => {
                    let allowed = tol.formation_ratio * self.gm_first + tol.formation_floor;
                    let holds = last.gamma_minus <= allowed;
                    out.push(InvariantReport {
                        name: "formation".into(),
                        holds,
                        measured: last.gamma_minus,
                        tolerance: allowed,
                        prediction: format!(
                            "gamma_minus decays exponentially: final <= {:.3e} x initial ({:.3e}) + noise floor {:.3e}",
                            tol.formation_ratio, first.gamma_minus, tol.formation_floor
                        ),
                        worst_tick: Some(last.tick),
                        first_violation_tick: (!holds).then_some(last.tick),
                        violations: u64::from(!holds),
                    });
                }
            }
        }
        let r = cfg.safety.agent_radius;
        let rt = cfg.safety.target_radius;
        for (name, closest, required) in [
            ("agent-collisions", self.closest_agents, 2.0 * r),
            ("target-collisions", self.closest_target, r + rt),
        ] {
            if let Some(c) = closest {
                let holds = c.distance >= required;
                out.push(InvariantReport {
                    name: name.into(),
                    holds,
                    measured: c.distance,
                    tolerance: required,
                    prediction: format!(
                        "closest pair ({}, {}) stays at least {required} apart",
                        c.i, c.j
                    ),
                    worst_tick: Some(c.tick),
                    first_violation_tick: (!holds).then_some(c.tick),
                    violations: u64::from(!holds),
                });
            }
        }
        let missed: u64 = self.missed.iter().sum();
        out.push(InvariantReport {
            name: "commands".into(),
            holds: missed == 0 && self.world_rejected == 0,
            measured: (missed + self.world_rejected) as f64,
            tolerance: 0.0,
            prediction: "every agent's command arrives for every tick; none is rejected".into(),
            worst_tick: None,
            first_violation_tick: None,
            violations: self.ticks_with_missed,
        });
        out.push(InvariantReport {
            name: "ticks".into(),
            holds: self.complete && self.ticks_missing == 0,
            measured: self.ticks_missing as f64,
            tolerance: 0.0,
            prediction: "the monitor sees every tick up to the last".into(),
            worst_tick: None,
            first_violation_tick: None,
            violations: self.ticks_missing + u64::from(!self.complete),
        });
        out
    }

    /// The summary numbers of the report.
    pub fn summary(&self) -> serde_json::Value {
        let f = self.first.as_ref();
        let l = self.last.as_ref();
        serde_json::json!({
            "first_tick": f.map(|r| r.tick),
            "last_tick": l.map(|r| r.tick),
            "s_o_initial": f.map(|r| r.s_o),
            "s_o_final": l.map(|r| r.s_o),
            "alpha_o_initial": f.map(|r| r.alpha_o),
            "alpha_o_final": l.map(|r| r.alpha_o),
            "gamma_initial": f.map(|r| r.gamma),
            "gamma_final": l.map(|r| r.gamma),
            "gamma_minus_initial": f.map(|r| r.gamma_minus),
            "gamma_minus_final": l.map(|r| r.gamma_minus),
            "centroid_distance_final": l.map(|r| r.centroid_distance),
            "centroid_distance_max": self.max_centroid_distance,
            "closest_agents": self.closest_agents,
            "closest_target": self.closest_target,
            "max_target_speed": self.max_target_speed,
            "preconditions": self.preconditions,
            "tolerances": self.tol,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{Header, NodeId};

    const CONFIG: &str = r#"
name = "t"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [2.0, 0.0], [1.0, 2.0]]
initial = [[0.1, 0.2], [2.3, -0.1], [0.9, 2.2]]
[target]
motion = "static"
start = [1.0, 0.7]
[clock]
steps = 3
"#;

    fn state(tick: u64, agents: &[Vec2], velocities: &[Vec2], last: bool) -> State {
        State {
            header: Header::new(NodeId::World, tick, tick),
            t: tick as f64 * 0.01,
            target: [1.0, 0.7],
            agents: agents.iter().map(|a| [a.x, a.y]).collect(),
            velocities: velocities.iter().map(|a| [a.x, a.y]).collect(),
            scales: vec![1.0; agents.len()],
            frames: vec![0.0; agents.len()],
            missed: vec![],
            command_age: vec![0; agents.len()],
            rejected: 0,
            last,
        }
    }

    /// Drive the analyzer with the exact law; then with one agent that moves wrongly.
    fn run(perturb: bool) -> Vec<InvariantReport> {
        let config = Config::from_toml_str(CONFIG).unwrap();
        let pattern = config.pattern.clone();
        let ctrl = config.controller;
        let mut q = config.initial.clone();
        let target = Vec2::new(1.0, 0.7);
        let mut an = Analyzer::new(config);
        for tick in 0..=3u64 {
            let u: Vec<Vec2> = (0..3)
                .map(|k| {
                    let rel: Vec<Vec2> = q.iter().map(|p| p - q[k]).collect();
                    let f = enclose_core::pattern_fit::fit(&pattern, &rel).unwrap();
                    let mut u = ctrl.command(&pattern, k, &f, target - q[k]);
                    if perturb && k == 1 {
                        u *= 1.5;
                    }
                    u
                })
                .collect();
            an.push(&state(tick, &q, &u, tick == 3));
            for (p, u) in q.iter_mut().zip(&u) {
                *p += u * 0.01;
            }
        }
        an.invariants()
    }

    #[test]
    fn the_exact_law_passes_and_a_wrong_agent_is_caught() {
        let good = run(false);
        assert!(good.iter().all(|i| i.holds), "{good:#?}");
        let bad = run(true);
        let failed: Vec<&str> = bad
            .iter()
            .filter(|i| !i.holds)
            .map(|i| i.name.as_str())
            .collect();
        assert!(
            failed.contains(&"scale") || failed.contains(&"angle"),
            "{failed:?}"
        );
        assert!(failed.contains(&"centroid"), "{failed:?}");
    }
}
