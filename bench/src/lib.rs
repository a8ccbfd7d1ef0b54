//! enclose-bench: the loop, the processes and the transport of enclose, measured from
//! outside against Zenoh's own round trip in the same run. Not part of the product.
//!
//! - [`floor`]: Zenoh's round trip between two processes with our session settings.
//! - [`scenario`]: one run of the real binaries with a generated config, measured.
//! - [`probe`]: the bench's Zenoh client that times states and commands.
//! - [`procs`]: the child processes and their `/proc` samples.
//! - [`report`]: the tables (stdout, `bench/results/<date>.md` and `.csv`).

pub mod floor;
pub mod probe;
pub mod procs;
pub mod report;
pub mod scenario;
pub mod stats;
pub mod topology;

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use enclose_node::session::{DefaultRole, ZenohArgs};
use zenoh::Wait;

use crate::report::{Report, Row};
use crate::scenario::{AgentProgram, Bins, Clock, Spec};
use crate::stats::Dist;
use crate::topology::{Endpoints, Topology};

/// Command line of `enclose-bench`.
#[derive(Debug, Parser)]
#[command(
    name = "enclose-bench",
    version,
    about = "Benchmarks enclose's processes on loopback against Zenoh's own round trip.",
    args_conflicts_with_subcommands = true
)]
pub struct Args {
    /// The smoke run: smallest sizes, a few seconds each (under a minute in all).
    #[arg(long)]
    pub quick: bool,
    /// Seconds of each realtime run [default: 60, quick: 2].
    #[arg(long, value_name = "SECS", value_parser = enclose_core::args::positive_secs)]
    pub secs: Option<f64>,
    /// Steps of each lockstep run [default: 3000, quick: 200].
    #[arg(long)]
    pub steps: Option<u64>,
    /// Round trips timed for the floor [default: 5000, quick: 500].
    #[arg(long)]
    pub pings: Option<usize>,
    /// Agent counts of the lockstep runs [default: 2,4,8,16,32,64; quick: 2,8].
    #[arg(long, value_delimiter = ',')]
    pub lockstep_n: Vec<usize>,
    /// Agent counts of the realtime runs [default: 4,16,64; quick: 4].
    #[arg(long, value_delimiter = ',')]
    pub realtime_n: Vec<usize>,
    /// Target rates of the realtime runs, Hz [default: 100,500,1000; quick: 100].
    #[arg(long, value_delimiter = ',')]
    pub rates: Vec<f64>,
    /// Agent counts of the Python agent's realtime runs [default: 4,16; quick: none].
    #[arg(long, value_delimiter = ',')]
    pub python_n: Vec<usize>,
    /// Sections to run [default: all]: floor, lockstep, realtime, python, topology.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Folder of enclose-world, enclose-agent, enclose-monitor [default: next to this
    /// executable].
    #[arg(long, value_name = "DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Python interpreter with the agent kit (`pip install ./python`, which brings eclipse-zenoh).
    #[arg(long, env = "ENCLOSE_BENCH_PYTHON", default_value = "python3")]
    pub python: PathBuf,
    /// `ZENOH_RUNTIME` for every agent process (unset: Zenoh's defaults).
    #[arg(long, value_name = "RON")]
    pub agent_runtime: Option<String>,
    /// `ZENOH_RUNTIME` for the world process (unset: Zenoh's defaults).
    #[arg(long, value_name = "RON")]
    pub world_runtime: Option<String>,
    /// Folder for `<date>[-label].md` and `.csv` [default: bench/results].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run every lockstep and realtime row twice, side by side: Zenoh's default transport,
    /// then its low-latency one (`[transport] lowlatency`), each against its own floor.
    #[arg(long)]
    pub lowlatency: bool,
    /// Run enclose-agent as hosts of this many agents each (`enclose-agent --id 0,1,..`:
    /// a thread and a Zenoh session per agent, one Zenoh worker per process) instead of one
    /// process per agent.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub agents_per_process: u16,
    /// What the monitor records into recording.mcap in every run: `none`, `truth` (the
    /// state and telemetry) or `all` (observations and commands too).
    #[arg(long, value_name = "WHAT", default_value = "none")]
    pub record: enclose_core::config::Record,
    /// Keep the temp folder with every run's config, logs and outputs.
    #[arg(long)]
    pub keep: bool,
    /// Suffix of the result files and a note in them (e.g. `before`).
    #[arg(long)]
    pub label: Option<String>,
    /// Internal: the pong side of the floor measurement.
    #[command(subcommand)]
    pub command: Option<Sub>,
}

