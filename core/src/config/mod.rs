//! The run's configuration: TOML with unknown keys rejected, parsed into raw serde structs,
//! then validated into a [`Config`] whose errors name the offending key.
//!
//! ```toml
//! name = "example"
//! [swarm]
//! law = "fixed"            # a name in crate::law::REGISTRY
//! gain = 1.0               # K_c, 1/s
//! dalpha = 0.0             # rad, for the rotating laws
//! pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
//! initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
//! [target]
//! motion = "static"
//! start = [0.5, 0.3]
//! ```
//! Every other key has a default; docs/configuration.md is the configuration reference.

use serde::{Deserialize, Serialize};

mod clock;
mod compare;
mod failover;
pub mod fixture;
mod model;
mod monitor;
mod network;
mod sensing;
mod steer;
mod switch;
mod transport;
mod world;

pub use clock::Clock;
use clock::{validate_clock, RawClock};
pub use compare::CompareSettings;
use compare::{validate_compare, RawCompare};
use failover::{validate_failover, RawFailover};
pub use model::Model;
use model::{validate_model, ModelName, RawUnicycle};
use monitor::validate_radii_and_tolerances;
pub use monitor::{MonitorSettings, Record, RestartPolicy};
pub use network::{Hosts, Network};
pub use sensing::Sensing;
use sensing::{refuse_with_a_partial_view, validate_sensing, RawSensing};
use steer::{validate_steer, RawSteer};
use switch::{validate_rule, validate_switches, RawRule, RawSwitch};
pub use transport::Transport;
use world::{validate_world, RawWorld};
pub use world::{Backend, PoseType, Ros2};

use crate::faults::{Fault, RawFault, RunShape};
use crate::law::{Conditions, LawSpec, Precondition};
use crate::pattern::Pattern;
use crate::target::TargetMotion;
use crate::Vec2;

/// A configuration that cannot be used, with the key to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// Not valid TOML, an unknown key, or a value of the wrong type. The message from the
    /// TOML parser names the line, the column and the key.
    #[error("{0}")]
    Parse(String),
    /// Parsed, but a value is out of range or inconsistent with another.
    #[error("`{key}`: {message}")]
    Invalid {
        /// Dotted key, e.g. `swarm.initial`.
        key: String,
        /// What is wrong and how to fix it.
        message: String,
    },
}

/// A TOML error as the user should read it. A missing required table or key has no place
/// in the file to point at (the parser points at the start of the enclosing table, often a
/// comment on line 1): name the key and what to add instead.
fn parse_error(e: toml::de::Error) -> ConfigError {
    let message = e.message();
    if let Some(rest) = message.strip_prefix("missing field `") {
        if let Some(field) = rest.split('`').next() {
            let table = match field {
                "swarm" | "target" => format!("a `[{field}]` table"),
                _ => format!("`{field}`"),
            };
            return ConfigError::Invalid {
                key: field.to_string(),
                message: format!(
                    "is required: add {table} (docs/configuration.md lists every key)"
                ),
            };
        }
    }
    ConfigError::Parse(e.to_string())
}

fn invalid(key: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: key.to_string(),
        message: message.into(),
    }
}

pub use crate::clock::ClockMode;

