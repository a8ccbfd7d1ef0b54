//! `enclose run CONFIG`: one world, N agents and a monitor as separate processes.
//!
//! [`launch`] reads as the run goes: [`plan`] who takes part and how, [`start`] them under
//! a [`Supervisor`] ([`running`]), [`wait`] for the monitor's verdict while the supervisor
//! carries out the process faults, [`shut_down`] what is left, and give the [`verdict`]
//! ([`ending`]).

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::{default_run_dir, valid_name, Config, Hosts as NetworkHosts};
use enclose_core::exit::{Exit, Usage};
use enclose_core::faults::FaultKind;
use enclose_core::keys::Keys;
use enclose_node::session::{DefaultRole, ZenohArgs};

mod ending;
mod running;

use crate::check;
use crate::children;
use crate::netns::Hosts;
use crate::process_faults::Schedule;
use crate::revive::MonitorRevival;
use crate::say::say;
use crate::supervisor::{Binaries, Lineup, Supervisor};
use ending::{shut_down, verdict, wait};
use running::{Progress, Running};

/// Arguments of `enclose run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The run's config (TOML); see configs/ for examples.
    pub config: PathBuf,
    /// Folder for everything the run writes [default: runs/<name>-<UTC time>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Swarm name for the keys [default: <name>-<launcher pid>, unique on this machine].
    #[arg(long)]
    pub swarm: Option<String>,
    /// Loopback port the world listens on [default: a free one].
    #[arg(long)]
    pub port: Option<u16>,
    /// Give up (and stop every process) after this many seconds.
    #[arg(long, value_name = "SECS", value_parser = enclose_core::args::positive_secs)]
    pub timeout: Option<f64>,
    /// Do not forward the monitor's progress lines (the one that says where `--foxglove`
    /// serves is still said).
    #[arg(long, short)]
    pub quiet: bool,
    /// Run through an existing Zenoh router (stock `zenohd` or `enclose router`) at
    /// ENDPOINT: every process, the world included, is a client of it.
    #[arg(long, value_name = "ENDPOINT", conflicts_with_all = ["local_router", "port"])]
    pub router: Option<String>,
    /// Start an `enclose router` of our own on a free loopback port and run through it
    /// (implied when the config declares a `router-restart` fault).
    #[arg(long)]
    pub local_router: bool,
    /// Show the live terminal view (invariants, faults, agents) instead of progress lines;
    /// `q` stops the run. Needs a terminal: otherwise the plain lines are shown.
    #[arg(long)]
    pub tui: bool,
    /// Serve the run live to Foxglove at ADDR (the monitor's `--foxglove`) [default ADDR:
    /// 127.0.0.1:8765, Foxglove's "Open connection" default; port 0 picks a free one].
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = enclose_monitor::foxglove::live::DEFAULT_ADDR)]
    pub foxglove: Option<std::net::SocketAddr>,
    /// Run agent K with PROGRAM instead of enclose-agent, e.g.
    /// `--agent '2=python3 python/examples/controller1.py'` (a law of your own; repeatable).
    /// PROGRAM is split on spaces and given `--id K --swarm S --connect ENDPOINT`.
    #[arg(long, value_name = "K=PROGRAM", value_parser = parse_agent_program)]
    pub agent: Vec<(usize, Vec<String>)>,
    /// Run the agents as hosts of K each (`enclose-agent --id a,b,..`): less CPU per lockstep
    /// tick (BENCHMARKS.md); refused with agent crash or pause faults; not for fast realtime.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub agents_per_process: u16,
}

/// `K=PROGRAM ARGS...` of `--agent`.
fn parse_agent_program(s: &str) -> Result<(usize, Vec<String>), String> {
    let (k, program) = s.split_once('=').ok_or_else(|| {
        format!("`{s}`: expected K=PROGRAM, e.g. `2=python3 python/examples/controller1.py`")
    })?;
    let k = k
        .trim()
        .parse()
        .map_err(|_| format!("`{k}` is not an agent id (0, 1, ...)"))?;
    let words: Vec<String> = program.split_whitespace().map(str::to_string).collect();
    if words.is_empty() {
        return Err(format!("`{s}`: no program after `=`"));
    }
    Ok((k, words))
}

