//! The team an agent still counts on (the agents it has not excluded) and the pattern the
//! survivors re-form by (`swarm.failover.rule`).
//!
//! The reduced team is a paper team of its own: `N'` agents with a pattern whose places sum
//! to zero (the target at their centroid, section 2), so the unchanged law run on the
//! survivors' positions alone keeps every result of section 5 for them.

use serde::{Deserialize, Serialize};

use crate::pattern::{Pattern, PatternError};
use crate::Vec2;

/// How the survivors re-form after an exclusion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rule {
    /// Each survivor keeps its place `c_j`, re-centred so that the target is again the
    /// survivors' centroid: `c'_j = c_j - mean over survivors of c`.
    #[default]
    Keep,
    /// A circle pattern only: the survivors take `N'` evenly spaced places on the same
    /// circle, starting at the lowest surviving id's original angle.
    Respread,
}

impl Rule {
    /// The config's name.
    pub fn name(self) -> &'static str {
        match self {
            Rule::Keep => "keep",
            Rule::Respread => "respread",
        }
    }
}

/// Why a reduced team cannot be formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TeamError {
    /// `respread` needs every place at one distance from the pattern's centre.
    #[error("`respread` needs a circle pattern: agent {agent} is {radius} from the pattern's centre, agent 0 {first}")]
    NotACircle {
        /// The first agent off the circle.
        agent: usize,
        /// Its distance from the centre.
        radius: f64,
        /// Agent 0's distance from the centre.
        first: f64,
    },
    /// The survivors' places do not make a pattern (fewer than 2 of them).
    #[error(transparent)]
    Pattern(#[from] PatternError),
}

/// Relative tolerance on the radii of a circle pattern.
const CIRCLE_TOLERANCE: f64 = 1e-9;

/// The radius of a circle pattern (every centred place at one distance from the centre).
pub fn circle_radius(pattern: &Pattern) -> Result<f64, TeamError> {
    let first = pattern.offset(0).norm();
    for (agent, c) in pattern.offsets().iter().enumerate() {
        let radius = c.norm();
        if (radius - first).abs() > CIRCLE_TOLERANCE * first {
            return Err(TeamError::NotACircle {
                agent,
                radius,
                first,
            });
        }
    }
    Ok(first)
}

/// The agents a team counts on, in id order, and the pattern they form (indexed like them).
#[derive(Debug, Clone, PartialEq)]
pub struct Team {
    members: Vec<usize>,
    pattern: Pattern,
}

impl Team {
    /// Every agent of `pattern`, with it.
    pub fn full(pattern: &Pattern) -> Self {
        Self {
            members: (0..pattern.n_agents()).collect(),
            pattern: pattern.clone(),
        }
    }

    /// This team without `excluded`, re-formed from the `full` pattern by `rule` (the rule
    /// always starts from the original places, so two exclusions in a row give the same
    /// pattern as both at once).
    pub fn without(
        &self,
        full: &Pattern,
        excluded: &[usize],
        rule: Rule,
    ) -> Result<Self, TeamError> {
        let members: Vec<usize> = self
            .members
            .iter()
            .copied()
            .filter(|j| !excluded.contains(j))
            .collect();
        let pattern = reduced_pattern(full, &members, rule)?;
        Ok(Self { members, pattern })
    }

    /// The members' ids, increasing.
    pub fn members(&self) -> &[usize] {
        &self.members
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.members.len()
    }

    /// Never: a team has at least two members.
    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// Whether agent `agent_id` is a member.
    pub fn contains(&self, agent_id: usize) -> bool {
        self.index_of(agent_id).is_some()
    }

    /// A member's index in the team (its place in the reduced pattern).
    pub fn index_of(&self, agent_id: usize) -> Option<usize> {
        self.members.binary_search(&agent_id).ok()
    }

    /// The pattern the team forms, indexed like [`Team::members`], centred on the target's
    /// place.
    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }
}

/// The survivors' pattern (indexed like `survivors`, which are increasing ids) by `rule`.
pub fn reduced_pattern(
    full: &Pattern,
    survivors: &[usize],
    rule: Rule,
) -> Result<Pattern, TeamError> {
    let places: Vec<Vec2> = match rule {
        // Pattern::new centres the places: c'_j = c_j - mean over survivors of c.
        Rule::Keep => survivors.iter().map(|&j| full.offset(j)).collect(),
        Rule::Respread => respread(full, survivors)?,
    };
    Ok(Pattern::new(&places)?)
}

