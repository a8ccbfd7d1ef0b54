//! The coordinates an agent detects failures in, and the unit `c` between a command's
//! numbers and the displacement it causes in them.
//!
//! A healthy team's positions must need no per-tick scale correction in these coordinates,
//! so that displacements summed over a window telescope and measurement noise enters only
//! at the window's two ends:
//!
//! - [`Coordinates::Raw`], the measurements as they are, when their scale is constant in
//!   time (metric, given scales, or unknown scales without wobble). A command `u` (in the
//!   law's units, which normalising may rescale) moves the agent by `dt c u` in them, with
//!   `c` the agent's own measurement scale: 1 when metric, otherwise unknown and constant.
//! - [`Coordinates::Scene`], when the measurement scale varies in time: the law's positions
//!   divided by the team's own fitted `s_o` (over the team, with its pattern) and
//!   multiplied by the known growth of `s_o` since the start (1 per tick for Controller 1,
//!   and for the sampled-exact Controller 2 at the metric gain;
//!   `Controller::step_prediction` for the others). Lemma 5.1 (exact in discrete time) makes
//!   these world positions divided by one constant, and `c` its inverse: unknown, constant.
//!
//! An unknown `c` is estimated by least squares of the windowed observed relative
//! displacements on the predicted ones (windowed, so that the noise of the observation a
//! prediction was made from is nearly uncorrelated with the displacement it is compared to),
//! accumulated over the run; it is used once its standard error is below 5 % of it.

use crate::sensing::ScaleSpec;
use crate::Vec2;

/// Which coordinates an agent detects failures in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coordinates {
    /// The measurements as they are: their scale is constant in time.
    Raw,
    /// Divided by the team's fitted `s_o`, times its known growth: the scale varies.
    Scene,
}

impl Coordinates {
    /// The coordinates for a run's measurement scales.
    pub fn for_scales(scales: &ScaleSpec) -> Self {
        match scales {
            ScaleSpec::Unknown { wobble, .. } if *wobble > 0.0 => Coordinates::Scene,
            _ => Coordinates::Raw,
        }
    }
}

/// The relative standard error under which an estimated unit is used.
const PRECISION: f64 = 0.05;

/// The unit `c`: known, or estimated from the team's relative motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    known: Option<f64>,
    /// Normal equations: `sum A . B` and `sum |A|^2` over windowed samples.
    num: f64,
    den: f64,
    /// A bound on the variance of `num` from measurement noise (4 sigma^2 sum |A|^2).
    var: f64,
    ready: bool,
}

impl Unit {
    /// A unit known to be `c` (1 with metric sensing).
    pub fn known(c: f64) -> Self {
        Self {
            known: Some(c),
            num: 0.0,
            den: 0.0,
            var: 0.0,
            ready: true,
        }
    }

    /// A unit to estimate.
    pub fn estimated() -> Self {
        Self {
            known: None,
            num: 0.0,
            den: 0.0,
            var: 0.0,
            ready: false,
        }
    }

    /// Whether it is estimated rather than known.
    pub fn is_estimated(&self) -> bool {
        self.known.is_none()
    }

    /// `c`, once known well enough.
    pub fn value(&self) -> Option<f64> {
        self.known
            .or_else(|| self.ready.then(|| self.num / self.den))
    }

    /// Add windowed samples `(A_j, B_j)` (predicted relative displacement in command units,
    /// observed one in coordinates) of the teammates the fit kept; centred on their means
    /// when the agent's own error is fitted too (3 teammates or more). `sigma` is the
    /// agent's measurement noise in its coordinates, `floor` the motion below which nothing
    /// moved.
    pub fn add(&mut self, samples: &[(Vec2, Vec2)], centred: bool, sigma: f64, floor: f64) {
        if self.known.is_some() || samples.is_empty() {
            return;
        }
        let count = samples.len() as f64;
        let (mean_a, mean_b) = if centred {
            let a: Vec2 = samples.iter().map(|s| s.0).sum();
            let b: Vec2 = samples.iter().map(|s| s.1).sum();
            (a / count, b / count)
        } else {
            (Vec2::zeros(), Vec2::zeros())
        };
        for (a, b) in samples {
            let (a, b) = (a - mean_a, b - mean_b);
            self.num += a.dot(&b);
            self.den += a.norm_squared();
        }
        self.var = 4.0 * sigma * sigma * self.den;
        if !self.ready && self.den > 0.0 {
            let c = self.num / self.den;
            let error = self.var.sqrt() / self.den;
            self.ready = c > 0.0 && error <= PRECISION * c && self.den.sqrt() * c >= floor;
        }
    }

    /// The coordinates were rescaled by `rho` (a new team's reference): so is `c`.
    pub fn rescale(&mut self, rho: f64) {
        if self.known.is_none() {
            self.num *= rho;
            self.var *= rho * rho;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_unit_is_found_at_once_without_noise_and_later_with_it() {
        let samples = [
            (Vec2::new(0.1, 0.0), Vec2::new(0.07, 0.0)),
            (Vec2::new(0.0, -0.2), Vec2::new(0.0, -0.14)),
            (Vec2::new(0.05, 0.05), Vec2::new(0.035, 0.035)),
        ];
        let mut u = Unit::estimated();
        assert_eq!(u.value(), None);
        u.add(&samples, true, 0.0, 1e-6);
        assert!((u.value().unwrap() - 0.7).abs() < 1e-12);
        u.rescale(2.0);
        assert!((u.value().unwrap() - 1.4).abs() < 1e-12);
        // With noise the same samples are not enough at first.
        let mut noisy = Unit::estimated();
        noisy.add(&samples, true, 0.01, 1e-6);
        assert_eq!(noisy.value(), None);
        for _ in 0..200 {
            noisy.add(&samples, true, 0.01, 1e-6);
        }
        assert!((noisy.value().unwrap() - 0.7).abs() < 1e-12);
        assert_eq!(Unit::known(1.0).value(), Some(1.0));
    }

    #[test]
    fn no_relative_motion_teaches_nothing() {
        let mut u = Unit::estimated();
        u.add(
            &[(Vec2::new(1e-9, 0.0), Vec2::new(1e-9, 0.0))],
            false,
            0.0,
            1e-6,
        );
        assert_eq!(u.value(), None);
        u.add(
            &[(Vec2::new(0.1, 0.0), Vec2::new(0.1, 0.0)); 3],
            true,
            0.0,
            1e-6,
        );
        assert_eq!(
            u.value(),
            None,
            "equal samples are no relative motion once centred"
        );
    }
}