/// A free TCP port on loopback: bind port 0, read it, release it.
fn free_port() -> Result<u16> {
    let l = TcpListener::bind("127.0.0.1:0").context("finding a free loopback port")?;
    Ok(l.local_addr()?.port())
}

/// The sibling binary `name` next to our own executable.
fn sibling(name: &str) -> Result<PathBuf> {
    let me = std::env::current_exe().context("locating the enclose executable")?;
    let path = me.with_file_name(name);
    if !path.exists() {
        bail!(
            "{} not found next to {}: build the whole workspace (`cargo build --release`)",
            name,
            me.display()
        );
    }
    Ok(path)
}

/// Validate the config and the arguments, then run.
pub fn run(args: &RunArgs) -> Result<Exit> {
    let (config, _) = check::load(&args.config)?;
    if let Some(s) = &args.swarm {
        if !valid_name(s) {
            return Err(Usage(format!(
                "--swarm `{s}` must be 1-64 ASCII letters, digits, `-` or `_`"
            ))
            .into());
        }
    }
    launch(args, &config)
}

/// One run, from plan to verdict.
fn launch(args: &RunArgs, config: &Config) -> Result<Exit> {
    let lineup = plan(args, config)?;
    let started = Instant::now();
    let deadline = args.timeout.map(|s| started + Duration::from_secs_f64(s));
    let mut run = start(args, config, lineup)?;
    let mut waited = wait(&mut run, deadline);
    shut_down(&mut run, &mut waited)?;
    Ok(verdict(&waited, started.elapsed(), run.sup.lineup()))
}

/// Who takes part in the run and how each is started; says so, and makes the run's folder.
fn plan(args: &RunArgs, config: &Config) -> Result<Lineup> {
    let n = config.n_agents();
    let swarm = args
        .swarm
        .clone()
        .unwrap_or_else(|| format!("{}-{}", config.name, std::process::id()));
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&config.name, std::time::SystemTime::now()));
    let logs = out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let declares = |kind: fn(&FaultKind) -> bool| config.faults.iter().any(|f| kind(&f.kind));
    let (mut endpoint, local_router) =
        meeting_point(args, declares(|k| matches!(k, FaultKind::RouterRestart)))?;
    let programs = agent_programs(args, n)?;
    let per_process = usize::from(args.agents_per_process);
    let netns = hosts(args, config, per_process)?;
    let mut watch_at = endpoint.clone();
    if let Some(h) = &netns {
        (endpoint, watch_at) = (h.endpoint(), h.launcher_endpoint());
    }
    if per_process > 1 && !programs.is_empty() {
        return Err(Usage(format!("--agents-per-process {per_process} hosts enclose-agents only: drop it or --agent K=PROGRAM")).into());
    }
    if per_process > 1 && Schedule::new(config).acts_on_agents() {
        return Err(Usage(format!("--agents-per-process {per_process}: the config's [[faults]] crash, pause or cut the links of agent processes, which needs one process per agent; drop --agents-per-process")).into());
    }
    let binaries = Binaries {
        world: sibling("enclose-world")?,
        agent: sibling("enclose-agent")?,
        monitor: sibling("enclose-monitor")?,
        enclose: std::env::current_exe().context("locating the enclose executable")?,
    };
    say(&format!(
        "enclose: run `{}`: {n} agents, law {}, {:?}, {} steps of {} s; swarm {swarm} on {endpoint}{}{}; writing {}; watch it live with `{}`",
        config.name,
        config.law.name(),
        config.clock.mode,
        config.clock.steps,
        config.clock.dt_secs,
        match (local_router, &args.router) {
            (true, _) => " (through a router of our own)",
            (false, Some(_)) => " (through the router there)",
            _ => "",
        },
        match &netns {
            Some(h) => format!(" (network-namespace hosts {}*)", h.stem()),
            None => String::new(),
        },
        out.display(),
        watch_command(&swarm, &watch_at, config.transport.lowlatency)
    ));
    Ok(Lineup {
        binaries,
        config: args.config.clone(),
        n_agents: n,
        local_router,
        injector: declares(|k| matches!(k, FaultKind::Garbage { .. })),
        via_router: local_router || args.router.is_some(),
        swarm,
        endpoint,
        out,
        logs,
        lowlatency: config.transport.lowlatency,
        programs,
        foxglove: args.foxglove,
        per_process,
        netns,
    })
}

