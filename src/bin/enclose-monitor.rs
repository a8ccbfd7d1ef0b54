//! `enclose-monitor`: see the library docs. Exit code 0 when every invariant held, 1 when
//! one did not (or the run ended early), 2 for bad usage, 3 when the run could not be watched.

use std::process::ExitCode;

use clap::Parser;
use enclose_monitor::{run_monitor, MonitorArgs, Outcome};

fn main() -> ExitCode {
    enclose_core::logging::init("info");
    let args = MonitorArgs::parse();
    match run_monitor(&args) {
        Ok(Outcome::Pass) => ExitCode::SUCCESS,
        Ok(Outcome::Fail) => ExitCode::from(1),
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::from(3)
        }
    }
}
