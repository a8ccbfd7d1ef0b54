//! The sampled closed loop in the world frame: what the law makes the team do in one tick,
//! written in the complex form `z = P + i P_perp`, so that the monitor can predict `s_o`,
//! `alpha_o` and the centroid from the truth even when agents answer observations of
//! different ages (realtime).
//!
//! With points as complex numbers, `z = 2N sum_i q_i conj(c_i)` (eq. 8 with the pattern
//! centred) and `s R(alpha) c_i = (w z / c_s) c_i`, where `w = (s / s_o) e^{i (alpha -
//! alpha_o)}` is the law's reference factor. Agent i, acting with gain ratio `r` on the
//! truth of some tick, commands `u_i = K_c r (q_target - q_i + (w z / c_s) c_i)` (eq. 17), and
//! over one tick of length `dt` the team moves `z` by `2N dt sum_i u_i conj(c_i)` and the
//! centroid by `dt / n sum_i u_i`. A steering agent (Remark 5, [`crate::steer`]) adds its
//! term to its command.

use nalgebra::Complex;

use crate::control::Controller;
use crate::pattern::Pattern;
use crate::steer::Steer;
use crate::Vec2;

fn c(v: Vec2) -> Complex<f64> {
    Complex::new(v.x, v.y)
}

/// `z = P + i P_perp` of world-frame agent positions, `2N sum_i (q_i - mean q) conj(c_i)`.
pub fn z_of(pattern: &Pattern, agents: &[Vec2]) -> Complex<f64> {
    let mean = agents.iter().sum::<Vec2>() / agents.len() as f64;
    let two_n = 2.0 * pattern.n_elements() as f64;
    agents
        .iter()
        .zip(pattern.offsets())
        .map(|(q, ci)| c(q - mean) * c(*ci).conj())
        .sum::<Complex<f64>>()
        * two_n
}

/// The truth of one tick, as an agent acting on it saw it (in world terms).
#[derive(Debug, Clone, Copy)]
pub struct TickView<'a> {
    /// World-frame agent positions at that tick.
    pub agents: &'a [Vec2],
    /// The target at that tick.
    pub target: Vec2,
    /// `z` at that tick.
    pub z: Complex<f64>,
    /// The common gain ratio the agents act with at that tick.
    pub gain_ratio: f64,
    /// The law in force for an observation of that tick (the run's, or its schedule's;
    /// [`crate::schedule`]).
    pub controller: Controller,
}

/// What the law predicts for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawStep {
    /// Change of `z = P + i P_perp`.
    pub dz: Complex<f64>,
    /// Change of the agents' centroid.
    pub dcentroid: Vec2,
}

/// Agent i's command in world terms (eq. 17 with its effective gain), acting on `src`; with
/// the steering term if agent i steers (Remark 5: from the truth's `s_o` and `alpha_o`, which
/// the steering agent, sensing distances, measures in its own frame).
pub fn law_command(
    pattern: &Pattern,
    steer: Option<&Steer>,
    i: usize,
    src: &TickView<'_>,
) -> Complex<f64> {
    let controller = &src.controller;
    let (factor, offset) = controller.reference_factor();
    let w = Complex::from_polar(factor, offset);
    let reference = w * src.z / pattern.c_s() * c(pattern.offset(i));
    let law =
        (c(src.target - src.agents[i]) + reference) * (controller.gain_per_sec() * src.gain_ratio);
    match steer.filter(|s| s.agent_id() == i) {
        Some(s) => {
            let turn = controller.step_prediction(src.gain_ratio).turn_rad;
            law + c(s.velocity(pattern, src.z.norm() / pattern.c_s(), src.z.arg() + turn))
        }
        None => law,
    }
}

