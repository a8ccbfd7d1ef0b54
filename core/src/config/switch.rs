//! `[[swarm.switch]]`: the laws the team switches to at given times (Remark 5;
//! [`crate::schedule`]).
//!
//! ```toml
//! [[swarm.switch]]
//! t = 3.0                    # s; must increase from one switch to the next, within the run
//! law = "rotating-sampled"   # one of the paper's laws
//! dalpha = 0.5               # rad, for the rotating laws
//!
//! [swarm.rule]               # or: switch on each agent's own measurements
//! target_speed_below = 0.2   # the agent's own length units per s, > 0
//! law = "rotating-sampled"   # the law while the target is slower
//! dalpha = 0.5
//! ```

use serde::Deserialize;

use super::{invalid, ConfigError};
use crate::control::{ControlError, Controller};
use crate::law::{LawSpec, Precondition};
use crate::schedule::{Rule, Schedule, Switch};
use crate::sensing::ScaleSpec;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSwitch {
    t: f64,
    law: String,
    #[serde(default)]
    dalpha: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRule {
    target_speed_below: f64,
    law: String,
    #[serde(default)]
    dalpha: Option<f64>,
}

/// The paper's law named `name` with `dalpha`, the gain of `base`; errors name `prefix.law`
/// and `prefix.dalpha`.
fn paper_law(
    prefix: &str,
    name: &str,
    dalpha: Option<f64>,
    base: &Controller,
    dt_secs: f64,
) -> Result<Controller, ConfigError> {
    let variant = Schedule::variant(name).ok_or_else(|| {
        invalid(
            &format!("{prefix}.law"),
            format!("unknown law `{name}`: use `fixed`, `rotating` or `rotating-sampled`"),
        )
    })?;
    Controller::new(variant, base.gain_per_sec(), dalpha.unwrap_or(0.0), dt_secs).map_err(|e| {
        match e {
            ControlError::Dalpha(_) => invalid(&format!("{prefix}.dalpha"), e.to_string()),
            other => invalid("swarm.gain", other.to_string()),
        }
    })
}

/// The run's law, for a switch or a rule keyed `key`: one of the paper's, unsteered.
fn base_law(key: &str, law: &LawSpec, steering: bool) -> Result<Controller, ConfigError> {
    let Some(base) = law.controller() else {
        return Err(invalid(
            key,
            format!(
                "switches between Aranda et al.'s laws, not from `{}`",
                law.name()
            ),
        ));
    };
    if steering {
        return Err(invalid(
            key,
            "cannot be combined with `[swarm.steer]` (the monitor predicts either, not both)",
        ));
    }
    Ok(base)
}

/// Validate `[swarm.rule]`; it cannot be combined with a schedule.
pub(super) fn validate_rule(
    raw: RawRule,
    law: &LawSpec,
    steering: bool,
    scheduled: bool,
    dt_secs: f64,
) -> Result<Rule, ConfigError> {
    let base = base_law("swarm.rule", law, steering)?;
    if scheduled {
        return Err(invalid(
            "swarm.rule",
            "cannot be combined with `[[swarm.switch]]`: switch by time or by the rule",
        ));
    }
    let speed = raw.target_speed_below;
    if !(speed.is_finite() && speed > 0.0) {
        return Err(invalid(
            "swarm.rule.target_speed_below",
            format!("must be a finite number > 0 (length units per s), got {speed}"),
        ));
    }
    let below = paper_law("swarm.rule", &raw.law, raw.dalpha, &base, dt_secs)?;
    Ok(Rule { base, below, speed })
}

/// `[swarm.rule]`'s condition: every agent measures the target's speed in the same units
/// (metric or equal scales, or all normalising to one pair), or one threshold means
/// different speeds to different agents and they need not switch together.
pub(super) fn rule_precondition(scales: &ScaleSpec, normalise: Option<[usize; 2]>) -> Precondition {
    let (holds, reason) = match (normalise, scales) {
        (Some([i, j]), _) => (true, format!("every agent measures in units of the pair ({i}, {j})")),
        (None, ScaleSpec::Unit) => (true, "metric sensing: one threshold for all".to_string()),
        (None, ScaleSpec::Given(v)) if v.iter().all(|r| *r == v[0]) => {
            (true, format!("every agent's scale is {}", v[0]))
        }
        (None, _) => (
            false,
            "unequal measurement scales without `swarm.normalise`: `swarm.rule.target_speed_below` is in each agent's own units, so the agents compare different speeds and need not switch together".to_string(),
        ),
    };
    Precondition {
        name: "rule-one-unit",
        holds,
        reason,
    }
}

/// Validate the switches of a run under `law`, `steps` ticks of `dt_secs`; none gives no
/// schedule.
pub(super) fn validate_switches(
    raw: Vec<RawSwitch>,
    law: &LawSpec,
    steering: bool,
    dt_secs: f64,
    steps: u64,
) -> Result<Option<Schedule>, ConfigError> {
    if raw.is_empty() {
        return Ok(None);
    }
    let base = base_law("swarm.switch", law, steering)?;
    let mut switches: Vec<Switch> = Vec::with_capacity(raw.len());
    for (i, s) in raw.into_iter().enumerate() {
        let key = |k: &str| format!("swarm.switch[{i}].{k}");
        let run_secs = steps as f64 * dt_secs;
        let tick = (s.t / dt_secs).round();
        if !(s.t.is_finite() && tick >= 1.0 && tick <= steps as f64) {
            return Err(invalid(
                &key("t"),
                format!(
                    "{} s is outside the run: use a time in (0, {run_secs}] s",
                    s.t
                ),
            ));
        }
        let tick = tick as u64;
        if let Some(prev) = switches.last().filter(|p| p.tick >= tick) {
            return Err(invalid(
                &key("t"),
                format!(
                    "{} s (tick {tick}) must come after the previous switch (tick {}): times must increase",
                    s.t, prev.tick
                ),
            ));
        }
        let controller = paper_law(
            &format!("swarm.switch[{i}]"),
            &s.law,
            s.dalpha,
            &base,
            dt_secs,
        )?;
        switches.push(Switch { tick, controller });
    }
    Ok(Some(Schedule::new(base, switches)))
}

#[cfg(test)]
mod tests {
    use crate::config::tests::key_of;
    use crate::config::Config;
    use crate::control::Variant;

    const BASE: &str = r#"
name = "switch"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[[swarm.switch]]
t = 2.0
law = "rotating-sampled"
dalpha = 0.5
[[swarm.switch]]
t = 6.0
law = "fixed"
[target]
motion = "static"
start = [0.5, 0.3]
"#;

    #[test]
    fn a_schedule_parses_into_ticks() {
        let c = Config::from_toml_str(BASE).unwrap();
        let s = c.schedule.unwrap();
        let at = |k| s.controller_at(k).variant();
        assert_eq!(
            [at(199), at(200), at(599), at(600)],
            [
                Variant::Fixed,
                Variant::RotatingSampled,
                Variant::RotatingSampled,
                Variant::Fixed
            ]
        );
        assert!(Config::from_toml_str(&BASE.replace("t = 2.0", "")).is_err());
    }

    #[test]
    fn bad_schedules_name_the_key() {
        for (from, to, key) in [
            ("t = 6.0", "t = 2.0", "swarm.switch[1].t"),
            ("t = 6.0", "t = 1.0", "swarm.switch[1].t"),
            ("t = 2.0", "t = 0.0", "swarm.switch[0].t"),
            ("t = 6.0", "t = 10.5", "swarm.switch[1].t"),
            ("t = 2.0", "t = nan", "swarm.switch[0].t"),
            (
                "law = \"rotating-sampled\"",
                "law = \"spinning\"",
                "swarm.switch[0].law",
            ),
            ("dalpha = 0.5", "dalpha = 2.0", "swarm.switch[0].dalpha"),
            ("dalpha = 0.5", "", "swarm.switch[0].dalpha"),
        ] {
            assert_eq!(key_of(&BASE.replacen(from, to, 1)), key, "{to}");
        }
        let steered = format!("{BASE}[swarm.steer]\nagent = 0\ns_star = 1.0\ngain = 1.0\n");
        assert_eq!(key_of(&steered), "swarm.switch");
    }

    #[test]
    fn a_rule_parses_and_bad_rules_name_the_key() {
        let start = BASE.find("[[swarm.switch]]").unwrap();
        let end = BASE.find("[target]").unwrap();
        let rule =
            "[swarm.rule]\ntarget_speed_below = 0.2\nlaw = \"rotating-sampled\"\ndalpha = 0.5\n";
        let text = format!("{}{rule}{}", &BASE[..start], &BASE[end..]);
        let r = Config::from_toml_str(&text).unwrap().rule.unwrap();
        assert_eq!(r.speed, 0.2);
        assert_eq!(r.below.variant(), Variant::RotatingSampled);
        for (from, to, key) in [
            (
                "below = 0.2",
                "below = 0.0",
                "swarm.rule.target_speed_below",
            ),
            (
                "below = 0.2",
                "below = inf",
                "swarm.rule.target_speed_below",
            ),
            ("\"rotating-sampled\"", "\"spin\"", "swarm.rule.law"),
            ("dalpha = 0.5", "dalpha = 1.6", "swarm.rule.dalpha"),
        ] {
            assert_eq!(key_of(&text.replacen(from, to, 1)), key, "{to}");
        }
        let both = format!("{}{rule}{}", &BASE[..end], &BASE[end..]);
        assert_eq!(key_of(&both), "swarm.rule");
        let unequal = format!("{text}[sensing]\nscales = [1.0, 2.0, 1.0]\n");
        let c = Config::from_toml_str(&unequal).unwrap();
        let p = c.law_preconditions();
        assert!(
            p.iter().any(|p| p.name == "rule-one-unit" && !p.holds),
            "{p:?}"
        );
        let c = Config::from_toml_str(&text).unwrap();
        assert!(c.law_preconditions().iter().all(|p| p.holds));
    }
}
