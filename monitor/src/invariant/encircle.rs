//! What Franchi et al.'s encirclement promises (`encircle`, `enclose_core::law::encircle`):
//! every agent's distance to the target converges to `radius`, the angular gaps to `2 pi /
//! N`, the ring's angular speed to `omega` (collisions are checked for every law). Each is
//! a convergence, judged once at the end on the last tick seen, `unknown` while the run goes
//! on and if a declared fault never recovered.

use enclose_core::contracts::report::Tolerances;
use enclose_core::law::encircle::{even_gap, Encircle};
use enclose_core::ring::Ring;

use super::{Bound, Invariant, Invariants, Measured, RunView};

/// The final radius error's bound, length: `radius_rel` of `law.radius`.
pub fn radius_tolerance(p: &Encircle, tol: &Tolerances) -> f64 {
    tol.radius_rel * p.radius
}

/// The final angular speed error's bound, rad/s: `angular_speed_rel` of `max(|omega|, 0.1)`.
pub fn angular_speed_tolerance(p: &Encircle, tol: &Tolerances) -> f64 {
    tol.angular_speed_rel * p.omega.abs().max(0.1)
}

/// The largest distance of an agent's from `radius`.
pub fn radius_error(r: &Ring, radius: f64) -> f64 {
    (r.radius_min - radius)
        .abs()
        .max((r.radius_max - radius).abs())
}

/// The invariants of `encircle` for `n` agents, with the run's tolerances (`[monitor]`
/// `radius_tolerance`, `gap_tolerance`, `angular_speed_tolerance`).
pub fn franchi(p: &Encircle, n: usize, tol: &Tolerances) -> Invariants {
    Invariants::default()
        .over_the_run(Converges {
            name: "radius",
            prediction: format!(
                "every agent's distance to the target converges to radius = {} (exponentially, at k_radius = {} 1/s)",
                p.radius, p.k_radius
            ),
            tolerance: radius_tolerance(p, tol),
            error: {
                let radius = p.radius;
                Box::new(move |r: &Ring| radius_error(r, radius))
            },
        })
        .over_the_run(Converges {
            name: "gaps",
            prediction: format!(
                "the angular gaps between neighbours converge to 2 pi / N = {:.6} rad (ring Laplacian, k_phase = {} 1/s)",
                even_gap(n),
                p.k_phase
            ),
            tolerance: tol.gap_rad,
            error: Box::new(|r: &Ring| r.gap_error_max),
        })
        .over_the_run(Converges {
            name: "angular-speed",
            prediction: format!(
                "the ring turns around the target at omega = {} rad/s",
                p.omega
            ),
            tolerance: angular_speed_tolerance(p, tol),
            error: {
                let omega = p.omega;
                Box::new(move |r: &Ring| (r.angular_speed - omega).abs())
            },
        })
}

/// One quantity of the ring converging, judged on the last tick.
struct Converges {
    name: &'static str,
    prediction: String,
    tolerance: f64,
    error: Box<dyn Fn(&Ring) -> f64 + Send>,
}

impl std::fmt::Debug for Converges {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Converges")
            .field("name", &self.name)
            .field("tolerance", &self.tolerance)
            .finish_non_exhaustive()
    }
}

impl Invariant<RunView> for Converges {
    fn name(&self) -> &'static str {
        self.name
    }
    fn prediction(&self) -> String {
        self.prediction.clone()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, run: &RunView) -> Measured {
        match (run.finished, run.unresolved_fault, run.last_ring) {
            (false, _, _) => Measured::Nothing,
            (true, true, _) => Measured::Excused,
            (true, false, Some(ring)) => Measured::Value((self.error)(&ring)),
            (true, false, None) => Measured::Value(f64::NAN),
        }
    }
}
