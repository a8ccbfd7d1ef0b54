//! One agent that knows distances steers the team's optimal scale (Remark 5).
//!
//! Remark 5: "agents with knowledge of distances may use it to steer the team's optimal
//! scale (one agent suffices)". With `z = P + i P_perp` (eq. 8, sums over all `N + 1`
//! elements, target included) an extra velocity `v` of agent `j` moves `z` by
//! `2 (N + 1) dt v conj(c_j)` over one tick. Agent `j` adds to the law's command
//!
//! ```text
//! v_j = k_s (s_star - s_o) (sum_i |c_i|^2 / |c_j|^2) R(alpha_o + turn) c_j
//! ```
//!
//! computed in its own frame from its own metric fit, where `turn` is the law's own turn of
//! `alpha_o` over the tick ([`Controller::step_prediction`]; 0 for Controller 1). Then
//! `v_j conj(c_j) = k_s (s_star - s_o) sum_i |c_i|^2 e^{i (alpha_o + turn)}` and the tick
//! moves `z` by `dt k_s (s_star - s_o) c_s` along the direction the law turns `z` to, so
//!
//! ```text
//! s_o(k+1) = f s_o(k) + dt k_s (s_star - s_o(k)),   alpha_o(k+1) = alpha_o(k) + turn
//! ```
//!
//! with `f` the law's own factor on `s_o` per tick (1 for Controller 1 and the sampled-exact
//! Controller 2). In closed form ([`Steer::scale_after`]) `s_o(k) = s_fix + (s_o(0) - s_fix)
//! (f - dt k_s)^k` with `s_fix = dt k_s s_star / (1 - f + dt k_s)`; for `f = 1` that is
//! `s_star + (s_o(0) - s_star)(1 - dt k_s)^k` (DESIGN.md, "One agent can steer the scale").
//! DESIGN.md's term uses `R(alpha_o)`, which is exact for Controller 1 only: under a rotating
//! law it is `turn` behind the direction `z` turns to, and `s_o` follows the closed form only
//! to first order (the unit test measures by how much).
//!
//! The steering agent needs metric distances: its `s_o` must be the team's true scale. The
//! others may run the unchanged law with unknown scales, normalised to an agreed pair.

use crate::control::Controller;
use crate::pattern::Pattern;
use crate::pattern_fit::PatternFit;
use crate::{rotate, Vec2};

/// Why a steering term cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SteerError {
    /// `s_star` must be finite and positive.
    #[error("s_star must be a finite number > 0, got {0}")]
    Scale(f64),
    /// The gain must be finite and positive.
    #[error("gain must be a finite number > 0 (1/s), got {0}")]
    Gain(f64),
    /// `gain * dt` must be at most 1, or `s_o` overshoots `s_star` every tick.
    #[error("gain * dt = {0} must be at most 1 (s_o would overshoot s_star): lower the gain")]
    GainDt(f64),
}

/// The steering agent, its desired scale and its gain (Remark 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steer {
    agent_id: usize,
    s_star: f64,
    gain_per_sec: f64,
    dt_secs: f64,
}

impl Steer {
    /// Validate `s_star > 0`, `gain > 0` and `gain * dt <= 1`.
    pub fn new(
        agent_id: usize,
        s_star: f64,
        gain_per_sec: f64,
        dt_secs: f64,
    ) -> Result<Self, SteerError> {
        if !(s_star.is_finite() && s_star > 0.0) {
            return Err(SteerError::Scale(s_star));
        }
        if !(gain_per_sec.is_finite() && gain_per_sec > 0.0) {
            return Err(SteerError::Gain(gain_per_sec));
        }
        if gain_per_sec * dt_secs > 1.0 {
            return Err(SteerError::GainDt(gain_per_sec * dt_secs));
        }
        Ok(Self {
            agent_id,
            s_star,
            gain_per_sec,
            dt_secs,
        })
    }

    /// The agent that steers.
    pub fn agent_id(&self) -> usize {
        self.agent_id
    }

    /// The desired optimal scale.
    pub fn s_star(&self) -> f64 {
        self.s_star
    }

    /// `k_s`, 1/s.
    pub fn gain_per_sec(&self) -> f64 {
        self.gain_per_sec
    }

