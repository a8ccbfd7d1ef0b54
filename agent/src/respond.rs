//! From one observation to one command, with no I/O: rescale (section 6.1) if the run says
//! so, fit the pattern (eq. 9, 11), apply the law (eq. 17).

use enclose_core::control::Controller;
use enclose_core::pattern::Pattern;
use enclose_core::pattern_fit::{fit, FitError};
use enclose_core::sensing::{normalise_pair, NormaliseError};
use enclose_core::wire::Observation;
use enclose_core::Vec2;

/// What an agent makes of one observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// The command, in the agent's frame.
    pub velocity: Vec2,
    /// `alpha_o` as the agent computed it (its frame).
    pub alpha_o: f64,
    /// `s_o` as the agent computed it (its scale, after any rescaling).
    pub s_o: f64,
}

/// Why no command could be computed from an observation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RespondError {
    /// The configuration was degenerate.
    #[error(transparent)]
    Fit(#[from] FitError),
    /// The normalising pair was degenerate.
    #[error(transparent)]
    Normalise(#[from] NormaliseError),
    /// The command came out non-finite (it is never published).
    #[error("the command is not finite")]
    NotFinite,
}

/// One agent's fixed knowledge: its id, the pattern, its law, and the agreed pair.
#[derive(Debug, Clone)]
pub struct Brain {
    /// This agent's id.
    pub agent_id: usize,
    /// The prescribed pattern.
    pub pattern: Pattern,
    /// The law with its parameters.
    pub controller: Controller,
    /// The agreed pair to rescale to unit length (section 6.1), if any.
    pub normalise: Option<[usize; 2]>,
}

impl Brain {
    /// Compute the command for an already validated observation.
    pub fn respond(
        &self,
        obs: &Observation,
        scratch: &mut Vec<Vec2>,
    ) -> Result<Response, RespondError> {
        scratch.clear();
        scratch.extend(obs.agents.iter().map(|p| Vec2::new(p[0], p[1])));
        let mut target = Vec2::new(obs.target[0], obs.target[1]);
        if let Some(pair) = self.normalise {
            normalise_pair(scratch, &mut target, pair)?;
        }
        let f = fit(&self.pattern, scratch)?;
        let velocity = self
            .controller
            .command(&self.pattern, self.agent_id, &f, target);
        if !(velocity.x.is_finite() && velocity.y.is_finite()) {
            return Err(RespondError::NotFinite);
        }
        Ok(Response {
            velocity,
            alpha_o: f.alpha_o,
            s_o: f.s_o,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::control::Law;
    use enclose_core::wire::{Header, NodeId};

    fn brain(normalise: Option<[usize; 2]>) -> Brain {
        Brain {
            agent_id: 1,
            pattern: Pattern::new(&[
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 1.0),
            ])
            .unwrap(),
            controller: Controller::new(Law::Fixed, 1.0, 0.0, 0.01).unwrap(),
            normalise,
        }
    }

    fn obs(scale: f64) -> Observation {
        Observation {
            header: Header::new(NodeId::World, 0, 0),
            agents: vec![
                [-scale, 0.2 * scale],
                [0.0, 0.0],
                [-0.9 * scale, 1.1 * scale],
            ],
            target: [-0.5 * scale, 0.4 * scale],
            last: false,
        }
    }

    #[test]
    fn normalising_removes_the_unknown_scale() {
        let b = brain(Some([0, 1]));
        let mut s = Vec::new();
        let a = b.respond(&obs(1.0), &mut s).unwrap();
        let c = b.respond(&obs(7.5), &mut s).unwrap();
        assert!((a.velocity - c.velocity).norm() < 1e-12);
        assert!((a.s_o - c.s_o).abs() < 1e-12);
        // Without it the command scales with r_k (eq. 41).
        let b = brain(None);
        let a = b.respond(&obs(1.0), &mut s).unwrap();
        let c = b.respond(&obs(7.5), &mut s).unwrap();
        assert!((a.velocity * 7.5 - c.velocity).norm() < 1e-12);
    }

    #[test]
    fn degenerate_observations_give_errors() {
        let b = brain(Some([0, 1]));
        let mut s = Vec::new();
        let mut o = obs(1.0);
        o.agents = vec![[0.0, 0.0]; 3];
        assert!(matches!(
            b.respond(&o, &mut s),
            Err(RespondError::Normalise(_))
        ));
        let b = brain(None);
        assert!(matches!(
            b.respond(&o, &mut s),
            Err(RespondError::Fit(FitError::Degenerate { .. }))
        ));
    }
}
