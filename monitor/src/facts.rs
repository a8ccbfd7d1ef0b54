//! A tick's facts: everything the monitor works out from one tick of truth on its own,
//! once, before any observer reads it. The truth as the world published it (positions,
//! target, applied commands, frames, scales), the optimal similarity (eq. 9 and 11, through
//! `z`, eq. 8) and the costs (eq. 14 and 15) as the row of `trajectory.csv`
//! ([`TickRecord`]), the centroid, the agents' effective scales and the gain ratio the
//! theory assumes, the formation's relative error, the closest pairs, the ring, and how this
//! tick follows the one seen before it.
//!
//! This module imports no observer: every observer reads these facts and none of them
//! works any of it out again.

use enclose_core::closed_loop::z_of;
use enclose_core::config::Config;
use enclose_core::contracts::report::Closest;
use enclose_core::cost::costs;
use enclose_core::pattern::Pattern;
use enclose_core::ring::{self, Ring};
use enclose_core::wire::State;
use enclose_core::Vec2;
use nalgebra::Complex;

use crate::tick::TickRecord;

/// What one tick of truth says, worked out once for every observer.
#[derive(Debug, Clone, PartialEq)]
pub struct Facts {
    /// The row of `trajectory.csv`: tick, time, positions, `s_o`, `alpha_o`, gamma,
    /// gamma_minus, the centroid's distance, the headings.
    pub record: TickRecord,
    /// The last tick of the run.
    pub last: bool,
    /// `z = P + i P_perp` (eq. 8), `|z| = s_o c_s` (eq. 11).
    pub z: Complex<f64>,
    /// The agents' centroid.
    pub centroid: Vec2,
    /// Each agent's effective measurement scale: `1/|q_i - q_j|` for every agent when the
    /// run normalises by agents `i, j` (section 6.1), else its own `r_k(t)`.
    pub agent_scales: Vec<f64>,
    /// The common gain ratio the theory assumes: the mean of the agents' scales.
    pub gain_ratio: f64,
    /// The formation's error relative to its size, `sqrt(gamma_minus / (s_o^2 sum_ij
    /// |c_i - c_j|^2))`; infinite where that is not a number (a degenerate fit).
    pub formation_error: f64,
    /// The velocity the world applied to each agent over this tick (world frame), as
    /// published (a missed command's is the world's hold).
    pub velocities: Vec<[f64; 2]>,
    /// Each agent's frame rotation `theta_k`, rad.
    pub frames: Vec<f64>,
    /// The velocity applied to each agent over this tick; none where its command was missed.
    pub applied: Vec<Option<Vec2>>,
    /// The age of the tick each agent acted on: its command's age, 0 for a missed one (the
    /// theory has every agent act on every tick).
    pub acted_on_age: Vec<u64>,
    /// Commands not applied at this tick.
    pub commands_lost: u64,
    /// The agents whose command was not applied at this tick.
    pub missed: Vec<usize>,
    /// The age of each agent's command applied over this tick, ticks, as the world says.
    pub command_age: Vec<u64>,
    /// Unicycles: the robots whose inputs hit their limits over this tick.
    pub saturated: Vec<usize>,
    /// Commands the world rejected so far (its running count).
    pub world_rejected_commands: u64,
    /// The ticks between the one seen before and this one that never came, first and last.
    pub unseen: Option<(u64, u64)>,
    /// The two agents closest to each other (none with fewer than two agents).
    pub closest_agents: Option<Closest>,
    /// The agent closest to the target (`j = n`).
    pub closest_target: Option<Closest>,
    /// The team as a ring around the target (every law); its angular speed over the step
    /// from the previous tick, when that tick was the one seen before.
    pub ring: Ring,
    /// The target's speed over the step from the previous tick, when that tick was the one
    /// seen before.
    pub target_speed: Option<f64>,
}

/// `sum_ij |c_i - c_j|^2` over the pattern's agent pairs: the scale of gamma_minus.
pub fn gamma_minus_scale(pattern: &Pattern, n: usize) -> f64 {
    let offsets: Vec<Vec2> = (0..n).map(|i| pattern.offset(i)).collect();
    let sum: Vec2 = offsets.iter().sum();
    2.0 * n as f64 * offsets.iter().map(|c| c.norm_squared()).sum::<f64>()
        - 2.0 * sum.norm_squared()
}

