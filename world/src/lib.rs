//! enclose-world: integrates the agents and the target, tells each agent what it senses,
//! and publishes the truth.
//!
//! Each tick k (t = k dt) the world publishes to every agent k the relative positions of all
//! agents and of the target as k senses them (`r_k R(theta_k) (q_j - q_k) + noise`, see
//! [`enclose_core::sensing`]), takes their commands, publishes the ground truth, and steps
//! `q(t_k+1) = q(t_k) + dt R(theta_k)^T u_k`. In `lockstep` it waits for every live agent's
//! command of tick k (bounded by `clock.command_timeout_ms`); in `realtime` it steps on the
//! wall clock with the newest command of each agent.

//!
//! The world is one value, [`World`], generic over the [`Link`] its loops talk through:
//! [`WorldLink`] over Zenoh in the process, a fake in the tests (`world/tests/`). A tick
//! passes through `World::publish_observations` (`Simulation::observe_all`, then
//! `FaultPlan::outgoing`, then `Link::publish_observation`), the clock's wait for commands
//! (`Link::next_event`), `FaultPlan::deliver` and `FaultPlan::apply`, then
//! `World::publish_truth` (`Simulation::state`, `Link::publish_state`) and `World::step`.

pub mod error;
pub mod faults;
pub mod intake;
pub mod link;
pub mod presence;
pub mod sim;
pub mod zenoh_link;

mod lockstep;
mod outage;
mod realtime;
mod run;
mod world;

use std::path::PathBuf;

use clap::Parser;
use enclose_core::config::Config;
use enclose_core::session::ZenohArgs;

pub use enclose_core::contracts::world::{LivelinessChange, WorldSummary};
pub use error::{ConfigFileError, StartupError, WorldError};
pub use link::{Event, Link, LinkError, Probe, RouterId};
pub use outage::RouterGone;
pub use run::run_world;
pub use world::World;
pub use zenoh_link::WorldLink;

/// Command-line arguments of `enclose-world`.
#[derive(Debug, Parser)]
#[command(
    name = "enclose-world",
    version,
    about = "The world of an enclose swarm: integrates agents and target, publishes what each agent senses and the ground truth."
)]
pub struct WorldArgs {
    /// The run's configuration (TOML).
    pub config: PathBuf,
    /// Swarm name: every key is under `enclose/<swarm>/`. Agents and monitor must use the same.
    #[arg(long, env = "ENCLOSE_SWARM", default_value = "default")]
    pub swarm: String,
    /// Folder for `world.json` (the world's own summary).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Start without waiting for a monitor (overrides `clock.wait_for_monitor`).
    #[arg(long)]
    pub no_monitor: bool,
    /// Zenoh session settings.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Read and validate the config file named on the command line.
pub fn load_config(path: &std::path::Path) -> Result<(Config, String), ConfigFileError> {
    let text = std::fs::read_to_string(path).map_err(|error| ConfigFileError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    let config = Config::from_toml_str(&text).map_err(|error| ConfigFileError::Invalid {
        path: path.to_path_buf(),
        error,
    })?;
    Ok((config, text))
}
