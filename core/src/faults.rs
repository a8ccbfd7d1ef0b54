//! Declared faults, `[[faults]]`: what goes wrong, to whom, and when.
//!
//! ```toml
//! [[faults]]
//! kind = "drop"        # see [`FaultKind`]
//! start = 3.0          # s of run time (tick = round(start / dt))
//! duration = 1.0       # s, or `end = 4.0`; default: to the end of the run
//! agents = [1]         # default: every agent
//! on = "obs"           # drop, delay, duplicate: "obs", "cmd" or "both" (default "both")
//! probability = 0.3    # drop, duplicate, reorder, outlier (default 1)
//! ```
//!
//! Times are run time (`tick * dt`), in both clock modes, so a fault hits the same ticks in
//! every run of a config. Who applies a fault: the world (`drop`, `delay`, `duplicate`,
//! `reorder`, `freeze`, `noise-burst`, `outlier`, `target-jump`, deterministic from the
//! seed), the launcher on the real OS processes (`crash`, `pause`, `monitor-crash`), or a
//! separate injector process on the real keys (`garbage`). This module only describes and
//! validates the schedule; it does no I/O.

use serde::{Deserialize, Serialize};

use crate::config::{ClockMode, ConfigError};

/// Which messages a transport fault acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Channel {
    /// Observations, world to agent.
    Obs,
    /// Commands, agent to world.
    Cmd,
    /// Both.
    Both,
}

impl Channel {
    /// Whether observations are hit.
    pub fn obs(self) -> bool {
        matches!(self, Channel::Obs | Channel::Both)
    }
    /// Whether commands are hit.
    pub fn cmd(self) -> bool {
        matches!(self, Channel::Cmd | Channel::Both)
    }
}

/// One variety of bad bytes the injector sends (`garbage`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Garbage {
    /// Random bytes of random length (never a valid message).
    RandomBytes,
    /// A valid message cut short.
    Truncated,
    /// A valid message with another schema version.
    WrongSchema,
    /// A message whose first sequence claims a huge length.
    HugeLength,
    /// A well-formed message carrying NaN.
    Nan,
    /// A well-formed message carrying an infinity.
    Infinite,
    /// A well-formed message from an agent id beyond the swarm.
    OutOfRangeId,
    /// A well-formed message on agent k's key claiming to come from agent j.
    WrongSender,
    /// A genuine message of an earlier tick, sent again.
    Replay,
    /// A genuine message of every type (observation, command, telemetry, state) captured
    /// off the wire and mutated: bits flipped, bytes set, cut, extended, huge varints
    /// spliced in, fields changed (a future tick, `u64::MAX`, the `last` flag flipped,
    /// another sender) under the original tag, moved to another agent's key, or sealed
    /// with another run's key. Never re-sealed with this run's key: that would be a
    /// malicious insider, which only the secure profile keeps out.
    Mutated,
}

impl Garbage {
    /// Every variety.
    pub const ALL: [Garbage; 10] = [
        Garbage::RandomBytes,
        Garbage::Truncated,
        Garbage::WrongSchema,
        Garbage::HugeLength,
        Garbage::Nan,
        Garbage::Infinite,
        Garbage::OutOfRangeId,
        Garbage::WrongSender,
        Garbage::Replay,
        Garbage::Mutated,
    ];

    /// Kebab-case name, as in the config and the injector's counts.
    pub fn name(self) -> &'static str {
        match self {
            Garbage::RandomBytes => "random-bytes",
            Garbage::Truncated => "truncated",
            Garbage::WrongSchema => "wrong-schema",
            Garbage::HugeLength => "huge-length",
            Garbage::Nan => "nan",
            Garbage::Infinite => "infinite",
            Garbage::OutOfRangeId => "out-of-range-id",
            Garbage::WrongSender => "wrong-sender",
            Garbage::Replay => "replay",
            Garbage::Mutated => "mutated",
        }
    }
}

