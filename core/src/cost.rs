//! The cost functions gamma (eq. 14) and gamma_minus (eq. 15), in O(N).
//!
//! With `e_i = q_i - s_o R_o c_i` for every element (the target's `c` is zero, so
//! `e_target = q_target`), `q_ij - s_o R_o c_ij = e_i - e_j` and
//! `1/2 sum_{i,j} |e_i - e_j|^2 = M sum_i |e_i|^2 - |sum_i e_i|^2` over any M elements.

use crate::pattern::Pattern;
use crate::pattern_fit::{fit, FitError, PatternFit};
use crate::{rotate, Vec2};

/// Both costs at one instant, with the fit they were computed from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Costs {
    /// The optimal similarity at this instant.
    pub fit: PatternFit,
    /// gamma, eq. (14): the distance to the optimally rotated and scaled pattern with the
    /// target at its centroid.
    pub gamma: f64,
    /// gamma_minus, eq. (15): the same over agent-agent pairs only.
    pub gamma_minus: f64,
}

/// `1/2 sum_{i,j} |e_i - e_j|^2` for the given residuals, as `M sum_i |e_i - mean(e)|^2`
/// (the same in exact arithmetic, without the cancellation of `M sum |e|^2 - |sum e|^2`).
fn pair_spread(residuals: impl Iterator<Item = Vec2> + Clone) -> f64 {
    let m = residuals.clone().count() as f64;
    let mean: Vec2 = residuals.clone().sum::<Vec2>() / m;
    m * residuals.map(|e| (e - mean).norm_squared()).sum::<f64>()
}

/// gamma and gamma_minus for agent positions and the target's position in one frame.
pub fn costs(pattern: &Pattern, agents: &[Vec2], target: Vec2) -> Result<Costs, FitError> {
    let f = fit(pattern, agents)?;
    let residuals = agents
        .iter()
        .zip(pattern.offsets())
        .map(move |(q, c)| q - rotate(*c, f.alpha_o) * f.s_o);
    let gamma_minus = pair_spread(residuals.clone());
    let gamma = pair_spread(residuals.chain(std::iter::once(target)));
    Ok(Costs {
        fit: f,
        gamma,
        gamma_minus,
    })
}

/// The paper's pair sums for gamma (eq. 14) and gamma_minus (eq. 15), O(N^2), as printed.
pub mod reference {
    use super::*;

    /// `(gamma, gamma_minus)` summing over ordered pairs, with the given `s`, `alpha`.
    pub fn gamma_and_gamma_minus(
        pattern: &Pattern,
        agents: &[Vec2],
        target: Vec2,
        s: f64,
        alpha: f64,
    ) -> (f64, f64) {
        let n = pattern.n_agents();
        let at = |k: usize| if k == n { target } else { agents[k] };
        let term = |i: usize, j: usize| {
            (at(i) - at(j) - rotate(pattern.c_between(i, j), alpha) * s).norm_squared()
        };
        let (mut gamma, mut gamma_minus) = (0.0, 0.0);
        for i in 0..=n {
            for j in 0..=n {
                let t = term(i, j);
                gamma += t;
                if i < n && j < n {
                    gamma_minus += t;
                }
            }
        }
        (gamma / 2.0, gamma_minus / 2.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn fast_costs_match_pair_sums(
            raw in prop::collection::vec((-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64), 2..10),
            tx in -5.0..5.0f64, ty in -5.0..5.0f64,
        ) {
            let pat: Vec<Vec2> = raw.iter().map(|r| Vec2::new(r.0, r.1)).collect();
            let q: Vec<Vec2> = raw.iter().map(|r| Vec2::new(r.2, r.3)).collect();
            let Ok(pattern) = Pattern::new(&pat) else { return Ok(()) };
            let target = Vec2::new(tx, ty);
            let Ok(c) = costs(&pattern, &q, target) else { return Ok(()) };
            let (g, gm) = reference::gamma_and_gamma_minus(&pattern, &q, target, c.fit.s_o, c.fit.alpha_o);
            prop_assert!((c.gamma - g).abs() <= 1e-9 * (1.0 + g));
            prop_assert!((c.gamma_minus - gm).abs() <= 1e-9 * (1.0 + gm));
            // Eq. (16): gamma >= gamma_minus.
            prop_assert!(c.gamma + 1e-9 >= c.gamma_minus);
        }

        #[test]
        fn exact_pattern_gives_zero_cost(
            raw in prop::collection::vec((-5.0..5.0f64, -5.0..5.0f64), 2..10),
            alpha in -3.0..3.0f64, s in 0.2..4.0f64, ox in -5.0..5.0f64, oy in -5.0..5.0f64,
        ) {
            let pat: Vec<Vec2> = raw.iter().map(|r| Vec2::new(r.0, r.1)).collect();
            let Ok(pattern) = Pattern::new(&pat) else { return Ok(()) };
            let o = Vec2::new(ox, oy);
            let q: Vec<Vec2> = pattern.offsets().iter().map(|c| rotate(*c, alpha) * s + o).collect();
            let c = costs(&pattern, &q, o).unwrap();
            // Zero up to rounding of positions of size |o| + s |c|.
            let size = (o.norm() + s * pattern.c_s().sqrt()).powi(2) * pattern.c_s();
            prop_assert!(c.gamma <= 1e-24 * size.max(1.0), "{}", c.gamma);
            prop_assert!(c.gamma_minus <= 1e-24 * size.max(1.0), "{}", c.gamma_minus);
        }
    }
}
