//! What each agent senses (section 6): the relative positions of every agent and of the
//! target in its own rotated frame, times its unknown scale, plus noise:
//! `m_kj = r_k(t) R(theta_k) (q_j - q_k) + n`. And the agent-side rescaling of section 6.1.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::{rotate, Vec2};

/// Each agent's frame rotation.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameSpec {
    /// Every frame is the world frame.
    Aligned,
    /// Uniform in `(-pi, pi]`, drawn from the run's seed.
    Random,
    /// Given per agent, rad.
    Given(Vec<f64>),
}

/// Each agent's measurement scale `r_k`.
#[derive(Debug, Clone, PartialEq)]
pub enum ScaleSpec {
    /// `r_k = 1`: metric sensing.
    Unit,
    /// `r_k(t)` unknown and varying in time (no distance sensing, section 6.1):
    /// `r_k(t) = b_k (1 + wobble sin(w_k t + phi_k))` with `b_k` in `range` and `w_k`, `phi_k`
    /// drawn from the seed.
    Unknown {
        /// Range of the base scale `b_k`.
        range: [f64; 2],
        /// Relative amplitude of the variation, in `[0, 1)`.
        wobble: f64,
        /// Typical angular rate of the variation, rad/s.
        omega: f64,
    },
    /// Given per agent, constant.
    Given(Vec<f64>),
}

#[derive(Debug, Clone)]
enum Scales {
    Constant(Vec<f64>),
    Varying {
        base: Vec<f64>,
        wobble: f64,
        omega: Vec<f64>,
        phase: Vec<f64>,
    },
}

/// Stream ids mixed into the seed, one per use, so that each use is reproducible on its own.
const FRAME_STREAM: u64 = 0x6672_616d_6573; // "frames"
const SCALE_STREAM: u64 = 0x7363_616c_6573; // "scales"
const NOISE_STREAM: u64 = 0x006e_6f69_7365; // "noise"

/// The world's sensing model for a run: frames, scales and the noise stream.
#[derive(Debug, Clone)]
pub struct SensingModel {
    frames_rad: Vec<f64>,
    scales: Scales,
    noise: Option<Normal<f64>>,
    rng: ChaCha8Rng,
}

impl SensingModel {
    /// Resolve the specs for `n` agents from `seed`. `noise_std` must be finite and >= 0 and
    /// the `Given` lists of length `n` (the config validates both).
    pub fn new(
        n: usize,
        frames: &FrameSpec,
        scales: &ScaleSpec,
        noise_std: f64,
        seed: u64,
    ) -> Self {
        let frames_rad = resolve_frames(n, frames, seed);
        let scales = match scales {
            ScaleSpec::Unit => Scales::Constant(vec![1.0; n]),
            ScaleSpec::Given(v) => Scales::Constant(v.clone()),
            ScaleSpec::Unknown {
                range,
                wobble,
                omega,
            } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed ^ SCALE_STREAM);
                let mut draw = |lo: f64, hi: f64| {
                    if hi > lo {
                        rng.random_range(lo..hi)
                    } else {
                        lo
                    }
                };
                let base = (0..n).map(|_| draw(range[0], range[1])).collect();
                let om = (0..n).map(|_| omega * draw(0.5, 1.5)).collect();
                let phase = (0..n)
                    .map(|_| draw(-std::f64::consts::PI, std::f64::consts::PI))
                    .collect();
                Scales::Varying {
                    base,
                    wobble: *wobble,
                    omega: om,
                    phase,
                }
            }
        };
        let noise = (noise_std > 0.0)
            .then(|| Normal::new(0.0, noise_std).expect("noise_std is finite and > 0"));
        Self {
            frames_rad,
            scales,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed ^ NOISE_STREAM),
        }
    }

    /// Number of agents.
    pub fn n_agents(&self) -> usize {
        self.frames_rad.len()
    }

    /// Agent k's frame rotation `theta_k` (world to agent), rad.
    pub fn frame_rad(&self, agent_id: usize) -> f64 {
        self.frames_rad[agent_id]
    }

    /// All frame rotations.
    pub fn frames_rad(&self) -> &[f64] {
        &self.frames_rad
    }

    /// Agent k's scale `r_k(t)`.
    pub fn scale(&self, agent_id: usize, t_secs: f64) -> f64 {
        match &self.scales {
            Scales::Constant(v) => v[agent_id],
            Scales::Varying {
                base,
                wobble,
                omega,
                phase,
            } => {
                base[agent_id] * (1.0 + wobble * (omega[agent_id] * t_secs + phase[agent_id]).sin())
            }
        }
    }

    /// What agent k senses at time t of world-frame positions: fills `agents_out` with
    /// `m_kj` for every agent j (its own entry exactly zero, no noise) and returns the target's.
    /// Draws noise from the model's stream (agent by agent, agents then target, x then y).
    pub fn observe(
        &mut self,
        agent_id: usize,
        t_secs: f64,
        agents: &[Vec2],
        target: Vec2,
        agents_out: &mut Vec<Vec2>,
    ) -> Vec2 {
        let theta = self.frames_rad[agent_id];
        let r = self.scale(agent_id, t_secs);
        let own = agents[agent_id];
        agents_out.clear();
        for (j, q) in agents.iter().enumerate() {
            if j == agent_id {
                agents_out.push(Vec2::zeros());
            } else {
                let m = rotate(q - own, theta) * r + self.draw_noise();
                agents_out.push(m);
            }
        }
        rotate(target - own, theta) * r + self.draw_noise()
    }

    fn draw_noise(&mut self) -> Vec2 {
        match &self.noise {
            Some(d) => Vec2::new(d.sample(&mut self.rng), d.sample(&mut self.rng)),
            None => Vec2::zeros(),
        }
    }

    /// A world-frame vector as agent k senses it at `t_secs`, without noise: `r_k R(theta_k) v`.
    pub fn to_local(&self, agent_id: usize, t_secs: f64, v: Vec2) -> Vec2 {
        rotate(v, self.frames_rad[agent_id]) * self.scale(agent_id, t_secs)
    }

    /// Agent k's command, given in its own frame, in the world frame: `R(theta_k)^T u`.
    pub fn to_world(&self, agent_id: usize, u_local: Vec2) -> Vec2 {
        rotate(u_local, -self.frames_rad[agent_id])
    }
}