/// Subcommands (internal).
#[derive(Debug, Subcommand)]
pub enum Sub {
    /// Echo pings (the far side of the floor measurement); started by the bench itself.
    #[command(hide = true)]
    Pong {
        /// Keys are `bench/<tag>/ping` and `bench/<tag>/pong`.
        #[arg(long)]
        tag: String,
        /// Zenoh session settings.
        #[command(flatten)]
        zenoh: ZenohArgs,
    },
}

/// The sizes and durations of a suite, from the flags.
struct Plan {
    secs: f64,
    steps: u64,
    pings: usize,
    lockstep_n: Vec<usize>,
    realtime_n: Vec<usize>,
    rates: Vec<f64>,
    python_n: Vec<usize>,
    topology_n: usize,
}

impl Plan {
    fn from(args: &Args) -> Self {
        let q = args.quick;
        let or = |v: &Vec<usize>, full: &[usize], quick: &[usize]| {
            if !v.is_empty() {
                v.clone()
            } else if q {
                quick.to_vec()
            } else {
                full.to_vec()
            }
        };
        Self {
            secs: args.secs.unwrap_or(if q { 2.0 } else { 60.0 }),
            steps: args.steps.unwrap_or(if q { 200 } else { 3000 }),
            pings: args.pings.unwrap_or(if q { 500 } else { 5000 }),
            lockstep_n: or(&args.lockstep_n, &[2, 4, 8, 16, 32, 64], &[2, 8]),
            realtime_n: or(&args.realtime_n, &[4, 16, 64], &[4]),
            rates: if !args.rates.is_empty() {
                args.rates.clone()
            } else if q {
                vec![100.0]
            } else {
                vec![100.0, 500.0, 1000.0]
            },
            python_n: or(&args.python_n, &[4, 16], &[]),
            topology_n: if q { 2 } else { 8 },
        }
    }
}

/// Run the suite (or the pong side).
pub fn run(args: &Args) -> Result<()> {
    if let Some(Sub::Pong { tag, zenoh }) = &args.command {
        return floor::pong(zenoh, tag, Duration::from_secs(1));
    }
    let plan = Plan::from(args);
    let me = std::env::current_exe().context("locating enclose-bench")?;
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => me.parent().context("enclose-bench has no folder")?.into(),
    };
    let bins = Bins {
        world: bin_dir.join("enclose-world"),
        agent: bin_dir.join("enclose-agent"),
        monitor: bin_dir.join("enclose-monitor"),
    };
    for b in [&bins.world, &bins.agent, &bins.monitor] {
        if !b.is_file() {
            bail!(
                "{} not found: build them first (`cargo build --release -p enclose -p enclose-bench`) or pass --bin-dir",
                b.display()
            );
        }
    }
    let mut tmp = tempfile::Builder::new()
        .prefix("enclose-bench-")
        .tempdir()
        .context("making a temp dir")?;
    let outcome = suite(args, &plan, &me, &bins, tmp.path());
    if outcome.is_err() || args.keep {
        // Keep the configs and logs of a failed run for a look.
        tmp.disable_cleanup(true);
        tracing::info!("runs kept in {}", tmp.path().display());
    }
    outcome
}