/// The run's network-namespace hosts, when the config asks for them (`[network] hosts =
/// "netns"`): one per agent process and one for the rest.
fn hosts(args: &RunArgs, config: &Config, per_process: usize) -> Result<Option<Arc<Hosts>>> {
    if config.network.hosts != NetworkHosts::Netns {
        return Ok(None);
    }
    if args.router.is_some() {
        return Err(Usage("--router: a run on network-namespace hosts (`[network] hosts = \"netns\"`) has its router, if any, on its own core host: drop --router (--local-router starts one there)".into()).into());
    }
    if args.foxglove.is_some() {
        return Err(Usage("--foxglove: the monitor of a run on network-namespace hosts (`[network] hosts = \"netns\"`) is on a host of its own, out of this machine's reach: drop --foxglove, or `[network]` to run on loopback".into()).into());
    }
    let first_ids: Vec<usize> = (0..config.n_agents()).step_by(per_process).collect();
    Ok(Some(Arc::new(Hosts::new(&first_ids)?)))
}

/// Where the run's processes meet, and whether the launcher starts a router of its own
/// there (`--local-router`, or implied by a `router-restart` fault, `restarts_router`): the
/// given `--router`, else loopback on `--port` or a free port.
fn meeting_point(args: &RunArgs, restarts_router: bool) -> Result<(String, bool)> {
    if restarts_router && args.router.is_some() {
        bail!("the config declares a `router-restart` fault, which needs a router of the launcher's own: drop --router (--local-router is implied)");
    }
    let local_router = args.local_router || restarts_router;
    let endpoint = match &args.router {
        Some(e) => e.clone(),
        None => format!(
            "tcp/127.0.0.1:{}",
            match args.port {
                Some(p) => p,
                None => free_port()?,
            }
        ),
    };
    Ok((endpoint, local_router))
}

/// The programs `--agent K=PROGRAM` runs in place of enclose-agent, by agent id (each of
/// the run's `n` agents at most once).
fn agent_programs(args: &RunArgs, n: usize) -> Result<BTreeMap<usize, Vec<String>>> {
    let mut programs = BTreeMap::new();
    for (k, program) in &args.agent {
        if *k >= n {
            bail!(
                "--agent {k}=...: the run has agents 0 to {} ({n} in [swarm] initial)",
                n - 1
            );
        }
        if programs.insert(*k, program.clone()).is_some() {
            bail!("--agent {k}=... is given twice");
        }
    }
    Ok(programs)
}

/// The `enclose watch` command line that shows this run live, from this machine.
fn watch_command(swarm: &str, endpoint: &str, lowlatency: bool) -> String {
    format!(
        "enclose watch --swarm {swarm} --connect {endpoint}{}",
        if lowlatency { " --lowlatency" } else { "" }
    )
}

