//! `encircle`: a planar encirclement controller after Franchi, Stegagno and Oriolo,
//! "Decentralized multi-robot encirclement of a 3D target with guaranteed collision
//! avoidance", Autonomous Robots 40(2), 2016, in its cylindrical-coordinate form reduced to
//! the plane (no altitude), the baseline of the paper's section 7 and Fig. 3.
//!
//! Agent `i`, with `p_i = q_i - q_t` its position relative to the target, `rho_i = |p_i|`,
//! `e_r = p_i / rho_i`, `e_t = A e_r` (counter-clockwise) and `beta_i+`, `beta_i-` the
//! angular gaps to its counter-clockwise and clockwise neighbours around the target:
//!
//! ```text
//! u_i = v_t^ + k_radius (radius - rho_i) e_r + rho_i (omega + k_phase (beta_i+ - beta_i-)) e_t
//! ```
//!
//! so that `d rho_i / dt = k_radius (radius - rho_i)` (the radius converges exponentially),
//! `d phi_i / dt = omega + k_phase (beta_i+ - beta_i-)` (the ring Laplacian on the phases:
//! every gap `beta_i+` obeys `d beta_i / dt = k_phase (beta_i+1 - 2 beta_i + beta_i-1)` and
//! converges to `2 pi / N`; the mean phase turns at `omega`), and the target's velocity is
//! fed forward.
//!
//! Departures from the original: Franchi et al. estimate the global quantities (the target's
//! state, the neighbours' phases) by local communication between robots; here each agent
//! computes them from its own observation and nothing else, since it senses every agent and
//! the target. The neighbours are the nearest bearings around the target at each tick (no
//! fixed ring order). The target velocity `v_t^` is estimated from successive observations
//! and the agent's own last command, `v_t^ = (d_k - d_k-1) / (m dt) + u_k-1` with `d` the
//! target relative to the agent and `m` the ticks between the two observations (zero on the
//! first): exact for a target moving at constant velocity with every command applied, one
//! tick late otherwise (a lag of about `dt` times the target's acceleration). Their
//! collision-avoidance terms (a repulsive potential) are left out: the monitor checks
//! collisions for every law.
//!
//! Frames: every quantity is a relative bearing or distance in the agent's own frame, so a
//! rotated frame rotates the command with it (the law is frame-invariant). Scales: `radius`
//! is metric. With an unknown constant scale `r` an agent senses `r rho` and settles at
//! `radius / r`, turning at `r omega`, and its velocity estimate is off by `(1 - r) u dt`;
//! with normalising (section 6.1) the radius is measured against the pair, which the ring
//! itself changes. Both put a run outside this law's theory ([`Law::preconditions`]).

use std::f64::consts::TAU;

use super::{
    Conditions, Law, LawConfigError, LawError, LawSetup, Params, Precondition, Promise,
    Registration, Sight, TargetEstimate,
};
use crate::sensing::ScaleSpec;
use crate::{perp, Vec2};

/// The registry line.
pub const REGISTRATION: Registration = Registration {
    name: "encircle",
    about: "Franchi et al. 2016 encirclement, planar: radius, angular speed, even gaps, target feed-forward",
    build,
};

/// What the law promises: the ring's radius, its angular speed and even gaps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encircle {
    /// Prescribed distance to the target, length units (metric).
    pub radius: f64,
    /// Prescribed angular speed around the target, rad/s (counter-clockwise positive).
    pub omega: f64,
    /// Gain on the radius error, 1/s.
    pub k_radius: f64,
    /// Gain on the phase (gap) error, 1/s.
    pub k_phase: f64,
    /// Whether the target's estimated velocity is fed forward.
    pub feedforward: bool,
}

fn build(setup: &LawSetup<'_>) -> Result<Box<dyn Law>, LawConfigError> {
    for (key, v) in [("swarm.gain", setup.gain), ("swarm.dalpha", setup.dalpha)] {
        if v.is_some() {
            return Err(LawConfigError::new(
                key,
                "is not used by law `encircle`: remove it (its gains are `law.k_radius` and `law.k_phase`)",
            ));
        }
    }
    let mut p = Params::new(setup.name, setup.params);
    let radius = p.positive("radius", "length units")?;
    let omega = p.number("omega")?.unwrap_or(0.0);
    if !omega.is_finite() {
        return Err(LawConfigError::new(
            "law.omega",
            "must be a finite number (rad/s)",
        ));
    }
    let k_radius = p.positive("k_radius", "1/s")?;
    let k_phase = p.positive("k_phase", "1/s")?;
    let feedforward = p.flag("feedforward", true)?;
    p.finish()?;
    let dt = setup.dt_secs;
    if k_radius * dt > 1.0 {
        return Err(LawConfigError::new(
            "law.k_radius",
            format!("k_radius * dt = {} must be at most 1 (the sampled radius loop overshoots above 1): lower it or clock.dt", k_radius * dt),
        ));
    }
    if k_phase * dt > 0.5 {
        return Err(LawConfigError::new(
            "law.k_phase",
            format!("k_phase * dt = {} must be at most 0.5 (the sampled ring Laplacian oscillates above it): lower it or clock.dt", k_phase * dt),
        ));
    }
    Ok(Box::new(EncircleLaw {
        params: Encircle {
            radius,
            omega,
            k_radius,
            k_phase,
            feedforward,
        },
        estimate: TargetEstimate::default(),
    }))
}

