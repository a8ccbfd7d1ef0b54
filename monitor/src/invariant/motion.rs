//! What Aranda et al.'s laws promise of the team's motion, step by step in discrete time
//! (DESIGN.md "Sampled control"): the optimal scale and angle move as the law says (Lemma
//! 5.1, 5.2), the centroid tracks the target (Theorem 5.4), and the cost gamma_minus (eq. 15)
//! shrinks by the law's factor or decays to a floor. Each is measured against the law's
//! prediction of the step ([`Prediction`]), and excused while a declared fault takes the
//! motion outside the theory.

use enclose_core::contracts::report::Tolerances;
use enclose_core::control::{Controller, Variant};
use enclose_core::steer::Steer;
use nalgebra::Complex;

use super::{Bound, Invariant, Invariants, Measured, RunView, TickView};
use crate::step::{Prediction, Step};
use crate::tick::TickRecord;

/// What Remark 5 adds to a run, for [`aranda`]: the steering agent, whether its closed
/// form for `s_o` is claimed (lockstep: every command answers its own tick), and whether the
/// team switches laws.
#[derive(Debug, Clone, Copy, Default)]
pub struct Remark5 {
    /// The steering agent, if any.
    pub steer: Option<Steer>,
    /// Claim the closed form.
    pub closed_form: bool,
    /// How the team switches laws, if it does: `[[swarm.switch]]` or `[swarm.rule]` (the
    /// one-step checks follow the law in force).
    pub switched: Option<&'static str>,
}

/// What the one-step predictions of a run are made from, and so what the checks of `s_o`,
/// `alpha_o` and the centroid measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Regime {
    /// Inside the theory, lockstep: every agent acts on the tick it is at, with one gain;
    /// the checks are Lemma 5.1, 5.2 and Theorem 5.4 in discrete time. With the agents'
    /// common gain ratio `r` if it is constant and known (1 with metric sensing), none if it
    /// varies (normalising, unknown scales).
    Lockstep {
        /// The common gain ratio, if constant.
        gain_ratio: Option<f64>,
    },
    /// Inside the theory, realtime: each command answers a tick one or more ticks old, and
    /// the ages may differ between agents, which the theory does not have.
    Realtime,
    /// Outside the theory: the agents act with unequal effective gains `K_c r_k`, or on a
    /// partial view, and each step is predicted with each agent's own gain and (`views`)
    /// from the fit of what each agent saw ([`crate::views`]).
    OwnGains {
        /// The view is partial: each agent commands from its own view's fit.
        views: bool,
    },
}

impl Regime {
    /// The check's name: the Lemma's quantity inside the theory, `<quantity>-step` outside
    /// it, where what is checked is only that the agents ran the law.
    fn name(self, quantity: &'static str, step: &'static str) -> &'static str {
        match self {
            Regime::OwnGains { .. } => step,
            _ => quantity,
        }
    }

    /// What the prediction of one step is made from, for a check that is not the Lemma's
    /// own form: `None` inside the theory in lockstep. `what` moves, `claim` is the result
    /// of the paper it is not.
    fn step_sentence(self, what: &str, claim: &str) -> Option<String> {
        match self {
            Regime::Lockstep { .. } => None,
            Regime::Realtime => Some(format!(
                "{what} moves as one step of the law from the tick each command answered predicts, step by step ({claim} has every agent act on the same instant)"
            )),
            Regime::OwnGains { views: false } => Some(format!(
                "{what} moves as one step of the law with each agent's own gain K_c r_k predicts, step by step ({claim} does not apply: unequal effective gains)"
            )),
            Regime::OwnGains { views: true } => Some(format!(
                "{what} moves as one step of the law from each agent's fit of the teammates it sees predicts, step by step ({claim} does not apply: a partial view)"
            )),
        }
    }
}