impl From<crate::faults::FaultError> for ConfigError {
    fn from(e: crate::faults::FaultError) -> Self {
        ConfigError::Invalid {
            key: e.key,
            message: e.message,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    name: String,
    swarm: RawSwarm,
    target: TargetMotion,
    #[serde(default)]
    sensing: RawSensing,
    #[serde(default)]
    clock: RawClock,
    #[serde(default)]
    safety: Safety,
    #[serde(default)]
    monitor: MonitorSettings,
    #[serde(default)]
    transport: Transport,
    #[serde(default)]
    network: Network,
    #[serde(default)]
    world: RawWorld,
    #[serde(default)]
    faults: Vec<RawFault>,
    #[serde(default)]
    law: toml::Table,
    #[serde(default)]
    unicycle: Option<RawUnicycle>,
    #[serde(default)]
    compare: RawCompare,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSwarm {
    law: String,
    #[serde(default)]
    gain: Option<f64>,
    #[serde(default)]
    dalpha: Option<f64>,
    pattern: Vec<[f64; 2]>,
    initial: Vec<[f64; 2]>,
    #[serde(default)]
    normalise: Option<[usize; 2]>,
    #[serde(default)]
    model: ModelName,
    #[serde(default)]
    steer: Option<RawSteer>,
    #[serde(default)]
    switch: Vec<RawSwitch>,
    #[serde(default)]
    rule: Option<RawRule>,
    #[serde(default)]
    failover: Option<RawFailover>,
}

/// Physical sizes for the collision checks (Theorem 5.5), `[safety]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    /// Agent disk radius `r`.
    #[serde(default = "default_radius")]
    pub agent_radius: f64,
    /// Target disk radius `r_t`.
    #[serde(default = "default_radius")]
    pub target_radius: f64,
}

fn default_radius() -> f64 {
    0.05
}

impl Default for Safety {
    fn default() -> Self {
        Self {
            agent_radius: default_radius(),
            target_radius: default_radius(),
        }
    }
}

/// A validated run configuration.
#[derive(Debug, Clone)]
pub struct Config {
    /// Run name (also the default swarm name).
    pub name: String,
    /// The law every agent runs, with its parameters (`swarm.law`, `swarm.gain`,
    /// `swarm.dalpha`, `[law]`).
    pub law: LawSpec,
    /// The prescribed pattern, as given.
    pub pattern_points: Vec<Vec2>,
    /// The prescribed pattern, centred.
    pub pattern: Pattern,
    /// World-frame start positions (of the axle centres, for unicycles).
    pub initial: Vec<Vec2>,
    /// What the agents are (`swarm.model`, `[unicycle]`).
    pub model: Model,
    /// The agreed pair every agent rescales to unit length (section 6.1), if any.
    pub normalise: Option<[usize; 2]>,
    /// The target's motion.
    pub target: TargetMotion,
    /// Sensing model.
    pub sensing: Sensing,
    /// Clock.
    pub clock: Clock,
    /// Radii.
    pub safety: Safety,
    /// Monitor tolerance overrides.
    pub monitor: MonitorSettings,
    /// What every process's Zenoh session must agree on (`[transport]`).
    pub transport: Transport,
    /// Where `enclose run` places the processes (`[network]`).
    pub network: Network,
    /// What the world is: simulated, or real robots over ROS 2 (`[world]`).
    pub backend: Backend,
    /// Declared faults, in config order.
    pub faults: Vec<Fault>,
    /// The agent that steers the team's scale, if any (`[swarm.steer]`, Remark 5).
    pub steer: Option<crate::steer::Steer>,
    /// The laws the team switches to and when, if any (`[[swarm.switch]]`, Remark 5).
    pub schedule: Option<crate::schedule::Schedule>,
    /// The law the agents switch to on their own measurements, if any (`[swarm.rule]`).
    pub rule: Option<crate::schedule::Rule>,
    /// How `enclose compare` runs this config against its baseline (`[compare]`).
    pub compare: CompareSettings,
    /// Failover without communication, if on (`[swarm.failover]`).
    pub failover: Option<crate::failover::settings::Settings>,
}

/// Whether `name` may be used as a run or swarm name (it goes into key expressions and
/// folder names): ASCII letters, digits, `-` and `_`.
pub fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// The default folder of a run, `runs/<name>-<YYYYMMDD-HHMMSS>` (UTC).
pub fn default_run_dir(name: &str, now: std::time::SystemTime) -> std::path::PathBuf {
    let stamp = humantime::format_rfc3339_seconds(now).to_string();
    let stamp = stamp
        .trim_end_matches('Z')
        .replace(['-', ':'], "")
        .replace('T', "-");
    std::path::Path::new("runs").join(format!("{name}-{stamp}"))
}

impl Config {
    /// Parse and validate a TOML document.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let raw: RawConfig = toml::from_str(text).map_err(parse_error)?;
        let config = Self::validate(raw)?;
        let failover_steps = config.failover.map(|_| config.clock.steps);
        config
            .transport
            .check_sizes(text, config.n_agents(), failover_steps)?;
        Ok(config)
    }

    /// Number of agents.
    pub fn n_agents(&self) -> usize {
        self.initial.len()
    }

    /// What every message of this run is validated against: its agents and its last tick.
    pub fn limits(&self) -> crate::wire::Limits {
        crate::wire::Limits {
            n_agents: self.n_agents(),
            steps: self.clock.steps,
        }
    }

    /// What the law's theory assumes of the run, judged for this config.
    pub fn law_preconditions(&self) -> Vec<Precondition> {
        let mut p = self.law.preconditions(&Conditions {
            frames: &self.sensing.frames,
            scales: &self.sensing.scales,
            normalise: self.normalise,
            noise_std: self.sensing.noise_std,
            mode: self.clock.mode,
        });
        if let Some(partial) = sensing::partial_view_precondition(&self.sensing.visibility) {
            p.push(partial);
        }
        if self.rule.is_some() {
            p.push(switch::rule_precondition(
                &self.sensing.scales,
                self.normalise,
            ));
        }
        p
    }

    fn validate(raw: RawConfig) -> Result<Self, ConfigError> {
        if !valid_name(&raw.name) {
            let why = "must be 1-64 ASCII letters, digits, `-` or `_`";
            return Err(invalid("name", format!("`{}` {why}", raw.name)));
        }
        let s = raw.swarm;
        let (pattern_points, pattern, law) = validate_law(&s, raw.clock.dt, raw.law)?;
        let n = pattern.n_agents();
        let initial = validate_initial(&s.initial, n, s.normalise)?;
        raw.target
            .validate()
            .map_err(|e| invalid(&format!("target.{}", e.key), e.message))?;

        let sensing = validate_sensing(raw.sensing, n)?;
        let clock = validate_clock(raw.clock)?;
        let target_speed = || {
            raw.target
                .path(clock.dt_secs, sensing.seed)
                .max_speed(clock.steps)
        };
        let model = validate_model(s.model, raw.unicycle, n, target_speed)?;
        let backend = validate_world(raw.world, n, clock.mode)?;
        let (steer, schedule, rule) = validate_remark5(
            (s.steer, s.switch, s.rule),
            &law,
            &sensing.scales,
            &clock,
            n,
        )?;
        let safety = raw.safety;
        let m = raw.monitor;
        validate_radii_and_tolerances(&safety, &m)?;
        let shape = RunShape {
            n_agents: n,
            dt_secs: clock.dt_secs,
            steps: clock.steps,
            mode: clock.mode,
        };
        let faults = validate_faults(raw.faults, &shape, &law)?;
        raw.network.check_faults(&faults)?;
        let compare = validate_compare(
            raw.compare,
            &law,
            clock.dt_secs,
            clock.steps as f64 * clock.dt_secs,
        )?;
        let mut config = Config {
            name: raw.name,
            law,
            pattern_points,
            pattern,
            initial,
            model,
            normalise: s.normalise,
            target: raw.target,
            sensing,
            clock,
            safety,
            monitor: m,
            transport: raw.transport,
            network: raw.network,
            backend,
            faults,
            steer,
            schedule,
            rule,
            compare,
            failover: None,
        };
        config.failover = s
            .failover
            .map(|f| validate_failover(f, &config))
            .transpose()?;
        refuse_with_a_partial_view(&config)?;
        Ok(config)
    }
}

/// What Remark 5's keys give: the steering agent, the schedule, the rule.
type Remark5 = (
    Option<crate::steer::Steer>,
    Option<crate::schedule::Schedule>,
    Option<crate::schedule::Rule>,
);

/// Remark 5's three ways to move the team, `[swarm.steer]`, `[[swarm.switch]]` and
/// `[swarm.rule]`, each against the law and the ones before it.
fn validate_remark5(
    (steer, switch, rule): (Option<RawSteer>, Vec<RawSwitch>, Option<RawRule>),
    law: &LawSpec,
    scales: &crate::sensing::ScaleSpec,
    clock: &Clock,
    n: usize,
) -> Result<Remark5, ConfigError> {
    let steer = steer
        .map(|st| validate_steer(st, n, law, scales, clock.dt_secs))
        .transpose()?;
    let schedule = validate_switches(switch, law, steer.is_some(), clock.dt_secs, clock.steps)?;
    let rule = rule
        .map(|r| validate_rule(r, law, steer.is_some(), schedule.is_some(), clock.dt_secs))
        .transpose()?;
    Ok((steer, schedule, rule))
}

/// `[[faults]]`, each on its own, then together, then the laws of `wrong-law` faults.
/// `swarm.pattern`, then `clock.dt` (a law is built for a tick), then the law
/// (`swarm.law`, `swarm.gain`, `swarm.dalpha`, `[law]`): the pattern as given, centred, and
/// the law.
fn validate_law(
    s: &RawSwarm,
    dt: f64,
    table: toml::Table,
) -> Result<(Vec<Vec2>, Pattern, LawSpec), ConfigError> {
    let pattern_points: Vec<Vec2> = s.pattern.iter().map(|p| Vec2::new(p[0], p[1])).collect();
    let pattern =
        Pattern::new(&pattern_points).map_err(|e| invalid("swarm.pattern", e.to_string()))?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(invalid(
            "clock.dt",
            format!("must be a finite number > 0 (s), got {dt}"),
        ));
    }
    let law = LawSpec::new(&s.law, &pattern, dt, s.gain, s.dalpha, table)
        .map_err(|e| invalid(&e.key, e.message))?;
    Ok((pattern_points, pattern, law))
}

