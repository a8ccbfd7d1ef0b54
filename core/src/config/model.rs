//! `swarm.model` and `[unicycle]`: what the agents are. Single integrators (the paper's
//! model, the default) or unicycles controlled through an offset point ([`crate::unicycle`]).

use serde::Deserialize;

use super::{invalid, ConfigError};
use crate::unicycle::Unicycle;

/// `swarm.model`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum ModelName {
    /// `q' = u` (the paper's model).
    #[default]
    SingleIntegrator,
    /// x, y, heading with inputs `(v, omega)`.
    Unicycle,
}

/// `[unicycle]`, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawUnicycle {
    #[serde(default = "default_offset")]
    offset: f64,
    #[serde(default = "default_v_max")]
    v_max: f64,
    #[serde(default = "default_omega_max")]
    omega_max: f64,
    #[serde(default)]
    headings: Option<Vec<f64>>,
}

fn default_offset() -> f64 {
    0.1
}
fn default_v_max() -> f64 {
    2.0
}
fn default_omega_max() -> f64 {
    10.0
}

/// What the agents are.
#[derive(Debug, Clone, PartialEq)]
pub enum Model {
    /// Single integrators, `q(k+1) = q(k) + dt u`: `swarm.initial` are the agents.
    SingleIntegrator,
    /// Unicycles: `swarm.initial` are their axle centres, `headings` their headings at t = 0
    /// (world frame, rad); the law runs on the points `robot.offset` ahead.
    Unicycle {
        /// Geometry and limits, the same for every robot.
        robot: Unicycle,
        /// Headings at t = 0, one per agent.
        headings: Vec<f64>,
    },
}

impl Model {
    /// The robot, for unicycles.
    pub fn unicycle(&self) -> Option<&Unicycle> {
        match self {
            Model::SingleIntegrator => None,
            Model::Unicycle { robot, .. } => Some(robot),
        }
    }

    /// The points the law runs on at t = 0, from `swarm.initial`: the agents themselves, or
    /// the unicycles' offset points.
    pub fn points(&self, initial: &[crate::Vec2]) -> Vec<crate::Vec2> {
        match self {
            Model::SingleIntegrator => initial.to_vec(),
            Model::Unicycle { robot, headings } => initial
                .iter()
                .zip(headings)
                .map(|(c, h)| robot.offset_point(*c, *h))
                .collect(),
        }
    }
}

/// `swarm.model` with `[unicycle]`, for `n` agents and a target that moves at up to
/// `target_speed()`: the limits must let the robots keep up with it.
pub(super) fn validate_model(
    name: ModelName,
    raw: Option<RawUnicycle>,
    n: usize,
    target_speed: impl FnOnce() -> f64,
) -> Result<Model, ConfigError> {
    let raw = match (name, raw) {
        (ModelName::SingleIntegrator, None) => return Ok(Model::SingleIntegrator),
        (ModelName::SingleIntegrator, Some(_)) => {
            return Err(invalid(
                "unicycle",
                "is given but `swarm.model` is `single-integrator`: set `model = \"unicycle\"` under `[swarm]`, or remove `[unicycle]`",
            ))
        }
        (ModelName::Unicycle, raw) => raw.unwrap_or(RawUnicycle {
            offset: default_offset(),
            v_max: default_v_max(),
            omega_max: default_omega_max(),
            headings: None,
        }),
    };
    for (key, v, unit) in [
        ("unicycle.offset", raw.offset, "m"),
        ("unicycle.v_max", raw.v_max, "m/s"),
        ("unicycle.omega_max", raw.omega_max, "rad/s"),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(
                key,
                format!("must be a finite number > 0 ({unit}), got {v}"),
            ));
        }
    }
    // In steady state each robot moves with the target, straight on: |v| is its speed.
    let target_speed = target_speed();
    if target_speed >= raw.v_max {
        return Err(invalid(
            "unicycle.v_max",
            format!(
                "is {} m/s but the target moves at up to {target_speed:.3} m/s: the robots could not keep up with it (the law would be infeasible); raise `v_max` above the target's speed",
                raw.v_max
            ),
        ));
    }
    let headings = raw.headings.unwrap_or_else(|| vec![0.0; n]);
    if headings.len() != n {
        return Err(invalid(
            "unicycle.headings",
            format!(
                "has {} entries but swarm.pattern has {n}: give one heading (rad) per agent",
                headings.len()
            ),
        ));
    }
    if headings.iter().any(|h| !h.is_finite()) {
        return Err(invalid("unicycle.headings", "must be finite numbers (rad)"));
    }
    Ok(Model::Unicycle {
        robot: Unicycle {
            offset: raw.offset,
            v_max: raw.v_max,
            omega_max: raw.omega_max,
        },
        headings,
    })
}

#[cfg(test)]
mod tests {
    use crate::config::{Config, ConfigError, Model};

    fn config(swarm_extra: &str, unicycle: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(&format!(
            "name = \"u\"\n[swarm]\nlaw = \"fixed\"\ngain = 1.0\n{swarm_extra}\n\
             pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]\n\
             initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]\n\
             [target]\nmotion = \"linear\"\nstart = [0.5, 0.3]\nvelocity = [0.6, 0.0]\n{unicycle}"
        ))
    }

    fn key(r: Result<Config, ConfigError>) -> String {
        match r {
            Err(ConfigError::Invalid { key, .. }) => key,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn unicycles_default_to_sensible_limits_and_zero_headings() {
        let c = config("model = \"unicycle\"", "").unwrap();
        let Model::Unicycle { robot, headings } = c.model else {
            panic!("{:?}", c.model)
        };
        assert_eq!(
            (robot.offset, robot.v_max, robot.omega_max),
            (0.1, 2.0, 10.0)
        );
        assert_eq!(headings, vec![0.0; 3]);
        assert_eq!(config("", "").unwrap().model, Model::SingleIntegrator);
    }

    #[test]
    fn bad_unicycles_name_the_key() {
        let u = "model = \"unicycle\"";
        assert_eq!(
            key(config(u, "[unicycle]\noffset = 0.0")),
            "unicycle.offset"
        );
        assert_eq!(
            key(config(u, "[unicycle]\nomega_max = -1.0")),
            "unicycle.omega_max"
        );
        assert_eq!(
            key(config(u, "[unicycle]\nheadings = [0.0]")),
            "unicycle.headings"
        );
        // The target moves at 0.6 m/s: robots of 0.5 m/s cannot enclose it.
        let slow = config(u, "[unicycle]\nv_max = 0.5");
        assert_eq!(key(slow.clone()), "unicycle.v_max");
        assert!(format!("{}", slow.unwrap_err()).contains("0.600 m/s"));
        assert_eq!(key(config("", "[unicycle]\noffset = 0.2")), "unicycle");
        assert!(matches!(
            config("model = \"bicycle\"", ""),
            Err(ConfigError::Parse(_))
        ));
    }
}