/// The motion invariants of the `fixed`, `rotating` and `rotating-sampled` laws.
///
/// Outside the theory ([`Regime::OwnGains`]), the one-step predictions from the truth with
/// each agent's own gain (and, with a partial view, its own view's fit) still hold and are checked, under names that say so
/// (`scale-step`, `angle-step`, `centroid-step`); the formation's decay, which needs one
/// gain for all, is not claimed. What the Lemmas claim is measured instead
/// (`crate::claims`).
pub fn aranda(
    controller: &Controller,
    tol: &Tolerances,
    first: &TickRecord,
    regime: Regime,
    steering: Remark5,
) -> Invariants {
    let mut scale = Scale::new(controller, steering.steer.as_ref(), tol.scale_rel, regime);
    let mut angle = Angle::new(controller, tol.angle_rad, regime);
    if let Some(how) = steering.switched {
        for (text, what, claim) in [
            (&mut scale.prediction, "s_o", "Lemma 5.1"),
            (&mut angle.prediction, "alpha_o", "Lemma 5.2"),
        ] {
            *text = match regime.step_sentence(what, claim) {
                Some(t) => format!("{t}; the law in force follows {how}"),
                None => format!(
                    "{what} moves as one step of the law in force ({how}) predicts, step by step"
                ),
            };
        }
    }
    let mut set = Invariants::default()
        .every_tick(scale)
        .every_tick(angle)
        .every_tick(Centroid::new(tol.centroid, regime));
    if let Some(steer) = steering.steer.filter(|_| steering.closed_form) {
        set = set.every_tick(SteeredScale::new(
            controller,
            &steer,
            first.s_o,
            tol.scale_rel,
        ));
    }
    if matches!(regime, Regime::OwnGains { .. }) {
        set
    } else if tol.formation_exact {
        set.every_tick(FormationShrinks {
            tolerance: tol.formation_rel,
            floor: tol.formation_floor,
        })
    } else {
        set.over_the_run(FormationDecays {
            ratio: tol.formation_ratio,
            initial: first.gamma_minus,
            floor: tol.formation_floor,
        })
    }
}

/// The step's prediction, or why there is none.
pub(super) fn predicted(step: &Step) -> Result<&Prediction, Measured> {
    match step {
        Step::Predicted(p) => Ok(p),
        Step::Disturbed => Err(Measured::Excused),
        Step::Anchored | Step::Unpredicted | Step::Free => Err(Measured::Nothing),
    }
}

/// The predicted step's drift of `z` relative to `z` itself: its real part is the relative
/// error of `s_o`, its imaginary part the error of `alpha_o`'s turn (small-angle).
fn relative_drift(v: &TickView<'_>) -> Result<Complex<f64>, Measured> {
    predicted(v.step).map(|p| p.z_drift * v.z.conj() / v.z.norm_sqr())
}

/// `s_o` moves as the law says: constant for `fixed` (Lemma 5.1) and `rotating-sampled`
/// (at gain ratio 1), growing by `sqrt(1 + (K_c dt r tan(dalpha))^2)` per tick for the
/// printed Controller 2. Measured: the drift of `z` along `z` against the one-step
/// predictions summed from the anchor, relative.
#[derive(Debug)]
pub struct Scale {
    name: &'static str,
    prediction: String,
    tolerance: f64,
}

impl Scale {
    /// For the run's controller, its steering agent if any, and its regime.
    pub fn new(
        controller: &Controller,
        steer: Option<&Steer>,
        tolerance: f64,
        regime: Regime,
    ) -> Self {
        let prediction = match (steer, regime.step_sentence("s_o", "Lemma 5.1")) {
            (Some(s), _) => format!(
                "s_o moves as the law and agent {}'s steering term predict, step by step (Remark 5){}",
                s.agent_id(),
                match regime {
                    Regime::Realtime => ", from the tick each command answered",
                    Regime::OwnGains { .. } => ", with each agent's own gain K_c r_k (Lemma 5.1 does not apply: unequal effective gains)",
                    Regime::Lockstep { .. } => "",
                }
            ),
            (None, Some(step)) => step,
            (None, None) => {
                let Regime::Lockstep { gain_ratio } = regime else {
                    unreachable!("only lockstep inside the theory has no step sentence")
                };
                lockstep_scale(controller, gain_ratio)
            }
        };
        Self {
            name: regime.name("scale", "scale-step"),
            prediction,
            tolerance,
        }
    }
}

/// What `s_o` does under the paper's law in lockstep, at the common gain ratio `r` if it
/// is constant (`None`: it varies from tick to tick).
fn lockstep_scale(controller: &Controller, gain_ratio: Option<f64>) -> String {
    match (controller.variant(), gain_ratio) {
        (Variant::Fixed, _) => "s_o constant (Lemma 5.1)".to_string(),
        (Variant::RotatingSampled, Some(1.0)) => {
            "s_o constant (sampled-exact Controller 2)".to_string()
        }
        (Variant::RotatingSampled, Some(r)) => format!(
            "s_o moves by |1 - r + r e^(i dt K_c tan(dalpha))| = {:.12} per tick at the common gain ratio r = {r} (the sampled-exact Controller 2 is exact at r = 1 only)",
            controller.step_prediction(r).scale_factor
        ),
        (Variant::RotatingSampled, None) => "s_o moves by |1 - r + r e^(i dt K_c tan(dalpha))| per tick, r the tick's common gain ratio (the sampled-exact Controller 2 is exact at r = 1 only)".to_string(),
        (Variant::Rotating, Some(r)) => format!(
            "s_o grows by {:.12} per tick (the printed Controller 2, sampled{}; DESIGN.md)",
            controller.step_prediction(r).scale_factor,
            if r == 1.0 { String::new() } else { format!(", at the common gain ratio r = {r}") }
        ),
        (Variant::Rotating, None) => "s_o grows by sqrt(1 + (K_c dt r tan(dalpha))^2) per tick, r the tick's common gain ratio (the printed Controller 2, sampled; DESIGN.md)".to_string(),
    }
}

