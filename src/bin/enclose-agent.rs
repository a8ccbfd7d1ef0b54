//! `enclose-agent --id K`: see the library docs; its exit codes are [`Exit`]'s.

use std::process::ExitCode;

use clap::Parser;
use enclose_agent::{run_agent, AgentArgs};
use enclose_core::exit::Exit;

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
            Exit::Success
        }
        Err(e) => {
            tracing::error!(agent_id = args.id, "{e:#}");
            Exit::Failure
        }
    }
    .into()
}
