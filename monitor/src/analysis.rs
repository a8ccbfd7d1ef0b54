//! The monitor's checks, with no I/O: feed it each tick's truth, it computes the optimal
//! similarity, the costs and the distances, compares `s_o`, `alpha_o`, the centroid and
//! `gamma_minus` with what the law predicts in discrete time, checks each agent's own estimate
//! against the truth, and keeps every check's record over time ([`crate::check`]).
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
use enclose_core::control::Law;
use enclose_core::cost::costs;
use enclose_core::wire::{NodeId, State, Telemetry};
use enclose_core::{wrap_angle, Vec2};
use nalgebra::Complex;
use serde::Serialize;

pub use crate::outcome::FaultOutcome;
use crate::outcome::FaultView;

use crate::check::{Check, InvariantReport};
use crate::health::Health;
use crate::series::{Sample, Series};
use crate::tolerance::Tolerances;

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

/// A recent tick, to predict later ones from and to check agents' estimates against.
#[derive(Debug, Clone)]
struct Past {
    tick: u64,
    t: f64,
    agents: Vec<Vec2>,
    target: Vec2,
    centroid: Vec2,
    z: Complex<f64>,
    s_o: f64,
    alpha_o: f64,
    /// The common gain ratio the theory assumes at this tick.
    gain_ratio: f64,
    /// Each agent's effective measurement scale at this tick (after any normalising).
    agent_scales: Vec<f64>,
    frames: Vec<f64>,
    /// Age of each agent's command applied over this tick (0 for a missed one: the theory
    /// assumes every agent acted on this tick).
    ages: Vec<u64>,
    gm_pred: f64,
    /// A declared fault took the motion outside the theory at this tick.
    disturbed: bool,
}

/// How many past ticks are kept for commands that answer old observations and for
/// telemetry that arrives late.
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

/// Every check, created on the first tick seen (their tolerances depend on it).
#[derive(Debug)]
struct Checks {
    scale: Check,
    angle: Check,
    centroid: Check,
    formation_exact: Option<Check>,
    agent_distance: Check,
    target_distance: Check,
    agreement_scale: Check,
    agreement_angle: Check,
}

/// The monitor's running analysis of one run.
#[derive(Debug)]
pub struct Analyzer {
    config: Config,
    tol: Option<Tolerances>,
    checks: Option<Checks>,
    history: VecDeque<Past>,
    z_error: Complex<f64>,
    pending_telemetry: Vec<Telemetry>,
    first: Option<TickRecord>,
    last: Option<TickRecord>,
    closest_agents: Option<Closest>,
    closest_target: Option<Closest>,
    max_centroid_distance: f64,
    max_target_speed: f64,
    preconditions: Option<Preconditions>,
    /// Transport health.
    pub health: Health,
    /// The time series for the plots.
    pub series: Series,
    /// Ticks seen.
    pub ticks: u64,
    /// Ticks the monitor expected but did not see (gaps in the tick sequence).
    pub ticks_missing: u64,
    /// Ticks not seen while a declared router restart cut the monitor off.
    pub ticks_missing_excused: u64,
    /// Ticks whose prediction needed a tick older than the history kept (not checked).
    pub ticks_unchecked: u64,
    /// Whether the last tick of the run was seen.
    pub complete: bool,
    /// Whether the run is over for the monitor (last tick seen, or the world gone).
    ended: bool,
    /// The declared faults, followed.
    faults: Vec<FaultOutcome>,
    /// Commands not applied at ticks no declared fault explains.
    missed_undeclared: u64,
    /// `sum_ij |c_i - c_j|^2` over agent pairs, the scale of gamma_minus.
    gm_scale: f64,
}