impl Invariant<TickView<'_>> for Scale {
    fn name(&self) -> &'static str {
        self.name
    }
    fn prediction(&self) -> String {
        self.prediction.clone()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match relative_drift(v) {
            Ok(d) => Measured::Value(d.re.abs()),
            Err(m) => m,
        }
    }
}

/// `alpha_o` moves as the law says: constant for `fixed` (Lemma 5.2), turning by
/// `atan(K_c dt r tan(dalpha))` per tick for the printed Controller 2 and by
/// `K_c dt tan(dalpha)` for the sampled-exact one (at gain ratio 1). Measured: the drift of
/// `z` across `z` against the one-step predictions summed from the anchor.
#[derive(Debug)]
pub struct Angle {
    name: &'static str,
    prediction: String,
    tolerance: f64,
}

impl Angle {
    /// For the run's controller and regime.
    pub fn new(controller: &Controller, tolerance: f64, regime: Regime) -> Self {
        let prediction = match (regime, regime.step_sentence("alpha_o", "Lemma 5.2")) {
            (_, Some(step)) => step,
            (Regime::Lockstep { gain_ratio }, None) => lockstep_angle(controller, gain_ratio),
            (_, None) => unreachable!("only lockstep inside the theory has no step sentence"),
        };
        Self {
            name: regime.name("angle", "angle-step"),
            prediction,
            tolerance,
        }
    }
}

/// What `alpha_o` does under the paper's law in lockstep, at the common gain ratio `r` if it
/// is constant (`None`: it varies from tick to tick).
fn lockstep_angle(controller: &Controller, gain_ratio: Option<f64>) -> String {
    let turn = |r: f64| controller.step_prediction(r).turn_rad;
    match (controller.variant(), gain_ratio) {
        (Variant::Fixed, _) => "alpha_o constant (Lemma 5.2)".to_string(),
        (Variant::Rotating, Some(1.0)) => format!(
            "alpha_o turns by atan(K_c dt tan(dalpha)) = {:.12e} rad per tick",
            turn(1.0)
        ),
        (Variant::Rotating, Some(r)) => format!(
            "alpha_o turns by atan(K_c dt r tan(dalpha)) = {:.12e} rad per tick at the common gain ratio r = {r}",
            turn(r)
        ),
        (Variant::Rotating, None) => {
            "alpha_o turns by atan(K_c dt r tan(dalpha)) per tick, r the tick's common gain ratio".to_string()
        }
        (Variant::RotatingSampled, Some(1.0)) => format!(
            "alpha_o turns by dt K_c tan(dalpha) = {:.12e} rad per tick",
            turn(1.0)
        ),
        (Variant::RotatingSampled, Some(r)) => format!(
            "alpha_o turns by arg(1 - r + r e^(i dt K_c tan(dalpha))) = {:.12e} rad per tick at the common gain ratio r = {r}",
            turn(r)
        ),
        (Variant::RotatingSampled, None) => "alpha_o turns by arg(1 - r + r e^(i dt K_c tan(dalpha))) per tick, r the tick's common gain ratio (dt K_c tan(dalpha) at r = 1)".to_string(),
    }
}

impl Invariant<TickView<'_>> for Angle {
    fn name(&self) -> &'static str {
        self.name
    }
    fn prediction(&self) -> String {
        self.prediction.clone()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match relative_drift(v) {
            Ok(d) => Measured::Value(d.im.abs()),
            Err(m) => m,
        }
    }
}

/// One agent steers the scale (Remark 5, `enclose_core::steer`): from the anchor on,
/// `s_o(k) = s_fix + (s_o(0) - s_fix) (f - dt k_s)^k`, `s_fix = dt k_s s_star / (1 - f + dt
/// k_s)`, `f` the law's own factor per tick (1 for Controller 1 and the sampled-exact
/// Controller 2, so `s_fix = s_star`). Measured: the relative error of `s_o` against it.
#[derive(Debug)]
pub struct SteeredScale {
    prediction: String,
    tolerance: f64,
}

