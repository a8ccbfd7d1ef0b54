//! enclose-core: the math, the wire and the configuration of enclose, with no I/O.
//!
//! The method is Aranda, Mezouar, López-Nicolás and Sagüés (2019), "Enclosing a moving target
//! with an optimally rotated and scaled multiagent pattern". Equation numbers in the doc
//! comments refer to that paper.
//!
//! - [`pattern`]: the prescribed pattern, centred so that the target's place is the origin.
//! - [`pattern_fit`]: the optimal rotation `alpha_o` (eq. 9) and scale `s_o` (eq. 11/12) in O(N),
//!   with the paper's O(N^2) pair sums kept in [`pattern_fit::reference`].
//! - [`control`]: Controller 1 (`fixed`), Controller 2 as printed (`rotating`) and the
//!   sampled-exact Controller 2 (`rotating-sampled`), plus the per-tick prediction of how
//!   `s_o` and `alpha_o` move under each law in discrete time.
//! - [`closed_loop`]: the sampled closed loop in complex form, for predicting the team from
//!   the truth when agents act on observations of different ages.
//! - [`law`]: the `Law` trait every control law implements, and the registry of laws by name.
//! - [`ring`]: the team as a ring around the target (distances, bearings, gaps).
//! - [`cost`]: the cost functions gamma (eq. 14) and gamma_minus (eq. 15).
//! - [`collision`]: the collision-avoidance conditions of Theorem 5.5.
//! - [`target`]: target motions evaluated at each tick.
//! - [`sensing`]: what an agent senses: frame rotation, unknown scale, noise.
//! - [`unicycle`]: unicycle robots through an offset point, with sampled-exact inputs.
//! - [`input`]: what a command asks of its robot, a velocity or a unicycle's inputs, typed.
//! - [`config`]: the run's TOML configuration, parsed and validated.
//! - [`contracts`]: the JSON files and streams one process writes and another reads.
//! - [`failover`]: each agent finds a failed teammate from its own observations, leaves it
//!   out and re-forms with the survivors, with no communication (issue 25).
//! - [`faults`]: the declared faults of a run, `[[faults]]`, and who applies each.
//! - [`wire`]: message types and the one codec (postcard); [`keys`]: every key expression.
//! - [`exit`]: the exit codes of every binary, and how a child's code is read back;
//!   [`args`]: the value parsers of their flags of seconds and rates.
//!
//! Nothing here starts a process, opens a socket or touches a file: Zenoh sessions, joining a
//! run and logging are enclose-node's.

// Every public item documented: this is the API the other crates and readers build on.
#![warn(missing_docs)]

pub mod args;
pub mod clock;
pub mod closed_loop;
pub mod collision;
pub mod config;
pub mod contracts;
pub mod control;
pub mod cost;
pub mod exit;
pub mod failover;
pub mod faults;
pub mod input;
pub mod keys;
pub mod law;
pub mod pattern;
pub mod pattern_fit;
pub mod ring;
pub mod schedule;
pub mod sensing;
pub mod steer;
pub mod target;
pub mod unicycle;
pub mod view_fit;
pub mod visibility;
pub mod wire;

/// A 2-D vector (a relative position, a velocity) in some frame.
pub type Vec2 = nalgebra::Vector2<f64>;

/// Rotate a vector by `angle_rad` (counter-clockwise), `R(angle) v`.
pub fn rotate(v: Vec2, angle_rad: f64) -> Vec2 {
    let (s, c) = angle_rad.sin_cos();
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// The perpendicular `A v` with `A = [(0, 1)^T, (-1, 0)^T]`, i.e. `v` turned by +pi/2
/// (the `c_perp = A c` of eq. 6-8).
pub fn perp(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

/// Wrap an angle to `(-pi, pi]`.
pub fn wrap_angle(angle_rad: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut a = angle_rad.rem_euclid(TAU);
    if a > PI {
        a -= TAU;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_lands_in_half_open_interval() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-15);
        assert!((wrap_angle(-0.5 - 4.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn rotate_and_perp_agree_at_quarter_turn() {
        let v = Vec2::new(0.3, -1.7);
        let r = rotate(v, std::f64::consts::FRAC_PI_2);
        assert!((r - perp(v)).norm() < 1e-15);
    }
}
