//! `enclose-agent --id K[,K...]`: see the library docs; its exit codes are [`Exit`]'s.

use std::process::ExitCode;

use clap::Parser;
use enclose_agent::{run_agents, AgentArgs};
use enclose_core::exit::Exit;

fn main() -> ExitCode {
    enclose_agent::default_zenoh_runtime();
    enclose_node::logging::init("info");
    let args = AgentArgs::parse();
    let mut ids = args.ids.clone();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        tracing::error!(
            "--id {} is given twice: each agent id once (e.g. --id 0,1,2)",
            w[0]
        );
        return Exit::Usage.into();
    }
    let mut exit = Exit::Success;
    for (k, outcome) in run_agents(&args) {
        match outcome {
            Ok(summary) => tracing::info!(
                agent_id = k,
                commands = summary.commands,
                rejected = summary.rejected,
                resent = summary.resent,
                "agent done"
            ),
            Err(e) => {
                tracing::error!(agent_id = k, "{e:#}");
                exit = Exit::Failure;
            }
        }
    }
    exit.into()
}