fn v(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

impl Facts {
    /// The facts of `state` (validated against the run's limits); `gm_scale` is
    /// [`gamma_minus_scale`] of the run, `previous` the record of the tick seen before.
    pub fn of(
        config: &Config,
        gm_scale: f64,
        state: &State,
        previous: Option<&TickRecord>,
    ) -> Self {
        let agents: Vec<Vec2> = state.agents.iter().map(|p| v(*p)).collect();
        let (tick, target) = (state.header.tick, v(state.target));
        let centroid = agents.iter().sum::<Vec2>() / agents.len() as f64;
        let record = row(config, state, &agents, (centroid - target).norm());
        let dt = config.clock.dt_secs;
        let follows = previous.filter(|p| p.tick + 1 == tick);
        let ring = ring::measure(
            &agents,
            target,
            follows.map(|p| (p.agents.as_slice(), p.target)),
            dt,
        );
        let agent_scales: Vec<f64> = match config.normalise {
            Some([i, j]) => vec![1.0 / (agents[i] - agents[j]).norm(); agents.len()],
            None => state.scales.clone(),
        };
        let gain_ratio = agent_scales.iter().sum::<f64>() / agents.len() as f64;
        let formation_error = (record.gamma_minus / (record.s_o * record.s_o * gm_scale)).sqrt();
        let mut acted_on_age = state.command_age.clone();
        let mut applied: Vec<Option<Vec2>> = state.velocities.iter().map(|u| Some(v(*u))).collect();
        for &k in &state.missed {
            acted_on_age[k as usize] = 0;
            applied[k as usize] = None;
        }
        let (closest_agents, closest_target) = closest(&agents, target, tick);
        Self {
            last: state.last,
            z: z_of(&config.pattern, &agents),
            centroid,
            agent_scales,
            gain_ratio,
            formation_error: if formation_error.is_finite() {
                formation_error
            } else {
                f64::INFINITY
            },
            velocities: state.velocities.clone(),
            frames: state.frames.clone(),
            applied,
            acted_on_age,
            commands_lost: state.missed.len() as u64,
            missed: state.missed.iter().map(|&k| k as usize).collect(),
            command_age: state.command_age.clone(),
            saturated: state.saturated.iter().map(|&k| k as usize).collect(),
            world_rejected_commands: state.rejected,
            unseen: previous
                .filter(|p| tick > p.tick + 1)
                .map(|p| (p.tick + 1, tick - 1)),
            closest_agents,
            closest_target,
            ring,
            target_speed: follows.map(|p| (target - p.target).norm() / dt),
            record,
        }
    }

    /// The tick.
    pub fn tick(&self) -> u64 {
        self.record.tick
    }
}

/// The row of `trajectory.csv`: the optimal similarity and the costs of the truth (NaN
/// where the fit is degenerate).
fn row(config: &Config, state: &State, agents: &[Vec2], centroid_distance: f64) -> TickRecord {
    let c = costs(&config.pattern, agents, v(state.target)).ok();
    let (alpha_o, s_o) = c.map_or((f64::NAN, f64::NAN), |c| (c.fit.alpha_o, c.fit.s_o));
    let (gamma, gamma_minus) = c.map_or((f64::NAN, f64::NAN), |c| (c.gamma, c.gamma_minus));
    TickRecord {
        tick: state.header.tick,
        t: state.t,
        target: v(state.target),
        agents: agents.to_vec(),
        alpha_o,
        s_o,
        gamma,
        gamma_minus,
        centroid_distance,
        headings: state.headings.clone(),
    }
}

/// The closest two agents and the agent closest to the target (`j = n`), at one tick.
fn closest(agents: &[Vec2], target: Vec2, tick: u64) -> (Option<Closest>, Option<Closest>) {
    let n = agents.len();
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
    (closest_agents, closest_target)
}

#[cfg(test)]
#[path = "facts_tests.rs"]
mod tests;
