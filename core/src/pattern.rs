//! The prescribed pattern, centred on the target's desired place.
//!
//! The paper prescribes relative vectors `c_ij` between agents and `c_iN` from the target to
//! each agent, with the target at the agents' centroid (`sum_i c_iN = 0`). We take the agent
//! positions of the pattern as given by the user and centre them: `c_i = pattern_i -
//! mean(pattern)`, `c_target = 0`, so `c_ij = c_i - c_j` and `c_iN = c_i`.

use crate::Vec2;

/// Why a pattern cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatternError {
    /// Fewer than two agents.
    #[error("a pattern needs at least 2 agents, got {0}")]
    TooFewAgents(usize),
    /// A coordinate is NaN or infinite.
    #[error("pattern position {index} is not finite")]
    NotFinite {
        /// Agent index of the bad entry.
        index: usize,
    },
    /// Two agents share one place in the pattern; the paper requires `c_ij != 0` for `i != j`.
    #[error("pattern positions {i} and {j} coincide (the paper requires c_ij != 0)")]
    Coincident {
        /// First agent.
        i: usize,
        /// Second agent.
        j: usize,
    },
}

/// A prescribed pattern for `n` agents, centred so that the target's place is the origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    offsets: Vec<Vec2>,
    c_s: f64,
}

impl Pattern {
    /// Centre the given agent positions. Errors on fewer than two agents, non-finite
    /// numbers, or two coincident agents.
    pub fn new(positions: &[Vec2]) -> Result<Self, PatternError> {
        if positions.len() < 2 {
            return Err(PatternError::TooFewAgents(positions.len()));
        }
        if let Some(index) = positions
            .iter()
            .position(|p| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(PatternError::NotFinite { index });
        }
        let mean = positions.iter().sum::<Vec2>() / positions.len() as f64;
        let offsets: Vec<Vec2> = positions.iter().map(|p| p - mean).collect();
        let size = offsets.iter().map(|c| c.norm()).fold(0.0, f64::max);
        for i in 0..offsets.len() {
            for j in (i + 1)..offsets.len() {
                if (offsets[i] - offsets[j]).norm() <= 1e-12 * size.max(f64::MIN_POSITIVE) {
                    return Err(PatternError::Coincident { i, j });
                }
            }
        }
        let n_elements = (offsets.len() + 1) as f64;
        let c_s = 2.0 * n_elements * offsets.iter().map(|c| c.norm_squared()).sum::<f64>();
        Ok(Self { offsets, c_s })
    }

    /// Number of agents `n` (the paper's N - 1).
    pub fn n_agents(&self) -> usize {
        self.offsets.len()
    }

    /// Number of elements `N = n + 1` (agents and the target).
    pub fn n_elements(&self) -> usize {
        self.offsets.len() + 1
    }

    /// `c_i`: agent i's place relative to the target's place (the paper's `c_iN`).
    pub fn offset(&self, agent_id: usize) -> Vec2 {
        self.offsets[agent_id]
    }

    /// All `c_i`, agent by agent.
    pub fn offsets(&self) -> &[Vec2] {
        &self.offsets
    }

    /// `c_s = sum_{i,j in N} |c_ij|^2` (defined after eq. 11), computed as `2N sum_i |c_i|^2`.
    pub fn c_s(&self) -> f64 {
        self.c_s
    }

    /// The prescribed vector `c_ij = c_i - c_j` between any two elements, where index `n`
    /// (one past the last agent) is the target, whose place is the origin.
    pub fn c_between(&self, i: usize, j: usize) -> Vec2 {
        let at = |k: usize| {
            if k == self.offsets.len() {
                Vec2::zeros()
            } else {
                self.offsets[k]
            }
        };
        at(i) - at(j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centring_puts_the_target_at_the_origin() {
        let p = Pattern::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(1.0, 3.0),
        ])
        .unwrap();
        let sum: Vec2 = p.offsets().iter().sum();
        assert!(sum.norm() < 1e-15);
        assert_eq!(p.n_elements(), 4);
        // c_s via the definition: sum over all ordered pairs of elements.
        let mut c_s = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                c_s += p.c_between(i, j).norm_squared();
            }
        }
        assert!((c_s - p.c_s()).abs() < 1e-12 * c_s);
    }

    #[test]
    fn bad_patterns_are_errors() {
        assert_eq!(
            Pattern::new(&[Vec2::new(0.0, 0.0)]),
            Err(PatternError::TooFewAgents(1))
        );
        assert_eq!(
            Pattern::new(&[Vec2::new(0.0, 0.0), Vec2::new(f64::NAN, 0.0)]),
            Err(PatternError::NotFinite { index: 1 })
        );
        assert_eq!(
            Pattern::new(&[
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 1.0),
                Vec2::new(1.0, 0.0)
            ]),
            Err(PatternError::Coincident { i: 0, j: 2 })
        );
    }
}