fn resolve_frames(n: usize, frames: &FrameSpec, seed: u64) -> Vec<f64> {
    match frames {
        FrameSpec::Aligned => vec![0.0; n],
        FrameSpec::Given(v) => v.clone(),
        FrameSpec::Random => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ FRAME_STREAM);
            (0..n)
                .map(|_| rng.random_range(-std::f64::consts::PI..std::f64::consts::PI))
                .collect()
        }
    }
}

/// Why an agent cannot rescale its measurements.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NormaliseError {
    /// The agreed pair is (numerically) at one point, so it cannot be given unit length.
    #[error("the normalising pair ({i}, {j}) has length {length:e}, too small to rescale by")]
    Degenerate {
        /// First agent of the pair.
        i: usize,
        /// Second agent of the pair.
        j: usize,
        /// Its measured length.
        length: f64,
    },
}

/// Section 6.1: rescale an agent's measurements so that the agreed pair `(i, j)` has unit
/// length. Every agent that does this shares one effective scale `r_g = 1 / |q_i - q_j|`.
/// Returns the factor applied.
pub fn normalise_pair(
    agents: &mut [Vec2],
    target: &mut Vec2,
    pair: [usize; 2],
) -> Result<f64, NormaliseError> {
    let [i, j] = pair;
    let length = (agents[i] - agents[j]).norm();
    if !(length.is_finite() && length > 1e-12) {
        return Err(NormaliseError::Degenerate { i, j, length });
    }
    let factor = 1.0 / length;
    for m in agents.iter_mut() {
        *m *= factor;
    }
    *target *= factor;
    Ok(factor)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn observation_is_rotated_scaled_and_relative() {
        let mut m = SensingModel::new(
            3,
            &FrameSpec::Given(vec![0.0, 0.5, -1.0]),
            &ScaleSpec::Given(vec![1.0, 2.0, 0.5]),
            0.0,
            1,
        );
        let q = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 2.0),
        ];
        let target = Vec2::new(1.0, 1.0);
        let mut out = Vec::new();
        let t_rel = m.observe(1, 0.0, &q, target, &mut out);
        assert_eq!(out[1], Vec2::zeros());
        assert!((out[0] - rotate(q[0] - q[1], 0.5) * 2.0).norm() < 1e-15);
        assert!((t_rel - rotate(target - q[1], 0.5) * 2.0).norm() < 1e-15);
        let u = Vec2::new(0.3, 0.4);
        assert!((rotate(m.to_world(1, u), 0.5) - u).norm() < 1e-15);
    }

    #[test]
    fn seeded_parts_are_reproducible() {
        let spec = ScaleSpec::Unknown {
            range: [0.5, 2.0],
            wobble: 0.3,
            omega: 0.5,
        };
        let a = SensingModel::new(4, &FrameSpec::Random, &spec, 0.1, 3);
        let b = SensingModel::new(4, &FrameSpec::Random, &spec, 0.1, 3);
        assert_eq!(a.frames_rad(), b.frames_rad());
        assert_eq!(a.scale(2, 1.5), b.scale(2, 1.5));
        assert_ne!(a.scale(2, 0.0), a.scale(2, 3.0));
        let c = SensingModel::new(4, &FrameSpec::Random, &spec, 0.1, 4);
        assert_ne!(a.frames_rad(), c.frames_rad());
    }

    #[test]
    fn normalising_gives_the_pair_unit_length() {
        let mut agents = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(3.0, 4.0),
            Vec2::new(1.0, 1.0),
        ];
        let mut target = Vec2::new(5.0, 0.0);
        let f = normalise_pair(&mut agents, &mut target, [0, 1]).unwrap();
        assert!((f - 0.2).abs() < 1e-15);
        assert!(((agents[0] - agents[1]).norm() - 1.0).abs() < 1e-15);
        assert!((target.x - 1.0).abs() < 1e-15);
        let mut same = vec![Vec2::zeros(); 2];
        assert!(normalise_pair(&mut same, &mut target, [0, 1]).is_err());
    }
}