fn validate_faults(
    raw: Vec<RawFault>,
    shape: &RunShape,
    law: &LawSpec,
) -> Result<Vec<Fault>, ConfigError> {
    let faults = raw
        .into_iter()
        .enumerate()
        .map(|(i, f)| f.validate(i, shape))
        .collect::<Result<Vec<_>, _>>()?;
    crate::faults::validate_all(&faults)?;
    crate::faults::validate_wrong_laws(&faults, law)?;
    Ok(faults)
}

/// `swarm.initial`, one finite position per agent, and `swarm.normalise`, two different ids.
fn validate_initial(
    raw: &[[f64; 2]],
    n: usize,
    normalise: Option<[usize; 2]>,
) -> Result<Vec<Vec2>, ConfigError> {
    if raw.len() != n {
        return Err(invalid(
            "swarm.initial",
            format!(
                "has {} entries but swarm.pattern has {n}: give one start position per agent",
                raw.len()
            ),
        ));
    }
    let initial: Vec<Vec2> = raw.iter().map(|p| Vec2::new(p[0], p[1])).collect();
    if initial
        .iter()
        .any(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        return Err(invalid("swarm.initial", "must be finite numbers"));
    }
    if let Some([i, j]) = normalise {
        if i >= n || j >= n || i == j {
            return Err(invalid(
                "swarm.normalise",
                format!("[{i}, {j}] must be two different agent ids below {n}"),
            ));
        }
    }
    Ok(initial)
}

#[cfg(test)]
mod tests;
