//! enclose-agent: one agent of the swarm. It hears only its own observation key, computes
//! its command with enclose-core in its own frame and scale, and publishes the command and
//! its own estimate of the optimal rotation and scale. It never talks to another agent.

pub mod intake;
pub mod liar;
pub mod respond;

mod run;

use clap::Parser;
use enclose_node::session::ZenohArgs;

pub use run::{run_agent, run_agents, AgentSummary};

/// The Zenoh runtime an agent uses unless `ZENOH_RUNTIME` says otherwise: every Zenoh
/// task (receive, transmit, accept, network) on one worker thread. An agent has one link
/// and one message in flight; with one thread, the observation is received, answered and
/// its command written without waking another thread: faster per tick in lockstep, lower
/// latency in realtime (BENCHMARKS.md, "Numbers behind the code").
pub const ZENOH_RUNTIME: &str = "(rx: (handover: app), acc: (handover: app), tx: (handover: app), net: (handover: app), app: (worker_threads: 1))";

/// Set `ZENOH_RUNTIME` to [`ZENOH_RUNTIME`] unless it is set already. Call first thing in
/// `main`, before any thread starts (Zenoh reads it once, when its runtime starts).
pub fn default_zenoh_runtime() {
    if std::env::var_os("ZENOH_RUNTIME").is_none() {
        std::env::set_var("ZENOH_RUNTIME", ZENOH_RUNTIME);
    }
}

/// Command-line arguments of `enclose-agent`.
#[derive(Debug, Clone, Parser)]
#[command(
    name = "enclose-agent",
    version,
    about = "One agent of an enclose swarm: fetches the run's manifest, then turns each observation into a command."
)]
pub struct AgentArgs {
    /// This agent's id, 0-based (its place in the pattern). Several, comma-separated
    /// (`--id 0,1,2,3`), run that many agents in this one process (a host, like a ROS 2
    /// component container): each on a thread of its own with its own Zenoh session, its
    /// own keys and no state shared with the others; they share the process's Zenoh worker.
    /// `enclose run` starts one process per agent unless given `--agents-per-process K`.
    #[arg(
        long = "id",
        value_name = "K[,K...]",
        value_delimiter = ',',
        required = true
    )]
    pub ids: Vec<usize>,
    /// Swarm name: every key is under `enclose/<swarm>/`.
    #[arg(long, env = "ENCLOSE_SWARM", default_value = "default")]
    pub swarm: String,
    /// Use this law instead of the manifest's (to run a deliberately different agent): a
    /// name in enclose_core::law::REGISTRY.
    #[arg(long)]
    pub law: Option<String>,
    /// Use this gain K_c (1/s) instead of the manifest's.
    #[arg(long)]
    pub gain: Option<f64>,
    /// Use this dalpha (rad) instead of the manifest's.
    #[arg(long, allow_hyphen_values = true)]
    pub dalpha: Option<f64>,
    /// How long to wait for the world at start, s.
    #[arg(long, value_name = "SECS", default_value_t = 60.0, value_parser = enclose_core::args::positive_secs)]
    pub wait_world: f64,
    /// Zenoh session settings.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}
