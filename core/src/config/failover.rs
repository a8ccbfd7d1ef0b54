//! `[swarm.failover]`: each agent finds a failed teammate from its own observations, leaves
//! it out and re-forms with the survivors, with no communication ([`crate::failover`];
//! ARCHITECTURE.md, "Failover").
//!
//! ```toml
//! [swarm.failover]
//! window = 10          # ticks (an integer) or a duration ("0.1s", "100ms") a residual must
//!                      # stay above the threshold before its agent is excluded (default 10)
//! average = 1          # ticks or a duration summed in each residual (default 1 tick)
//! threshold = 0.5      # relative residual above which an agent counts as failing (> 0)
//! rule = "keep"        # "keep" (default) or "respread" (circle patterns)
//! clearance = 0.15     # m a survivor keeps from an excluded robot (default 3 agent radii,
//!                      # contact plus one radius; 0: off). Needs metres: metric or given
//!                      # scales, no `normalise` (otherwise refused, unless 0)
//! readmit = false      # only false: an excluded robot is never taken back
//! ```

use serde::Deserialize;

use super::{invalid, Config, ConfigError};
use crate::failover::settings::Settings;
use crate::failover::team::{circle_radius, Rule};
use crate::sensing::ScaleSpec;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFailover {
    #[serde(default)]
    window: Option<toml::Value>,
    #[serde(default)]
    average: Option<toml::Value>,
    #[serde(default)]
    threshold: Option<f64>,
    #[serde(default)]
    rule: Option<Rule>,
    #[serde(default)]
    readmit: Option<bool>,
    #[serde(default)]
    clearance: Option<f64>,
}

const DEFAULT_WINDOW_TICKS: u64 = 10;
const DEFAULT_THRESHOLD: f64 = 0.5;

/// Validate `[swarm.failover]` for the rest of the run, `run` (validated already).
pub(super) fn validate_failover(raw: RawFailover, run: &Config) -> Result<Settings, ConfigError> {
    if raw.readmit == Some(true) {
        return Err(invalid(
            "swarm.failover.readmit",
            "only `false` is supported: the team would have to agree, without a message, on the tick a robot is back, and an excluded robot's own view of the team is stale (ARCHITECTURE.md, \"Failover\"); remove the key",
        ));
    }
    refuse_outside_the_theory(run)?;
    let dt_secs = run.clock.dt_secs;
    let window_ticks = span("window", raw.window, DEFAULT_WINDOW_TICKS, dt_secs)?;
    let average_ticks = span("average", raw.average, 1, dt_secs)?;
    let threshold = raw.threshold.unwrap_or(DEFAULT_THRESHOLD);
    if !(threshold.is_finite() && threshold > 0.0) {
        return Err(invalid(
            "swarm.failover.threshold",
            format!("must be a finite number > 0 (a relative residual, e.g. 0.5), got {threshold}"),
        ));
    }
    let rule = raw.rule.unwrap_or_default();
    if rule == Rule::Respread {
        circle_radius(&run.pattern).map_err(|e| {
            invalid(
                "swarm.failover.rule",
                format!("{e}: use `rule = \"keep\"` for this pattern"),
            )
        })?;
    }
    Ok(Settings {
        window_ticks,
        average_ticks,
        threshold,
        rule,
        clearance_m: clearance(raw.clearance, run)?,
    })
}

/// `clearance`, m: by default three agent radii where the agents measure in metres (or known
/// multiples of them), off where they cannot know a metre.
fn clearance(value: Option<f64>, run: &Config) -> Result<f64, ConfigError> {
    let knows_metres =
        run.normalise.is_none() && !matches!(run.sensing.scales, ScaleSpec::Unknown { .. });
    match value {
        None if knows_metres => Ok(3.0 * run.safety.agent_radius),
        None => Ok(0.0),
        Some(c) if !(c.is_finite() && c >= 0.0) => Err(invalid(
            "swarm.failover.clearance",
            format!("must be a finite distance >= 0 in metres (0 turns it off), got {c}"),
        )),
        Some(c) if c > 0.0 && !knows_metres => Err(invalid(
            "swarm.failover.clearance",
            "needs the agents to know a metre: with `scales = \"unknown\"` or `swarm.normalise` they cannot; set it to 0 or remove it",
        )),
        Some(c) => Ok(c),
    }
}

