//! The paper's control laws: eq. (17) with the reference scale and angle of Controller 1, of
//! Controller 2 as printed, and of a sampled-exact Controller 2.
//!
//! Every law commands `u_k = K_c (q_Nk - s R(alpha) c_Nk)` (eq. 17) with `c_Nk = -c_k`. They
//! differ in the `(s, alpha)` they feed in, computed from the agent's own fit:
//!
//! - `fixed` (Controller 1): `s = s_o`, `alpha = alpha_o`.
//! - `rotating` (Controller 2 as printed): `s = s_o / cos(da)`, `alpha = alpha_o + da`.
//! - `rotating-sampled` (ours): with `a = K_c dt`, `phi = a tan(da)` and
//!   `w = e^{i phi} - 1 + a`, `s = s_o |w| / a`, `alpha = alpha_o + arg(w)`.
//!
//! Under a zero-order hold of period `dt`, one tick maps `z = P + i P_perp` to
//! `(1 - a) z + a c_s s e^{i alpha}`. [`Controller::step_prediction`] gives the resulting
//! per-tick factor on `s_o` and turn of `alpha_o` for each law; the monitor checks it.

use crate::pattern::Pattern;
use crate::pattern_fit::PatternFit;
use crate::{rotate, Vec2};

/// Which of the paper's laws a [`Controller`] runs (the registry names them, [`crate::law`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// Controller 1: the pattern keeps a fixed orientation.
    Fixed,
    /// Controller 2 exactly as printed: the pattern turns at `K_c tan(da)` in continuous time.
    Rotating,
    /// Controller 2 corrected for sampling: `s_o` constant and `alpha_o` turning by exactly
    /// `dt K_c tan(da)` per tick.
    RotatingSampled,
}

impl Variant {
    /// The name used in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Fixed => "fixed",
            Variant::Rotating => "rotating",
            Variant::RotatingSampled => "rotating-sampled",
        }
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a controller cannot be built from the given parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The gain must be finite and positive.
    #[error("gain must be a finite number > 0 (1/s), got {0}")]
    Gain(f64),
    /// The tick must be finite and positive.
    #[error("dt must be a finite number > 0 (s), got {0}")]
    Dt(f64),
    /// `gain * dt` must be in (0, 1]: above 1 the sampled loop overshoots, above 2 it diverges.
    #[error("gain * dt = {0} must be at most 1 (the sampled loop overshoots above 1 and diverges above 2): lower the gain or dt")]
    GainDt(f64),
    /// Controller 2 needs `0 < |da| < pi/2` (section 4).
    #[error("dalpha = {0} rad: the rotating laws need 0 < |dalpha| < pi/2")]
    Dalpha(f64),
}

/// One agent's controller: a law with its gain, rotation offset and tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    variant: Variant,
    gain_per_sec: f64,
    dalpha_rad: f64,
    dt_secs: f64,
    /// `s / s_o` of the law.
    scale_factor: f64,
    /// `alpha - alpha_o` of the law.
    angle_offset_rad: f64,
}

impl Controller {
    /// Validate the parameters and precompute the law's scale factor and angle offset.
    /// `dalpha_rad` is ignored by `fixed`.
    pub fn new(
        variant: Variant,
        gain_per_sec: f64,
        dalpha_rad: f64,
        dt_secs: f64,
    ) -> Result<Self, ControlError> {
        if !(gain_per_sec.is_finite() && gain_per_sec > 0.0) {
            return Err(ControlError::Gain(gain_per_sec));
        }
        if !(dt_secs.is_finite() && dt_secs > 0.0) {
            return Err(ControlError::Dt(dt_secs));
        }
        let a = gain_per_sec * dt_secs;
        if a > 1.0 {
            return Err(ControlError::GainDt(a));
        }
        let rotating = matches!(variant, Variant::Rotating | Variant::RotatingSampled);
        if rotating
            && !(dalpha_rad.is_finite()
                && dalpha_rad != 0.0
                && dalpha_rad.abs() < std::f64::consts::FRAC_PI_2)
        {
            return Err(ControlError::Dalpha(dalpha_rad));
        }
        let (scale_factor, angle_offset_rad) = match variant {
            Variant::Fixed => (1.0, 0.0),
            Variant::Rotating => (1.0 / dalpha_rad.cos(), dalpha_rad),
            Variant::RotatingSampled => {
                let phi = a * dalpha_rad.tan();
                let (w_re, w_im) = (phi.cos() - 1.0 + a, phi.sin());
                (w_re.hypot(w_im) / a, w_im.atan2(w_re))
            }
        };
        Ok(Self {
            variant,
            gain_per_sec,
            dalpha_rad,
            dt_secs,
            scale_factor,
            angle_offset_rad,
        })
    }

    /// Which of the paper's laws.
    pub fn variant(&self) -> Variant {
        self.variant
    }

