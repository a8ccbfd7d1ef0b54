//! Keeping clear of the robots the team excluded (ARCHITECTURE.md, "Failover"). An excluded
//! robot stays where it stopped, an obstacle Theorem 5.5 does not cover: a rotating ring
//! sweeps through its place. Each survivor removes from its command the part that closes on
//! an excluded robot nearer than `2 * clearance`, all of it from `clearance` in: moving
//! across or away from a point never brings it nearer, so a survivor outside `clearance`
//! stays outside. Every agent applies the same rule to its prediction of each teammate
//! (the rule is rotation-covariant), so a survivor steering clear does not read as a
//! failure. Wherever it acts the team is outside the paper's theory; the monitor excuses
//! those ticks.

use crate::Vec2;

/// The clearance rule: distances in metres, and the metres per law unit of the agent's
/// measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Closer than this nothing of a command closes on an excluded robot, m.
    pub clearance_m: f64,
    /// Metres per law unit (the agent's measurements, after any normalising).
    pub metres_per_unit: f64,
}

impl Clearance {
    /// Whether the rule acts on an agent `distance_m` metres from an excluded robot.
    pub fn acts_at(clearance_m: f64, distance_m: f64) -> bool {
        clearance_m > 0.0 && distance_m < 2.0 * clearance_m
    }

    /// `u` of an agent at `at`, with the part closing on each of `obstacles` (all in law
    /// units, one frame) taken out as the rule says.
    pub fn steer(&self, mut u: Vec2, at: Vec2, obstacles: &[Vec2]) -> Vec2 {
        let c = self.clearance_m;
        for &o in obstacles {
            let d = o - at;
            let rho = d.norm() * self.metres_per_unit;
            if !Self::acts_at(c, rho) || rho == 0.0 {
                continue;
            }
            let toward = d / d.norm();
            let closing = u.dot(&toward);
            if closing > 0.0 {
                let share = ((2.0 * c - rho) / c).clamp(0.0, 1.0);
                u -= toward * (closing * share);
            }
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotate;

    const RULE: Clearance = Clearance {
        clearance_m: 0.15,
        metres_per_unit: 1.0,
    };

    #[test]
    fn far_away_nothing_changes() {
        let u = Vec2::new(1.0, 0.5);
        assert_eq!(RULE.steer(u, Vec2::zeros(), &[Vec2::new(0.31, 0.0)]), u);
    }

    #[test]
    fn inside_the_clearance_nothing_closes_and_the_rest_stays() {
        let u = Vec2::new(1.0, 0.5);
        let v = RULE.steer(u, Vec2::zeros(), &[Vec2::new(0.1, 0.0)]);
        assert_eq!(v, Vec2::new(0.0, 0.5));
        // Moving away is left alone.
        let away = Vec2::new(-1.0, 0.5);
        assert_eq!(
            RULE.steer(away, Vec2::zeros(), &[Vec2::new(0.1, 0.0)]),
            away
        );
    }

    #[test]
    fn between_one_and_two_clearances_part_of_the_approach_goes() {
        let v = RULE.steer(Vec2::new(1.0, 0.0), Vec2::zeros(), &[Vec2::new(0.225, 0.0)]);
        assert!((v.x - 0.5).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn it_turns_with_the_frame_and_scales_with_the_units() {
        let (u, o) = (Vec2::new(0.7, -0.2), Vec2::new(0.12, 0.05));
        let theta = 0.9;
        let turned = RULE.steer(rotate(u, theta), Vec2::zeros(), &[rotate(o, theta)]);
        assert!((turned - rotate(RULE.steer(u, Vec2::zeros(), &[o]), theta)).norm() < 1e-15);
        // Twice the units per metre, the obstacle twice as far in them: the same rule.
        let half = Clearance {
            metres_per_unit: 0.5,
            ..RULE
        };
        let v = half.steer(u, Vec2::zeros(), &[o * 2.0]);
        assert!((v - RULE.steer(u, Vec2::zeros(), &[o])).norm() < 1e-15);
    }

    #[test]
    fn stepping_by_the_rule_never_enters_the_clearance() {
        let o = Vec2::new(0.0, 0.0);
        let mut q = Vec2::new(-0.5, 0.02);
        for _ in 0..2000 {
            let u = Vec2::new(1.0, 0.0) - q * 0.1;
            q += RULE.steer(u, q, &[o]) * 0.01;
            assert!((q - o).norm() >= 0.15 - 1e-9, "at {q:?}");
        }
    }

    #[test]
    fn a_zero_clearance_is_off() {
        let off = Clearance {
            clearance_m: 0.0,
            ..RULE
        };
        let u = Vec2::new(1.0, 0.0);
        assert_eq!(off.steer(u, Vec2::zeros(), &[Vec2::new(0.01, 0.0)]), u);
    }
}