/// Every section of the plan, in `dir`.
fn suite(
    args: &Args,
    plan: &Plan,
    me: &std::path::Path,
    bins: &Bins,
    dir: &std::path::Path,
) -> Result<()> {
    let want = |s: &str| args.only.is_empty() || args.only.iter().any(|o| o == s);
    let env = |runtime: &Option<String>| -> Vec<(String, String)> {
        runtime
            .iter()
            .map(|r| ("ZENOH_RUNTIME".to_string(), r.clone()))
            .collect()
    };
    let mut suite = Suite {
        plan,
        bins,
        dir,
        report: Report::new(
            args.quick,
            args.label.clone(),
            &args.agent_runtime,
            &args.world_runtime,
        ),
        agent_env: env(&args.agent_runtime),
        per_process: usize::from(args.agents_per_process),
        record: match args.record {
            enclose_core::config::Record::All => "all",
            enclose_core::config::Record::Truth => "truth",
            enclose_core::config::Record::None => "none",
        },
        world_env: env(&args.world_runtime),
    };
    // Fail now rather than after the other sections if the Python agent cannot run.
    if want("python") && !plan.python_n.is_empty() {
        check_python(&args.python)?;
    }
    // The floors first, so that every ratio of this run has its own floor.
    let floors = floors(me, dir, plan.pings, args.lowlatency, &mut suite.report)?;
    if want("lockstep") {
        suite.lockstep(&floors)?;
    }
    if want("realtime") {
        suite.realtime(AgentProgram::Ours, &plan.realtime_n, &floors)?;
    }
    if want("python") && !plan.python_n.is_empty() {
        suite.python(&args.python, &floors[..1])?;
    }
    if want("topology") {
        suite.topologies(me)?;
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/results")));
    let (md, csv) = suite.report.write(&out)?;
    #[allow(clippy::print_stdout)]
    {
        println!("{}", suite.report.markdown());
    }
    tracing::info!("wrote {} and {}", md.display(), csv.display());
    Ok(())
}

/// What every section of one suite run shares: the plan, the binaries, the folder, the
/// report being filled, and the environment of the agents and the world.
struct Suite<'a> {
    plan: &'a Plan,
    bins: &'a Bins,
    dir: &'a std::path::Path,
    report: Report,
    agent_env: Vec<(String, String)>,
    world_env: Vec<(String, String)>,
    per_process: usize,
    record: &'static str,
}

impl Suite<'_> {
    fn spec(&self, n: usize, clock: Clock, topology: Topology, agent: AgentProgram) -> Spec {
        Spec {
            n,
            clock,
            topology,
            agent,
            agent_env: self.agent_env.clone(),
            world_env: self.world_env.clone(),
            per_process: self.per_process,
            record: self.record,
        }
    }

    /// Lockstep at every size, on every transport with its floor.
    fn lockstep(&mut self, floors: &[(Topology, Dist)]) -> Result<()> {
        for &n in &self.plan.lockstep_n {
            for (topology, floor) in floors {
                let clock = Clock::Lockstep {
                    steps: self.plan.steps,
                };
                let s = self.spec(n, clock, *topology, AgentProgram::Ours);
                tracing::info!(n, topology = topology.name(), "lockstep");
                let o = scenario::run(&s, self.bins, self.dir, None)?;
                self.report.push(Row::run("lockstep", &o, Some(floor)));
            }
        }
        Ok(())
    }

    /// Realtime at every rate and size, with `agent`, on every transport in `floors`.
    fn realtime(
        &mut self,
        agent: AgentProgram,
        sizes: &[usize],
        floors: &[(Topology, Dist)],
    ) -> Result<()> {
        let secs = self.plan.secs;
        for &hz in &self.plan.rates {
            for &n in sizes {
                for (topology, floor) in floors {
                    tracing::info!(
                        n,
                        hz,
                        agent = agent.name(),
                        topology = topology.name(),
                        secs,
                        "realtime"
                    );
                    let s = self.spec(n, Clock::Realtime { hz, secs }, *topology, agent.clone());
                    let o = scenario::run(&s, self.bins, self.dir, None)?;
                    self.report.push(Row::run("realtime", &o, Some(floor)));
                }
            }
        }
        Ok(())
    }

    /// The kit's Controller 1 example (what a researcher writing a law in Python runs), then
    /// the same run with both programs at 100 Hz: the kit against enclose-agent under the
    /// same load.
    fn python(&mut self, python: &std::path::Path, floors: &[(Topology, Dist)]) -> Result<()> {
        let script = PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../python/examples/controller1.py"
        ));
        let program = AgentProgram::Python {
            python: python.to_path_buf(),
            script: script.clone(),
        };
        let sizes = self.plan.python_n.clone();
        self.realtime(program, &sizes, floors)?;
        let secs = self.plan.secs;
        let mixed = self.spec(
            4,
            Clock::Realtime { hz: 100.0, secs },
            Topology::PeerToPeer,
            AgentProgram::Mixed {
                python: python.to_path_buf(),
                script,
            },
        );
        tracing::info!(n = 4, hz = 100, secs, "realtime, python and enclose-agent");
        let o = scenario::run(&mixed, self.bins, self.dir, None)?;
        let (python, ours) = o.latency_by_program.unwrap_or_default();
        self.report.push(Row::part(&o, "python (same run)", python));
        self.report
            .push(Row::part(&o, "enclose-agent (same run)", ours));
        Ok(())
    }

    /// Lockstep peer to peer, over a Unix socket and through a router, each with its floor.
    fn topologies(&mut self, me: &std::path::Path) -> Result<()> {
        let port = procs::free_port()?;
        let router_ep = format!("tcp/127.0.0.1:{port}");
        let router_args = ZenohArgs {
            mode: Some("router".into()),
            listen: vec![router_ep.clone()],
            ..ZenohArgs::default()
        };
        let router = router_args
            .open(DefaultRole::Listener, Duration::from_secs(5))
            .context("opening the bench's router session")?;
        let n = self.plan.topology_n;
        for topology in [Topology::PeerToPeer, Topology::UnixSocket, Topology::Router] {
            let ep = (topology == Topology::Router).then_some(router_ep.as_str());
            let f = measure_floor(me, topology, self.dir, ep, self.plan.pings)?;
            self.report.push(Row::floor(topology, &f));
            let clock = Clock::Lockstep {
                steps: self.plan.steps,
            };
            let s = self.spec(n, clock, topology, AgentProgram::Ours);
            tracing::info!(topology = topology.name(), n, "lockstep");
            let o = scenario::run(&s, self.bins, self.dir, ep)?;
            self.report.push(Row::run("topology", &o, Some(&f)));
        }
        if let Err(e) = router.close().wait() {
            tracing::debug!("closing the router: {e}");
        }
        Ok(())
    }
}

