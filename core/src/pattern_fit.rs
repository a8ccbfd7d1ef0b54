//! The optimal rotation and scale of the pattern, in O(N).
//!
//! The paper writes `P` and `P_perp` (eq. 8) as sums over all ordered pairs of elements. With
//! the pattern centred (`sum_i c_i = 0`, `c_target = 0`) the pair sums collapse:
//! `sum_{i,j} (q_i - q_j)^T (c_i - c_j) = 2N sum_i q_i^T c_i - 2 (sum_i q_i)^T (sum_i c_i)
//! = 2N sum_i q_i^T c_i`. The target's position drops out, and so does any common
//! translation of the agents, so an agent can feed its own relative measurements
//! `q_j - q_k` straight in. [`reference`] keeps the paper's O(N^2) sums for tests and
//! benchmarks.

use crate::pattern::Pattern;
use crate::{perp, Vec2};

/// Why a fit could not be computed. Never a NaN: every failure is one of these.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The number of agent positions differs from the pattern's.
    #[error("expected {expected} agent positions, got {got}")]
    WrongLength {
        /// Agents in the pattern.
        expected: usize,
        /// Positions given.
        got: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("agent position {index} is not finite")]
    NotFinite {
        /// Index of the bad entry.
        index: usize,
    },
    /// `P` and `P_perp` are both (numerically) zero, so `alpha_o` is undefined and `s_o = 0`
    /// (section 3): every agent is in one place, or the configuration is orthogonal to the
    /// pattern.
    #[error(
        "degenerate configuration: P and P_perp are both ~0 (s_o = {s_o:e}), alpha_o is undefined"
    )]
    Degenerate {
        /// The (near-zero) optimal scale that was found.
        s_o: f64,
    },
}

/// The optimal similarity between the pattern and a set of agent positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternFit {
    /// `P = sum_{i,j} q_ij^T c_ij`, eq. (8).
    pub p: f64,
    /// `P_perp = sum_{i,j} q_ij^T c_ij_perp`, eq. (8).
    pub p_perp: f64,
    /// Optimal rotation `alpha_o = atan2(P_perp, P)`, eq. (9), in `(-pi, pi]`.
    pub alpha_o: f64,
    /// Optimal scale `s_o = hypot(P, P_perp) / c_s`, eq. (11)-(13).
    pub s_o: f64,
}

/// Relative size below which `hypot(P, P_perp)` counts as zero: it is compared with its
/// Cauchy-Schwarz bound `2N |q - mean(q)| |c|`.
const DEGENERATE_RELATIVE: f64 = 1e-12;

/// Fit the pattern to agent positions given in any one frame and origin (for agent k, its
/// own measurements with its own entry zero). O(n).
pub fn fit(pattern: &Pattern, agents: &[Vec2]) -> Result<PatternFit, FitError> {
    let n = pattern.n_agents();
    if agents.len() != n {
        return Err(FitError::WrongLength {
            expected: n,
            got: agents.len(),
        });
    }
    if let Some(index) = agents
        .iter()
        .position(|q| !(q.x.is_finite() && q.y.is_finite()))
    {
        return Err(FitError::NotFinite { index });
    }
    // Centre the positions first: it changes nothing in exact arithmetic (sum c = 0) and
    // keeps the sums well conditioned when the swarm is far from the frame's origin.
    let mean = agents.iter().sum::<Vec2>() / n as f64;
    let two_n = 2.0 * pattern.n_elements() as f64;
    let (mut dot, mut dot_perp, mut q_sq) = (0.0, 0.0, 0.0);
    for (q, c) in agents.iter().zip(pattern.offsets()) {
        let d = q - mean;
        dot += d.dot(c);
        dot_perp += d.dot(&perp(*c));
        q_sq += d.norm_squared();
    }
    let p = two_n * dot;
    let p_perp = two_n * dot_perp;
    let k = p.hypot(p_perp);
    let s_o = k / pattern.c_s();
    let bound = two_n * q_sq.sqrt() * (pattern.c_s() / two_n).sqrt();
    if k.is_nan() || k <= DEGENERATE_RELATIVE * bound || !s_o.is_finite() {
        return Err(FitError::Degenerate { s_o });
    }
    Ok(PatternFit {
        p,
        p_perp,
        alpha_o: p_perp.atan2(p),
        s_o,
    })
}

/// The paper's pair sums, O(N^2), written as printed: the reference the O(N) path is tested
/// and benchmarked against. `target` is the target's position in the same frame.
pub mod reference {
    use super::*;
    use crate::rotate;

    /// `(P, P_perp)` by eq. (8), summing over all ordered pairs of elements, target included.
    pub fn p_and_p_perp(pattern: &Pattern, agents: &[Vec2], target: Vec2) -> (f64, f64) {
        let n = pattern.n_agents();
        let at = |k: usize| if k == n { target } else { agents[k] };
        let (mut p, mut p_perp) = (0.0, 0.0);
        for i in 0..=n {
            for j in 0..=n {
                let q_ij = at(i) - at(j);
                let c_ij = pattern.c_between(i, j);
                p += q_ij.dot(&c_ij);
                p_perp += q_ij.dot(&perp(c_ij));
            }
        }
        (p, p_perp)
    }

