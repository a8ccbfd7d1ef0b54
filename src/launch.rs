//! `enclose run CONFIG`: one world, N agents and a monitor as separate processes.
//!
//! [`launch`] reads as the run goes: [`plan`] who takes part and how, [`start`] them under
//! a [`Supervisor`], [`wait`] for the monitor's verdict while the supervisor carries out
//! the process faults, [`shut_down`] what is left, and give the [`verdict`].

use std::io::IsTerminal;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::{default_run_dir, valid_name, Config};
use enclose_core::exit::{Exit, Usage};
use enclose_core::faults::FaultKind;
use enclose_core::keys::Keys;
use enclose_node::session::{DefaultRole, ZenohArgs};

use crate::check;
use crate::children;
use crate::process_faults::{Process, Schedule};
use crate::say::say;
use crate::supervisor::{Binaries, Event, Lineup, Status, Supervisor};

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
    let restarts_router = declares(|k| matches!(k, FaultKind::RouterRestart));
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
    let mut programs = std::collections::BTreeMap::new();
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
    let per_process = usize::from(args.agents_per_process);
    if per_process > 1 && !programs.is_empty() {
        return Err(Usage(format!("--agents-per-process {per_process} hosts enclose-agents only: drop it or --agent K=PROGRAM")).into());
    }
    if per_process > 1 && Schedule::new(config).acts_on_agents() {
        return Err(Usage(format!("--agents-per-process {per_process}: the config's [[faults]] crash or pause agent processes, which needs one process per agent; drop --agents-per-process")).into());
    }
    let binaries = Binaries {
        world: sibling("enclose-world")?,
        agent: sibling("enclose-agent")?,
        monitor: sibling("enclose-monitor")?,
        enclose: std::env::current_exe().context("locating the enclose executable")?,
    };
    say(&format!(
        "enclose: run `{}`: {n} agents, law {}, {:?}, {} steps of {} s; swarm {swarm} on {endpoint}{}; writing {}; watch it live with `{}`",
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
        out.display(),
        watch_command(&swarm, &endpoint, config.transport.lowlatency)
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
    })
}

/// The `enclose watch` command line that shows this run live, from this machine.
fn watch_command(swarm: &str, endpoint: &str, lowlatency: bool) -> String {
    format!(
        "enclose watch --swarm {swarm} --connect {endpoint}{}",
        if lowlatency { " --lowlatency" } else { "" }
    )
}

/// A run under way.
struct Running {
    sup: Supervisor,
    schedule: Schedule,
    /// The terminal view, if shown: its stop flag and its thread.
    tui: Option<(Arc<AtomicBool>, std::thread::JoinHandle<()>)>,
    progress: Progress,
}

/// Where the monitor's progress lines go.
#[derive(Debug, Clone)]
struct Progress {
    /// Nowhere (`--quiet`, or the terminal view shows the run), but for the line that says
    /// where Foxglove can connect.
    quiet: bool,
    /// The terminal view's note, when it shows the run: the Foxglove line goes there.
    note: Option<Arc<Mutex<Option<String>>>>,
}

impl Progress {
    /// Forward one of the monitor's progress lines. The one that says where its Foxglove
    /// server is (`foxglove: serving ws://...`) is what a user needs to connect, so it is
    /// said even when the others are not: into the terminal view when it shows the run.
    fn line(&self, line: String) {
        let foxglove = line.starts_with("foxglove:");
        match &self.note {
            Some(note) if foxglove => *note.lock().unwrap_or_else(|p| p.into_inner()) = Some(line),
            _ if foxglove || !self.quiet => say(&format!("  {line}")),
            _ => {}
        }
    }
}

/// Start every process, follow the ticks if the fault plan acts on them, and show the
/// terminal view if asked.
fn start(args: &RunArgs, config: &Config, lineup: Lineup) -> Result<Running> {
    let sup = Supervisor::start(lineup)?;
    let (swarm, endpoint) = (&sup.lineup().swarm, &sup.lineup().endpoint);
    let schedule = Schedule::new(config);
    let zenoh = ZenohArgs {
        connect: vec![endpoint.to_string()],
        lowlatency: config.transport.lowlatency,
        ..Default::default()
    };
    if !schedule.is_empty() {
        follow_ticks(sup.sender(), swarm, &zenoh, config.clock.startup_timeout);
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
    })
}

/// Why the wait for the verdict was cut short.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cut {
    /// Ctrl-C, SIGTERM or `q`.
    Interrupted,
    /// `--timeout` passed.
    TimedOut,
}

/// What the wait for the verdict saw.
#[derive(Debug, Default)]
struct Waited {
    /// How the monitor ended, once it did by itself.
    monitor: Option<Status>,
    /// How the world ended, once it did.
    world: Option<Status>,
    /// Why the wait was cut short, if it was.
    cut: Option<Cut>,
}

