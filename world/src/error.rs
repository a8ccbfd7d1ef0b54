//! The world's errors: why a run could not start, go on, or be written down.

use std::path::PathBuf;
use std::time::Duration;

use enclose_core::config::ConfigError;
use enclose_core::keys::SwarmNameError;
use enclose_node::session::SessionError;

use crate::link::LinkError;

/// The config file named on the command line cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigFileError {
    /// It cannot be read.
    #[error("cannot read config {}: {error}", path.display())]
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    /// It is not a valid config.
    #[error("invalid config {}: {error}", path.display())]
    Invalid {
        path: PathBuf,
        /// What is wrong, with the key to fix.
        error: ConfigError,
    },
    /// `--lowlatency` was given and the config does not ask for it.
    #[error("--lowlatency: config {} does not set `lowlatency = true` under `[transport]`, and the agents and the monitor learn the run's transport from the config: set it there (then `--lowlatency` may be left out here; every other process needs it), or drop --lowlatency", path.display())]
    Lowlatency { path: PathBuf },
}

/// The swarm did not come together before tick 0.
#[derive(Debug, thiserror::Error)]
pub enum StartupError {
    /// Someone the world waits for did not come within `clock.startup_timeout`.
    #[error("start-up timed out after {waited:?} waiting for {missing}")]
    TimedOut {
        /// How long the world waited.
        waited: Duration,
        /// Who did not come, and how to start them.
        missing: String,
    },
    /// Agents hold a token but no route reaches their observation key.
    #[error(
        "agents {0:?} hold a liveliness token but have no subscriber on their observation key"
    )]
    Unmatched(Vec<usize>),
    /// The link failed while waiting.
    #[error(transparent)]
    Link(#[from] LinkError),
}

/// A run of the world failed.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The swarm name cannot make keys.
    #[error(transparent)]
    Swarm(#[from] SwarmNameError),
    /// No Zenoh session.
    #[error("opening the world's Zenoh session: {0}")]
    Session(SessionError),
    /// The link failed (a declaration, a publication).
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The swarm did not come together.
    #[error(transparent)]
    Startup(#[from] StartupError),
    /// A lockstep run lost its router for good.
    #[error(transparent)]
    RouterGone(#[from] RouterGone),
    /// `world.json` could not be written.
    #[error("{what} {}: {error}", path.display())]
    Output {
        /// `creating` (the folder) or `writing` (the file).
        what: &'static str,
        /// The folder or file.
        path: PathBuf,
        error: std::io::Error,
    },
    /// `world.json` could not be serialised.
    #[error("serialising world.json: {0}")]
    Json(#[from] serde_json::Error),
    /// A ROS 2 world could not reach or talk to its robots.
    #[error(transparent)]
    Ros2(#[from] enclose_ros2::Ros2Error),
}

/// The router did not come back.
#[derive(Debug, thiserror::Error)]
#[error("lost the Zenoh router at tick {tick} and it did not answer again within {waited:?}: the lockstep run cannot go on")]
pub struct RouterGone {
    /// The tick the world was at.
    pub tick: u64,
    /// How long the world waited.
    pub waited: Duration,
}