/// The law for one agent: its parameters and what it saw and did last tick.
#[derive(Debug, Clone)]
pub struct EncircleLaw {
    params: Encircle,
    /// What it saw and did last tick, for the target's velocity.
    estimate: TargetEstimate,
}

impl EncircleLaw {
    /// The target's velocity in the agent's frame, from the last tick's observation and
    /// command (zero without one).
    fn target_velocity(&self, sight: &Sight<'_>) -> Vec2 {
        match self.estimate.velocity(sight) {
            Some(v) if self.params.feedforward => v,
            _ => Vec2::zeros(),
        }
    }
}

impl Law for EncircleLaw {
    fn command(&mut self, sight: &Sight<'_>) -> Result<Vec2, LawError> {
        let Encircle {
            radius,
            omega,
            k_radius,
            k_phase,
            ..
        } = self.params;
        let p = -sight.target;
        let rho = p.norm();
        if !(rho.is_finite() && rho > 1e-12) {
            return Err(LawError::Degenerate(
                "the agent is on the target: its bearing is undefined".into(),
            ));
        }
        let e_r = p / rho;
        let e_t = perp(e_r);
        let bearings = crate::ring::bearings(sight.agents, sight.target);
        let (ccw, cw) = crate::ring::gaps(&bearings, sight.own_index());
        let phase_rate = if sight.agents.len() > 1 {
            omega + k_phase * (ccw - cw)
        } else {
            omega
        };
        let u = self.target_velocity(sight)
            + e_r * (k_radius * (radius - rho))
            + e_t * (rho * phase_rate);
        self.estimate.answered(sight, u);
        Ok(u)
    }

    fn promise(&self) -> Promise {
        Promise::Encircle(self.params)
    }

    fn preconditions(&self, run: &Conditions<'_>) -> Vec<Precondition> {
        let metric = match (run.normalise, run.scales) {
            (Some(_), _) => (false, "`swarm.normalise` rescales every measurement to the pair's length, which the ring itself changes, but `law.radius` is metric: remove `normalise`".to_string()),
            (None, ScaleSpec::Unit) => (true, "metric sensing: the radius, the angular speed and the velocity estimate are in world units".to_string()),
            (None, _) => (false, "measurement scales other than 1: an agent with scale r settles at radius / r, turns at r omega and misestimates the target's velocity; `law.radius` is metric".to_string()),
        };
        vec![Precondition {
            name: "metric-sensing",
            holds: metric.0,
            reason: metric.1,
        }]
    }
}

