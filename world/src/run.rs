//! The world process: its arguments and config file; open the session and the link, wait
//! for everyone, run the ticks, write `world.json`, wait for the monitor to finish, leave.

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Parser;
use enclose_core::config::{Backend, Config};
use enclose_core::contracts::world::WorldSummary;
use enclose_core::keys::Keys;
use enclose_core::target::TargetMotion;
use enclose_core::wire::{Header, Manifest, NodeId, RunKey};
use enclose_node::session::{DefaultRole, ZenohArgs};

use crate::error::{ConfigFileError, WorldError};
use crate::world::World;
use crate::zenoh_link::{Qos, WorldLink};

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

/// The world's arguments with the run's transport: the low-latency one if the config asks
/// for it (`[transport] lowlatency`), with or without `--lowlatency`. `--lowlatency` with a
/// config that does not ask for it is refused: the other processes would not know.
pub fn with_transport(mut args: WorldArgs, config: &Config) -> Result<WorldArgs, ConfigFileError> {
    if args.zenoh.lowlatency && !config.transport.lowlatency {
        return Err(ConfigFileError::Lowlatency { path: args.config });
    }
    args.zenoh.lowlatency = config.transport.lowlatency;
    Ok(args)
}

/// How long the world waits after its last tick for the monitor to write its report.
const MONITOR_PATIENCE: Duration = Duration::from_secs(60);

/// Run the world for `config` until the last tick, then wait for the monitor to finish.
pub fn run_world(
    args: &WorldArgs,
    config: &Config,
    config_text: &str,
) -> Result<WorldSummary, WorldError> {
    let keys = Keys::new(&args.swarm)?;
    let n = config.n_agents();
    let session = args
        .zenoh
        .open(DefaultRole::Listener, config.clock.startup_timeout)
        .map_err(WorldError::Session)?;
    let run_key = RunKey::random();
    tracing::info!(key = run_key.fingerprint(), "this run's key");
    let manifest = Manifest {
        header: Header::new(NodeId::World, 0, 0),
        swarm: args.swarm.clone(),
        n_agents: n as u32,
        config_toml: config_text.to_string(),
        run_key,
    };
    let external = matches!(config.target, TargetMotion::External { .. });
    let qos = Qos::of(config.clock.mode);
    let recent = config.monitor.recovery_ticks(config.clock.dt_secs);
    let link = WorldLink::open(
        &session,
        &keys,
        manifest,
        qos,
        external,
        config.limits(),
        recent,
    )?;
    if external {
        tracing::info!(
            "the target is external: publish its position as JSON [x, y] on {}",
            keys.target()
        );
    }
    let with_monitor = config.clock.wait_for_monitor && !args.no_monitor;
    tracing::info!(swarm = %args.swarm, agents = n, mode = ?config.clock.mode, "world up, waiting for {n} agents{}", if with_monitor { " and a monitor" } else { "" });

    let mut world = World::new(config, &args.swarm, with_monitor, link);
    if let Backend::Ros2(ros2) = &config.backend {
        let fleet = enclose_ros2::Fleet::open(ros2)?;
        stop_on_signal(fleet.stopper());
        world = world.with_fleet(fleet, ros2.pose_timeout);
    }
    world.await_everyone()?;
    world.await_fleet()?;
    tracing::info!("everyone is here: starting tick 0");
    world.run()?;
    if let Some(dir) = &args.out {
        // A full disk: the run is done all the same, and the monitor has the verdict.
        if let Err(e) = write_summary(dir, world.summary()) {
            tracing::warn!("{e}");
        }
    }
    // Let the monitor read the last state and write its report before we go: it leaves
    // when it is done, and agents leave when we do.
    world.await_monitor_leaving(MONITOR_PATIENCE);
    let (link, summary) = world.into_parts();
    drop(link);
    enclose_node::shutdown::close(&session);
    Ok(summary)
}

/// Ctrl-C or SIGTERM (`enclose run` stopping its children) stops every robot before the
/// world leaves: real robots must not go on with their last command.
fn stop_on_signal(stopper: enclose_ros2::Stopper) {
    let handler = move || {
        stopper.stop_and_close();
        tracing::warn!("signalled: every robot sent a zero Twist; leaving");
        std::process::exit(1);
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        tracing::warn!("no signal handler, a signal will not stop the robots: {e}");
    }
}

/// Write `world.json` into `dir`.
fn write_summary(dir: &Path, summary: &WorldSummary) -> Result<(), WorldError> {
    std::fs::create_dir_all(dir).map_err(|error| WorldError::Output {
        what: "creating",
        path: dir.to_path_buf(),
        error,
    })?;
    let path = dir.join("world.json");
    std::fs::write(&path, serde_json::to_string_pretty(summary)?).map_err(|error| {
        WorldError::Output {
            what: "writing",
            path,
            error,
        }
    })
}