    /// `K_c` in 1/s.
    pub fn gain_per_sec(&self) -> f64 {
        self.gain_per_sec
    }

    /// `da` in rad.
    pub fn dalpha_rad(&self) -> f64 {
        self.dalpha_rad
    }

    /// The tick `dt` in s.
    pub fn dt_secs(&self) -> f64 {
        self.dt_secs
    }

    /// The law's reference factor: `(s / s_o, alpha - alpha_o)`.
    pub fn reference_factor(&self) -> (f64, f64) {
        (self.scale_factor, self.angle_offset_rad)
    }

    /// The `(s, alpha)` this law feeds into eq. (17), given the agent's fit.
    pub fn reference(&self, fit: &PatternFit) -> (f64, f64) {
        (
            fit.s_o * self.scale_factor,
            fit.alpha_o + self.angle_offset_rad,
        )
    }

    /// Eq. (17) for agent `agent_id`: `u = K_c (q_target - q_k + s R(alpha) c_k)`, in the
    /// same frame (and scale) as `target_rel`, the target relative to the agent.
    pub fn command(
        &self,
        pattern: &Pattern,
        agent_id: usize,
        fit: &PatternFit,
        target_rel: Vec2,
    ) -> Vec2 {
        let (s, alpha) = self.reference(fit);
        (target_rel + rotate(pattern.offset(agent_id), alpha) * s) * self.gain_per_sec
    }

    /// How `s_o` and `alpha_o` move in one tick of the sampled loop when every agent acts
    /// with the effective gain `gain_ratio * K_c` (1 with metric sensing; the common
    /// `r_g` of section 6.1 without it).
    pub fn step_prediction(&self, gain_ratio: f64) -> StepPrediction {
        let a = self.gain_per_sec * self.dt_secs;
        let r = gain_ratio;
        // The per-tick multiplier m of z = P + i P_perp, z' = m z.
        let (m_re, m_im) = match self.variant {
            Variant::Fixed => (1.0, 0.0),
            Variant::Rotating => (1.0, a * r * self.dalpha_rad.tan()),
            Variant::RotatingSampled => {
                let phi = a * self.dalpha_rad.tan();
                (1.0 - r + r * phi.cos(), r * phi.sin())
            }
        };
        StepPrediction {
            scale_factor: m_re.hypot(m_im),
            turn_rad: m_im.atan2(m_re),
        }
    }
}

impl Controller {
    /// The turn of `alpha_o` over one tick as Lemma 5.2 states it, in continuous time, at
    /// the effective gain `gain_ratio * K_c`: `dt K_c r tan(dalpha)` for Controller 2 (eq.
    /// 29), 0 for Controller 1. The sampled laws turn by [`Controller::step_prediction`]'s
    /// angle, which is this only for the sampled-exact law at `r = 1`.
    pub fn lemma_turn_rad(&self, gain_ratio: f64) -> f64 {
        match self.variant {
            Variant::Fixed => 0.0,
            Variant::Rotating | Variant::RotatingSampled => {
                self.dt_secs * self.gain_per_sec * gain_ratio * self.dalpha_rad.tan()
            }
        }
    }
}

