//! Who sees whom (`[sensing] range`, `k_nearest`, `fov_deg`): the sensing graph the world
//! applies to each agent at each tick. The paper assumes every agent sees every other one
//! (section 3); anything less is outside its theory, and this module is how a run asks the
//! second open question of section 8 (how little information the method can live on).
//!
//! The filters combine in a fixed order: `range` keeps the teammates within that world
//! distance, `fov_deg` those within half that angle either side of the agent's axis, and
//! `k_nearest` the `k` nearest of what is left (ties by id). An agent always sees itself and
//! the target.

use crate::Vec2;

/// The visibility model of a run. The default sees everyone.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Visibility {
    /// Largest world distance at which a teammate is seen, m.
    pub range: Option<f64>,
    /// How many of the nearest remaining teammates are seen.
    pub k_nearest: Option<usize>,
    /// Full opening of the field of view, rad, centred on the agent's axis.
    pub fov_rad: Option<f64>,
}

impl Visibility {
    /// Whether every agent sees every other one (the paper's assumption).
    pub fn is_full(&self) -> bool {
        self.range.is_none() && self.k_nearest.is_none() && self.fov_rad.is_none()
    }

    /// The ids agent `k` sees among world positions `agents`, itself included, increasing,
    /// into `out`. `axis_rad` is the world-frame angle the field of view is centred on (a
    /// unicycle's heading, a single integrator's own x axis); unused without `fov_rad`.
    pub fn seen_by(&self, k: usize, agents: &[Vec2], axis_rad: f64, out: &mut Vec<usize>) {
        out.clear();
        let own = agents[k];
        let mut candidates: Vec<(f64, usize)> = agents
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != k)
            .map(|(j, q)| ((q - own).norm(), j))
            .filter(|&(d, _)| self.range.is_none_or(|r| d <= r))
            .filter(|&(_, j)| {
                self.fov_rad.is_none_or(|fov| {
                    let d = agents[j] - own;
                    angle_between(d.y.atan2(d.x), axis_rad) <= fov / 2.0
                })
            })
            .collect();
        if let Some(k_nearest) = self.k_nearest {
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            candidates.truncate(k_nearest);
        }
        out.extend(candidates.iter().map(|&(_, j)| j));
        out.push(k);
        out.sort_unstable();
    }
}

/// The absolute angle between two directions, in `[0, pi]`.
fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn line() -> Vec<Vec2> {
        (0..5).map(|i| Vec2::new(i as f64, 0.0)).collect()
    }

    fn seen(v: Visibility, k: usize, agents: &[Vec2], axis: f64) -> Vec<usize> {
        let mut out = Vec::new();
        v.seen_by(k, agents, axis, &mut out);
        out
    }

    #[test]
    fn full_visibility_sees_everyone() {
        let v = Visibility::default();
        assert!(v.is_full());
        assert_eq!(seen(v, 2, &line(), 0.0), vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn range_keeps_teammates_within_it_and_always_the_agent_itself() {
        let v = Visibility {
            range: Some(1.0),
            ..Default::default()
        };
        assert_eq!(seen(v, 2, &line(), 0.0), vec![1, 2, 3]);
        assert_eq!(seen(v, 0, &line(), 0.0), vec![0, 1]);
        let blind = Visibility {
            range: Some(0.5),
            ..Default::default()
        };
        assert_eq!(
            seen(blind, 2, &line(), 0.0),
            vec![2],
            "sees no one but itself"
        );
    }

    #[test]
    fn k_nearest_breaks_ties_by_id() {
        let v = Visibility {
            k_nearest: Some(1),
            ..Default::default()
        };
        // 1 and 3 are both 1 m from 2: the lower id wins.
        assert_eq!(seen(v, 2, &line(), 0.0), vec![1, 2]);
        let two = Visibility {
            k_nearest: Some(2),
            ..Default::default()
        };
        assert_eq!(seen(two, 0, &line(), 0.0), vec![0, 1, 2]);
    }

    #[test]
    fn the_field_of_view_is_centred_on_the_axis() {
        let v = Visibility {
            fov_rad: Some(PI / 2.0),
            ..Default::default()
        };
        assert_eq!(seen(v, 2, &line(), 0.0), vec![2, 3, 4], "looking along +x");
        assert_eq!(seen(v, 2, &line(), PI), vec![0, 1, 2], "looking along -x");
        assert_eq!(seen(v, 2, &line(), PI / 2.0), vec![2], "looking along +y");
    }

    #[test]
    fn filters_combine_range_then_fov_then_nearest() {
        let v = Visibility {
            range: Some(2.0),
            fov_rad: Some(PI / 2.0),
            k_nearest: Some(1),
        };
        assert_eq!(seen(v, 0, &line(), 0.0), vec![0, 1]);
    }
}