/// `N'` evenly spaced places on the pattern's circle. The first survivor (lowest id) keeps
/// its angle; the others take the next places in the order they already have around the
/// circle, counter-clockwise from it, so that no two survivors cross to get there (for a
/// pattern numbered around the circle this is id order).
fn respread(full: &Pattern, survivors: &[usize]) -> Result<Vec<Vec2>, TeamError> {
    let radius = circle_radius(full)?;
    let Some(&first) = survivors.first() else {
        return Ok(Vec::new());
    };
    let angle = |j: usize| {
        let c = full.offset(j);
        c.y.atan2(c.x)
    };
    let start = angle(first);
    let ccw_from_start = |j: usize| (angle(j) - start).rem_euclid(std::f64::consts::TAU);
    let mut order: Vec<usize> = (0..survivors.len()).collect();
    order.sort_by(|&a, &b| {
        ccw_from_start(survivors[a])
            .total_cmp(&ccw_from_start(survivors[b]))
            .then(a.cmp(&b))
    });
    let step = std::f64::consts::TAU / survivors.len() as f64;
    let mut places = vec![Vec2::zeros(); survivors.len()];
    for (rank, &index) in order.iter().enumerate() {
        let a = start + step * rank as f64;
        places[index] = Vec2::new(radius * a.cos(), radius * a.sin());
    }
    Ok(places)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Pattern {
        Pattern::new(&[
            Vec2::new(-1.0, -1.0),
            Vec2::new(0.0, -1.0),
            Vec2::new(1.0, -1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(-1.0, 1.0),
            Vec2::new(-1.0, 0.0),
        ])
        .unwrap()
    }

    fn circle(n: usize, clockwise: bool) -> Pattern {
        let sign = if clockwise { -1.0 } else { 1.0 };
        let places: Vec<Vec2> = (0..n)
            .map(|i| {
                let a = sign * std::f64::consts::TAU * i as f64 / n as f64 + 0.3;
                Vec2::new(2.0 * a.cos(), 2.0 * a.sin())
            })
            .collect();
        Pattern::new(&places).unwrap()
    }

    #[test]
    fn keep_recentres_the_survivors_places_on_the_target() {
        let full = square();
        let team = Team::full(&full)
            .without(&full, &[2, 5], Rule::Keep)
            .unwrap();
        assert_eq!(team.members(), &[0, 1, 3, 4, 6, 7]);
        let mean: Vec2 = [0, 1, 3, 4, 6, 7]
            .iter()
            .map(|&j| full.offset(j))
            .sum::<Vec2>()
            / 6.0;
        for (index, &j) in team.members().iter().enumerate() {
            assert!((team.pattern().offset(index) - (full.offset(j) - mean)).norm() < 1e-15);
        }
        let sum: Vec2 = team.pattern().offsets().iter().sum();
        assert!(sum.norm() < 1e-14, "the target is the survivors' centroid");
        assert_eq!(team.index_of(3), Some(2));
        assert_eq!(team.index_of(2), None);
        // One exclusion after another gives the pattern of both at once.
        let twice = Team::full(&full)
            .without(&full, &[5], Rule::Keep)
            .unwrap()
            .without(&full, &[2], Rule::Keep)
            .unwrap();
        assert_eq!(twice, team);
    }

    #[test]
    fn respread_spaces_the_survivors_evenly_on_the_circle_in_their_order() {
        for clockwise in [false, true] {
            let full = circle(6, clockwise);
            let team = Team::full(&full)
                .without(&full, &[0, 3], Rule::Respread)
                .unwrap();
            assert_eq!(team.members(), &[1, 2, 4, 5]);
            let p = team.pattern();
            // Agent 1 keeps its angle; every place on the same circle, a quarter turn apart.
            assert!((p.offset(0) - full.offset(1)).norm() < 1e-12);
            let mut angles: Vec<f64> = p
                .offsets()
                .iter()
                .map(|c| {
                    assert!((c.norm() - 2.0).abs() < 1e-12);
                    c.y.atan2(c.x)
                })
                .collect();
            // In the order the survivors had around the circle: no one crosses another.
            let turn = if clockwise { -1.0 } else { 1.0 };
            for w in angles.windows(2) {
                let d = (turn * (w[1] - w[0])).rem_euclid(std::f64::consts::TAU);
                assert!(
                    (d - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
                    "{angles:?}"
                );
            }
            angles.clear();
        }
    }

    #[test]
    fn respread_refuses_a_pattern_that_is_not_a_circle() {
        let full = square();
        let e = Team::full(&full)
            .without(&full, &[1], Rule::Respread)
            .unwrap_err();
        assert!(matches!(e, TeamError::NotACircle { agent: 1, .. }), "{e}");
        assert!(circle_radius(&circle(5, false)).is_ok());
    }

    #[test]
    fn a_team_of_one_is_no_pattern() {
        let full = circle(3, false);
        let e = Team::full(&full)
            .without(&full, &[0, 1], Rule::Keep)
            .unwrap_err();
        assert!(matches!(
            e,
            TeamError::Pattern(PatternError::TooFewAgents(1))
        ));
    }
}
