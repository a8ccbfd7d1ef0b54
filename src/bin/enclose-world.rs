//! `enclose-world CONFIG`: see the library docs; its exit codes are [`Exit`]'s.

use std::process::ExitCode;

use clap::Parser;
use enclose_core::exit::Exit;
use enclose_world::{load_config, run_world, with_transport, WorldArgs};

fn main() -> ExitCode {
    enclose_node::logging::init("info");
    let args = WorldArgs::parse();
    let loaded = load_config(&args.config)
        .and_then(|(config, text)| Ok((with_transport(args, &config)?, config, text)));
    let (args, config, text) = match loaded {
        Ok(c) => c,
        Err(e) => {
            tracing::error!("{e:#}");
            return Exit::Usage.into();
        }
    };
    match run_world(&args, &config, &text) {
        Ok(summary) => {
            tracing::info!(
                ticks = summary.ticks,
                wall_secs = summary.wall_secs,
                "run complete"
            );
            Exit::Success
        }
        Err(e) => {
            tracing::error!("{e:#}");
            Exit::Failure
        }
    }
    .into()
}