/// The predicted change over one tick when agent i acts on `sources[i]` (and `steer`'s
/// agent adds its term).
pub fn law_step(pattern: &Pattern, steer: Option<&Steer>, sources: &[TickView<'_>]) -> LawStep {
    let n = pattern.n_agents();
    let two_n = 2.0 * pattern.n_elements() as f64;
    let Some(dt) = sources.first().map(|s| s.controller.dt_secs()) else {
        return LawStep {
            dz: Complex::new(0.0, 0.0),
            dcentroid: Vec2::zeros(),
        };
    };
    let mut dz = Complex::new(0.0, 0.0);
    let mut sum_u = Vec2::zeros();
    for (i, src) in sources.iter().enumerate().take(n) {
        let ci = c(pattern.offset(i));
        let u = law_command(pattern, steer, i, src);
        dz += u * ci.conj() * (two_n * dt);
        sum_u += Vec2::new(u.re, u.im);
    }
    LawStep {
        dz,
        dcentroid: sum_u * (dt / n as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Variant;
    use crate::pattern_fit::fit;

    #[test]
    fn z_matches_the_fit() {
        let pattern = Pattern::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(0.5, 1.5),
        ])
        .unwrap();
        let q = [
            Vec2::new(3.0, 1.0),
            Vec2::new(4.5, 2.0),
            Vec2::new(2.5, 3.0),
        ];
        let f = fit(&pattern, &q).unwrap();
        let z = z_of(&pattern, &q);
        assert!((z.re - f.p).abs() < 1e-12 && (z.im - f.p_perp).abs() < 1e-12);
    }

    /// Agents acting on observations of mixed ages, with and without a steering agent
    /// (Remark 5): the prediction equals what happens.
    #[test]
    fn law_step_predicts_the_team_with_delays() {
        let pattern = Pattern::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(0.5, 1.5),
            Vec2::new(-1.0, 1.0),
        ])
        .unwrap();
        let steering = Steer::new(2, 1.8, 0.9, 0.02).unwrap();
        for (law, steer) in [Variant::Fixed, Variant::Rotating, Variant::RotatingSampled]
            .into_iter()
            .flat_map(|law| [(law, None), (law, Some(&steering))])
        {
            let ctrl = Controller::new(law, 1.3, 0.4, 0.02).unwrap();
            let mut history: Vec<Vec<Vec2>> = vec![vec![
                Vec2::new(0.1, 0.0),
                Vec2::new(2.2, 0.3),
                Vec2::new(0.7, 1.4),
                Vec2::new(-1.2, 0.8),
            ]];
            let target = |k: usize| Vec2::new(0.3 * k as f64 * 0.02, 0.5);
            for k in 0..60 {
                let ages = [k % 2, 0, (k / 3) % 3, 1];
                let now = history[k].clone();
                let mut next = now.clone();
                let mut views = Vec::new();
                for (i, age) in ages.iter().enumerate() {
                    let j = k.saturating_sub(*age);
                    let q = &history[j];
                    let rel: Vec<Vec2> = q.iter().map(|p| p - q[i]).collect();
                    let f = fit(&pattern, &rel).unwrap();
                    let mut u = ctrl.command(&pattern, i, &f, target(j) - q[i]);
                    if let Some(s) = steer.filter(|s| s.agent_id() == i) {
                        u += s.command(&ctrl, &pattern, &f, 1.0);
                    }
                    next[i] += u * ctrl.dt_secs();
                    views.push(j);
                }
                let sources: Vec<TickView> = views
                    .iter()
                    .map(|&j| TickView {
                        agents: &history[j],
                        target: target(j),
                        z: z_of(&pattern, &history[j]),
                        gain_ratio: 1.0,
                        controller: ctrl,
                    })
                    .collect();
                let step = law_step(&pattern, steer, &sources);
                let z_next = z_of(&pattern, &next);
                let z_pred = z_of(&pattern, &now) + step.dz;
                assert!((z_next - z_pred).norm() < 1e-10, "{law} tick {k}");
                let mean = |v: &[Vec2]| v.iter().sum::<Vec2>() / v.len() as f64;
                assert!((mean(&next) - mean(&now) - step.dcentroid).norm() < 1e-12);
                history.push(next);
            }
        }
    }
}