/// What goes wrong.
#[derive(Debug, Clone, PartialEq)]
pub enum FaultKind {
    /// Each message lost with `probability`.
    Drop {
        /// Which messages.
        on: Channel,
        /// Probability of each loss.
        probability: f64,
    },
    /// Messages held back by `delay` ticks (lockstep) or ms (realtime), plus a uniform
    /// random `jitter` in the same unit.
    Delay {
        /// Which messages.
        on: Channel,
        /// Fixed part.
        delay: f64,
        /// Random part, uniform in `[0, jitter]`.
        jitter: f64,
    },
    /// Each message delivered twice with `probability`.
    Duplicate {
        /// Which messages.
        on: Channel,
        /// Probability.
        probability: f64,
    },
    /// With `probability`, an observation is held back and sent after the next one.
    Reorder {
        /// Probability.
        probability: f64,
    },
    /// The agent's actuators stop: its commands are ignored, it does not move.
    Freeze,
    /// The noise standard deviation is raised to `noise_std`.
    NoiseBurst {
        /// Noise std during the window (sensed units).
        noise_std: f64,
    },
    /// With `probability` per observation, one measured position is off by `magnitude`.
    Outlier {
        /// Probability per observation.
        probability: f64,
        /// Size of the gross error (sensed units).
        magnitude: f64,
    },
    /// The target teleports by `offset` at `start` (and back at the end, if one is given).
    TargetJump {
        /// Jump, world frame.
        offset: [f64; 2],
    },
    /// SIGKILL the agent process; with `restart_after`, a fresh one starts that many
    /// seconds of run time later.
    Crash {
        /// Seconds of run time until the restart, if any.
        restart_after: Option<f64>,
    },
    /// SIGSTOP the agent process at the start, SIGCONT at the end.
    Pause,
    /// SIGKILL the monitor; a fresh one starts `restart_after` s of run time later.
    MonitorCrash {
        /// Seconds of run time until the restart.
        restart_after: f64,
    },
    /// The launcher's own Zenoh router is killed at the start and a fresh one started at the
    /// end: every process loses every other for that long and must reconnect.
    RouterRestart,
    /// The injector sends `count` rounds of every variety in `varieties`, spread over the
    /// window, on the observation key of each target agent (to the agent) and on its
    /// command key (to the world).
    Garbage {
        /// Rounds.
        count: u32,
        /// Varieties in each round.
        varieties: Vec<Garbage>,
    },
}

/// Who carries a fault out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Actor {
    /// The world, deterministically from the seed.
    World,
    /// The launcher, on the OS processes.
    Launcher,
    /// The injector process, on the wire.
    Injector,
}

impl FaultKind {
    /// The config's name of the kind.
    pub fn name(&self) -> &'static str {
        match self {
            FaultKind::Drop { .. } => "drop",
            FaultKind::Delay { .. } => "delay",
            FaultKind::Duplicate { .. } => "duplicate",
            FaultKind::Reorder { .. } => "reorder",
            FaultKind::Freeze => "freeze",
            FaultKind::NoiseBurst { .. } => "noise-burst",
            FaultKind::Outlier { .. } => "outlier",
            FaultKind::TargetJump { .. } => "target-jump",
            FaultKind::Crash { .. } => "crash",
            FaultKind::Pause => "pause",
            FaultKind::MonitorCrash { .. } => "monitor-crash",
            FaultKind::RouterRestart => "router-restart",
            FaultKind::Garbage { .. } => "garbage",
        }
    }

    /// Who applies it.
    pub fn actor(&self) -> Actor {
        match self {
            FaultKind::Crash { .. }
            | FaultKind::Pause
            | FaultKind::MonitorCrash { .. }
            | FaultKind::RouterRestart => Actor::Launcher,
            FaultKind::Garbage { .. } => Actor::Injector,
            _ => Actor::World,
        }
    }

    /// Whether the fault changes the swarm's motion, so that the theory's liveness claims
    /// (scale, angle, centroid, formation, agreement) are `unknown` while it lasts. Faults
    /// our own protocol must absorb (duplicates, garbage, a monitor restart) do not suspend
    /// anything: the invariants must hold straight through them. Nor does a target jump:
    /// the target drops out of `s_o`, `alpha_o` and `gamma_minus`, and the centroid law
    /// (Theorem 5.4) predicts the chase exactly.
    pub fn disturbs_motion(&self) -> bool {
        !matches!(
            self,
            FaultKind::Duplicate { .. }
                | FaultKind::Garbage { .. }
                | FaultKind::MonitorCrash { .. }
                | FaultKind::TargetJump { .. }
        )
    }
}

/// One declared fault, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// Position in `[[faults]]`, for messages (`faults[i]`).
    pub index: usize,
    /// What.
    pub kind: FaultKind,
    /// First tick hit.
    pub start_tick: u64,
    /// First tick no longer hit (`> start_tick`); for a crash with a restart, the tick the
    /// new process is started at; for one without, the run's end.
    pub end_tick: u64,
    /// Agents hit (every agent when not given); empty for `monitor-crash`.
    pub agents: Vec<usize>,
}

