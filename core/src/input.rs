//! What a command asks of its robot, as a type: a single integrator's velocity or a
//! unicycle's inputs.
//!
//! On the wire both are the same two floats, [`Command::velocity`](crate::wire::Command);
//! which one they are is the run's model's (`swarm.model`), which every process knows from
//! the config. The agent builds an [`Input`] and writes it ([`Input::to_wire`]); the world
//! reads it once, where a command enters its loops ([`Input::from_wire`]), and carries the
//! typed value from there to the integrator.

use crate::config::Model;
use crate::unicycle::Inputs;
use crate::wire::Point;
use crate::Vec2;

/// One agent's command for one tick, by the run's model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    /// A single integrator's `u_k` (eq. 17), in the agent's own frame and scale: the world
    /// applies `R(theta_k)^T u_k` over the tick. On the wire: `[u_x, u_y]`.
    Velocity(Vec2),
    /// A unicycle's inputs over the tick, in the robot's own body (m/s, rad/s), before the
    /// actuators' limits ([`crate::unicycle`]). On the wire: `[v, omega]`.
    Unicycle(Inputs),
}

impl Input {
    /// The two floats of a command of a run of `model`, typed.
    pub fn from_wire(model: &Model, floats: Point) -> Self {
        let [a, b] = floats;
        match model {
            Model::SingleIntegrator => Input::Velocity(Vec2::new(a, b)),
            Model::Unicycle { .. } => Input::Unicycle(Inputs { v: a, omega: b }),
        }
    }

    /// The two floats this input is on the wire.
    pub fn to_wire(self) -> Point {
        match self {
            Input::Velocity(u) => [u.x, u.y],
            Input::Unicycle(i) => [i.v, i.omega],
        }
    }

    /// Whether both numbers are finite (a process never publishes a NaN).
    pub fn is_finite(self) -> bool {
        self.to_wire().iter().all(|x| x.is_finite())
    }

    /// The velocity, for a single integrator's input.
    pub fn velocity(self) -> Option<Vec2> {
        match self {
            Input::Velocity(u) => Some(u),
            Input::Unicycle(_) => None,
        }
    }

    /// The inputs, for a unicycle's.
    pub fn unicycle(self) -> Option<Inputs> {
        match self {
            Input::Unicycle(i) => Some(i),
            Input::Velocity(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::unicycle::Unicycle;

    fn unicycles() -> Model {
        Model::Unicycle {
            robot: Unicycle {
                offset: 0.1,
                v_max: 1.0,
                omega_max: 2.0,
            },
            headings: vec![0.0],
        }
    }

    #[test]
    fn the_model_says_what_the_two_floats_are() {
        let floats = [0.25, -1.5];
        assert_eq!(
            Input::from_wire(&Model::SingleIntegrator, floats),
            Input::Velocity(Vec2::new(0.25, -1.5))
        );
        assert_eq!(
            Input::from_wire(&unicycles(), floats),
            Input::Unicycle(Inputs {
                v: 0.25,
                omega: -1.5
            })
        );
        for model in [Model::SingleIntegrator, unicycles()] {
            assert_eq!(Input::from_wire(&model, floats).to_wire(), floats);
        }
    }

    #[test]
    fn each_kind_answers_only_for_itself() {
        let u = Input::Velocity(Vec2::new(1.0, 2.0));
        assert_eq!(u.velocity(), Some(Vec2::new(1.0, 2.0)));
        assert_eq!(u.unicycle(), None);
        let i = Input::Unicycle(Inputs { v: 1.0, omega: 2.0 });
        assert_eq!(i.unicycle(), Some(Inputs { v: 1.0, omega: 2.0 }));
        assert_eq!(i.velocity(), None);
        assert!(!Input::Velocity(Vec2::new(f64::NAN, 0.0)).is_finite());
        assert!(!Input::Unicycle(Inputs {
            v: 0.0,
            omega: f64::INFINITY
        })
        .is_finite());
        assert!(i.is_finite());
    }
}
