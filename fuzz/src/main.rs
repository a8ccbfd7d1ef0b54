//! `enclose-fuzz`: every decoder of enclose against millions of structured and mutated
//! inputs, in process. For each input it checks that the decoder does not panic, accepts
//! what is valid (decoding to exactly what was encoded), rejects what is not, accepts
//! nothing that is not valid and canonical, and allocates no more than [`ALLOC_LIMIT`]
//! bytes while it decodes (a counting global allocator measures it). Exits
//! [`Exit::Success`] when every check held, [`Exit::Failure`] otherwise.
//!
//! ```sh
//! cargo run --release -p enclose-fuzz -- --iterations 10000000
//! ```

mod gen;
mod mutate;
mod target;

use std::alloc::System;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use enclose_core::exit::Exit;
use enclose_core::keys::Keys;
use enclose_core::wire::Limits;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

use target::{Expect, ExternalTarget, ManifestTarget, Sealed, StatusTarget, Target, Verdict};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// The most one decode may allocate, bytes, plus [`ALLOC_PER_BYTE`] per input byte.
pub const ALLOC_LIMIT: usize = 16 * 1024;
/// Allocation allowed per input byte (a decoded vector of points takes 16 bytes for each
/// 16 bytes of input; a config string one for one).
pub const ALLOC_PER_BYTE: usize = 4;

/// Command-line arguments.
#[derive(Debug, Parser)]
#[command(
    name = "enclose-fuzz",
    version,
    about = "Fuzz every decoder of enclose in process: structured and mutated inputs, no panic, only valid messages accepted, bounded allocation."
)]
struct Args {
    /// Inputs per decoder.
    #[arg(long, default_value_t = 10_000_000)]
    iterations: u64,
    /// Seed of the inputs.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Agents in the run the messages belong to.
    #[arg(long, default_value_t = 8)]
    agents: usize,
    /// Only these decoders (comma-separated names).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
}

/// What came of one decoder's inputs.
#[derive(Debug, Default)]
struct Tally {
    inputs: u64,
    accepted: u64,
    rejected: u64,
    panics: u64,
    /// Expected accepted, rejected.
    false_rejects: u64,
    /// Expected rejected (or not valid and canonical), accepted.
    false_accepts: u64,
    max_alloc: usize,
    max_alloc_input: usize,
    over_limit: u64,
    first_failure: Option<String>,
}

fn hex(b: &[u8]) -> String {
    b.iter().take(96).map(|x| format!("{x:02x}")).collect()
}

fn fuzz(target: &mut dyn Target, iterations: u64, rng: &mut ChaCha8Rng) -> Tally {
    let mut t = Tally::default();
    let progress_every = (iterations / 10).max(1);
    for i in 0..iterations {
        let (bytes, expect) = target.input(rng);
        let region = Region::new(GLOBAL);
        let verdict =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| target.decode(&bytes)));
        let allocated = region.change().bytes_allocated;
        t.inputs += 1;
        if allocated > t.max_alloc {
            t.max_alloc = allocated;
            t.max_alloc_input = bytes.len();
        }
        let failed = |what: &str, t: &mut Tally| {
            if t.first_failure.is_none() {
                t.first_failure = Some(format!(
                    "{what}: input {} bytes {}",
                    bytes.len(),
                    hex(&bytes)
                ));
            }
        };
        if allocated > ALLOC_LIMIT + ALLOC_PER_BYTE * bytes.len() {
            t.over_limit += 1;
            failed(&format!("allocated {allocated} bytes"), &mut t);
        }
        match verdict {
            Err(_) => {
                t.panics += 1;
                failed("panicked", &mut t);
            }
            Ok(Verdict::Rejected) => {
                t.rejected += 1;
                if expect == Expect::Accept {
                    t.false_rejects += 1;
                    failed("a valid message was rejected", &mut t);
                }
            }
            Ok(Verdict::Accepted { faithful }) => {
                t.accepted += 1;
                if expect == Expect::Reject || !faithful {
                    t.false_accepts += 1;
                    failed("an invalid or non-canonical message was accepted", &mut t);
                }
            }
        }
        if (i + 1) % progress_every == 0 {
            eprint!("\r  {}: {}%", target.name(), (i + 1) * 100 / iterations);
        }
    }
    eprintln!();
    t
}

// The table on stdout is this program's output.
#[allow(clippy::print_stdout)]
fn main() -> ExitCode {
    let args = Args::parse();
    // A panic is counted, not printed 10 million times.
    std::panic::set_hook(Box::new(|_| {}));
    let limits = Limits {
        n_agents: args.agents.max(1),
        steps: 2000,
    };
    let keys = Keys::new("fuzz").expect("a valid swarm name");
    let mut targets: Vec<Box<dyn Target>> = vec![
        Box::new(Sealed::new(
            "observation",
            keys.obs(1),
            limits,
            Box::new(gen::observation),
            Box::new(gen::bad_observation),
        )),
        Box::new(Sealed::new(
            "command",
            keys.cmd(1),
            limits,
            Box::new(|r, l| gen::command(r, l, 1)),
            Box::new(|r, l, h| gen::bad_command(r, l, 1, h)),
        )),
        Box::new(Sealed::new(
            "state",
            keys.state(),
            limits,
            Box::new(gen::state),
            Box::new(gen::bad_state),
        )),
        Box::new(ManifestTarget::new(limits)),
        Box::new(ExternalTarget),
        Box::new(StatusTarget::new()),
    ];
    targets.retain(|t| args.only.is_empty() || args.only.iter().any(|o| o == t.name()));
    if targets.is_empty() {
        eprintln!("error: --only names no decoder (observation, command, state, manifest, external-target, status)");
        return Exit::Usage.into();
    }
    println!("| decoder | inputs | accepted | rejected | panics | false accepts | false rejects | max alloc (input) | over limit | s |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut ok = true;
    for target in &mut targets {
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
        let started = Instant::now();
        let t = fuzz(target.as_mut(), args.iterations, &mut rng);
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} B ({} B) | {} | {:.1} |",
            target.name(),
            t.inputs,
            t.accepted,
            t.rejected,
            t.panics,
            t.false_accepts,
            t.false_rejects,
            t.max_alloc,
            t.max_alloc_input,
            t.over_limit,
            started.elapsed().as_secs_f64()
        );
        if let Some(f) = &t.first_failure {
            ok = false;
            println!("  FAILED, first: {f}");
        }
    }
    if ok { Exit::Success } else { Exit::Failure }.into()
}