impl Fault {
    /// Whether `tick` is inside the window.
    pub fn active(&self, tick: u64) -> bool {
        (self.start_tick..self.end_tick).contains(&tick)
    }

    /// Whether agent `k` is hit at `tick`.
    pub fn hits(&self, tick: u64, k: usize) -> bool {
        self.active(tick) && self.agents.contains(&k)
    }

    /// A short human label, e.g. `drop(obs, p=0.3) agents [1] ticks 300..400`.
    pub fn label(&self) -> String {
        format!(
            "faults[{}] {} agents {:?} ticks {}..{}",
            self.index,
            self.kind.name(),
            self.agents,
            self.start_tick,
            self.end_tick
        )
    }
}

/// `[[faults]]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFault {
    kind: String,
    start: f64,
    duration: Option<f64>,
    end: Option<f64>,
    agents: Option<Vec<usize>>,
    on: Option<Channel>,
    probability: Option<f64>,
    delay: Option<f64>,
    jitter: Option<f64>,
    noise_std: Option<f64>,
    magnitude: Option<f64>,
    offset: Option<[f64; 2]>,
    restart_after: Option<f64>,
    count: Option<u32>,
    varieties: Option<Vec<Garbage>>,
}

fn invalid(i: usize, key: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: format!("faults[{i}].{key}"),
        message: message.into(),
    }
}

/// The kinds a config may name.
pub const KINDS: [&str; 13] = [
    "drop",
    "delay",
    "duplicate",
    "reorder",
    "freeze",
    "noise-burst",
    "outlier",
    "target-jump",
    "crash",
    "pause",
    "monitor-crash",
    "router-restart",
    "garbage",
];

/// The run's shape, as far as fault validation needs it.
pub(crate) struct RunShape {
    pub n_agents: usize,
    pub dt_secs: f64,
    pub steps: u64,
    pub mode: ClockMode,
}

impl RawFault {
    /// The keys given besides `kind`, `start`, `duration`, `end`, `agents`.
    fn given(&self) -> Vec<&'static str> {
        let mut g = Vec::new();
        let opts: [(&'static str, bool); 10] = [
            ("on", self.on.is_some()),
            ("probability", self.probability.is_some()),
            ("delay", self.delay.is_some()),
            ("jitter", self.jitter.is_some()),
            ("noise_std", self.noise_std.is_some()),
            ("magnitude", self.magnitude.is_some()),
            ("offset", self.offset.is_some()),
            ("restart_after", self.restart_after.is_some()),
            ("count", self.count.is_some()),
            ("varieties", self.varieties.is_some()),
        ];
        for (k, present) in opts {
            if present {
                g.push(k);
            }
        }
        g
    }

