//! `enclose-monitor`: see the library docs; its exit codes are [`Exit`]'s.

use std::process::ExitCode;

use clap::Parser;
use enclose_core::exit::Exit;
use enclose_monitor::{run_monitor, MonitorArgs, Outcome};

fn main() -> ExitCode {
    enclose_node::logging::init("info");
    let args = MonitorArgs::parse();
    match run_monitor(&args) {
        Ok(Outcome::Pass) => Exit::Success,
        Ok(Outcome::Fail) => Exit::Failure,
        Err(e) => {
            tracing::error!("{e:#}");
            Exit::RunError
        }
    }
    .into()
}
