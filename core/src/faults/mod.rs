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
//! seed), the launcher on the real OS processes (`crash`, `pause`, `monitor-crash`), a
//! separate injector process on the real keys (`garbage`), or the agent itself
//! (`wrong-law`: it commands by another law, or a constant velocity, a teammate that lies
//! about nothing but moves wrong); on network-namespace hosts (`[network] hosts = "netns"`)
//! the launcher also acts on the agents' links (`link-loss`, `partition`). This module
//! only describes and validates the schedule; it does no I/O.

mod kinds;
mod options;
mod raw;
mod validate;
mod wrong;

pub use kinds::{KindSpec, KINDS};
pub(crate) use raw::{RawFault, RunShape};
pub(crate) use wrong::validate_wrong_laws;
pub use wrong::Wrong;

use serde::{Deserialize, Serialize};

/// A `[[faults]]` entry that does not validate: the key (`faults[i].probability`) and what is
/// wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{key}`: {message}")]
pub struct FaultError {
    /// Dotted key, `faults[i].name`.
    pub key: String,
    /// What is wrong and how to fix it.
    pub message: String,
}

/// The error of entry `i`'s key `key`.
pub(crate) fn invalid(i: usize, key: &str, message: impl Into<String>) -> FaultError {
    FaultError {
        key: format!("faults[{i}].{key}"),
        message: message.into(),
    }
}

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
    /// The agent commands by another law (`law`, with `dalpha`), or a constant velocity in
    /// its own frame (`velocity`), instead of the run's law.
    WrongLaw(Wrong),
    /// `percent` % of the packets in and out of each hit agent's host dropped (nftables in
    /// its network namespace), for the window; needs `[network] hosts = "netns"`.
    LinkLoss {
        /// Percent of the packets lost, 1..=100.
        percent: u8,
    },
    /// Each hit agent's host's link down for the window's run time, then up again (the
    /// partition heals); needs `[network] hosts = "netns"`.
    Partition,
}

/// A fault kind without its options: the key into the table of [`KINDS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// `drop`.
    Drop,
    /// `delay`.
    Delay,
    /// `duplicate`.
    Duplicate,
    /// `reorder`.
    Reorder,
    /// `freeze`.
    Freeze,
    /// `noise-burst`.
    NoiseBurst,
    /// `outlier`.
    Outlier,
    /// `target-jump`.
    TargetJump,
    /// `crash`.
    Crash,
    /// `pause`.
    Pause,
    /// `monitor-crash`.
    MonitorCrash,
    /// `router-restart`.
    RouterRestart,
    /// `garbage`.
    Garbage,
    /// `wrong-law`.
    WrongLaw,
    /// `link-loss`.
    LinkLoss,
    /// `partition`.
    Partition,
}

impl Kind {
    /// Its row of [`KINDS`].
    pub fn spec(self) -> &'static KindSpec {
        KINDS
            .iter()
            .find(|s| s.kind == self)
            .expect("every kind has a row in KINDS")
    }

    /// The kind the config calls `name` (`"drop"`, `"freeze"`, ...).
    pub fn named(name: &str) -> Option<Kind> {
        KINDS.iter().find(|s| s.name == name).map(|s| s.kind)
    }
}

/// Written as the config's name of the kind (`"drop"`), as `world.json` has it.
impl Serialize for Kind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.spec().name)
    }
}

impl<'de> Deserialize<'de> for Kind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Kind::named(&name).ok_or_else(|| {
            let known: Vec<&str> = KINDS.iter().map(|s| s.name).collect();
            serde::de::Error::custom(format!(
                "unknown fault kind `{name}` (known: {})",
                known.join(", ")
            ))
        })
    }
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
    /// The agent process itself (`wrong-law`).
    Agent,
}

impl FaultKind {
    /// The kind without its options.
    pub fn kind(&self) -> Kind {
        match self {
            FaultKind::Drop { .. } => Kind::Drop,
            FaultKind::Delay { .. } => Kind::Delay,
            FaultKind::Duplicate { .. } => Kind::Duplicate,
            FaultKind::Reorder { .. } => Kind::Reorder,
            FaultKind::Freeze => Kind::Freeze,
            FaultKind::NoiseBurst { .. } => Kind::NoiseBurst,
            FaultKind::Outlier { .. } => Kind::Outlier,
            FaultKind::TargetJump { .. } => Kind::TargetJump,
            FaultKind::Crash { .. } => Kind::Crash,
            FaultKind::Pause => Kind::Pause,
            FaultKind::MonitorCrash { .. } => Kind::MonitorCrash,
            FaultKind::RouterRestart => Kind::RouterRestart,
            FaultKind::Garbage { .. } => Kind::Garbage,
            FaultKind::WrongLaw(_) => Kind::WrongLaw,
            FaultKind::LinkLoss { .. } => Kind::LinkLoss,
            FaultKind::Partition => Kind::Partition,
        }
    }

    /// Whether it acts on the links between network-namespace hosts (`link-loss`,
    /// `partition`), which the run must then have (`[network] hosts = "netns"`).
    pub fn on_links(&self) -> bool {
        matches!(self, FaultKind::LinkLoss { .. } | FaultKind::Partition)
    }

    /// The config's name of the kind.
    pub fn name(&self) -> &'static str {
        self.kind().spec().name
    }

    /// Who applies it.
    pub fn actor(&self) -> Actor {
        self.kind().spec().actor
    }

    /// Whether the fault changes the swarm's motion, so that the theory's liveness claims
    /// (scale, angle, centroid, formation, agreement) are `unknown` while it lasts (see
    /// [`KindSpec::disturbs_motion`]).
    pub fn disturbs_motion(&self) -> bool {
        self.kind().spec().disturbs_motion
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
pub(crate) fn validate_all(faults: &[Fault]) -> Result<(), FaultError> {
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
    use crate::config::fixture::three_agents;
    use crate::config::{Config, ConfigError};

    pub(super) fn with(fault: &str) -> Result<Config, ConfigError> {
        let base = three_agents("f", 1000);
        Config::from_toml_str(&format!("{base}[[faults]]\n{fault}\n"))
    }

    pub(super) fn key_of(fault: &str) -> String {
        match with(fault) {
            Err(ConfigError::Invalid { key, .. }) => key,
            other => panic!("expected an invalid key, got {other:?}"),
        }
    }

    /// world.json writes a kind by its config name, and reads back only names the config knows.
    #[test]
    fn a_kind_is_written_and_read_by_its_config_name() {
        for spec in &super::KINDS {
            let json = serde_json::to_string(&spec.kind).unwrap();
            assert_eq!(json, format!("\"{}\"", spec.name));
            assert_eq!(
                serde_json::from_str::<super::Kind>(&json).unwrap(),
                spec.kind
            );
        }
        let e = serde_json::from_str::<super::Kind>("\"melt\"").unwrap_err();
        assert!(e.to_string().contains("unknown fault kind `melt`"), "{e}");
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
        let base = three_agents("f", 1000);
        let text = format!(
            "{base}[[faults]]\nkind = \"pause\"\nstart = 1.0\nduration = 1.0\nagents = [0]\n\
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
