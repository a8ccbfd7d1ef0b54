//! `[swarm.steer]`: one agent that knows distances steers the team's optimal scale (Remark
//! 5; [`crate::steer`]).
//!
//! ```toml
//! [swarm.steer]
//! agent = 0      # the steering agent; it must sense distances (scale 1)
//! s_star = 1.5   # the desired optimal scale, > 0
//! gain = 0.8     # k_s, 1/s, with gain * dt <= 1
//! ```

use serde::Deserialize;

use super::{invalid, ConfigError};
use crate::law::LawSpec;
use crate::sensing::ScaleSpec;
use crate::steer::{Steer, SteerError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSteer {
    agent: Option<usize>,
    s_star: Option<f64>,
    gain: Option<f64>,
}

/// Validate `[swarm.steer]` for a run of `n` agents under `law`, with the agents' `scales`.
pub(super) fn validate_steer(
    raw: RawSteer,
    n: usize,
    law: &LawSpec,
    scales: &ScaleSpec,
    dt_secs: f64,
) -> Result<Steer, ConfigError> {
    let required = |key: &str, example: &str| {
        invalid(
            &format!("swarm.steer.{key}"),
            format!("is required: add `{key} = {example}` under `[swarm.steer]`"),
        )
    };
    let agent = raw.agent.ok_or_else(|| required("agent", "0"))?;
    let s_star = raw.s_star.ok_or_else(|| required("s_star", "1.5"))?;
    let gain = raw.gain.ok_or_else(|| required("gain", "0.8"))?;
    if agent >= n {
        return Err(invalid(
            "swarm.steer.agent",
            format!("{agent} is not an agent id: use one below {n}"),
        ));
    }
    if law.controller().is_none() {
        return Err(invalid(
            "swarm.steer",
            format!(
                "steers the scale of Aranda et al.'s laws (`fixed`, `rotating`, `rotating-sampled`), not of `{}`",
                law.name()
            ),
        ));
    }
    let metric = match scales {
        ScaleSpec::Unit => true,
        ScaleSpec::Given(v) => v[agent] == 1.0,
        ScaleSpec::Unknown { .. } => false,
    };
    if !metric {
        return Err(invalid(
            "swarm.steer.agent",
            format!("agent {agent} must sense distances (Remark 5): `sensing.scales` gives it an unknown scale; list the scales and give it 1.0"),
        ));
    }
    Steer::new(agent, s_star, gain, dt_secs).map_err(|e| {
        let key = match e {
            SteerError::Scale(_) => "swarm.steer.s_star",
            SteerError::Gain(_) | SteerError::GainDt(_) => "swarm.steer.gain",
        };
        invalid(key, e.to_string())
    })
}

#[cfg(test)]
mod tests {
    use crate::config::tests::key_of;
    use crate::config::Config;

    const BASE: &str = r#"
name = "steer"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[swarm.steer]
agent = 1
s_star = 1.5
gain = 0.8
[target]
motion = "static"
start = [0.5, 0.3]
"#;

    #[test]
    fn a_steering_agent_parses() {
        let c = Config::from_toml_str(BASE).unwrap();
        let s = c.steer.unwrap();
        assert_eq!((s.agent_id(), s.s_star(), s.gain_per_sec()), (1, 1.5, 0.8));
        assert!(Config::from_toml_str(&BASE.replace("[swarm.steer]", "[swarm.x]")).is_err());
    }

    #[test]
    fn bad_steering_names_the_key() {
        for (from, to, key) in [
            ("s_star = 1.5", "s_star = 0.0", "swarm.steer.s_star"),
            ("s_star = 1.5", "s_star = -1.0", "swarm.steer.s_star"),
            ("s_star = 1.5", "", "swarm.steer.s_star"),
            ("gain = 0.8", "gain = nan", "swarm.steer.gain"),
            ("gain = 0.8", "gain = inf", "swarm.steer.gain"),
            ("gain = 0.8", "gain = 200.0", "swarm.steer.gain"),
            ("agent = 1", "agent = 3", "swarm.steer.agent"),
        ] {
            assert_eq!(key_of(&BASE.replacen(from, to, 1)), key, "{to}");
        }
        let encircle = BASE.replace("law = \"fixed\"\ngain = 1.0", "law = \"encircle\"")
            + "[law]\nradius = 1.0\nk_radius = 1.0\nk_phase = 1.0\n";
        assert_eq!(key_of(&encircle), "swarm.steer");
    }

    /// Remark 5: the steering agent needs metric distances; the others need not.
    #[test]
    fn the_steering_agent_must_sense_distances() {
        let with = |scales: &str| format!("{BASE}[sensing]\nscales = {scales}\n");
        assert_eq!(key_of(&with("\"unknown\"")), "swarm.steer.agent");
        assert_eq!(key_of(&with("[1.0, 2.0, 1.0]")), "swarm.steer.agent");
        let others_unknown = with("[2.0, 1.0, 0.5]") + "";
        let c = Config::from_toml_str(
            &others_unknown.replace("initial =", "normalise = [0, 2]\ninitial ="),
        );
        assert!(c.is_ok(), "{c:?}");
    }
}
