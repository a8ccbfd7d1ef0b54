//! `enclose`: run a whole swarm from one config, or check a config.
//!
//! `enclose run CONFIG` starts one `enclose-world`, N `enclose-agent` and one
//! `enclose-monitor` as separate processes talking over Zenoh on loopback, shows the
//! monitor's progress, and exits with the monitor's verdict: 0 pass, 1 fail, 2 bad config
//! or usage, 3 when the run could not be carried out.

mod agents;
mod campaign;
mod check;
mod children;
mod inject;
mod launch;
mod process_faults;
mod router;
mod secure;
mod watch;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit code for a bad config or bad usage.
const EXIT_USAGE: u8 = 2;
/// Exit code for a run that could not be carried out (a process failed to start, ...).
const EXIT_RUN_ERROR: u8 = 3;

#[derive(Debug, Parser)]
#[command(
    name = "enclose",
    version,
    about = "Enclose a moving target with an optimally rotated and scaled multiagent pattern (Aranda et al. 2019), as a real swarm of processes over Zenoh."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a swarm from a config: world, one process per agent, and a monitor.
    Run(launch::RunArgs),
    /// Validate a config and print the collision-avoidance condition of Theorem 5.5 for it.
    Check {
        /// The config (TOML).
        config: PathBuf,
    },
    /// Run a matrix of fault scenarios x laws x seeds and tabulate what each did to the
    /// invariants (campaign.md, campaign.csv); exits 1 if any run fails its verdict.
    Campaign(campaign::CampaignArgs),
    /// Publish bad bytes on a run's keys during its `garbage` fault windows (`enclose run`
    /// starts it when the config declares one; it can also be started by hand).
    Inject(inject::InjectArgs),
    /// Start a batch of agents on this machine for a run whose world is elsewhere.
    Agents(agents::AgentsArgs),
    /// A Zenoh router (router mode, Zenoh's own routing) for runs across machines.
    Router(router::RouterArgs),
    /// Write a secure deployment for N agents: router config with user/password
    /// authentication and a default-deny ACL, credentials, one client config per process.
    SecureConfig(secure::SecureArgs),
    /// Follow a run live in a terminal view (the monitor's JSON status over Zenoh).
    Watch(watch::WatchArgs),
    /// Run the monitor's analysis again over a run's recording.mcap and write its report.
    Replay {
        /// A run's recording, e.g. runs/NAME-TIME/recording.mcap.
        recording: PathBuf,
        /// Folder for the replayed report [default: replay/ beside the recording].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    enclose_core::logging::init("info");
    let cli = Cli::parse();
    match cli.command {
        Command::Run(args) => launch::run(&args),
        Command::Check { config } => check::check(&config),
        Command::Replay { recording, out } => replay(&recording, out),
        Command::Campaign(args) => campaign::run(&args),
        Command::Agents(args) => agents::run(&args),
        Command::SecureConfig(args) => match secure::write(&args) {
            Ok(files) => {
                for f in files {
                    tracing::info!("wrote {}", f.display());
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(EXIT_RUN_ERROR)
            }
        },
        Command::Router(args) => match router::run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(EXIT_RUN_ERROR)
            }
        },
        Command::Watch(args) => match watch::watch(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(EXIT_RUN_ERROR)
            }
        },
        Command::Inject(args) => match inject::run(&args) {
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(EXIT_RUN_ERROR)
            }
        },
    }
}

#[allow(clippy::print_stdout)]
fn replay(recording: &std::path::Path, out: Option<PathBuf>) -> ExitCode {
    if !recording.is_file() {
        eprintln!(
            "error: {} is not a file: give a run's recording.mcap",
            recording.display()
        );
        return ExitCode::from(EXIT_USAGE);
    }
    let out = out.unwrap_or_else(|| recording.with_file_name("replay"));
    match enclose_monitor::replay::replay(recording, &out) {
        Ok(outcome) => {
            let pass = outcome == enclose_monitor::Outcome::Pass;
            println!(
                "enclose: replayed {}: verdict {}; report in {}",
                recording.display(),
                if pass { "PASS" } else { "FAIL" },
                out.display()
            );
            ExitCode::from(if pass { 0 } else { 1 })
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(EXIT_RUN_ERROR)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_well_formed() {
        Cli::command().debug_assert();
    }
}
