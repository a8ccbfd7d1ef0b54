//! Aranda et al.'s laws behind the [`Law`] seam: eq. (17) with the reference of Controller 1
//! (`fixed`), of Controller 2 as printed (`rotating`) and of the sampled-exact Controller 2
//! (`rotating-sampled`); the math is [`crate::control`]. Their parameters are `swarm.gain`
//! (`K_c`) and `swarm.dalpha`; they take no `[law]` table.

use super::{
    Conditions, LawConfigError, LawError, LawSetup, Params, Precondition, Promise, Registration,
    Sight,
};
use crate::control::{ControlError, Controller, Variant};
use crate::pattern::Pattern;
use crate::sensing::ScaleSpec;
use crate::Vec2;

/// Controller 1.
pub const FIXED: Registration = Registration {
    name: "fixed",
    about: "Controller 1 (Aranda et al. 2019, eq. 17): the pattern keeps its orientation",
    build: build_fixed,
};

/// Controller 2 as printed.
pub const ROTATING: Registration = Registration {
    name: "rotating",
    about: "Controller 2 as printed (eq. 17, alpha = alpha_o + dalpha): the pattern turns",
    build: build_rotating,
};

/// Controller 2, sampled-exact.
pub const ROTATING_SAMPLED: Registration = Registration {
    name: "rotating-sampled",
    about: "Controller 2 corrected for sampling: s_o constant, alpha_o turns dt K_c tan(dalpha) per tick",
    build: build_rotating_sampled,
};

fn build_fixed(setup: &LawSetup<'_>) -> Result<Box<dyn super::Law>, LawConfigError> {
    build(setup, Variant::Fixed)
}

fn build_rotating(setup: &LawSetup<'_>) -> Result<Box<dyn super::Law>, LawConfigError> {
    build(setup, Variant::Rotating)
}

fn build_rotating_sampled(setup: &LawSetup<'_>) -> Result<Box<dyn super::Law>, LawConfigError> {
    build(setup, Variant::RotatingSampled)
}

fn build(setup: &LawSetup<'_>, variant: Variant) -> Result<Box<dyn super::Law>, LawConfigError> {
    Params::new(setup.name, setup.params).finish()?;
    let gain = setup.gain.ok_or_else(|| {
        LawConfigError::new(
            "swarm.gain",
            format!(
                "is required by law `{}`: add `gain = 1.0` (K_c, 1/s) under `[swarm]`",
                setup.name
            ),
        )
    })?;
    let controller = Controller::new(variant, gain, setup.dalpha.unwrap_or(0.0), setup.dt_secs)
        .map_err(|e| {
            let key = match e {
                ControlError::Gain(_) | ControlError::GainDt(_) => "swarm.gain",
                ControlError::Dt(_) => "clock.dt",
                ControlError::Dalpha(_) => "swarm.dalpha",
            };
            LawConfigError::new(key, e.to_string())
        })?;
    Ok(Box::new(Aranda {
        controller,
        pattern: setup.pattern.clone(),
    }))
}

/// One of Aranda et al.'s laws, for one agent. Stateless.
#[derive(Debug, Clone)]
pub struct Aranda {
    controller: Controller,
    pattern: Pattern,
}

impl super::Law for Aranda {
    /// Eq. (17) from the agent's own fit: `u = K_c (q_target - q_k + s R(alpha) c_k)`.
    fn command(&mut self, sight: &Sight<'_>) -> Result<Vec2, LawError> {
        let fit = sight.fit.as_ref().map_err(|e| LawError::Fit(e.clone()))?;
        Ok(self
            .controller
            .command(&self.pattern, sight.agent_id, fit, sight.target))
    }

    fn promise(&self) -> Promise {
        Promise::Similarity(self.controller)
    }

    /// Lemma 5.1, 5.2 and Theorem 5.4 assume one gain for every agent: with unknown scales
    /// each agent acts with `K_c r_k`, equal only if the agents normalise (section 6.1) or
    /// their scales happen to be equal.
    fn preconditions(&self, run: &Conditions<'_>) -> Vec<Precondition> {
        let (holds, reason) = match (run.normalise, run.scales) {
            (Some([i, j]), _) => (
                true,
                format!("every agent rescales to the pair ({i}, {j}), so all act with one gain (section 6.1)"),
            ),
            (None, ScaleSpec::Unit) => (true, "metric sensing: every agent acts with K_c".to_string()),
            (None, ScaleSpec::Given(v)) if v.iter().all(|r| *r == v[0]) => (
                true,
                format!("every agent's scale is {}: all act with one gain K_c r", v[0]),
            ),
            (None, _) => (
                false,
                "unequal measurement scales without `swarm.normalise`: agent k acts with K_c r_k, and Lemma 5.1, 5.2 and Theorem 5.4 assume one gain for all (section 6.1); set `normalise` to an agreed pair".to_string(),
            ),
        };
        vec![Precondition {
            name: "equal-gains",
            holds,
            reason,
        }]
    }
}
