//! The pattern fit of a partial view (`[sensing] range`, `k_nearest`, `fov_deg`): an agent
//! that sees only some teammates fits the pattern's places of the agents it sees, itself
//! included, to their positions (the sums of eq. 8, 9 and 11 over that subset, the places
//! re-centred on their own centroid), and commands from that fit by eq. (17) with its own
//! place `c_k` of the whole pattern. With every agent in view it is eq. (9, 11) exactly.
//!
//! An agent that sees no teammate has no shape to fit: it holds the last fit it made, and
//! before its first one it takes `s = 1`, `alpha = 0` in its own frame and scale (it goes
//! to its place in the pattern as its own frame draws it).

use crate::pattern::Pattern;
use crate::pattern_fit::{fit, FitError, PatternFit};
use crate::Vec2;

/// One agent's fits of its partial views, with the last one it could make.
#[derive(Debug, Clone, Default)]
pub struct ViewFit {
    last: Option<PatternFit>,
    places: Vec<Vec2>,
}

impl ViewFit {
    /// The fit of the view in which the agents `seen` (ids, increasing, the agent itself
    /// among them) are at `agents` (one position per id, in the agent's frame).
    pub fn fit(
        &mut self,
        pattern: &Pattern,
        seen: &[usize],
        agents: &[Vec2],
    ) -> Result<PatternFit, FitError> {
        if seen.len() < 2 {
            return Ok(self.last.unwrap_or(PatternFit {
                p: pattern.c_s(),
                p_perp: 0.0,
                alpha_o: 0.0,
                s_o: 1.0,
            }));
        }
        self.places.clear();
        self.places.extend(seen.iter().map(|&j| pattern.offset(j)));
        // Places of a valid pattern are finite and distinct, so any two or more make one.
        let view = Pattern::new(&self.places).map_err(|_| FitError::WrongLength {
            expected: pattern.n_agents(),
            got: seen.len(),
        })?;
        let f = fit(&view, agents)?;
        self.last = Some(f);
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotate;

    fn square() -> Pattern {
        Pattern::new(&[
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(0.0, -1.0),
        ])
        .unwrap()
    }

    #[test]
    fn a_full_view_is_the_full_fit() {
        let q: Vec<Vec2> = square()
            .offsets()
            .iter()
            .map(|c| rotate(*c, 0.3) * 2.0 + Vec2::new(0.5, -1.0))
            .collect();
        let whole = fit(&square(), &q).unwrap();
        let view = ViewFit::default()
            .fit(&square(), &[0, 1, 2, 3], &q)
            .unwrap();
        assert_eq!(view, whole);
    }

    #[test]
    fn a_subset_in_formation_gives_the_team_s_rotation_and_scale() {
        let (alpha, s) = (0.7, 1.5);
        let q: Vec<Vec2> = square()
            .offsets()
            .iter()
            .map(|c| rotate(*c, alpha) * s + Vec2::new(3.0, 1.0))
            .collect();
        let mut v = ViewFit::default();
        let f = v.fit(&square(), &[0, 1], &[q[0], q[1]]).unwrap();
        assert!((f.alpha_o - alpha).abs() < 1e-12, "{}", f.alpha_o);
        assert!((f.s_o - s).abs() < 1e-12, "{}", f.s_o);
    }

    #[test]
    fn alone_it_holds_its_last_fit_and_before_any_takes_unit_scale() {
        let mut v = ViewFit::default();
        let alone = v.fit(&square(), &[2], &[Vec2::zeros()]).unwrap();
        assert_eq!((alone.alpha_o, alone.s_o), (0.0, 1.0));
        let q = [
            rotate(Vec2::new(1.0, 0.0), 0.4) * 2.0,
            rotate(Vec2::new(0.0, 1.0), 0.4) * 2.0,
        ];
        let seen = v.fit(&square(), &[0, 1], &q).unwrap();
        let held = v.fit(&square(), &[1], &[Vec2::zeros()]).unwrap();
        assert_eq!(held, seen);
    }
}
