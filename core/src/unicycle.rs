//! Unicycle robots through an offset point (the paper's future work, section 8): x, y and a
//! heading theta, inputs `(v, omega)`, and the point `p = (x, y) + l (cos theta, sin theta)` at
//! distance `l` ahead, on which the law runs.
//!
//! In continuous time the near-identity transformation
//! `v = cos(theta) u_x + sin(theta) u_y`, `omega = (cos(theta) u_y - sin(theta) u_x) / l`
//! makes `dp/dt = u` exactly (DESIGN.md). Held over a tick, though, `(v, omega)` turn `p`'s
//! velocity with the heading, and `p` drifts from `p + dt u` by O(dt^2 omega). This module
//! uses the sampled-exact inputs instead: with `(v, omega)` constant over `dt` the robot
//! moves on an arc, and for `phi = omega dt`, `a = v dt` the offset point moves, in the
//! robot's frame at the start of the tick, by
//!
//! `d = a (sin(phi)/phi, (1 - cos(phi))/phi) + l (cos(phi) - 1, sin(phi))`.
//!
//! Solving `d = dt R(-theta) u` gives `tan(phi / 2) = d_y / (d_x + 2 l)` in closed form, then
//! `a`; so [`Unicycle::inputs`] and [`Unicycle::advance`] make `p(k+1) = p(k) + dt u` hold to
//! rounding, and every invariant of the single-integrator theory holds for the offset
//! points, tick by tick, while no limit is hit. Near-identity is the limit dt -> 0.

use crate::{rotate, Vec2};

/// One robot's geometry and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unicycle {
    /// `l`, the distance of the controlled point ahead of the axle centre, m (> 0).
    pub offset: f64,
    /// Largest `|v|`, m/s.
    pub v_max: f64,
    /// Largest `|omega|`, rad/s.
    pub omega_max: f64,
}

/// A unicycle's inputs over one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// Forward speed, m/s.
    pub v: f64,
    /// Turn rate, rad/s.
    pub omega: f64,
}

/// `(sin(phi)/phi, (1 - cos(phi))/phi)`, without cancellation near 0.
fn arc(phi: f64) -> Vec2 {
    if phi == 0.0 {
        return Vec2::new(1.0, 0.0);
    }
    let h = (0.5 * phi).sin();
    Vec2::new(phi.sin() / phi, 2.0 * h * h / phi)
}

/// `(cos(phi) - 1, sin(phi))`, without cancellation near 0.
fn swing(phi: f64) -> Vec2 {
    let h = (0.5 * phi).sin();
    Vec2::new(-2.0 * h * h, phi.sin())
}

impl Unicycle {
    /// The inputs that move the offset point by `dt u` over one tick, for a robot whose
    /// heading is `heading` (both in the same frame, whichever it is): sampled-exact (see the
    /// module docs), with no limit applied.
    pub fn inputs(&self, heading: f64, u: Vec2, dt: f64) -> Inputs {
        let d = rotate(u * dt, -heading);
        let l = self.offset;
        let phi = 2.0 * d.y.atan2(d.x + 2.0 * l);
        // d = a w + l swing(phi): a is d - l swing along w (exact when d is reachable).
        let w = arc(phi);
        let a = (d - l * swing(phi)).dot(&w) / w.norm_squared();
        Inputs {
            v: a / dt,
            omega: phi / dt,
        }
    }

    /// `inputs` within the limits, and whether a limit bit.
    pub fn limit(&self, inputs: Inputs) -> (Inputs, bool) {
        let v = inputs.v.clamp(-self.v_max, self.v_max);
        let omega = inputs.omega.clamp(-self.omega_max, self.omega_max);
        (Inputs { v, omega }, v != inputs.v || omega != inputs.omega)
    }

    /// How far the offset point moves (in the heading's frame) and how much the heading
    /// turns over `dt` with `inputs` held: the exact arc.
    pub fn advance(&self, heading: f64, inputs: Inputs, dt: f64) -> (Vec2, f64) {
        let phi = inputs.omega * dt;
        let d = inputs.v * dt * arc(phi) + self.offset * swing(phi);
        (rotate(d, heading), phi)
    }

    /// The offset point of a robot at `centre` with `heading`.
    pub fn offset_point(&self, centre: Vec2, heading: f64) -> Vec2 {
        centre + self.offset * Vec2::new(heading.cos(), heading.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROBOT: Unicycle = Unicycle {
        offset: 0.15,
        v_max: 1e9,
        omega_max: 1e9,
    };

    #[test]
    fn the_inputs_move_the_offset_point_by_dt_u_exactly() {
        let dt = 0.01;
        for (heading, u) in [
            (0.3, Vec2::new(0.7, -0.2)),
            (-2.9, Vec2::new(-1.5, 0.4)),
            (1.0, Vec2::new(0.0, 3.0)),
            (0.0, Vec2::new(2.0, 0.0)),
            (0.5, Vec2::new(-40.0, 1.0)),
            (0.1, Vec2::new(1e-12, -1e-12)),
        ] {
            let i = ROBOT.inputs(heading, u, dt);
            let (d, _) = ROBOT.advance(heading, i, dt);
            let err = (d - dt * u).norm();
            assert!(
                err <= 1e-15 * (1.0 + dt * u.norm()),
                "{heading} {u:?}: {err:e}"
            );
        }
    }

    #[test]
    fn for_small_steps_the_inputs_are_the_near_identity_transformation() {
        let (heading, u, l) = (0.8_f64, Vec2::new(0.3, -0.5), ROBOT.offset);
        let (c, s) = (heading.cos(), heading.sin());
        let near = Inputs {
            v: c * u.x + s * u.y,
            omega: (c * u.y - s * u.x) / l,
        };
        let exact = ROBOT.inputs(heading, u, 1e-6);
        assert!((exact.v - near.v).abs() < 1e-5, "{exact:?} {near:?}");
        assert!(
            (exact.omega - near.omega).abs() < 1e-4,
            "{exact:?} {near:?}"
        );
    }

    #[test]
    fn limits_clamp_and_say_so() {
        let r = Unicycle {
            v_max: 1.0,
            omega_max: 2.0,
            ..ROBOT
        };
        assert_eq!(
            r.limit(Inputs {
                v: 0.5,
                omega: -1.0
            }),
            (
                Inputs {
                    v: 0.5,
                    omega: -1.0
                },
                false
            )
        );
        assert_eq!(
            r.limit(Inputs {
                v: -3.0,
                omega: 5.0
            }),
            (
                Inputs {
                    v: -1.0,
                    omega: 2.0
                },
                true
            )
        );
    }
}
