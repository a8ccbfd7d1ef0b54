//! `enclose`: run a whole swarm from one config, or check a config.
//!
//! `enclose run CONFIG` starts one `enclose-world`, N `enclose-agent` and one
//! `enclose-monitor` as separate processes talking over Zenoh on loopback, shows the
//! monitor's progress, and exits with the monitor's verdict. Every subcommand's outcome is
//! mapped to its exit code here, in [`main`]; the codes are [`Exit`]'s.

#[macro_use]
mod say;
mod agents;
mod campaign;
mod check;
mod children;
mod compare;
mod inject;
mod launch;
mod netns;
mod process_faults;
mod revive;
mod router;
mod secure;
mod supervisor;
mod sweep;
mod watch;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use enclose_core::exit::{Exit, Usage};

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
    /// Validate a run config and print the collision-avoidance condition of Theorem 5.5 for
    /// it, or validate a campaign file (its base config and every run's config; nothing runs)
    /// and say what `enclose campaign` would run.
    Check {
        /// A run config or a campaign file (TOML).
        config: PathBuf,
    },
    /// Run a matrix of fault scenarios x laws x seeds and tabulate what each did to the
    /// invariants (campaign.md, campaign.csv); exits 1 if any run fails its verdict.
    Campaign(campaign::CampaignArgs),
    /// Run two laws side by side from identical initial conditions and target motion (the
    /// paper's Fig. 3): one paper-law config (its `encircle` counterpart derived) or two.
    Compare(compare::CompareArgs),
    /// Run a grid of real runs of one config over the values of any config keys (`--set
    /// KEY=V1,V2,..`) and seeds, and tabulate and plot what each measured (sweep.csv,
    /// sweep.md, sweep.png).
    Sweep(sweep::SweepArgs),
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
    enclose_node::logging::init("info");
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(exit) => exit,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.is::<Usage>() {
                Exit::Usage
            } else {
                Exit::RunError
            }
        }
    }
    .into()
}

/// Carry out one subcommand: what it came to, or the error that stopped it (a [`Usage`]
/// error when the user's to mend).
fn run(command: Command) -> Result<Exit> {
    let done = |()| Exit::Success;
    match command {
        Command::Run(args) => launch::run(&args),
        Command::Check { config } => Ok(check::check_file(&config).map(done)?),
        Command::Replay { recording, out } => replay(&recording, out),
        Command::Campaign(args) => campaign::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Agents(args) => Ok(match agents::run(&args)? {
            true => Exit::Success,
            false => Exit::Failure,
        }),
        Command::SecureConfig(args) => {
            for f in secure::write(&args)? {
                tracing::info!("wrote {}", f.display());
            }
            Ok(Exit::Success)
        }
        Command::Router(args) => router::run(&args).map(done),
        Command::Watch(args) => watch::watch(&args).map(done),
        Command::Inject(args) => inject::run(&args).map(|_| Exit::Success),
    }
}

fn replay(recording: &std::path::Path, out: Option<PathBuf>) -> Result<Exit> {
    if !recording.is_file() {
        return Err(Usage(format!(
            "{} is not a file: give a run's recording.mcap",
            recording.display()
        ))
        .into());
    }
    let out = out.unwrap_or_else(|| recording.with_file_name("replay"));
    let replayed = enclose_monitor::replay::replay(recording, &out)?;
    if let Some(t) = &replayed.torn {
        say!(
            "enclose: {} was torn (its monitor did not finish it): {}; replayed its first {} of {} bytes, up to tick {}; {}",
            recording.display(),
            t.why,
            t.kept,
            t.total,
            replayed.ticks.saturating_sub(1),
            match &t.repaired {
                Ok(original) => format!(
                    "it is repaired in place for stock readers, the torn original kept as {}",
                    original.display()
                ),
                Err(e) => e.clone(),
            }
        );
    }
    let pass = replayed.outcome == enclose_monitor::Outcome::Pass;
    say!(
        "enclose: replayed {}: verdict {}; report in {}",
        recording.display(),
        if pass { "PASS" } else { "FAIL" },
        out.display()
    );
    Ok(if pass { Exit::Success } else { Exit::Failure })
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
