//! `[clock]`: lockstep or realtime, the step, how many, and how long the world waits.

use std::time::Duration;

use serde::Deserialize;

use super::{invalid, ClockMode, ConfigError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawClock {
    #[serde(default = "lockstep")]
    mode: ClockMode,
    #[serde(default = "default_dt")]
    pub(super) dt: f64,
    #[serde(default = "default_steps")]
    steps: u64,
    #[serde(default = "default_command_timeout_ms")]
    command_timeout_ms: u64,
    #[serde(default)]
    agent_timeout_ms: Option<u64>,
    #[serde(default = "default_startup_timeout_s")]
    startup_timeout_s: f64,
    #[serde(default = "yes")]
    wait_for_monitor: bool,
}

fn lockstep() -> ClockMode {
    ClockMode::Lockstep
}
fn default_dt() -> f64 {
    0.01
}
fn default_steps() -> u64 {
    1000
}
fn default_command_timeout_ms() -> u64 {
    2000
}
fn default_startup_timeout_s() -> f64 {
    30.0
}
fn yes() -> bool {
    true
}

impl Default for RawClock {
    fn default() -> Self {
        Self {
            mode: lockstep(),
            dt: default_dt(),
            steps: default_steps(),
            command_timeout_ms: default_command_timeout_ms(),
            agent_timeout_ms: None,
            startup_timeout_s: default_startup_timeout_s(),
            wait_for_monitor: true,
        }
    }
}

/// Clock settings, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Lockstep or realtime.
    pub mode: ClockMode,
    /// Tick, s.
    pub dt_secs: f64,
    /// Integration steps; the run has `steps + 1` ticks.
    pub steps: u64,
    /// Lockstep: how long the world waits for a live agent's command before counting it missed.
    pub command_timeout: Duration,
    /// Realtime: an agent silent for longer than this is stopped (velocity 0).
    pub agent_timeout: Duration,
    /// How long the world waits at start for every agent (and the monitor).
    pub startup_timeout: Duration,
    /// Whether the world waits for a monitor before tick 0.
    pub wait_for_monitor: bool,
}

/// `[clock]`: steps, timeouts, and the agents' timeout defaulting to 20 ticks (100 ms at
/// least).
pub(super) fn validate_clock(c: RawClock) -> Result<Clock, ConfigError> {
    if c.steps == 0 {
        return Err(invalid("clock.steps", "must be at least 1"));
    }
    if !(c.startup_timeout_s.is_finite() && c.startup_timeout_s > 0.0) {
        return Err(invalid("clock.startup_timeout_s", "must be > 0"));
    }
    if c.command_timeout_ms == 0 {
        return Err(invalid("clock.command_timeout_ms", "must be at least 1"));
    }
    let dt_ms = (c.dt * 1000.0).ceil() as u64;
    Ok(Clock {
        mode: c.mode,
        dt_secs: c.dt,
        steps: c.steps,
        command_timeout: Duration::from_millis(c.command_timeout_ms),
        agent_timeout: Duration::from_millis(c.agent_timeout_ms.unwrap_or((20 * dt_ms).max(100))),
        startup_timeout: Duration::from_secs_f64(c.startup_timeout_s),
        wait_for_monitor: c.wait_for_monitor,
    })
}
