//! `[monitor]`: the monitor's tolerance overrides, what it records, and what the launcher
//! does when it dies.

use serde::{Deserialize, Serialize};

use super::{invalid, ConfigError, Safety};

/// Optional tolerance overrides for the monitor's checks, `[monitor]`. Unset values are
/// derived from the mode and the noise (see the monitor's documentation).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonitorSettings {
    /// Relative tolerance on `s_o` against its prediction.
    pub scale_tolerance: Option<f64>,
    /// Tolerance on `alpha_o` against its prediction, rad.
    pub angle_tolerance: Option<f64>,
    /// Tolerance on the centroid-tracking residual, length units.
    pub centroid_tolerance: Option<f64>,
    /// Required ratio `gamma_minus(end) / gamma_minus(0)` for the formation to count as
    /// converged (the rotating laws; `fixed` is checked against its exact law).
    pub formation_ratio: Option<f64>,
    /// Relative formation error under which the formation counts as re-converged after a
    /// declared fault (default 0.01, or 3 times the noise floor).
    pub converged_error: Option<f64>,
    /// `encircle`: how close to `law.radius` every agent's final distance to the target
    /// must be, as a fraction of it (default 0.01).
    pub radius_tolerance: Option<f64>,
    /// `encircle`: how close to `2 pi / N` the final gaps between neighbours must be, rad
    /// (default 0.01).
    pub gap_tolerance: Option<f64>,
    /// `encircle`: how close to `law.omega` the ring's final angular speed must be, as a
    /// fraction of `max(|omega|, 0.1 rad/s)` (default 0.01).
    pub angular_speed_tolerance: Option<f64>,
    /// What goes into recording.mcap.
    #[serde(default)]
    pub record: Record,
    /// What the launcher does when the monitor dies without a verdict (a signal, or an exit
    /// code that is not one).
    #[serde(default)]
    pub restart: RestartPolicy,
    /// How many times the launcher starts a new monitor in one run (default 3).
    pub max_restarts: Option<u32>,
    /// How many of its last states the world keeps for a monitor that takes over from one
    /// that died (default: [`DEFAULT_RECOVERY_SECS`] of the run's ticks; 0 keeps none).
    pub recovery_ticks: Option<u64>,
}

impl MonitorSettings {
    /// `max_restarts`, its default filled in; none with `restart = "never"`.
    pub fn restarts_allowed(&self) -> u32 {
        match self.restart {
            RestartPolicy::Never => 0,
            RestartPolicy::OnFailure => self.max_restarts.unwrap_or(DEFAULT_MAX_RESTARTS),
        }
    }

    /// `recovery_ticks`, its default filled in for ticks of `dt_secs`: the length of the
    /// world's ring of recent states.
    pub fn recovery_ticks(&self, dt_secs: f64) -> usize {
        let ticks = self
            .recovery_ticks
            .unwrap_or_else(|| (DEFAULT_RECOVERY_SECS / dt_secs).ceil() as u64);
        ticks.min(MAX_RECOVERY_TICKS) as usize
    }
}

/// The run time the world's ring of recent states covers when `[monitor] recovery_ticks` is
/// not given, s: longer than a monitor's restart takes (its successor must join before the
/// oldest missed tick leaves the ring).
pub const DEFAULT_RECOVERY_SECS: f64 = 10.0;

/// The largest `[monitor] recovery_ticks`: the world holds every state of the ring in memory
/// (a few hundred bytes to a few kB each, by the team's size).
pub const MAX_RECOVERY_TICKS: u64 = 100_000;

/// `[monitor] max_restarts` when not given.
pub const DEFAULT_MAX_RESTARTS: u32 = 3;

/// The largest `[monitor] max_restarts`: a monitor that keeps dying is a bug to look at, not
/// to restart forever.
const MAX_RESTARTS_LIMIT: u32 = 100;

/// `[monitor] restart`: whether the launcher replaces a monitor that died without a verdict.
/// The new one joins the run where it is (report.md says at which tick); the world and the
/// agents never wait for the monitor, so the run itself goes on either way.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Start a new monitor, at most `max_restarts` times per run.
    #[default]
    OnFailure,
    /// Never: the run ends with exit 3, "the monitor could not finish".
    Never,
}

/// What the monitor records into `recording.mcap`, `[monitor] record`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Record {
    /// Every topic: truth, telemetry, status, liveliness, and every observation and command.
    #[default]
    All,
    /// Everything but observations and commands (about half the monitor's CPU with 8 agents).
    Truth,
    /// No recording.
    None,
}

impl Record {
    /// Its name in a config (`all`, `truth`, `none`).
    pub fn name(self) -> &'static str {
        match self {
            Record::All => "all",
            Record::Truth => "truth",
            Record::None => "none",
        }
    }
}