/// The floor of peer-to-peer TCP, and with `lowlatency` that of the low-latency transport
/// too: the transports each lockstep and realtime row runs on, with their floors.
fn floors(
    me: &std::path::Path,
    dir: &std::path::Path,
    pings: usize,
    lowlatency: bool,
    report: &mut Report,
) -> Result<Vec<(Topology, Dist)>> {
    let mut transports = vec![Topology::PeerToPeer];
    if lowlatency {
        transports.push(Topology::LowLatency);
    }
    let mut floors = Vec::new();
    for topology in transports {
        let f = measure_floor(me, topology, dir, None, pings)?;
        report.push(Row::floor(topology, &f));
        floors.push((topology, f));
    }
    Ok(floors)
}

/// The floor over `topology`: a pong child process, the ping side here.
fn measure_floor(
    me: &std::path::Path,
    topology: Topology,
    dir: &std::path::Path,
    router: Option<&str>,
    pings: usize,
) -> Result<Dist> {
    static FLOOR: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let i = FLOOR.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tag = format!("floor-{}-{i}", std::process::id());
    let fdir = dir.join(&tag);
    std::fs::create_dir_all(&fdir)?;
    let ep = Endpoints::new(topology, &fdir, router)?;
    let session = ep
        .world
        .open(DefaultRole::Listener, Duration::from_secs(10))
        .context("opening the ping session")?;
    let mut procs = procs::Procs::new(&fdir)?;
    let mut pong = Command::new(me);
    pong.args(["pong", "--tag", &tag])
        .args(topology::zenoh_flags(&ep.client));
    procs.spawn("pong", procs::Kind::Agent, pong)?;
    tracing::info!(topology = topology.name(), pings, "floor");
    let (d, _) = floor::ping(&session, &tag, pings)?;
    if let Err(e) = session.close().wait() {
        tracing::debug!("closing the ping session: {e}");
    }
    procs.wait_all(Duration::from_secs(20))?;
    Ok(d)
}

fn check_python(python: &std::path::Path) -> Result<()> {
    let out = Command::new(python)
        .args(["-c", "import zenoh, enclose_kit"])
        .output()
        .with_context(|| format!("running {}", python.display()))?;
    if !out.status.success() {
        bail!(
            "{} cannot import zenoh and enclose_kit: `pip install ./python` (or pass --python, or leave out the python section with --only): {}",
            python.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(())
}