    /// The extra velocity `k_s (s_star - s_o) (sum |c_i|^2 / |c_j|^2) R(angle) c_j`, in the
    /// frame `angle` is measured in (Remark 5; the module's derivation).
    pub fn velocity(&self, pattern: &Pattern, s_o: f64, angle_rad: f64) -> Vec2 {
        let c_j = pattern.offset(self.agent_id);
        let sum_sq: f64 = pattern.offsets().iter().map(|c| c.norm_squared()).sum();
        rotate(c_j, angle_rad)
            * (self.gain_per_sec * (self.s_star - s_o) * sum_sq / c_j.norm_squared())
    }

    /// The term this tick, from the steering agent's metric fit, when the law acts with the
    /// gain ratio `gain_ratio`: along the direction the law turns `alpha_o` to.
    pub fn command(
        &self,
        controller: &Controller,
        pattern: &Pattern,
        metric_fit: &PatternFit,
        gain_ratio: f64,
    ) -> Vec2 {
        let turn = controller.step_prediction(gain_ratio).turn_rad;
        self.velocity(pattern, metric_fit.s_o, metric_fit.alpha_o + turn)
    }

    /// `s_o` one tick later, from `s_o` now, under a law whose own factor on `s_o` per tick is
    /// `law_factor`.
    pub fn next_scale(&self, s_o: f64, law_factor: f64) -> f64 {
        law_factor * s_o + self.dt_secs * self.gain_per_sec * (self.s_star - s_o)
    }

    /// Where `s_o` settles under a law whose own factor per tick is `law_factor`:
    /// `s_fix = dt k_s s_star / (1 - f + dt k_s)`, `s_star` for `f = 1`.
    pub fn settles_at(&self, law_factor: f64) -> f64 {
        let a = self.dt_secs * self.gain_per_sec;
        a * self.s_star / (1.0 - law_factor + a)
    }

    /// `s_o` after `ticks` ticks from `s_0`, in closed form:
    /// `s_fix + (s_0 - s_fix) (f - dt k_s)^k` ([`Steer::settles_at`]).
    pub fn scale_after(&self, s_0: f64, ticks: u64, law_factor: f64) -> f64 {
        let s_fix = self.settles_at(law_factor);
        let base = law_factor - self.dt_secs * self.gain_per_sec;
        s_fix + (s_0 - s_fix) * base.powf(ticks as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Variant;
    use crate::pattern_fit::fit;
    use crate::sensing::normalise_pair;
    use crate::wrap_angle;

    fn pentagon() -> Pattern {
        let p: Vec<Vec2> = (0..5)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 5.0;
                Vec2::new(a.cos(), a.sin()) * (1.0 + 0.2 * i as f64)
            })
            .collect();
        Pattern::new(&p).unwrap()
    }

    /// How the team runs: agent 0 steers, every agent in its own frame (rotated by
    /// `frames[k]`) and scale (`scales[k]`, 1 for the steering agent), normalising to the
    /// pair (1, 2) when `normalise`.
    struct Team {
        controller: Controller,
        steer: Steer,
        frames: [f64; 5],
        scales: [f64; 5],
        normalise: bool,
        /// Use DESIGN.md's `R(alpha_o)` rather than `R(alpha_o + turn)`.
        design_md: bool,
    }

    impl Team {
        fn step(&self, pattern: &Pattern, q: &[Vec2], target: Vec2) -> Vec<Vec2> {
            let dt = self.controller.dt_secs();
            (0..q.len())
                .map(|k| {
                    let (th, r) = (self.frames[k], self.scales[k]);
                    let mut seen: Vec<Vec2> = q.iter().map(|p| rotate(p - q[k], th) * r).collect();
                    let mut t_seen = rotate(target - q[k], th) * r;
                    let metric = fit(pattern, &seen).unwrap();
                    let ratio = if self.normalise {
                        normalise_pair(&mut seen, &mut t_seen, [1, 2]).unwrap() * r
                    } else {
                        r
                    };
                    let f = fit(pattern, &seen).unwrap();
                    let mut u = self.controller.command(pattern, k, &f, t_seen);
                    if k == self.steer.agent_id() {
                        u += if self.design_md {
                            self.steer.velocity(pattern, metric.s_o, metric.alpha_o)
                        } else {
                            self.steer
                                .command(&self.controller, pattern, &metric, ratio)
                        };
                    }
                    q[k] + rotate(u, -th) * dt
                })
                .collect()
        }

