//! The collision-avoidance conditions of Theorem 5.5.
//!
//! Agents are disks of radius `r`, the target a disk of radius `r_t`, `r_m = max(r, r_t)`.
//! The theorem guarantees no inter-agent collision if, for every pair of elements,
//! `|q_ij - s_o R_o c_ij| < s_o |c_ij| - (r + r_m)` initially, and no agent-target collision
//! under Controller 1 if moreover `|v_t| < K_c (s_o min_i |c_iN| - (r + r_t))`.

use crate::pattern::Pattern;
use crate::pattern_fit::{fit, FitError};
use crate::{rotate, Vec2};

/// One pair of elements and how far inside (positive) or outside (negative) its safety
/// circle it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairMargin {
    /// First element (an agent id).
    pub i: usize,
    /// Second element: an agent id, or `n` for the target.
    pub j: usize,
    /// `s_o |c_ij| - (r + r_m) - |q_ij - s_o R_o c_ij|`: positive where the condition holds.
    pub margin: f64,
}

/// The whole Theorem 5.5 test for one initial configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyCondition {
    /// `s_o` at t = 0.
    pub s_o: f64,
    /// `alpha_o` at t = 0.
    pub alpha_o: f64,
    /// Every pair (i < j, the target as index n), with its margin.
    pub pairs: Vec<PairMargin>,
    /// The bound on the target's speed, `K_c (s_o min_i |c_iN| - (r + r_t))`.
    pub target_speed_bound: f64,
}

impl SafetyCondition {
    /// Pairs that fail the initial-configuration test (margin <= 0).
    pub fn failing_pairs(&self) -> impl Iterator<Item = &PairMargin> {
        self.pairs.iter().filter(|p| p.margin <= 0.0)
    }

    /// The smallest margin over all pairs.
    pub fn min_margin(&self) -> f64 {
        self.pairs
            .iter()
            .map(|p| p.margin)
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether the initial-configuration test holds for every pair.
    pub fn initial_holds(&self) -> bool {
        self.failing_pairs().next().is_none()
    }

    /// Whether a target moving at most at `max_target_speed` satisfies the speed bound.
    pub fn speed_holds(&self, max_target_speed: f64) -> bool {
        max_target_speed < self.target_speed_bound
    }
}

/// Evaluate Theorem 5.5 for world-frame initial agent positions and target position.
pub fn safety_condition(
    pattern: &Pattern,
    agents: &[Vec2],
    target: Vec2,
    gain_per_sec: f64,
    agent_radius: f64,
    target_radius: f64,
) -> Result<SafetyCondition, FitError> {
    let f = fit(pattern, agents)?;
    let n = pattern.n_agents();
    let r_m = agent_radius.max(target_radius);
    let at = |k: usize| if k == n { target } else { agents[k] };
    let mut pairs = Vec::with_capacity(n * (n + 1) / 2);
    for i in 0..n {
        for j in (i + 1)..=n {
            let c_ij = pattern.c_between(i, j);
            let desired = rotate(c_ij, f.alpha_o) * f.s_o;
            let margin =
                f.s_o * c_ij.norm() - (agent_radius + r_m) - (at(i) - at(j) - desired).norm();
            pairs.push(PairMargin { i, j, margin });
        }
    }
    let min_c = pattern
        .offsets()
        .iter()
        .map(|c| c.norm())
        .fold(f64::INFINITY, f64::min);
    let target_speed_bound = gain_per_sec * (f.s_o * min_c - (agent_radius + target_radius));
    Ok(SafetyCondition {
        s_o: f.s_o,
        alpha_o: f.alpha_o,
        pairs,
        target_speed_bound,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Pattern {
        Pattern::new(&[
            Vec2::new(-1.0, -1.0),
            Vec2::new(1.0, -1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(-1.0, 1.0),
        ])
        .unwrap()
    }

    #[test]
    fn exact_formation_has_full_margin() {
        let p = square();
        let q: Vec<Vec2> = p.offsets().to_vec();
        let c = safety_condition(&p, &q, Vec2::zeros(), 1.0, 0.1, 0.1).unwrap();
        assert!(c.initial_holds());
        assert_eq!(c.pairs.len(), 4 * 5 / 2);
        // The closest pair is an agent and the target, |c_iN| = sqrt(2), margin sqrt(2) - 0.2.
        assert!((c.min_margin() - (2f64.sqrt() - 0.2)).abs() < 1e-12);
        assert!((c.target_speed_bound - (2f64.sqrt() - 0.2)).abs() < 1e-12);
        assert!(c.speed_holds(1.0) && !c.speed_holds(1.3));
    }

    #[test]
    fn crossed_agents_fail_and_are_named() {
        let p = square();
        let mut q: Vec<Vec2> = p.offsets().to_vec();
        q.swap(0, 2);
        q[1] *= 1.5;
        let c = safety_condition(&p, &q, Vec2::new(0.3, 0.0), 1.0, 0.1, 0.1).unwrap();
        assert!(!c.initial_holds());
        assert!(c.failing_pairs().all(|m| m.margin <= 0.0));
        assert!(c.failing_pairs().count() >= 1);
    }
}
