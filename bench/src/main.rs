//! `enclose-bench`: benchmarks of the enclose processes against Zenoh's own round trip.
//!
//! Not part of the product. It starts the real release binaries (found next to its own
//! executable, or in `--bin-dir`) on loopback, measures them from outside, and prints and
//! writes a table (`bench/results/<date>.md` and `.csv`). See BENCHMARKS.md.

use std::process::ExitCode;

use clap::Parser;
use enclose_core::exit::Exit;

fn main() -> ExitCode {
    let args = enclose_bench::Args::parse();
    enclose_node::logging::init("info");
    match enclose_bench::run(&args) {
        Ok(()) => Exit::Success,
        Err(e) => {
            tracing::error!("{e:#}");
            Exit::Failure
        }
    }
    .into()
}