/// The predicted change of the optimal similarity over one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepPrediction {
    /// `s_o(k+1) / s_o(k)`.
    pub scale_factor: f64,
    /// `alpha_o(k+1) - alpha_o(k)`, rad.
    pub turn_rad: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern_fit::fit;
    use crate::wrap_angle;
    use proptest::prelude::*;

    fn triangle() -> Pattern {
        Pattern::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(3.0, 0.0),
            Vec2::new(1.0, 2.0),
        ])
        .unwrap()
    }

    /// One zero-order-hold step of the whole team in the global frame.
    fn step(ctrl: &Controller, pattern: &Pattern, q: &[Vec2], target: Vec2) -> Vec<Vec2> {
        (0..q.len())
            .map(|k| {
                let rel: Vec<Vec2> = q.iter().map(|p| p - q[k]).collect();
                let f = fit(pattern, &rel).unwrap();
                q[k] + ctrl.command(pattern, k, &f, target - q[k]) * ctrl.dt_secs()
            })
            .collect()
    }

    #[test]
    fn parameters_are_validated() {
        assert_eq!(
            Controller::new(Variant::Fixed, 0.0, 0.0, 0.01),
            Err(ControlError::Gain(0.0))
        );
        assert_eq!(
            Controller::new(Variant::Fixed, 1.0, 0.0, -1.0),
            Err(ControlError::Dt(-1.0))
        );
        assert!(matches!(
            Controller::new(Variant::Fixed, 200.0, 0.0, 0.01),
            Err(ControlError::GainDt(_))
        ));
        for bad in [0.0, 1.6, -1.6, f64::NAN] {
            assert!(matches!(
                Controller::new(Variant::Rotating, 1.0, bad, 0.01),
                Err(ControlError::Dalpha(_))
            ));
            assert!(matches!(
                Controller::new(Variant::RotatingSampled, 1.0, bad, 0.01),
                Err(ControlError::Dalpha(_))
            ));
        }
        assert!(Controller::new(Variant::Fixed, 1.0, 0.0, 0.01).is_ok());
    }

    #[test]
    fn each_law_moves_s_o_and_alpha_o_as_predicted_per_tick() {
        let pattern = triangle();
        let mut q0 = vec![
            Vec2::new(0.3, -0.2),
            Vec2::new(2.5, 0.7),
            Vec2::new(0.4, 2.9),
        ];
        let target = Vec2::new(5.0, -3.0);
        for law in [Variant::Fixed, Variant::Rotating, Variant::RotatingSampled] {
            let ctrl = Controller::new(law, 2.0, 0.5, 0.01).unwrap();
            let pred = ctrl.step_prediction(1.0);
            let mut q = q0.clone();
            let f0 = fit(&pattern, &q).unwrap();
            for k in 1..=500 {
                q = step(&ctrl, &pattern, &q, target);
                let f = fit(&pattern, &q).unwrap();
                let s_pred = f0.s_o * pred.scale_factor.powi(k);
                let a_pred = f0.alpha_o + pred.turn_rad * k as f64;
                assert!(
                    (f.s_o - s_pred).abs() <= 1e-10 * s_pred,
                    "{law}: s_o {} vs {}",
                    f.s_o,
                    s_pred
                );
                assert!(
                    wrap_angle(f.alpha_o - a_pred).abs() <= 1e-10,
                    "{law}: alpha_o"
                );
            }
            q0.rotate_left(1);
        }
    }

    #[test]
    fn printed_controller_2_grows_by_the_sampling_factor() {
        // DESIGN.md: +3.0 % over 2000 steps at K = 1, h = 0.01, da = 0.5.
        let ctrl = Controller::new(Variant::Rotating, 1.0, 0.5, 0.01).unwrap();
        let growth = ctrl.step_prediction(1.0).scale_factor.powi(2000);
        assert!((growth - 1.030).abs() < 0.001, "{growth}");
        let sampled = Controller::new(Variant::RotatingSampled, 1.0, 0.5, 0.01).unwrap();
        let p = sampled.step_prediction(1.0);
        assert!((p.scale_factor - 1.0).abs() < 1e-15);
        assert!((p.turn_rad - 0.01 * 0.5f64.tan()).abs() < 1e-15);
    }

    proptest! {
        /// Eq. (36)-(38): computed in a frame rotated by theta, the command is the global
        /// one rotated by theta. Eq. (39)-(41): with measurements scaled by r, it is r times
        /// the metric one.
        #[test]
        fn command_is_frame_equivariant_and_scales_with_r(
            theta in -3.1..3.1f64, r in 0.1..10.0f64, k in 0usize..3,
            tx in -3.0..3.0f64, ty in -3.0..3.0f64, law_ix in 0usize..3,
        ) {
            let law = [Variant::Fixed, Variant::Rotating, Variant::RotatingSampled][law_ix];
            let ctrl = Controller::new(law, 1.5, -0.7, 0.02).unwrap();
            let pattern = triangle();
            let q = [Vec2::new(0.3, -0.2), Vec2::new(2.5, 0.7), Vec2::new(0.4, 2.9)];
            let target = Vec2::new(tx, ty);
            let rel: Vec<Vec2> = q.iter().map(|p| p - q[k]).collect();
            let u = ctrl.command(&pattern, k, &fit(&pattern, &rel).unwrap(), target - q[k]);
            let seen: Vec<Vec2> = rel.iter().map(|v| rotate(*v, theta) * r).collect();
            let target_seen = rotate(target - q[k], theta) * r;
            let u_local = ctrl.command(&pattern, k, &fit(&pattern, &seen).unwrap(), target_seen);
            let expect = rotate(u, theta) * r;
            prop_assert!((u_local - expect).norm() <= 1e-9 * (1.0 + expect.norm()));
        }

        /// Translating everything (agents and target) leaves every command unchanged.
        #[test]
        fn command_is_translation_invariant(dx in -100.0..100.0f64, dy in -100.0..100.0f64, k in 0usize..3) {
            let ctrl = Controller::new(Variant::Fixed, 1.0, 0.0, 0.01).unwrap();
            let pattern = triangle();
            let q = [Vec2::new(0.3, -0.2), Vec2::new(2.5, 0.7), Vec2::new(0.4, 2.9)];
            let target = Vec2::new(1.0, 1.0);
            let d = Vec2::new(dx, dy);
            let moved: Vec<Vec2> = q.iter().map(|p| p + d).collect();
            let a = step(&ctrl, &pattern, &q, target);
            let b = step(&ctrl, &pattern, &moved, target + d);
            prop_assert!((a[k] + d - b[k]).norm() <= 1e-9 * (1.0 + d.norm()));
        }
    }
}