/// `2 pi / N`, the gap of an even ring.
pub fn even_gap(n_agents: usize) -> f64 {
    TAU / n_agents.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::ClockMode;
    use crate::law::LawSpec;
    use crate::pattern::Pattern;
    use crate::pattern_fit::fit;
    use crate::rotate;
    use crate::sensing::FrameSpec;

    const PARAMS: &str = "radius = 1.5\nomega = 0.4\nk_radius = 2.0\nk_phase = 1.0";

    fn circle() -> Pattern {
        Pattern::new(&[
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(0.0, -1.0),
        ])
        .unwrap()
    }

    fn spec(params: &str) -> Result<LawSpec, LawConfigError> {
        LawSpec::new(
            "encircle",
            &circle(),
            0.01,
            None,
            None,
            toml::from_str(params).unwrap(),
        )
    }

    fn target_at(t: f64) -> Vec2 {
        Vec2::new(0.05 * t + 0.5 * (0.3 * t).sin(), 0.5 * (0.6 * t).sin())
    }

    /// The team in the world frame, each agent sensing and commanding in its own frame
    /// rotated by `frames[k]`; returns the positions and the target after each tick.
    fn simulate(frames: &[f64], steps: u64) -> Vec<(Vec<Vec2>, Vec2)> {
        let spec = spec(PARAMS).unwrap();
        let mut laws: Vec<_> = frames.iter().map(|_| spec.build().unwrap()).collect();
        let mut q = vec![
            Vec2::new(1.039, 0.974),
            Vec2::new(-0.331, 1.958),
            Vec2::new(-1.746, -0.024),
            Vec2::new(-0.136, -1.137),
        ];
        let mut out = Vec::new();
        for tick in 0..steps {
            let target = target_at(tick as f64 * 0.01);
            let u: Vec<Vec2> = (0..q.len())
                .map(|k| {
                    let seen: Vec<Vec2> = q.iter().map(|p| rotate(p - q[k], frames[k])).collect();
                    let f = fit(&circle(), &seen);
                    let sight = Sight {
                        seen: None,
                        agent_id: k,
                        tick,
                        dt_secs: 0.01,
                        agents: &seen,
                        target: rotate(target - q[k], frames[k]),
                        fit: &f,
                    };
                    rotate(laws[k].command(&sight).unwrap(), -frames[k])
                })
                .collect();
            for (p, u) in q.iter_mut().zip(&u) {
                *p += u * 0.01;
            }
            out.push((q.clone(), target_at((tick + 1) as f64 * 0.01)));
        }
        out
    }

    /// In lockstep with a sinusoidal target, in random frames: the radius, the gaps and the
    /// angular speed converge to what the law prescribes, up to the lag of the one-tick-late
    /// velocity estimate: about `|a_t| dt / k_radius` (<= 0.18 * 0.01 / 2 here) on the radius.
    #[test]
    fn the_ring_converges_to_its_radius_gaps_and_angular_speed() {
        let run = simulate(&[0.3, -2.0, 1.1, 2.9], 3000);
        let (prev, now) = (&run[run.len() - 2], &run[run.len() - 1]);
        let ring = crate::ring::measure(&now.0, now.1, Some((&prev.0, prev.1)), 0.01);
        assert!(
            (ring.radius_min - 1.5).abs() < 3e-3 && (ring.radius_max - 1.5).abs() < 3e-3,
            "{ring:?}"
        );
        assert!(ring.gap_error_max < 3e-3, "{ring:?}");
        assert!((ring.angular_speed - 0.4).abs() < 1e-3, "{ring:?}");
        let start = crate::ring::measure(&run[0].0, run[0].1, None, 0.01);
        assert!(
            start.gap_error_max > 0.05 && (start.radius_max - 1.5).abs() > 0.1,
            "{start:?}"
        );
    }

    /// Only relative bearings and distances: agents in rotated frames move the team exactly
    /// as agents in the world frame.
    #[test]
    fn rotated_frames_move_the_team_as_aligned_ones() {
        let aligned = simulate(&[0.0; 4], 300);
        let rotated = simulate(&[0.3, -2.0, 1.1, 2.9], 300);
        for ((a, _), (b, _)) in aligned.iter().zip(&rotated) {
            for (p, q) in a.iter().zip(b) {
                assert!((p - q).norm() < 1e-9, "{p} vs {q}");
            }
        }
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let key = |params: &str| spec(params).unwrap_err().key;
        assert_eq!(
            key("omega = 0.4\nk_radius = 2.0\nk_phase = 1.0"),
            "law.radius"
        );
        assert_eq!(key(&format!("{PARAMS}\nradious = 1.0")), "law.radious");
        assert_eq!(
            key(&PARAMS.replace("k_phase = 1.0", "k_phase = 80.0")),
            "law.k_phase"
        );
        assert_eq!(
            key(&PARAMS.replace("k_radius = 2.0", "k_radius = -1")),
            "law.k_radius"
        );
        assert_eq!(
            key(&format!("{PARAMS}\nfeedforward = 1")),
            "law.feedforward"
        );
        let gain = LawSpec::new(
            "encircle",
            &circle(),
            0.01,
            Some(1.0),
            None,
            toml::from_str(PARAMS).unwrap(),
        );
        assert_eq!(gain.unwrap_err().key, "swarm.gain");
        let e = spec(&format!("{PARAMS}\nradious = 1.0")).unwrap_err();
        assert!(e.message.contains("`radius`"), "{e}");
    }

    #[test]
    fn its_radius_is_metric() {
        let s = spec(PARAMS).unwrap();
        let frames = FrameSpec::Random;
        let holds = |scales: &ScaleSpec, normalise| {
            s.preconditions(&Conditions {
                frames: &frames,
                scales,
                normalise,
                noise_std: 0.0,
                mode: ClockMode::Lockstep,
            })[0]
                .holds
        };
        assert!(holds(&ScaleSpec::Unit, None));
        assert!(!holds(&ScaleSpec::Unit, Some([0, 1])));
        assert!(!holds(&ScaleSpec::Given(vec![2.0; 4]), None));
    }
}