    /// `alpha_o` (eq. 9) and `s_o` (eq. 11, the pair sum of `q_ij^T R_o c_ij` over `c_s`).
    pub fn alpha_and_scale(pattern: &Pattern, agents: &[Vec2], target: Vec2) -> (f64, f64) {
        let (p, p_perp) = p_and_p_perp(pattern, agents, target);
        let alpha_o = p_perp.atan2(p);
        let n = pattern.n_agents();
        let at = |k: usize| if k == n { target } else { agents[k] };
        let mut num = 0.0;
        for i in 0..=n {
            for j in 0..=n {
                num += (at(i) - at(j)).dot(&rotate(pattern.c_between(i, j), alpha_o));
            }
        }
        (alpha_o, num / pattern.c_s())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotate;
    use proptest::prelude::*;

    fn vec2s(n: std::ops::Range<usize>) -> impl Strategy<Value = Vec<Vec2>> {
        prop::collection::vec((-10.0..10.0f64, -10.0..10.0f64), n)
            .prop_map(|v| v.into_iter().map(|(x, y)| Vec2::new(x, y)).collect())
    }

    fn pattern_and_positions() -> impl Strategy<Value = (Pattern, Vec<Vec2>, Vec2)> {
        (2usize..12)
            .prop_flat_map(|n| {
                (
                    vec2s(n..n + 1),
                    vec2s(n..n + 1),
                    (-10.0..10.0f64, -10.0..10.0f64),
                )
            })
            .prop_filter_map("pattern must be valid", |(pat, q, (tx, ty))| {
                Pattern::new(&pat).ok().map(|p| (p, q, Vec2::new(tx, ty)))
            })
    }

    proptest! {
        #[test]
        fn fast_path_matches_pair_sums((pattern, q, target) in pattern_and_positions()) {
            let (p_ref, pp_ref) = reference::p_and_p_perp(&pattern, &q, target);
            let scale = 1.0 + p_ref.abs().max(pp_ref.abs());
            match fit(&pattern, &q) {
                Ok(f) => {
                    prop_assert!((f.p - p_ref).abs() <= 1e-9 * scale);
                    prop_assert!((f.p_perp - pp_ref).abs() <= 1e-9 * scale);
                    let (a_ref, s_ref) = reference::alpha_and_scale(&pattern, &q, target);
                    prop_assert!((f.s_o - s_ref).abs() <= 1e-9 * (1.0 + s_ref));
                    prop_assert!(crate::wrap_angle(f.alpha_o - a_ref).abs() <= 1e-7);
                }
                Err(FitError::Degenerate { .. }) => prop_assert!(p_ref.hypot(pp_ref) <= 1e-6 * scale),
                Err(e) => prop_assert!(false, "unexpected error {e}"),
            }
        }

        #[test]
        fn exact_pattern_is_recovered(
            (pattern, _q, offset) in pattern_and_positions(),
            alpha in -3.1..3.1f64,
            s in 0.1..5.0f64,
        ) {
            let q: Vec<Vec2> = pattern.offsets().iter().map(|c| rotate(*c, alpha) * s + offset).collect();
            let f = fit(&pattern, &q).unwrap();
            prop_assert!((f.s_o - s).abs() <= 1e-9 * s);
            prop_assert!(crate::wrap_angle(f.alpha_o - alpha).abs() <= 1e-9);
        }

        /// Section 6, eq. (36)-(37): rotating agent k's frame by theta turns alpha_o by theta
        /// and leaves s_o; eq. (39)-(40): scaling by r scales s_o by r and leaves alpha_o.
        #[test]
        fn frame_rotation_and_scale_act_as_predicted(
            (pattern, q, _t) in pattern_and_positions(),
            theta in -3.1..3.1f64,
            r in 0.1..10.0f64,
        ) {
            let Ok(f) = fit(&pattern, &q) else { return Ok(()) };
            let seen: Vec<Vec2> = q.iter().map(|v| rotate(*v, theta) * r).collect();
            let g = fit(&pattern, &seen).unwrap();
            prop_assert!((g.s_o - r * f.s_o).abs() <= 1e-9 * r * f.s_o);
            prop_assert!(crate::wrap_angle(g.alpha_o - f.alpha_o - theta).abs() <= 1e-7);
        }
    }

    #[test]
    fn degenerate_and_bad_input_are_errors_not_nan() {
        let pattern = Pattern::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
        ])
        .unwrap();
        let same = vec![Vec2::new(2.0, 2.0); 3];
        assert!(matches!(
            fit(&pattern, &same),
            Err(FitError::Degenerate { .. })
        ));
        assert_eq!(
            fit(&pattern, &[Vec2::zeros(); 2]),
            Err(FitError::WrongLength {
                expected: 3,
                got: 2
            })
        );
        let nan = vec![Vec2::zeros(), Vec2::new(f64::INFINITY, 0.0), Vec2::zeros()];
        assert_eq!(fit(&pattern, &nan), Err(FitError::NotFinite { index: 1 }));
    }
}