/// The runs failover is refused for, each with the reason.
fn refuse_outside_the_theory(run: &Config) -> Result<(), ConfigError> {
    let refuse = |why: String| Err(invalid("swarm.failover", why));
    if run.model.unicycle().is_some() {
        return refuse("is for single integrators: a unicycle's command is its inputs [v, omega], not the velocity teammates predict; remove `[swarm.failover]` or use `swarm.model = \"single-integrator\"`".into());
    }
    if run.law.controller().is_none() {
        return refuse(format!(
            "predicts teammates with Aranda et al.'s laws (`fixed`, `rotating`, `rotating-sampled`), not `{}`: remove `[swarm.failover]` or change `swarm.law`",
            run.law.name()
        ));
    }
    if run.steer.is_some() {
        return refuse("cannot be combined with `[swarm.steer]`: the steering agent's extra term is not part of the law its teammates predict".into());
    }
    if run.rule.is_some() {
        return refuse("cannot be combined with `[swarm.rule]`: each agent switches on its own estimate of the target's speed, which its teammates do not know (`[[swarm.switch]]`, by time, is fine)".into());
    }
    if run.n_agents() < 3 {
        return refuse(format!(
            "needs at least 3 agents (this run has {}): with 2, neither can tell which of them failed, and a team never goes below 2",
            run.n_agents()
        ));
    }
    let unequal = match &run.sensing.scales {
        ScaleSpec::Unit => false,
        ScaleSpec::Given(v) => v.iter().any(|r| *r != v[0]),
        ScaleSpec::Unknown { .. } => true,
    };
    if unequal && run.normalise.is_none() {
        return refuse("needs every agent to act with one gain: with unequal measurement scales set `swarm.normalise` to an agreed pair (section 6.1), or teammates move by r_j / r_i of what an agent predicts".into());
    }
    Ok(())
}

/// A span in ticks: an integer number of ticks, or a duration string (`"0.2s"`, `"200ms"`)
/// rounded to ticks; at least 1.
fn span(
    key: &str,
    value: Option<toml::Value>,
    default: u64,
    dt_secs: f64,
) -> Result<u64, ConfigError> {
    let key = format!("swarm.failover.{key}");
    let fix =
        "give a whole number of ticks (e.g. 10) or a duration string (e.g. \"0.1s\", \"100ms\")";
    let ticks = match value {
        None => return Ok(default),
        Some(toml::Value::Integer(t)) => t,
        Some(toml::Value::String(s)) => {
            let t = s.trim();
            let secs = match (t.strip_suffix("ms"), t.strip_suffix('s')) {
                (Some(ms), _) => ms.trim().parse::<f64>().map(|v| v / 1000.0),
                (None, Some(s)) => s.trim().parse::<f64>(),
                (None, None) => {
                    return Err(invalid(&key, format!("`{s}` has no unit: {fix}")));
                }
            }
            .map_err(|_| invalid(&key, format!("`{s}` is not a duration: {fix}")))?;
            if !secs.is_finite() {
                return Err(invalid(&key, format!("`{s}` is not a duration: {fix}")));
            }
            (secs / dt_secs).round() as i64
        }
        Some(other) => {
            return Err(invalid(&key, format!("`{other}` is neither: {fix}")));
        }
    };
    if ticks < 1 {
        return Err(invalid(
            &key,
            format!("must be at least 1 tick, got {ticks}: {fix}"),
        ));
    }
    Ok(ticks as u64)
}

#[cfg(test)]
mod tests {
    use crate::config::tests::key_of;
    use crate::config::Config;
    use crate::failover::team::Rule;

    const BASE: &str = r#"
name = "failover"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
initial = [[1.1, 0.2], [0.1, 1.3], [-0.9, 0.1], [0.2, -1.2]]
[swarm.failover]
window = "0.05s"
average = 3
threshold = 0.4
rule = "respread"
[target]
motion = "static"
start = [0.0, 0.0]
"#;

    #[test]
    fn failover_settings_parse_in_ticks() {
        let c = Config::from_toml_str(BASE).unwrap();
        let f = c.failover.unwrap();
        assert_eq!((f.window_ticks, f.average_ticks), (5, 3));
        assert_eq!((f.threshold, f.rule), (0.4, Rule::Respread));
        let c = Config::from_toml_str(&BASE.replace("window = \"0.05s\"", "window = \"70ms\""))
            .unwrap();
        assert_eq!(c.failover.unwrap().window_ticks, 7);
        let defaults = BASE
            .replace("window = \"0.05s\"\n", "")
            .replace("average = 3\n", "")
            .replace("threshold = 0.4\n", "")
            .replace("rule = \"respread\"\n", "");
        let f = Config::from_toml_str(&defaults).unwrap().failover.unwrap();
        assert_eq!(
            (f.window_ticks, f.average_ticks, f.threshold, f.rule),
            (10, 1, 0.5, Rule::Keep)
        );
        assert!(Config::from_toml_str(&BASE.replace("[swarm.failover]\n", "")).is_err());
    }

