//! What Aranda et al.'s laws promise of each agent's own estimates: computed from its own
//! measurements only, in its own frame and scale, they agree with the truth up to that
//! frame and scale (the paper's "neither the angles nor the scales computed by the
//! different agents drifted"). Measured on every telemetry message, against the truth of the
//! tick it was computed at; excused at ticks a declared fault disturbed.

use enclose_core::contracts::report::Tolerances;
use enclose_core::wrap_angle;

use super::{Bound, EstimateView, Invariant, Invariants, Measured};

/// The agreement invariants of the `fixed`, `rotating` and `rotating-sampled` laws; with a
/// `partial` view each agent's estimate is held to its own view's fit (`crate::views`), the
/// truth of what it saw, and how far the agents' estimates spread is measured instead
/// (`crate::partial_view`).
pub fn aranda(tol: &Tolerances, partial: bool) -> Invariants {
    Invariants::default()
        .every_estimate(ScaleAgrees {
            tolerance: tol.agreement_rel,
            partial,
        })
        .every_estimate(AngleAgrees {
            tolerance: tol.agreement_rad,
            partial,
        })
}

/// What the truth is, in the sentences.
fn truth(partial: bool) -> &'static str {
    if partial {
        "its own view's fit (the teammates it sees)"
    } else {
        "the truth's"
    }
}

/// An agent's `s_o` is the truth's times its effective scale (eq. 37, 40). Measured: the
/// relative error.
#[derive(Debug)]
pub struct ScaleAgrees {
    tolerance: f64,
    partial: bool,
}

impl Invariant<EstimateView> for ScaleAgrees {
    fn name(&self) -> &'static str {
        "agreement-scale"
    }
    fn prediction(&self) -> String {
        format!(
            "each agent's s_o is {} times its own scale (eq. 37, 40)",
            truth(self.partial)
        )
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, e: &EstimateView) -> Measured {
        if e.disturbed {
            return Measured::Excused;
        }
        Measured::Value((e.s_o / (e.true_s_o * e.agent_scale) - 1.0).abs())
    }
}

/// An agent's `alpha_o` is the truth's plus its frame rotation (eq. 36). Measured: the
/// error, wrapped to `(-pi, pi]`.
#[derive(Debug)]
pub struct AngleAgrees {
    tolerance: f64,
    partial: bool,
}

impl Invariant<EstimateView> for AngleAgrees {
    fn name(&self) -> &'static str {
        "agreement-angle"
    }
    fn prediction(&self) -> String {
        format!(
            "each agent's alpha_o is {} plus its frame rotation (eq. 36)",
            truth(self.partial)
        )
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, e: &EstimateView) -> Measured {
        if e.disturbed {
            return Measured::Excused;
        }
        Measured::Value(wrap_angle(e.alpha_o - (e.true_alpha_o + e.frame_rad)).abs())
    }
}
