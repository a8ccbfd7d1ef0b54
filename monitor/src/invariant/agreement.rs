//! What Aranda et al.'s laws promise of each agent's own estimates: computed from its own
//! measurements only, in its own frame and scale, they agree with the truth up to that
//! frame and scale (the paper's "neither the angles nor the scales computed by the
//! different agents drifted"). Measured on every telemetry message, against the truth of the
//! tick it was computed at; excused at ticks a declared fault disturbed.

use enclose_core::contracts::report::Tolerances;
use enclose_core::wrap_angle;

use super::{Bound, EstimateView, Invariant, Invariants, Measured};

/// The agreement invariants of the `fixed`, `rotating` and `rotating-sampled` laws.
pub fn aranda(tol: &Tolerances) -> Invariants {
    Invariants::default()
        .every_estimate(ScaleAgrees {
            tolerance: tol.agreement_rel,
        })
        .every_estimate(AngleAgrees {
            tolerance: tol.agreement_rad,
        })
}

/// An agent's `s_o` is the truth's times its effective scale (eq. 37, 40). Measured: the
/// relative error.
#[derive(Debug)]
pub struct ScaleAgrees {
    tolerance: f64,
}

impl Invariant<EstimateView> for ScaleAgrees {
    fn name(&self) -> &'static str {
        "agreement-scale"
    }
    fn prediction(&self) -> String {
        "each agent's s_o is the truth's times its own scale (eq. 37, 40)".into()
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
}

impl Invariant<EstimateView> for AngleAgrees {
    fn name(&self) -> &'static str {
        "agreement-angle"
    }
    fn prediction(&self) -> String {
        "each agent's alpha_o is the truth's plus its frame rotation (eq. 36)".into()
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