    pub(crate) fn validate(self, i: usize, run: &RunShape) -> Result<Fault, ConfigError> {
        let allowed: &[&str] = match self.kind.as_str() {
            "drop" => &["on", "probability"],
            "delay" => &["on", "delay", "jitter"],
            "duplicate" => &["on", "probability"],
            "reorder" => &["probability"],
            "freeze" | "pause" => &[],
            "noise-burst" => &["noise_std"],
            "outlier" => &["probability", "magnitude"],
            "target-jump" => &["offset"],
            "crash" => &["restart_after"],
            "monitor-crash" => &["restart_after"],
            "router-restart" => &[],
            "garbage" => &["count", "varieties"],
            other => {
                return Err(invalid(
                    i,
                    "kind",
                    format!(
                        "`{other}` is not a fault kind: use one of {}",
                        KINDS.join(", ")
                    ),
                ))
            }
        };
        if let Some(extra) = self.given().into_iter().find(|k| !allowed.contains(k)) {
            return Err(invalid(
                i,
                extra,
                format!(
                    "is not used by kind `{}` (it takes {})",
                    self.kind,
                    if allowed.is_empty() {
                        "no options".to_string()
                    } else {
                        allowed.join(", ")
                    }
                ),
            ));
        }
        let tick_of = |secs: f64| (secs / run.dt_secs).round() as u64;
        if !(self.start.is_finite() && self.start >= 0.0) {
            return Err(invalid(i, "start", "must be >= 0 s"));
        }
        let start_tick = tick_of(self.start);
        if start_tick > run.steps {
            return Err(invalid(
                i,
                "start",
                format!(
                    "{} s is after the run's end ({} s)",
                    self.start,
                    run.steps as f64 * run.dt_secs
                ),
            ));
        }
        let run_end = run.steps + 1;
        let end_tick = match (self.duration, self.end) {
            (Some(_), Some(_)) => {
                return Err(invalid(i, "end", "give `duration` or `end`, not both"))
            }
            (Some(d), None) => {
                if !(d.is_finite() && d >= 0.0) {
                    return Err(invalid(i, "duration", "must be >= 0 s"));
                }
                tick_of(self.start + d)
            }
            (None, Some(e)) => {
                if !(e.is_finite() && e >= self.start) {
                    return Err(invalid(i, "end", "must be >= start"));
                }
                tick_of(e)
            }
            (None, None) => run_end,
        }
        .max(start_tick + 1)
        .min(run_end);
        let agents = match &self.agents {
            None => (0..run.n_agents).collect(),
            Some(list) => {
                if list.is_empty() {
                    return Err(invalid(i, "agents", "is empty: omit it to hit every agent"));
                }
                if let Some(bad) = list.iter().find(|&&k| k >= run.n_agents) {
                    return Err(invalid(
                        i,
                        "agents",
                        format!("agent {bad} does not exist (ids are 0..{})", run.n_agents),
                    ));
                }
                let mut l = list.clone();
                l.sort_unstable();
                l.dedup();
                l
            }
        };
        let probability = |default: f64| -> Result<f64, ConfigError> {
            let p = self.probability.unwrap_or(default);
            if !(0.0..=1.0).contains(&p) {
                return Err(invalid(
                    i,
                    "probability",
                    format!("must be in [0, 1], got {p}"),
                ));
            }
            Ok(p)
        };
        let on = self.on.unwrap_or(Channel::Both);
        let positive = |key: &str, v: Option<f64>| -> Result<f64, ConfigError> {
            match v {
                Some(v) if v.is_finite() && v > 0.0 => Ok(v),
                Some(v) => Err(invalid(i, key, format!("must be > 0, got {v}"))),
                None => Err(invalid(
                    i,
                    key,
                    format!("is required by kind `{}`", self.kind),
                )),
            }
        };
        let (kind, end_tick) = match self.kind.as_str() {
            "drop" => (
                FaultKind::Drop {
                    on,
                    probability: probability(1.0)?,
                },
                end_tick,
            ),
            "delay" => {
                let unit = match run.mode {
                    ClockMode::Lockstep => "ticks",
                    ClockMode::Realtime => "ms",
                };
                let delay = self.delay.unwrap_or(0.0);
                let jitter = self.jitter.unwrap_or(0.0);
                if !(delay.is_finite() && delay >= 0.0) {
                    return Err(invalid(i, "delay", format!("must be >= 0 {unit}")));
                }
                if !(jitter.is_finite() && jitter >= 0.0) {
                    return Err(invalid(i, "jitter", format!("must be >= 0 {unit}")));
                }
                if delay + jitter <= 0.0 {
                    return Err(invalid(
                        i,
                        "delay",
                        format!(
                            "give a delay (in {unit} in {:?} mode) or a jitter",
                            run.mode
                        ),
                    ));
                }
                if run.mode == ClockMode::Lockstep && (delay + jitter) > MAX_DELAY_TICKS as f64 {
                    return Err(invalid(
                        i,
                        "delay",
                        format!("delay + jitter must be at most {MAX_DELAY_TICKS} ticks"),
                    ));
                }
                (FaultKind::Delay { on, delay, jitter }, end_tick)
            }
            "duplicate" => (
                FaultKind::Duplicate {
                    on,
                    probability: probability(1.0)?,
                },
                end_tick,
            ),
            "reorder" => (
                FaultKind::Reorder {
                    probability: probability(1.0)?,
                },
                end_tick,
            ),
            "freeze" => (FaultKind::Freeze, end_tick),
            "pause" => (FaultKind::Pause, end_tick),
            "router-restart" => {
                if self.agents.is_some() {
                    return Err(invalid(i, "agents", "a router restart hits every process"));
                }
                if self.duration.is_none() && self.end.is_none() {
                    return Err(invalid(
                        i,
                        "duration",
                        "is required by kind `router-restart`: how long the router stays down",
                    ));
                }
                (FaultKind::RouterRestart, end_tick)
            }
            "noise-burst" => (
                FaultKind::NoiseBurst {
                    noise_std: positive("noise_std", self.noise_std)?,
                },
                end_tick,
            ),
            "outlier" => (
                FaultKind::Outlier {
                    probability: probability(1.0)?,
                    magnitude: positive("magnitude", self.magnitude)?,
                },
                end_tick,
            ),
            "target-jump" => {
                let offset = self
                    .offset
                    .ok_or_else(|| invalid(i, "offset", "is required by kind `target-jump`"))?;
                if !offset.iter().all(|v| v.is_finite()) {
                    return Err(invalid(i, "offset", "must be finite"));
                }
                // Without an end the target stays where it jumped to.
                let end = if self.duration.is_none() && self.end.is_none() {
                    run_end
                } else {
                    end_tick
                };
                (FaultKind::TargetJump { offset }, end)
            }
            "crash" | "monitor-crash" => {
                if self.duration.is_some() || self.end.is_some() {
                    return Err(invalid(
                        i,
                        if self.duration.is_some() { "duration" } else { "end" },
                        "a crash has no duration: give `restart_after` (s of run time) for a restart",
                    ));
                }
                let restart = match self.restart_after {
                    Some(r) if r.is_finite() && r > 0.0 => Some(r),
                    Some(r) => {
                        return Err(invalid(
                            i,
                            "restart_after",
                            format!("must be > 0 s, got {r}"),
                        ))
                    }
                    None => None,
                };
                let end = restart
                    .map(|r| tick_of(self.start + r).max(start_tick + 1).min(run_end))
                    .unwrap_or(run_end);
                if self.kind == "crash" {
                    (
                        FaultKind::Crash {
                            restart_after: restart,
                        },
                        end,
                    )
                } else {
                    let restart_after = restart.ok_or_else(|| {
                        invalid(i, "restart_after", "is required by kind `monitor-crash` (the run needs a monitor for its verdict)")
                    })?;
                    if self.agents.is_some() {
                        return Err(invalid(i, "agents", "a monitor crash hits no agent"));
                    }
                    (FaultKind::MonitorCrash { restart_after }, end)
                }
            }
            "garbage" => {
                let count = self.count.unwrap_or(1);
                if count == 0 {
                    return Err(invalid(i, "count", "must be at least 1"));
                }
                let mut varieties = self
                    .varieties
                    .clone()
                    .unwrap_or_else(|| Garbage::ALL.to_vec());
                if varieties.is_empty() {
                    return Err(invalid(
                        i,
                        "varieties",
                        "is empty: omit it for every variety",
                    ));
                }
                varieties.sort_unstable();
                varieties.dedup();
                (FaultKind::Garbage { count, varieties }, end_tick)
            }
            _ => unreachable!("kinds were matched above"),
        };
        let agents = if matches!(
            kind,
            FaultKind::MonitorCrash { .. } | FaultKind::RouterRestart
        ) {
            Vec::new()
        } else {
            agents
        };
        Ok(Fault {
            index: i,
            kind,
            start_tick,
            end_tick,
            agents,
        })
    }
}