/// Wait for the monitor's verdict (the world and the agents end on their own after it),
/// carrying out the process faults as they come due.
fn wait(run: &mut Running, deadline: Option<Instant>) -> Waited {
    let mut waited = Waited::default();
    let mut newest_tick = 0u64;
    while waited.monitor.is_none() {
        let wake = [deadline, run.schedule.next_wake()]
            .into_iter()
            .flatten()
            .min();
        let event = run.sup.next(wake);
        let now = Instant::now();
        match event {
            // Woken for a follow-up of the fault plan.
            None if deadline.is_none_or(|d| now < d) => {}
            None => {
                waited.cut = Some(Cut::TimedOut);
                break;
            }
            Some(Event::Line(line)) => run.progress.line(line),
            Some(Event::Tick(tick)) => newest_tick = newest_tick.max(tick),
            Some(Event::Exited {
                process: Process::Monitor,
                status,
                ..
            }) => waited.monitor = Some(status),
            Some(Event::Exited {
                process: Process::World,
                status,
                ..
            }) => {
                waited.world = Some(status);
                if !status.ok() {
                    tracing::error!(
                        "the world exited early ({}): see {}",
                        status.describe(),
                        run.sup.lineup().logs.join("world.log").display()
                    );
                    // The monitor notices that the world is gone and writes what it has.
                    waited.monitor = monitor_after_world(run);
                    break;
                }
            }
            Some(Event::Exited { name, status, .. }) => {
                if !status.ok() {
                    tracing::warn!(
                        "{name} exited ({}): see {}",
                        status.describe(),
                        run.sup.lineup().logs.join(format!("{name}.log")).display()
                    );
                }
            }
            Some(Event::Interrupt) => {
                waited.cut = Some(Cut::Interrupted);
                break;
            }
        }
        for action in run.schedule.due(newest_tick, now) {
            run.sup.carry_out(action, newest_tick);
        }
    }
    waited
}

/// How the monitor ended within 10 s of the world's failure, if it did.
fn monitor_after_world(run: &mut Running) -> Option<Status> {
    let grace = Instant::now() + Duration::from_secs(10);
    loop {
        match run.sup.next(Some(grace))? {
            Event::Line(l) => run.progress.line(l),
            Event::Exited {
                process: Process::Monitor,
                status,
                ..
            } => return Some(status),
            _ => {}
        }
    }
}

/// Let the world and the agents finish by themselves for a moment (unless the wait was
/// cut short), close the terminal view, write `faults.json`, then stop every process left.
fn shut_down(run: &mut Running, waited: &mut Waited) -> Result<()> {
    if waited.cut.is_none() {
        let grace = Instant::now() + Duration::from_secs(15);
        // Our router never leaves by itself: it is stopped with the rest below.
        while !run.sup.alive_but_router().is_empty() {
            match run.sup.next(Some(grace)) {
                Some(Event::Line(l)) => run.progress.line(l),
                Some(Event::Exited {
                    process: Process::World,
                    status,
                    ..
                }) => waited.world = Some(status),
                Some(Event::Interrupt) => {
                    waited.cut = Some(Cut::Interrupted);
                    break;
                }
                Some(_) => {}
                None => break,
            }
        }
    }
    if let Some((stop, view)) = run.tui.take() {
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let _ = view.join();
    }
    run.sup.resume_all();
    let faults = run.sup.lineup().out.join("faults.json");
    run.sup.write_faults(&faults, run.schedule.remaining())?;
    let lingering = run.sup.alive_but_router();
    let progress = run.progress.clone();
    let killed = run
        .sup
        .stop_all(Duration::from_secs(3), &mut |line| progress.line(line));
    if !lingering.is_empty() && waited.cut.is_none() {
        tracing::warn!(
            "stopped processes that did not exit by themselves: {}",
            lingering.join(", ")
        );
    }
    if !killed.is_empty() {
        tracing::warn!("needed SIGKILL: {}", killed.join(", "));
    }
    Ok(())
}

/// The run's exit, said in one line: the monitor's verdict if the world and the monitor
/// ended well, else why not.
fn verdict(waited: &Waited, wall: Duration, lineup: &Lineup) -> Exit {
    let wall = wall.as_secs_f64();
    match waited.cut {
        Some(Cut::Interrupted) => {
            say(&format!(
                "enclose: interrupted after {wall:.1} s; every process stopped; partial output in {}",
                lineup.out.display()
            ));
            return Exit::Interrupted;
        }
        Some(Cut::TimedOut) => {
            say(&format!(
                "enclose: gave up after --timeout {wall:.1} s; every process stopped; see {}",
                lineup.logs.display()
            ));
            return Exit::RunError;
        }
        None => {}
    }
    let world_failed = waited.world.is_some_and(|s| !s.ok());
    let exit = match waited.monitor.and_then(Status::exit) {
        _ if world_failed => Exit::RunError,
        Some(Exit::Success) => Exit::Success,
        Some(Exit::Failure) => Exit::Failure,
        _ => Exit::RunError,
    };
    say(&format!(
        "enclose: {} in {wall:.1} s; world {}; files: {}",
        match exit {
            Exit::Success => "verdict PASS",
            Exit::Failure => "verdict FAIL",
            _ if world_failed => "the world failed",
            _ => "the monitor could not finish",
        },
        match waited.world {
            Some(s) if s.ok() => "ok".to_string(),
            Some(s) => s.describe(),
            None => "stopped".to_string(),
        },
        written(&lineup.out)
    ));
    exit
}

