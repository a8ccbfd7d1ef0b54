//! `[compare]`: how `enclose compare` runs this config against the `encircle` baseline it
//! derives from it (the paper's section 7 and Fig. 3). `enclose run` ignores it.
//!
//! ```toml
//! [compare]
//! match = true            # tune the baseline's gains to this run, as the paper did
//! speed_within = 0.05     # mean initial agent speeds within 5 % of this run's
//! speed_over_secs = 0.1   # "initial": the mean over the first 0.1 s
//! ring_within = 0.01      # final radius and angular speed within 1 %
//! max_runs = 8            # baseline runs the search may take
//! ```

use serde::Deserialize;

use super::{invalid, ConfigError};
use crate::law::LawSpec;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCompare {
    #[serde(default, rename = "match")]
    matched: bool,
    speed_within: Option<f64>,
    speed_over_secs: Option<f64>,
    ring_within: Option<f64>,
    max_runs: Option<u32>,
}

/// `[compare]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareSettings {
    /// Tune the derived baseline's free gains (`k_radius`, `k_phase`) so that its mean
    /// initial agent speed, final radius and angular speed match this run's (`match`).
    pub matched: bool,
    /// The mean initial agent speeds within this fraction of this run's.
    pub speed_within: f64,
    /// Over how long from the start the initial speed is averaged, s.
    pub speed_over_secs: f64,
    /// The final radius and angular speed within this fraction of this run's (of 0.1
    /// rad/s at least, for the angular speed).
    pub ring_within: f64,
    /// Baseline runs the search may take, the derived gains' included.
    pub max_runs: u32,
}

impl Default for CompareSettings {
    fn default() -> Self {
        Self {
            matched: false,
            speed_within: 0.05,
            speed_over_secs: 0.1,
            ring_within: 0.01,
            max_runs: 8,
        }
    }
}

/// Validate `[compare]` for a run of `law` lasting `run_secs`.
pub(super) fn validate_compare(
    raw: RawCompare,
    law: &LawSpec,
    dt_secs: f64,
    run_secs: f64,
) -> Result<CompareSettings, ConfigError> {
    let d = CompareSettings::default();
    let fraction = |key: &str, v: Option<f64>, default: f64| match v {
        None => Ok(default),
        Some(x) if x.is_finite() && x > 0.0 && x < 1.0 => Ok(x),
        Some(x) => Err(invalid(
            &format!("compare.{key}"),
            format!("must be a fraction between 0 and 1 (0.05 is 5 %), got {x}"),
        )),
    };
    let settings = CompareSettings {
        matched: raw.matched,
        speed_within: fraction("speed_within", raw.speed_within, d.speed_within)?,
        ring_within: fraction("ring_within", raw.ring_within, d.ring_within)?,
        speed_over_secs: match raw.speed_over_secs {
            None => d.speed_over_secs.max(dt_secs),
            Some(x) if x.is_finite() && x >= dt_secs && x <= run_secs => x,
            Some(x) => {
                return Err(invalid(
                    "compare.speed_over_secs",
                    format!("must be at least one tick ({dt_secs} s) and at most the run ({run_secs} s), got {x}"),
                ))
            }
        },
        max_runs: match raw.max_runs {
            None => d.max_runs,
            Some(n) if (2..=20).contains(&n) => n,
            Some(n) => {
                return Err(invalid(
                    "compare.max_runs",
                    format!("must be 2 to 20 (a search of real runs), got {n}"),
                ))
            }
        },
    };
    if settings.matched && law.controller().is_none() {
        return Err(invalid(
            "compare.match",
            format!(
                "tunes the `encircle` baseline that `enclose compare` derives from a run of a paper law (`fixed`, `rotating`, `rotating-sampled`), and this run's law is `{}`: remove it",
                law.name()
            ),
        ));
    }
    Ok(settings)
}

#[cfg(test)]
mod tests {
    use super::super::tests::key_of;
    use super::super::Config;

    const RUN: &str = r#"
name = "cmp"
[swarm]
law = "rotating-sampled"
gain = 1.0
dalpha = 0.6
pattern = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
initial = [[2.1, 0.4], [0.3, 1.2], [-1.6, 1.1], [-0.4, -2.3]]
[target]
motion = "static"
start = [0.0, 0.0]
[clock]
steps = 100
"#;

    #[test]
    fn compare_settings_default_and_validate_naming_the_key() {
        let c = Config::from_toml_str(RUN).unwrap();
        assert!(!c.compare.matched && c.compare.speed_within == 0.05);
        let with = |t: &str| format!("{RUN}[compare]\n{t}\n");
        let c = Config::from_toml_str(&with("match = true\nmax_runs = 5")).unwrap();
        assert!(c.compare.matched && c.compare.max_runs == 5);
        assert_eq!(key_of(&with("speed_within = 5")), "compare.speed_within");
        assert_eq!(key_of(&with("ring_within = 0")), "compare.ring_within");
        assert_eq!(key_of(&with("max_runs = 1")), "compare.max_runs");
        assert_eq!(
            key_of(&with("speed_over_secs = 2.0")),
            "compare.speed_over_secs"
        );
        assert!(Config::from_toml_str(&with("matched = true")).is_err());
        let encircle = with("match = true").replace(
            "law = \"rotating-sampled\"\ngain = 1.0\ndalpha = 0.6",
            "law = \"encircle\"",
        ) + "[law]\nradius = 1.5\nk_radius = 1.0\nk_phase = 1.0\n";
        assert_eq!(key_of(&encircle), "compare.match");
    }
}