/// Start every process, follow the ticks if the fault plan acts on them, and show the
/// terminal view if asked.
fn start(args: &RunArgs, config: &Config, lineup: Lineup) -> Result<Running> {
    let schedule = Schedule::new(config);
    // With process faults the monitor starts only once the launcher follows the ticks: the
    // world starts tick 0 only once a monitor listens, so no tick a fault acts on can pass
    // before the launcher hears it (a 400-tick run at 3000 ticks/s ended before the
    // follower had joined, and its pause never happened).
    let follow = !schedule.is_empty();
    let mut sup = Supervisor::start(lineup, follow)?;
    let (swarm, endpoint) = (sup.lineup().swarm.clone(), sup.lineup().launcher_endpoint());
    let swarm = swarm.as_str();
    let zenoh = ZenohArgs {
        connect: vec![endpoint.to_string()],
        lowlatency: config.transport.lowlatency,
        ..Default::default()
    };
    if follow {
        let wait = config.clock.startup_timeout;
        let following = follow_ticks(sup.sender(), swarm, &zenoh, wait);
        match following.recv_timeout(wait) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => bail!("the fault plan cannot follow the run: {e}"),
            Err(_) => bail!(
                "the fault plan could not follow the run within clock.startup_timeout_s ({} s)",
                wait.as_secs_f64()
            ),
        }
        sup.start_monitor()?;
    }
    let note = Arc::new(Mutex::new(None));
    let tui = if args.tui {
        if std::io::stdout().is_terminal() {
            Some(start_tui(sup.sender(), swarm, &zenoh, note.clone())?)
        } else {
            tracing::warn!("--tui needs a terminal on stdout: showing plain progress lines");
            None
        }
    } else {
        None
    };
    let progress = Progress {
        quiet: args.quiet || tui.is_some(),
        note: tui.is_some().then_some(note),
    };
    Ok(Running {
        sup,
        schedule,
        tui,
        progress,
        revival: MonitorRevival::new(&config.monitor),
    })
}

/// Follow the world's ticks from a thread of our own, as [`crate::supervisor::Event::Tick`]s: the process
/// faults act on them. The session lives as long as the launcher. The receiver says once
/// when the subscription is declared, or why it could not be.
fn follow_ticks(
    tx: Sender<children::Event>,
    swarm: &str,
    zenoh: &ZenohArgs,
    connect_wait: Duration,
) -> std::sync::mpsc::Receiver<Result<(), String>> {
    let (zenoh, lowlatency) = (zenoh.clone(), zenoh.lowlatency);
    let swarm = swarm.to_string();
    let (ready, following) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let subscribed = (|| {
            let keys = Keys::new(&swarm).map_err(|e| e.to_string())?;
            let session = zenoh
                .open(DefaultRole::Connector, connect_wait)
                .map_err(|e| e.to_string())?;
            // The world's key is in its manifest: join the run like any process.
            let joined = enclose_node::join::join_run(
                &session,
                &keys,
                Instant::now() + connect_wait,
                lowlatency,
            )
            .map_err(|e| e.to_string())?;
            let sub =
                enclose_node::liveliness::follow_ticks(&session, &keys, &joined, move |t, _| {
                    let _ = tx.send(children::Event::Tick(t));
                })
                .map_err(|e| e.to_string())?;
            Ok((session, sub))
        })();
        match subscribed {
            Ok(_kept) => {
                let _ = ready.send(Ok(()));
                loop {
                    std::thread::park();
                }
            }
            Err(e) => {
                let _ = ready.send(Err(e));
            }
        }
    });
    following
}

/// The terminal view in a thread of its own, following the monitor's status, with `note`'s
/// line at its top; `q` in it interrupts the run like Ctrl-C. Set the flag to close it.
fn start_tui(
    tx: Sender<children::Event>,
    swarm: &str,
    zenoh: &ZenohArgs,
    note: Arc<Mutex<Option<String>>>,
) -> Result<(Arc<AtomicBool>, std::thread::JoinHandle<()>)> {
    let (session, statuses) = crate::watch::follow(zenoh, swarm)?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let view = std::thread::spawn(move || {
        match crate::watch::show(&statuses, &flag, &note) {
            Ok(true) => {
                let _ = tx.send(children::Event::Interrupt);
            }
            Ok(false) => {}
            Err(e) => tracing::warn!("the terminal view failed: {e:#}"),
        }
        drop(session);
    });
    Ok((stop, view))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_watch_command_names_the_runs_swarm_and_endpoint() {
        assert_eq!(
            watch_command("ex1-42", "tcp/127.0.0.1:7447", false),
            "enclose watch --swarm ex1-42 --connect tcp/127.0.0.1:7447"
        );
        assert!(watch_command("s", "tcp/127.0.0.1:7447", true).ends_with(" --lowlatency"));
    }
}