impl SteeredScale {
    /// For the run's controller and steering agent, from the first tick's `s_o`.
    pub fn new(controller: &Controller, steer: &Steer, s_0: f64, tolerance: f64) -> Self {
        let f = controller.step_prediction(1.0).scale_factor;
        let prediction = format!(
            "s_o(k) = s_fix + (s_o(0) - s_fix) (f - dt k_s)^k with s_o(0) = {s_0:.6}, s_star = {}, k_s = {} 1/s, f = {f:.12}, s_fix = {:.6} (agent {} steers, Remark 5)",
            steer.s_star(),
            steer.gain_per_sec(),
            steer.settles_at(f),
            steer.agent_id(),
        );
        Self {
            prediction,
            tolerance,
        }
    }
}

impl Invariant<TickView<'_>> for SteeredScale {
    fn name(&self) -> &'static str {
        "steered-scale"
    }
    fn prediction(&self) -> String {
        self.prediction.clone()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match predicted(v.step).map(|p| p.steered_s_o) {
            Ok(Some(s)) => Measured::Value((v.record.s_o - s).abs() / s),
            Ok(None) => Measured::Nothing,
            Err(m) => m,
        }
    }
}

/// The centroid tracks the target, `p_k+1 = p_k + K_c dt r (q_target(t_k) - p_k)` (Theorem
/// 5.4 in discrete time). Measured: the one-tick residual against the step the law predicts
/// (from the tick each command answered, with each agent's own gain).
#[derive(Debug)]
pub struct Centroid {
    name: &'static str,
    prediction: String,
    tolerance: f64,
}

impl Centroid {
    /// For the run's regime.
    pub fn new(tolerance: f64, regime: Regime) -> Self {
        Self {
            name: regime.name("centroid", "centroid-step"),
            prediction: regime
                .step_sentence("the centroid", "Theorem 5.4")
                .unwrap_or_else(|| {
                    "p_k+1 = p_k + K_c dt r (q_target(t_k) - p_k) (Theorem 5.4)".into()
                }),
            tolerance,
        }
    }
}

impl Invariant<TickView<'_>> for Centroid {
    fn name(&self) -> &'static str {
        self.name
    }
    fn prediction(&self) -> String {
        self.prediction.clone()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match predicted(v.step) {
            Ok(p) => Measured::Value((v.centroid - p.previous_centroid - p.dcentroid).norm()),
            Err(m) => m,
        }
    }
}

/// `fixed`, lockstep, noise-free: gamma_minus (eq. 15) shrinks by exactly `(1 - K_c dt r)^2`
/// per tick. Measured: its relative error against that.
#[derive(Debug)]
pub struct FormationShrinks {
    tolerance: f64,
    /// Added to the prediction, so that a formation already at rounding level is not
    /// judged relative to zero.
    floor: f64,
}

impl Invariant<TickView<'_>> for FormationShrinks {
    fn name(&self) -> &'static str {
        "formation"
    }
    fn prediction(&self) -> String {
        "gamma_minus shrinks by (1 - K_c dt r)^2 per tick".into()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match predicted(v.step) {
            Ok(p) => Measured::Value(
                (v.record.gamma_minus - p.gamma_minus).abs() / (p.gamma_minus + self.floor),
            ),
            Err(m) => m,
        }
    }
}

/// Otherwise (a rotating law, realtime, noise): gamma_minus decays exponentially, to a
/// fraction of its start plus a noise floor by the end. Judged once, at the end; `unknown`
/// while the run goes on, and if a declared fault never recovered.
#[derive(Debug)]
pub struct FormationDecays {
    /// Allowed `gamma_minus(end) / gamma_minus(0)`.
    ratio: f64,
    /// gamma_minus at the first tick seen.
    initial: f64,
    floor: f64,
}

impl Invariant<RunView> for FormationDecays {
    fn name(&self) -> &'static str {
        "formation"
    }
    fn prediction(&self) -> String {
        format!(
            "gamma_minus decays exponentially: final <= {:.3e} x initial ({:.3e}) + noise floor {:.3e}",
            self.ratio, self.initial, self.floor
        )
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.ratio * self.initial + self.floor)
    }
    fn measure(&self, run: &RunView) -> Measured {
        match (run.finished, run.unresolved_fault) {
            (false, _) => Measured::Nothing,
            (true, true) => Measured::Excused,
            (true, false) => Measured::Value(run.last_gamma_minus),
        }
    }
}