/// What a run wrote into `dir`, as `dir/{a,b,...}`: the outputs a run may write, in the
/// order README's table has them, then anything else there, folders with a `/`.
fn written(dir: &Path) -> String {
    const KNOWN: [&str; 10] = [
        "trajectory.csv",
        "report.json",
        "report.md",
        "recording.mcap",
        "plots.png",
        "world.json",
        "config.toml",
        "faults.json",
        "inject.json",
        "logs",
    ];
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if e.path().is_dir() {
                        format!("{name}/")
                    } else {
                        name
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    let rank = |n: &String| {
        let bare = n.trim_end_matches('/');
        KNOWN.iter().position(|k| *k == bare).unwrap_or(KNOWN.len())
    };
    names.sort_by(|a, b| rank(a).cmp(&rank(b)).then_with(|| a.cmp(b)));
    format!("{}/{{{}}}", dir.display(), names.join(","))
}

/// Follow the world's ticks from a thread of our own, as [`Event::Tick`]s: the process
/// faults act on them. The session lives as long as the launcher.
fn follow_ticks(
    tx: Sender<children::Event>,
    swarm: &str,
    zenoh: &ZenohArgs,
    connect_wait: Duration,
) {
    let (zenoh, lowlatency) = (zenoh.clone(), zenoh.lowlatency);
    let swarm = swarm.to_string();
    std::thread::spawn(move || {
        let keys = match Keys::new(&swarm) {
            Ok(k) => k,
            Err(e) => return tracing::error!("the fault plan cannot follow the run: {e}"),
        };
        let session = match zenoh.open(DefaultRole::Connector, connect_wait) {
            Ok(s) => s,
            Err(e) => return tracing::error!("the fault plan cannot follow the run: {e}"),
        };
        // The world's key is in its manifest: join the run like any process.
        let joined = match enclose_node::join::join_run(
            &session,
            &keys,
            Instant::now() + connect_wait,
            lowlatency,
        ) {
            Ok(j) => j,
            Err(e) => return tracing::error!("the fault plan cannot follow the run: {e}"),
        };
        let _sub =
            match enclose_node::liveliness::follow_ticks(&session, &keys, &joined, move |t, _| {
                let _ = tx.send(children::Event::Tick(t));
            }) {
                Ok(s) => s,
                Err(e) => return tracing::error!("the fault plan cannot follow the run: {e}"),
            };
        loop {
            std::thread::park();
        }
    });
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

    /// With the terminal view, the Foxglove line goes into its note and nothing else does.
    #[test]
    fn the_foxglove_line_reaches_the_terminal_view() {
        let note = Arc::new(Mutex::new(None));
        let progress = Progress {
            quiet: true,
            note: Some(note.clone()),
        };
        progress.line("tick 100/800 t=1.00 s ...".into());
        assert_eq!(*note.lock().unwrap(), None);
        progress.line("foxglove: serving ws://127.0.0.1:8765 (in Foxglove: ...)".into());
        assert!(note
            .lock()
            .unwrap()
            .as_deref()
            .is_some_and(|l| l.contains("ws://127.0.0.1:8765")));
    }

    #[test]
    fn the_watch_command_names_the_runs_swarm_and_endpoint() {
        assert_eq!(
            watch_command("ex1-42", "tcp/127.0.0.1:7447", false),
            "enclose watch --swarm ex1-42 --connect tcp/127.0.0.1:7447"
        );
        assert!(watch_command("s", "tcp/127.0.0.1:7447", true).ends_with(" --lowlatency"));
    }

    #[test]
    fn the_files_line_lists_what_the_run_wrote() {
        let dir = tempfile::tempdir().unwrap();
        for f in ["world.json", "recording.mcap", "report.json", "run.toml"] {
            std::fs::write(dir.path().join(f), "").unwrap();
        }
        std::fs::create_dir(dir.path().join("logs")).unwrap();
        assert_eq!(
            written(dir.path()),
            format!(
                "{}/{{report.json,recording.mcap,world.json,logs/,run.toml}}",
                dir.path().display()
            )
        );
    }
}