        /// Worst relative error of `s_o` against the closed form and worst error of
        /// `alpha_o` against `alpha_o(0) + k turn`, over `ticks` ticks.
        fn run(&self, ticks: u64) -> (f64, f64, f64) {
            let pattern = pentagon();
            let mut q: Vec<Vec2> = pattern
                .offsets()
                .iter()
                .enumerate()
                .map(|(i, c)| rotate(*c, 0.4) * 0.9 + Vec2::new(0.3 * (i as f64).sin(), 0.1))
                .collect();
            let f0 = fit(&pattern, &q).unwrap();
            let pred = self.controller.step_prediction(1.0);
            let (mut worst_s, mut worst_a) = (0.0f64, 0.0f64);
            for k in 1..=ticks {
                let t = (k - 1) as f64 * self.controller.dt_secs();
                let target = Vec2::new(0.3 * t, 0.5 * (0.7 * t).sin());
                q = self.step(&pattern, &q, target);
                let f = fit(&pattern, &q).unwrap();
                let s_pred = self.steer.scale_after(f0.s_o, k, pred.scale_factor);
                worst_s = worst_s.max((f.s_o - s_pred).abs() / s_pred);
                let a_pred = f0.alpha_o + pred.turn_rad * k as f64;
                worst_a = worst_a.max(wrap_angle(f.alpha_o - a_pred).abs());
            }
            (worst_s, worst_a, fit(&pattern, &q).unwrap().s_o)
        }
    }

    fn team(variant: Variant) -> Team {
        Team {
            controller: Controller::new(variant, 1.0, 0.5, 0.01).unwrap(),
            steer: Steer::new(0, 1.5, 0.8, 0.01).unwrap(),
            frames: [0.3, -1.2, 2.5, 0.9, -2.8],
            scales: [1.0; 5],
            normalise: false,
            design_md: false,
        }
    }

    /// DESIGN.md's claim, checked: Controller 1, random frames, moving target, dt 0.01,
    /// k_s 0.8, 1000 ticks: `s_o` is the closed form and `alpha_o` constant to rounding.
    #[test]
    fn controller_1_follows_the_closed_form_exactly() {
        for design_md in [false, true] {
            let (s, a, end) = Team {
                design_md,
                ..team(Variant::Fixed)
            }
            .run(1000);
            assert!(s < 1e-13 && a < 1e-13, "s_o {s:e}, alpha_o {a:e}");
            assert!((end - 1.5).abs() < 1e-3, "s_o ends at {end}");
        }
    }

    /// Controller 2 (sampled-exact and as printed): with the term along `R(alpha_o + turn)`
    /// the closed form (with the law's own factor) holds exactly and `alpha_o` turns as the
    /// law alone would; DESIGN.md's `R(alpha_o)` is off at first order in `turn`.
    #[test]
    fn controller_2_follows_the_closed_form_with_the_turned_term() {
        for variant in [Variant::RotatingSampled, Variant::Rotating] {
            let (s, a, _) = team(variant).run(1000);
            assert!(
                s < 1e-12 && a < 1e-12,
                "{variant}: s_o {s:e}, alpha_o {a:e}"
            );
            let (s, a, _) = Team {
                design_md: true,
                ..team(variant)
            }
            .run(1000);
            assert!(s > 1e-7 && a > 1e-7, "{variant}: s_o {s:e}, alpha_o {a:e}");
        }
    }

    /// The others with unknown scales, every agent normalising to the pair (1, 2): the
    /// steering agent measures metrically and Controller 1's closed form still holds (the
    /// law leaves `z` unchanged whatever the common gain).
    #[test]
    fn the_others_may_have_unknown_normalised_scales() {
        let (s, a, _) = Team {
            scales: [1.0, 2.0, 0.5, 3.0, 0.7],
            normalise: true,
            ..team(Variant::Fixed)
        }
        .run(1000);
        assert!(s < 1e-12 && a < 1e-12, "s_o {s:e}, alpha_o {a:e}");
    }

    #[test]
    fn the_closed_form_is_the_recurrence() {
        let st = Steer::new(1, 2.0, 0.5, 0.02).unwrap();
        for f in [1.0, 1.0004] {
            let mut s = 0.7;
            for k in 1..=300 {
                s = st.next_scale(s, f);
                assert!((s - st.scale_after(0.7, k, f)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn parameters_are_validated() {
        assert_eq!(Steer::new(0, 0.0, 1.0, 0.01), Err(SteerError::Scale(0.0)));
        assert!(matches!(
            Steer::new(0, 1.0, f64::NAN, 0.01),
            Err(SteerError::Gain(_))
        ));
        assert!(matches!(
            Steer::new(0, 1.0, 200.0, 0.01),
            Err(SteerError::GainDt(_))
        ));
    }
}
