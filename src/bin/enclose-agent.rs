//! `enclose-agent --id K`: see the library docs.

use std::process::ExitCode;

use clap::Parser;
use enclose_agent::{run_agent, AgentArgs};

fn main() -> ExitCode {
    enclose_agent::default_zenoh_runtime();
    enclose_core::logging::init("info");
    let args = AgentArgs::parse();
    match run_agent(&args) {
        Ok(summary) => {
            tracing::info!(
                agent_id = args.id,
                commands = summary.commands,
                rejected = summary.rejected,
                "agent done"
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            tracing::error!(agent_id = args.id, "{e:#}");
            ExitCode::from(1)
        }
    }
}