/// Seconds a process waits for the world to come back after its liveliness token vanished
/// before it concludes the run is over: long enough to ride out the declared router
/// restarts, 0 (leave at once) when there are none.
pub fn world_grace_secs(faults: &[Fault], dt_secs: f64) -> f64 {
    faults
        .iter()
        .filter(|f| matches!(f.kind, FaultKind::RouterRestart))
        .map(|f| (f.end_tick - f.start_tick) as f64 * dt_secs + 10.0)
        .fold(0.0, f64::max)
}

/// The longest lockstep delay the world buffers, ticks.
pub const MAX_DELAY_TICKS: u64 = 50;

/// Check the faults together: one process fault per agent at a time.
pub(crate) fn validate_all(faults: &[Fault]) -> Result<(), ConfigError> {
    for (a, f) in faults.iter().enumerate() {
        if f.kind.actor() != Actor::Launcher {
            continue;
        }
        for g in &faults[a + 1..] {
            if g.kind.actor() != Actor::Launcher {
                continue;
            }
            let overlap = f.start_tick < g.end_tick && g.start_tick < f.end_tick;
            let shared = f.agents.iter().any(|k| g.agents.contains(k))
                || (f.agents.is_empty() && g.agents.is_empty());
            if overlap && shared {
                return Err(invalid(
                    g.index,
                    "start",
                    format!(
                        "overlaps faults[{}] on the same process: one process fault at a time",
                        f.index
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::config::{Config, ConfigError};

    const BASE: &str = r#"
name = "f"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[target]
motion = "static"
start = [0.5, 0.3]
[clock]
steps = 1000
"#;

    fn with(fault: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(&format!("{BASE}[[faults]]\n{fault}\n"))
    }

    fn key_of(fault: &str) -> String {
        match with(fault) {
            Err(ConfigError::Invalid { key, .. }) => key,
            other => panic!("expected an invalid key, got {other:?}"),
        }
    }

    #[test]
    fn windows_are_ticks_of_run_time() {
        let c = with("kind = \"drop\"\nstart = 2.0\nduration = 0.5\nagents = [1]\non = \"obs\"\nprobability = 0.25").unwrap();
        let f = &c.faults[0];
        assert_eq!((f.start_tick, f.end_tick), (200, 250));
        assert_eq!(f.agents, vec![1]);
        assert!(f.hits(200, 1) && f.hits(249, 1) && !f.hits(250, 1) && !f.hits(220, 0));
        let c = with("kind = \"freeze\"\nstart = 9.0").unwrap();
        assert_eq!(
            (
                c.faults[0].start_tick,
                c.faults[0].end_tick,
                c.faults[0].agents.len()
            ),
            (900, 1001, 3)
        );
        let c = with("kind = \"crash\"\nstart = 1.0\nrestart_after = 0.5\nagents = [2]").unwrap();
        assert_eq!((c.faults[0].start_tick, c.faults[0].end_tick), (100, 150));
    }

    #[test]
    fn bad_faults_name_their_key() {
        assert_eq!(key_of("kind = \"explode\"\nstart = 1.0"), "faults[0].kind");
        assert_eq!(
            key_of("kind = \"freeze\"\nstart = 1.0\nprobability = 0.5"),
            "faults[0].probability"
        );
        assert_eq!(
            key_of("kind = \"drop\"\nstart = 1.0\nprobability = 1.5"),
            "faults[0].probability"
        );
        assert_eq!(key_of("kind = \"drop\"\nstart = 20.0"), "faults[0].start");
        assert_eq!(
            key_of("kind = \"drop\"\nstart = 1.0\nagents = [3]"),
            "faults[0].agents"
        );
        assert_eq!(
            key_of("kind = \"noise-burst\"\nstart = 1.0"),
            "faults[0].noise_std"
        );
        assert_eq!(key_of("kind = \"delay\"\nstart = 1.0"), "faults[0].delay");
        assert_eq!(
            key_of("kind = \"delay\"\nstart = 1.0\ndelay = 80"),
            "faults[0].delay"
        );
        assert_eq!(
            key_of("kind = \"crash\"\nstart = 1.0\nduration = 1.0"),
            "faults[0].duration"
        );
        assert_eq!(
            key_of("kind = \"monitor-crash\"\nstart = 1.0"),
            "faults[0].restart_after"
        );
        assert_eq!(
            key_of("kind = \"router-restart\"\nstart = 1.0"),
            "faults[0].duration"
        );
        assert_eq!(
            key_of("kind = \"router-restart\"\nstart = 1.0\nduration = 1.0\nagents = [1]"),
            "faults[0].agents"
        );
        assert_eq!(
            key_of("kind = \"drop\"\nstart = 2.0\nend = 1.0"),
            "faults[0].end"
        );
        let e = with("kind = \"freeze\"\nstart = 1.0\nprobability = 0.5")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not used by kind `freeze`"), "{e}");
        let e = with("kind = \"drop\"\nstart = 1.0\nsometimes = 1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sometimes"), "{e}");
    }

    #[test]
    fn two_process_faults_on_one_agent_may_not_overlap() {
        let text = format!(
            "{BASE}[[faults]]\nkind = \"pause\"\nstart = 1.0\nduration = 1.0\nagents = [0]\n\
             [[faults]]\nkind = \"crash\"\nstart = 1.5\nagents = [0]\n"
        );
        match Config::from_toml_str(&text) {
            Err(ConfigError::Invalid { key, .. }) => assert_eq!(key, "faults[1].start"),
            other => panic!("{other:?}"),
        }
        let ok = text
            .replace("agents = [0]\n\n", "agents = [0]\n")
            .replace("start = 1.5\nagents = [0]", "start = 1.5\nagents = [1]");
        assert!(Config::from_toml_str(&ok).is_ok());
    }
}