fn v(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

impl Analyzer {
    /// A fresh analysis for a validated config.
    pub fn new(config: Config) -> Self {
        let n = config.n_agents();
        let steps = config.clock.steps;
        let faults = config.faults.iter().map(FaultOutcome::new).collect();
        let offsets: Vec<Vec2> = (0..n).map(|i| config.pattern.offset(i)).collect();
        let sum: Vec2 = offsets.iter().sum();
        let gm_scale = 2.0 * n as f64 * offsets.iter().map(|c| c.norm_squared()).sum::<f64>()
            - 2.0 * sum.norm_squared();
        let dt = config.clock.dt_secs;
        let fault_windows = config
            .faults
            .iter()
            .map(|f| (f.start_tick as f64 * dt, f.end_tick as f64 * dt))
            .collect();
        Self {
            config,
            tol: None,
            checks: None,
            history: VecDeque::with_capacity(HISTORY),
            z_error: Complex::new(0.0, 0.0),
            pending_telemetry: Vec::new(),
            first: None,
            last: None,
            closest_agents: None,
            closest_target: None,
            max_centroid_distance: 0.0,
            max_target_speed: 0.0,
            preconditions: None,
            health: Health::new(n),
            series: Series {
                fault_windows,
                ..Series::new(steps, n)
            },
            ticks: 0,
            ticks_missing: 0,
            ticks_missing_excused: 0,
            ticks_unchecked: 0,
            complete: false,
            ended: false,
            faults,
            missed_undeclared: 0,
            gm_scale,
        }
    }

    /// The declared faults as followed so far.
    pub fn faults(&self) -> &[FaultOutcome] {
        &self.faults
    }

    /// The run is over (the world left): checks decided at the end are decided now.
    pub fn mark_ended(&mut self) {
        self.ended = true;
    }

    fn finished(&self) -> bool {
        self.complete || self.ended
    }

    /// The config.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The tolerances (known after the first tick).
    pub fn tolerances(&self) -> Option<&Tolerances> {
        self.tol.as_ref()
    }

    /// The first tick's record.
    pub fn first(&self) -> Option<&TickRecord> {
        self.first.as_ref()
    }

    /// The newest tick's record.
    pub fn last(&self) -> Option<&TickRecord> {
        self.last.as_ref()
    }

    /// One agent's telemetry (already validated): counted now, checked against the truth of
    /// its tick once that tick has been seen.
    pub fn telemetry(&mut self, t: &Telemetry) {
        self.health.telemetry(t);
        self.pending_telemetry.push(t.clone());
        self.match_telemetry();
    }

    /// Check waiting telemetry whose tick has been seen.
    fn match_telemetry(&mut self) {
        let Some(newest) = self.history.back().map(|p| p.tick) else {
            return;
        };
        let oldest = self.history.front().map(|p| p.tick).unwrap_or(newest);
        let pending = std::mem::take(&mut self.pending_telemetry);
        for t in pending {
            let tick = t.header.tick;
            if tick > newest {
                self.pending_telemetry.push(t);
                continue;
            }
            let (Some(past), Some(checks), NodeId::Agent(k)) = (
                self.history.iter().find(|p| p.tick == tick),
                self.checks.as_mut(),
                t.header.sender,
            ) else {
                if tick < oldest {
                    self.health.telemetry_unmatched += 1;
                }
                continue;
            };
            let k = k as usize;
            if past.disturbed {
                checks.agreement_scale.excuse();
                checks.agreement_angle.excuse();
                continue;
            }
            checks.agreement_scale.resume();
            checks.agreement_angle.resume();
            // Eq. (37), (40): the agent's s_o is the truth's times its effective scale; eq.
            // (36): its alpha_o is the truth's plus its frame rotation.
            let s_expected = past.s_o * past.agent_scales[k];
            let a_expected = past.alpha_o + past.frames[k];
            checks
                .agreement_scale
                .observe(tick, (t.s_o / s_expected - 1.0).abs());
            checks
                .agreement_angle
                .observe(tick, wrap_angle(t.alpha_o - a_expected).abs());
            self.series.push_estimate(
                k,
                tick,
                past.t,
                t.alpha_o - past.frames[k],
                t.s_o / past.agent_scales[k],
            );
        }
    }

    /// Analyse one tick of truth (already validated against the run's limits).
    pub fn push(&mut self, state: &State) -> TickRecord {
        if self.checks.is_none() {
            let agents: Vec<Vec2> = state.agents.iter().map(|p| v(*p)).collect();
            let first = self.record(state, &agents);
            let ratio = self.gain_ratio(state, &agents).1;
            self.start_checks(&first, ratio);
        }
        let cfg = &self.config;
        let n = cfg.n_agents();
        let tick = state.header.tick;
        let agents: Vec<Vec2> = state.agents.iter().map(|p| v(*p)).collect();
        let target = v(state.target);
        let centroid = agents.iter().sum::<Vec2>() / n as f64;
        let record = self.record(state, &agents);
        let (s_o, alpha_o, gamma_minus) = (record.s_o, record.alpha_o, record.gamma_minus);
        let (agent_scales, ratio) = self.gain_ratio(state, &agents);
        let a = cfg.controller.gain_per_sec() * cfg.clock.dt_secs;
        self.health.state(state);
        self.max_centroid_distance = self.max_centroid_distance.max(record.centroid_distance);

        let z = z_of(&cfg.pattern, &agents);
        let mut ages: Vec<u64> = state.command_age.clone();
        for &k in &state.missed {
            ages[k as usize] = 0;
        }
        let prev = self.history.back().filter(|p| p.tick + 1 == tick).cloned();
        // Declared faults: is the motion outside the theory at this tick?
        let formation_error = (gamma_minus / (s_o * s_o * self.gm_scale)).sqrt();
        let converged_error = self.tol.map_or(0.01, |t| t.converged_error);
        let view = FaultView {
            formation_error: if formation_error.is_finite() {
                formation_error
            } else {
                f64::INFINITY
            },
            converged_error,
            centroid: record.centroid_distance,
            previous_centroid: self.last.as_ref().map(|l| l.centroid_distance),
            dt_secs: cfg.clock.dt_secs,
            first_tick: self.first.as_ref().map_or(tick, |f| f.tick),
        };
        let lost = state.missed.len() as u64;
        let mut disturbed = false;
        for f in &mut self.faults {
            disturbed |= f.follow(tick, lost, view);
        }
        if !disturbed {
            self.missed_undeclared += lost;
        }
        // The step into this tick answers the previous tick's commands.
        let step_excused = prev.as_ref().is_some_and(|p| p.disturbed);
        if let Some(p) = self.history.back() {
            if tick > p.tick + 1 {
                // A gap that opens inside a declared router restart is the restart's.
                let restart = self.config.faults.iter().any(|f| {
                    matches!(f.kind, enclose_core::faults::FaultKind::RouterRestart)
                        && (f.start_tick..=f.end_tick).contains(&(p.tick + 1))
                });
                if restart {
                    self.ticks_missing_excused += tick - p.tick - 1;
                } else {
                    self.ticks_missing += tick - p.tick - 1;
                }
                for f in &mut self.faults {
                    f.unseen(p.tick + 1, tick - 1);
                }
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
        let checks = self
            .checks
            .as_mut()
            .expect("checks exist after the first tick");
        let tol = self.tol.expect("tolerances exist after the first tick");
        let gm_pred = match (&prev, sources) {
            (Some(_), _) if step_excused => {
                // A declared fault moved the swarm outside the theory: no prediction; the
                // next one starts from what we see now.
                checks.scale.excuse();
                checks.angle.excuse();
                checks.centroid.excuse();
                if let Some(ch) = checks.formation_exact.as_mut() {
                    ch.excuse();
                }
                gamma_minus
            }
            (Some(p), Some(sources)) => {
                checks.scale.resume();
                checks.angle.resume();
                checks.centroid.resume();
                if let Some(ch) = checks.formation_exact.as_mut() {
                    ch.resume();
                }
                let step = law_step(&cfg.controller, &cfg.pattern, &sources);
                let gm_pred = p.gm_pred * (1.0 - a * p.gain_ratio).powi(2);
                self.max_target_speed = self
                    .max_target_speed
                    .max((target - p.target).norm() / cfg.clock.dt_secs);
                self.z_error += z - (p.z + step.dz);
                let along = self.z_error * z.conj() / z.norm_sqr();
                checks.scale.observe(tick, along.re.abs());
                checks.angle.observe(tick, along.im.abs());
                checks
                    .centroid
                    .observe(tick, (centroid - p.centroid - step.dcentroid).norm());
                if let Some(ch) = checks.formation_exact.as_mut() {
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
                self.history.clear();
                self.z_error = Complex::new(0.0, 0.0);
                gamma_minus
            }
        };
        // Distances: every pair, every tick.
        let mut closest_target: Option<Closest> = None;
        let mut closest_agents: Option<Closest> = None;
        for i in 0..n {
            let d = (agents[i] - target).norm();
            if closest_target.is_none_or(|c| d < c.distance) {
                closest_target = Some(Closest {
                    distance: d,
                    tick,
                    i,
                    j: n,
                });
            }
            for j in (i + 1)..n {
                let d = (agents[i] - agents[j]).norm();
                if closest_agents.is_none_or(|c| d < c.distance) {
                    closest_agents = Some(Closest {
                        distance: d,
                        tick,
                        i,
                        j,
                    });
                }
            }
        }
        if let Some(c) = closest_agents {
            checks.agent_distance.observe(tick, c.distance);
            if self.closest_agents.is_none_or(|o| c.distance < o.distance) {
                self.closest_agents = Some(c);
            }
        }
        if let Some(c) = closest_target {
            checks.target_distance.observe(tick, c.distance);
            if self.closest_target.is_none_or(|o| c.distance < o.distance) {
                self.closest_target = Some(c);
            }
        }
        if self.history.len() == HISTORY {
            self.history.pop_front();
        }
        self.series.push(Sample {
            tick,
            t: state.t,
            agents: &agents,
            target,
            velocities: &state.velocities,
            gamma: record.gamma,
            gamma_minus,
            alpha_o,
            s_o,
            centroid_distance: record.centroid_distance,
            gain: cfg.controller.gain_per_sec() * ratio,
        });
        self.history.push_back(Past {
            tick,
            t: state.t,
            agents,
            target,
            centroid,
            z,
            s_o,
            alpha_o,
            gain_ratio: ratio,
            agent_scales,
            frames: state.frames.clone(),
            ages,
            gm_pred,
            disturbed,
        });
        self.match_telemetry();
        self.ticks += 1;
        if state.last {
            self.complete = true;
        }
        self.last = Some(record.clone());
        record
    }

    /// What the monitor derives from one tick's truth.
    fn record(&self, state: &State, agents: &[Vec2]) -> TickRecord {
        let cfg = &self.config;
        let target = v(state.target);
        let centroid = agents.iter().sum::<Vec2>() / agents.len() as f64;
        let c = costs(&cfg.pattern, agents, target).ok();
        let (alpha_o, s_o) = c
            .map(|c| (c.fit.alpha_o, c.fit.s_o))
            .unwrap_or((f64::NAN, f64::NAN));
        let (gamma, gamma_minus) = c
            .map(|c| (c.gamma, c.gamma_minus))
            .unwrap_or((f64::NAN, f64::NAN));
        TickRecord {
            tick: state.header.tick,
            t: state.t,
            target,
            agents: agents.to_vec(),
            alpha_o,
            s_o,
            gamma,
            gamma_minus,
            centroid_distance: (centroid - target).norm(),
        }
    }

    /// Each agent's effective measurement scale, and the common gain ratio the theory
    /// assumes (their mean). With normalising every agent's is `1/|q_i - q_j|` (section
    /// 6.1); otherwise its `r_k(t)`.
    fn gain_ratio(&self, state: &State, agents: &[Vec2]) -> (Vec<f64>, f64) {
        let n = agents.len();
        let scales: Vec<f64> = match self.config.normalise {
            Some([i, j]) => vec![1.0 / (agents[i] - agents[j]).norm(); n],
            None => state.scales.clone(),
        };
        let mean = scales.iter().sum::<f64>() / n as f64;
        (scales, mean)
    }

    fn start_checks(&mut self, first: &TickRecord, ratio: f64) {
        let cfg = &self.config;
        let tol = Tolerances::for_run(cfg, first.s_o, ratio);
        let p = cfg.controller.step_prediction(1.0);
        let (scale_pred, angle_pred) = match cfg.controller.law() {
            Law::Fixed => (
                "s_o constant (Lemma 5.1)".to_string(),
                "alpha_o constant (Lemma 5.2)".to_string(),
            ),
            Law::Rotating => (
                format!(
                    "s_o grows by {:.12} per tick (the printed Controller 2, sampled; DESIGN.md)",
                    p.scale_factor
                ),
                format!(
                    "alpha_o turns by atan(K_c dt tan(dalpha)) = {:.12e} rad per tick",
                    p.turn_rad
                ),
            ),
            Law::RotatingSampled => (
                "s_o constant (sampled-exact Controller 2)".to_string(),
                format!(
                    "alpha_o turns by dt K_c tan(dalpha) = {:.12e} rad per tick",
                    p.turn_rad
                ),
            ),
        };
        let r = cfg.safety.agent_radius;
        let rt = cfg.safety.target_radius;
        self.checks = Some(Checks {
            scale: Check::at_most("scale", scale_pred, tol.scale_rel),
            angle: Check::at_most("angle", angle_pred, tol.angle_rad),
            centroid: Check::at_most(
                "centroid",
                "p_k+1 = p_k + K_c dt r (q_target(t_k) - p_k) (Theorem 5.4)".into(),
                tol.centroid,
            ),
            formation_exact: tol.formation_exact.then(|| {
                Check::at_most(
                    "formation",
                    "gamma_minus shrinks by (1 - K_c dt r)^2 per tick".into(),
                    tol.formation_rel,
                )
            }),
            agent_distance: Check::at_least(
                "agent-collisions",
                format!("agents stay at least 2r = {} apart", 2.0 * r),
                2.0 * r,
            ),
            target_distance: Check::at_least(
                "target-collisions",
                format!("agents stay at least r + r_t = {} from the target", r + rt),
                r + rt,
            ),
            agreement_scale: Check::at_most(
                "agreement-scale",
                "each agent's s_o is the truth's times its own scale (eq. 37, 40)".into(),
                tol.agreement_rel,
            ),
            agreement_angle: Check::at_most(
                "agreement-angle",
                "each agent's alpha_o is the truth's plus its frame rotation (eq. 36)".into(),
                tol.agreement_rad,
            ),
        });
        if let Ok(c) = safety_condition(
            &cfg.pattern,
            &first.agents,
            first.target,
            cfg.controller.gain_per_sec(),
            r,
            rt,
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

    /// The outcome of every invariant so far; with `series`, each check's margin series.
    pub fn invariants(&self, series: bool) -> Vec<InvariantReport> {
        let Some(checks) = &self.checks else {
            return Vec::new();
        };
        let mut out: Vec<InvariantReport> = [&checks.scale, &checks.angle, &checks.centroid]
            .iter()
            .map(|c| c.report(series))
            .collect();
        let (Some(first), Some(last), Some(tol)) = (&self.first, &self.last, &self.tol) else {
            return out;
        };
        match &checks.formation_exact {
            Some(ch) => out.push(ch.report(series)),
            None => {
                // Decay mode: one comparison, at the end; `unknown` while the run goes on.
                let allowed = tol.formation_ratio * first.gamma_minus + tol.formation_floor;
                let mut ch = Check::at_most(
                    "formation",
                    format!(
                        "gamma_minus decays exponentially: final <= {:.3e} x initial ({:.3e}) + noise floor {:.3e}",
                        tol.formation_ratio, first.gamma_minus, tol.formation_floor
                    ),
                    allowed,
                );
                // A fault still unresolved at the end leaves the formation's fate unknown.
                let unresolved = self
                    .faults
                    .iter()
                    .any(|f| f.suspends_checks && !f.before_monitor && f.recovered_tick.is_none());
                if self.finished() && unresolved {
                    ch.excuse();
                } else if self.finished() {
                    ch.observe(last.tick, last.gamma_minus);
                }
                out.push(ch.report(false));
            }
        }
        out.push(checks.agent_distance.report(series));
        out.push(checks.target_distance.report(series));
        out.push(checks.agreement_scale.report(series));
        out.push(checks.agreement_angle.report(series));
        // Messages the world rejected (bad bytes, replays, anything from outside the run)
        // changed nothing it applied: they are transport health, not a violation. A genuine
        // command that could not be used shows up here as a missed one.
        let missed = self.missed_undeclared;
        let mut commands = Check::at_most(
            "commands",
            if self.faults.is_empty() {
                "every agent's command arrives for every tick (rejected messages are counted under transport)"
            } else {
                "every agent's command arrives for every tick outside the declared faults (rejected messages are counted under transport)"
            }
            .into(),
            0.0,
        );
        commands.observe(last.tick, missed as f64);
        out.push(commands.report(false));
        // In lockstep nothing may be lost; in realtime the truth is published with
        // congestion control Drop (the monitor never slows the swarm), so a lost state is
        // transport health (`ticks_missing`), not a violation: only the end must arrive.
        let lockstep = self.config.clock.mode == enclose_core::config::ClockMode::Lockstep;
        let (prediction, lost) = if lockstep {
            (
                "the monitor sees every tick up to the last",
                self.ticks_missing,
            )
        } else {
            ("the monitor sees the last tick (realtime: lost ticks are reported under transport)", 0)
        };
        let mut ticks = Check::at_most("ticks", prediction.into(), 0.0);
        // Completeness is only known at the end; until then only lost ticks count.
        if self.finished() || lost > 0 {
            ticks.observe(last.tick, (lost + u64::from(!self.complete)) as f64);
        }
        out.push(ticks.report(false));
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
            "ticks_unchecked": self.ticks_unchecked,
            "ticks_missing_in_router_restarts": self.ticks_missing_excused,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::Header;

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

    /// Drive the analyzer with the exact law (agents' telemetry included); then with one
    /// agent that moves wrongly and reports a wrong estimate.
    fn run(perturb: bool) -> Vec<InvariantReport> {
        let config = Config::from_toml_str(CONFIG).unwrap();
        let pattern = config.pattern.clone();
        let ctrl = config.controller;
        let mut q = config.initial.clone();
        let target = Vec2::new(1.0, 0.7);
        let mut an = Analyzer::new(config);
        for tick in 0..=3u64 {
            let mut tele = Vec::new();
            let u: Vec<Vec2> = (0..3)
                .map(|k| {
                    let rel: Vec<Vec2> = q.iter().map(|p| p - q[k]).collect();
                    let f = enclose_core::pattern_fit::fit(&pattern, &rel).unwrap();
                    let mut u = ctrl.command(&pattern, k, &f, target - q[k]);
                    let mut s_o = f.s_o;
                    if perturb && k == 1 {
                        u *= 1.5;
                        s_o *= 1.1;
                    }
                    tele.push(Telemetry {
                        header: Header::new(NodeId::Agent(k as u32), tick, tick),
                        alpha_o: f.alpha_o,
                        s_o,
                        rejected: 0,
                        degenerate: 0,
                    });
                    u
                })
                .collect();
            // Telemetry of a tick arrives before its state, as in lockstep.
            for t in &tele {
                an.telemetry(t);
            }
            an.push(&state(tick, &q, &u, tick == 3));
            for (p, u) in q.iter_mut().zip(&u) {
                *p += u * 0.01;
            }
        }
        an.invariants(true)
    }

    /// A declared freeze: the liveness checks are `unknown` while the frozen agent's
    /// commands are not applied, and hold again (re-anchored) once they are.
    #[test]
    fn a_declared_fault_makes_liveness_unknown_then_checked_again() {
        let text = CONFIG.replace("steps = 3", "steps = 6")
            + "[[faults]]\nkind = \"freeze\"\nstart = 0.01\nduration = 0.02\nagents = [0]\n";
        let config = Config::from_toml_str(&text).unwrap();
        let pattern = config.pattern.clone();
        let ctrl = config.controller;
        let mut q = config.initial.clone();
        let target = Vec2::new(1.0, 0.7);
        let mut an = Analyzer::new(config);
        let mut statuses = Vec::new();
        for tick in 0..=6u64 {
            let frozen = (1..3).contains(&tick);
            let u: Vec<Vec2> = (0..3)
                .map(|k| {
                    let rel: Vec<Vec2> = q.iter().map(|p| p - q[k]).collect();
                    let f = enclose_core::pattern_fit::fit(&pattern, &rel).unwrap();
                    if frozen && k == 0 {
                        Vec2::zeros()
                    } else {
                        ctrl.command(&pattern, k, &f, target - q[k])
                    }
                })
                .collect();
            let mut st = state(tick, &q, &u, tick == 6);
            if frozen {
                st.missed = vec![0];
            }
            an.push(&st);
            let scale = an
                .invariants(false)
                .into_iter()
                .find(|i| i.name == "scale")
                .unwrap();
            statuses.push(scale.status);
            for (p, u) in q.iter_mut().zip(&u) {
                *p += u * 0.01;
            }
        }
        use crate::check::Status::{Holds, Unknown};
        // Tick 0: nothing to compare yet; ticks 2, 3: the steps out of frozen ticks 1, 2.
        assert_eq!(
            statuses,
            vec![Unknown, Holds, Unknown, Unknown, Holds, Holds, Holds]
        );
        let f = &an.faults()[0];
        assert_eq!((f.recovered_tick, f.commands_lost), (Some(3), 2));
    }

    /// A lost state is a violation in lockstep, transport health in realtime.
    #[test]
    fn a_gap_in_the_ticks_counts_by_mode() {
        for (mode, holds) in [("lockstep", false), ("realtime", true)] {
            let config = Config::from_toml_str(
                &CONFIG.replace("steps = 3", &format!("steps = 3\nmode = \"{mode}\"")),
            )
            .unwrap();
            let q = config.initial.clone();
            let zero = vec![Vec2::zeros(); 3];
            let mut an = Analyzer::new(config);
            for tick in [0, 1, 3] {
                an.push(&state(tick, &q, &zero, tick == 3));
            }
            assert_eq!(an.ticks_missing, 1);
            an.mark_ended();
            let ticks = an
                .invariants(false)
                .into_iter()
                .find(|i| i.name == "ticks")
                .unwrap();
            assert_eq!(ticks.holds, holds, "{mode}");
        }
    }

    #[test]
    fn the_exact_law_passes_and_a_wrong_agent_is_caught() {
        let good = run(false);
        assert!(good.iter().all(|i| i.holds), "{good:#?}");
        assert!(
            good.iter()
                .find(|i| i.name == "agreement-scale")
                .unwrap()
                .checked
                == 12
        );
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
        assert!(failed.contains(&"agreement-scale"), "{failed:?}");
        let agree = bad.iter().find(|i| i.name == "agreement-scale").unwrap();
        assert_eq!(agree.violation_intervals, vec![(0, 3)]);
    }
}