    #[test]
    fn bad_failover_settings_name_their_key() {
        for (from, to, key) in [
            ("window = \"0.05s\"", "window = 0", "swarm.failover.window"),
            (
                "window = \"0.05s\"",
                "window = 0.5",
                "swarm.failover.window",
            ),
            (
                "window = \"0.05s\"",
                "window = \"5\"",
                "swarm.failover.window",
            ),
            (
                "window = \"0.05s\"",
                "window = \"soon\"",
                "swarm.failover.window",
            ),
            (
                "window = \"0.05s\"",
                "window = \"1ms\"",
                "swarm.failover.window",
            ),
            ("average = 3", "average = -2", "swarm.failover.average"),
            (
                "threshold = 0.4",
                "threshold = 0.0",
                "swarm.failover.threshold",
            ),
            (
                "threshold = 0.4",
                "threshold = nan",
                "swarm.failover.threshold",
            ),
            (
                "rule = \"respread\"",
                "readmit = true",
                "swarm.failover.readmit",
            ),
        ] {
            assert_eq!(key_of(&BASE.replacen(from, to, 1)), key, "{to}");
        }
        let e = Config::from_toml_str(
            &BASE
                .replace("readmit", "x")
                .replace("rule = \"respread\"", "readmit = true"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("without a message"), "{e}");
        let e = Config::from_toml_str(&BASE.replace("rule = \"respread\"", "rule = \"scatter\""))
            .unwrap_err();
        assert!(e.to_string().contains("scatter"), "{e}");
    }

    #[test]
    fn respread_needs_a_circle() {
        let square = BASE.replace(
            "pattern = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]",
            "pattern = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -2.0]]",
        );
        assert_eq!(key_of(&square), "swarm.failover.rule");
        assert!(Config::from_toml_str(&square.replace("\"respread\"", "\"keep\"")).is_ok());
    }

    /// Runs outside the failover's theory are refused, naming `swarm.failover` and the fix.
    #[test]
    fn failover_is_refused_where_teammates_cannot_be_predicted() {
        let refused = |text: &str, says: &str| {
            let e = Config::from_toml_str(text).unwrap_err().to_string();
            assert!(e.contains("swarm.failover") && e.contains(says), "{e}");
        };
        refused(
            &BASE.replace("gain = 1.0\n", "gain = 1.0\nmodel = \"unicycle\"\n"),
            "single integrators",
        );
        refused(
            &(BASE.replace("law = \"fixed\"\ngain = 1.0", "law = \"encircle\"")
                + "[law]\nradius = 1.0\nk_radius = 1.0\nk_phase = 0.4\n"),
            "`encircle`",
        );
        refused(
            &BASE.replace(
                "[swarm.failover]",
                "[swarm.steer]\nagent = 0\ns_star = 1.5\ngain = 0.8\n[swarm.failover]",
            ),
            "[swarm.steer]",
        );
        refused(
            &BASE.replace("[swarm.failover]", "[swarm.rule]\ntarget_speed_below = 0.1\nlaw = \"rotating-sampled\"\ndalpha = 0.5\n[swarm.failover]"),
            "[swarm.rule]",
        );
        refused(
            &(BASE.to_string() + "[sensing]\nscales = [1.0, 2.0, 1.0, 1.0]\n"),
            "swarm.normalise",
        );
        refused(
            &BASE
                .replace(
                    "[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]",
                    "[[1.0, 0.0], [-1.0, 0.0]]",
                )
                .replace(
                    "[[1.1, 0.2], [0.1, 1.3], [-0.9, 0.1], [0.2, -1.2]]",
                    "[[1.1, 0.2], [-0.9, 0.1]]",
                ),
            "at least 3 agents",
        );
        // Equal scales, or unequal ones with an agreed pair, are fine; so is a schedule.
        assert!(Config::from_toml_str(
            &(BASE.to_string() + "[sensing]\nscales = [2.0, 2.0, 2.0, 2.0]\n")
        )
        .is_ok());
        let normalised = BASE.replace("initial =", "normalise = [0, 2]\ninitial =")
            + "[sensing]\nscales = \"unknown\"\n";
        assert!(Config::from_toml_str(&normalised).is_ok());
        let switched = BASE.replace(
            "[swarm.failover]",
            "[[swarm.switch]]\nt = 0.5\nlaw = \"rotating-sampled\"\ndalpha = 0.5\n[swarm.failover]",
        );
        assert!(Config::from_toml_str(&switched).is_ok());
    }
}