impl std::str::FromStr for Record {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "all" => Ok(Record::All),
            "truth" => Ok(Record::Truth),
            "none" => Ok(Record::None),
            other => Err(format!(
                "unknown record level `{other}`, expected `all`, `truth` or `none`"
            )),
        }
    }
}

/// `[safety]` radii and the `[monitor]` tolerances given.
pub(super) fn validate_radii_and_tolerances(
    safety: &Safety,
    m: &MonitorSettings,
) -> Result<(), ConfigError> {
    for (key, r) in [
        ("safety.agent_radius", safety.agent_radius),
        ("safety.target_radius", safety.target_radius),
    ] {
        if !(r.is_finite() && r >= 0.0) {
            return Err(invalid(key, format!("must be >= 0, got {r}")));
        }
    }
    for (key, v) in [
        ("monitor.scale_tolerance", m.scale_tolerance),
        ("monitor.angle_tolerance", m.angle_tolerance),
        ("monitor.centroid_tolerance", m.centroid_tolerance),
        ("monitor.formation_ratio", m.formation_ratio),
        ("monitor.converged_error", m.converged_error),
        ("monitor.radius_tolerance", m.radius_tolerance),
        ("monitor.gap_tolerance", m.gap_tolerance),
        ("monitor.angular_speed_tolerance", m.angular_speed_tolerance),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, format!("must be > 0, got {v}")));
            }
        }
    }
    if let Some(n) = m.max_restarts {
        if m.restart == RestartPolicy::Never {
            return Err(invalid(
                "monitor.max_restarts",
                "is set but `monitor.restart` is \"never\": remove one of the two",
            ));
        }
        if n > MAX_RESTARTS_LIMIT {
            return Err(invalid(
                "monitor.max_restarts",
                format!("must be at most {MAX_RESTARTS_LIMIT}, got {n}"),
            ));
        }
    }
    if let Some(n) = m.recovery_ticks {
        if n > MAX_RECOVERY_TICKS {
            return Err(invalid(
                "monitor.recovery_ticks",
                format!(
                    "must be at most {MAX_RECOVERY_TICKS} (the world keeps them in memory), got {n}"
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{RestartPolicy, DEFAULT_MAX_RESTARTS};
    use crate::config::fixture::three_agents;
    use crate::config::tests::key_of;
    use crate::config::Config;

    fn with_monitor(table: &str) -> String {
        format!("{}[monitor]\n{table}\n", three_agents("restart", 40))
    }

    #[test]
    fn a_monitor_is_restarted_on_failure_three_times_unless_told_otherwise() {
        let c = Config::from_toml_str(&three_agents("restart", 40)).unwrap();
        assert_eq!(c.monitor.restart, RestartPolicy::OnFailure);
        assert_eq!(c.monitor.restarts_allowed(), DEFAULT_MAX_RESTARTS);
        let c = Config::from_toml_str(&with_monitor("max_restarts = 7")).unwrap();
        assert_eq!(c.monitor.restarts_allowed(), 7);
        let c = Config::from_toml_str(&with_monitor("restart = \"never\"")).unwrap();
        assert_eq!(c.monitor.restarts_allowed(), 0);
    }

    #[test]
    fn bad_restart_settings_name_their_key() {
        for (table, key) in [
            (
                "restart = \"never\"\nmax_restarts = 2",
                "monitor.max_restarts",
            ),
            ("max_restarts = 101", "monitor.max_restarts"),
            ("recovery_ticks = 100001", "monitor.recovery_ticks"),
        ] {
            assert_eq!(key_of(&with_monitor(table)), key, "{table}");
        }
        let e = Config::from_toml_str(&with_monitor("restart = \"always\"")).unwrap_err();
        assert!(e.to_string().contains("on-failure"), "{e}");
        let e = Config::from_toml_str(&with_monitor("max_restarts = -1")).unwrap_err();
        assert!(e.to_string().contains("max_restarts"), "{e}");
        let e = Config::from_toml_str(&with_monitor("recovery_ticks = -1")).unwrap_err();
        assert!(e.to_string().contains("recovery_ticks"), "{e}");
    }

    #[test]
    fn the_ring_of_recent_states_covers_ten_seconds_unless_told_otherwise() {
        let c = Config::from_toml_str(&three_agents("ring", 40)).unwrap();
        let ticks = (10.0 / c.clock.dt_secs).ceil() as usize;
        assert_eq!(c.monitor.recovery_ticks(c.clock.dt_secs), ticks);
        let c = Config::from_toml_str(&with_monitor("recovery_ticks = 0")).unwrap();
        assert_eq!(c.monitor.recovery_ticks(c.clock.dt_secs), 0);
        let c = Config::from_toml_str(&with_monitor("recovery_ticks = 250")).unwrap();
        assert_eq!(c.monitor.recovery_ticks(0.001), 250);
    }
}
