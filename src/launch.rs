//! `enclose run CONFIG`: one world, N agents and a monitor as separate processes.

use std::net::TcpListener;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::{default_run_dir, valid_name};
use enclose_core::exit::{Exit, Usage};

use std::collections::HashSet;
use std::io::IsTerminal;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use enclose_core::faults::FaultKind;
use enclose_core::keys::Keys;
use enclose_core::session::{DefaultRole, ZenohArgs};
use nix::sys::signal::Signal;

use crate::check;
use crate::children::{Children, Event};
use crate::process_faults::{Act, Done, Process, Schedule};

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
    #[arg(long, value_name = "SECS")]
    pub timeout: Option<f64>,
    /// Do not forward the monitor's progress lines.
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

/// A line for the user on stdout; a closed pipe (`enclose run ... | head`) is not an error.
fn say(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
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

fn launch(args: &RunArgs, config: &enclose_core::config::Config) -> Result<Exit> {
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
    let restarts_router = config
        .faults
        .iter()
        .any(|f| matches!(f.kind, FaultKind::RouterRestart));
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
    let via_router = local_router || args.router.is_some();
    let (world_bin, agent_bin, monitor_bin) = (
        sibling("enclose-world")?,
        sibling("enclose-agent")?,
        sibling("enclose-monitor")?,
    );

    say(&format!(
        "enclose: run `{}`: {n} agents, law {}, {:?}, {} steps of {} s; swarm {swarm} on {endpoint}{}; writing {}",
        config.name,
        config.controller.law(),
        config.clock.mode,
        config.clock.steps,
        config.clock.dt_secs,
        match (local_router, &args.router) {
            (true, _) => " (through a router of our own)",
            (false, Some(_)) => " (through the router there)",
            _ => "",
        },
        out.display()
    ));
    let started = Instant::now();
    let mut children = Children::new()?;
    let me = std::env::current_exe().context("locating the enclose executable")?;
    let spawn_router = |children: &mut Children, name: &str| -> Result<()> {
        let mut router = Command::new(&me);
        router.args(["router", "--listen", &endpoint]);
        children.spawn(name, router, &logs.join(format!("{name}.log")), false)
    };
    let mut router_name = "router".to_string();
    if local_router {
        spawn_router(&mut children, &router_name)?;
    }
    let mut world = Command::new(&world_bin);
    world.arg(&args.config).args(["--swarm", &swarm]);
    if via_router {
        world.args(["--mode", "client", "--connect", &endpoint]);
    } else {
        world.args(["--listen", &endpoint]);
    }
    world.arg("--out").arg(&out);
    children.spawn("world", world, &logs.join("world.log"), false)?;
    let spawn_monitor = |children: &mut Children, name: &str| -> Result<()> {
        let mut monitor = Command::new(&monitor_bin);
        monitor
            .args(["--swarm", &swarm, "--connect", &endpoint])
            .arg("--out")
            .arg(&out);
        children.spawn(name, monitor, &logs.join(format!("{name}.log")), true)
    };
    let spawn_agent = |children: &mut Children, k: usize, name: &str| -> Result<()> {
        let mut agent = Command::new(&agent_bin);
        agent.args([
            "--id",
            &k.to_string(),
            "--swarm",
            &swarm,
            "--connect",
            &endpoint,
        ]);
        children.spawn(name, agent, &logs.join(format!("{name}.log")), false)
    };
    spawn_monitor(&mut children, "monitor")?;
    if config
        .faults
        .iter()
        .any(|f| matches!(f.kind, FaultKind::Garbage { .. }))
    {
        let mut inject = Command::new(std::env::current_exe()?);
        inject
            .args(["inject", "--swarm", &swarm, "--connect", &endpoint])
            .arg("--out")
            .arg(&out);
        children.spawn("injector", inject, &logs.join("injector.log"), false)?;
    }
    let mut agent_names: Vec<String> = (0..n).map(|k| format!("agent-{k}")).collect();
    for (k, name) in agent_names.iter().enumerate() {
        spawn_agent(&mut children, k, name)?;
    }
    let mut schedule = Schedule::new(config);
    if !schedule.is_empty() {
        follow_ticks(&children, &swarm, &endpoint, config.clock.startup_timeout);
    }
    let mut monitor_name = "monitor".to_string();
    let mut expected_exits: HashSet<String> = HashSet::new();
    let mut done: Vec<Done> = Vec::new();
    let mut restarts = 0usize;
    let mut newest_tick = 0u64;
    // A killed router comes back after its fault's duration of wall time (in lockstep the
    // world waits for it, so the ticks stop): (when, fault index).
    let mut router_back: Option<(Instant, usize)> = None;

    let tui = if args.tui {
        if std::io::stdout().is_terminal() {
            Some(start_tui(&children, &swarm, &endpoint)?)
        } else {
            tracing::warn!("--tui needs a terminal on stdout: showing plain progress lines");
            None
        }
    } else {
        None
    };
    let quiet = args.quiet || tui.is_some();
    let mut on_line = |line: String| {
        if !quiet {
            say(&format!("  {line}"));
        }
    };
    let deadline = args
        .timeout
        .map(|s| started + Duration::from_secs_f64(s.max(0.0)));
    let mut monitor_code: Option<Option<i32>> = None;
    let mut world_code: Option<Option<i32>> = None;
    let mut interrupted = false;
    let mut timed_out = false;
    // Wait for the monitor's verdict; the world and the agents end on their own after it.
    while monitor_code.is_none() {
        let wake = match (deadline, router_back) {
            (Some(d), Some((r, _))) => Some(d.min(r)),
            (d, r) => d.or(r.map(|(r, _)| r)),
        };
        let event = children.next(wake);
        if let Some((at, fault)) = router_back {
            if Instant::now() >= at {
                router_back = None;
                restarts += 1;
                let fresh = format!("router.r{restarts}");
                let acted_at = unix_now();
                let ok = spawn_router(&mut children, &fresh).is_ok();
                tracing::info!("fault {fault}: Restart {fresh} at tick {newest_tick}");
                router_name = fresh.clone();
                done.push(Done {
                    fault,
                    process: Process::Router,
                    act: Act::Restart,
                    planned_tick: newest_tick,
                    at_tick: newest_tick,
                    child: fresh,
                    ok,
                    unix_secs: acted_at,
                });
            }
        }
        if event.is_none() && deadline.is_none_or(|d| Instant::now() < d) {
            continue;
        }
        match event {
            Some(Event::Line(line)) => on_line(line),
            Some(Event::Tick(tick)) => {
                newest_tick = newest_tick.max(tick);
                for action in schedule.due(newest_tick) {
                    let child = match action.process {
                        Process::Agent(k) => agent_names[k].clone(),
                        Process::Monitor => monitor_name.clone(),
                        Process::Router => router_name.clone(),
                    };
                    if action.process == Process::Router && action.act == Act::Kill {
                        let down = config.faults[action.fault].end_tick
                            - config.faults[action.fault].start_tick;
                        router_back = Some((
                            Instant::now()
                                + Duration::from_secs_f64(down as f64 * config.clock.dt_secs),
                            action.fault,
                        ));
                    }
                    // The act's time is taken before it is done: whoever sees its effect
                    // (the world, the monitor) sees it at this time or later.
                    let acted_at = unix_now();
                    let ok = match action.act {
                        Act::Kill => {
                            expected_exits.insert(child.clone());
                            children.signal(&child, Signal::SIGKILL)
                        }
                        Act::Stop => children.signal(&child, Signal::SIGSTOP),
                        Act::Continue => children.signal(&child, Signal::SIGCONT),
                        Act::Restart => {
                            restarts += 1;
                            let base = child.split('.').next().unwrap_or(&child).to_string();
                            let fresh = format!("{base}.r{restarts}");
                            let started = match action.process {
                                Process::Agent(k) => spawn_agent(&mut children, k, &fresh),
                                Process::Monitor => spawn_monitor(&mut children, &fresh),
                                Process::Router => spawn_router(&mut children, &fresh),
                            };
                            if let Err(e) = &started {
                                tracing::error!("could not restart {base}: {e:#}");
                            }
                            match action.process {
                                Process::Agent(k) => agent_names[k] = fresh.clone(),
                                Process::Monitor => monitor_name = fresh.clone(),
                                Process::Router => router_name = fresh.clone(),
                            }
                            started.is_ok()
                        }
                    };
                    let line = format!(
                        "fault {}: {:?} {} at tick {} (planned {})",
                        action.fault, action.act, child, newest_tick, action.tick
                    );
                    if ok {
                        tracing::info!("{line}");
                    } else {
                        tracing::warn!("{line}: the process was not there");
                    }
                    done.push(Done {
                        fault: action.fault,
                        process: action.process,
                        act: action.act,
                        planned_tick: action.tick,
                        at_tick: newest_tick,
                        child: match action.act {
                            Act::Restart => match action.process {
                                Process::Agent(k) => agent_names[k].clone(),
                                Process::Monitor => monitor_name.clone(),
                                Process::Router => router_name.clone(),
                            },
                            _ => child,
                        },
                        ok,
                        unix_secs: acted_at,
                    });
                }
            }
            Some(Event::Exited { name, .. }) if expected_exits.contains(&name) => {
                tracing::debug!("{name} exited as the fault plan said");
            }
            Some(Event::Exited { name, code, signal }) => {
                if name == monitor_name {
                    monitor_code = Some(code);
                } else if name == "world" {
                    world_code = Some(code);
                    if Exit::of_code(code) != Some(Exit::Success) {
                        tracing::error!(
                            "the world exited early ({}): see {}",
                            describe(code, signal),
                            logs.join("world.log").display()
                        );
                        // The monitor notices that the world is gone and writes what it has.
                        let grace = Instant::now() + Duration::from_secs(10);
                        while monitor_code.is_none() {
                            match children.next(Some(grace)) {
                                Some(Event::Line(l)) => on_line(l),
                                Some(Event::Exited { name, code, .. }) if name == monitor_name => {
                                    monitor_code = Some(code)
                                }
                                Some(_) => {}
                                None => break,
                            }
                        }
                        break;
                    }
                } else if Exit::of_code(code) != Some(Exit::Success) {
                    tracing::warn!(
                        "{name} exited ({}): see {}",
                        describe(code, signal),
                        logs.join(format!("{name}.log")).display()
                    );
                }
            }
            Some(Event::Interrupt) => {
                interrupted = true;
                break;
            }
            None => {
                timed_out = true;
                break;
            }
        }
    }
    // Let the world and the agents finish by themselves for a moment, then stop them.
    if !interrupted && !timed_out {
        let grace = Instant::now() + Duration::from_secs(15);
        // Our router never leaves by itself: it is stopped with the rest below.
        while children.alive().iter().any(|c| !c.starts_with("router")) {
            match children.next(Some(grace)) {
                Some(Event::Line(l)) => on_line(l),
                Some(Event::Exited { name, code, .. }) if name == "world" => {
                    world_code = Some(code)
                }
                Some(Event::Interrupt) => {
                    interrupted = true;
                    break;
                }
                Some(_) => {}
                None => break,
            }
        }
    }
    if let Some((stop, view)) = tui {
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let _ = view.join();
    }
    // No process is left stopped by a pause.
    children.signal_all(Signal::SIGCONT);
    if !done.is_empty() {
        let path = out.join("faults.json");
        let text = serde_json::to_string_pretty(&serde_json::json!({
            "done": done,
            "not_done": schedule.remaining().iter().map(|a| serde_json::json!({
                "fault": a.fault, "process": a.process, "act": a.act, "planned_tick": a.tick
            })).collect::<Vec<_>>(),
        }))?;
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    let lingering: Vec<String> = children
        .alive()
        .into_iter()
        .filter(|c| !c.starts_with("router"))
        .collect();
    let killed = children.stop_all(Duration::from_secs(3), &mut on_line);
    if !lingering.is_empty() && !interrupted && !timed_out {
        tracing::warn!(
            "stopped processes that did not exit by themselves: {}",
            lingering.join(", ")
        );
    }
    if !killed.is_empty() {
        tracing::warn!("needed SIGKILL: {}", killed.join(", "));
    }
    let wall = started.elapsed().as_secs_f64();
    if interrupted {
        say(&format!(
            "enclose: interrupted after {wall:.1} s; every process stopped; partial output in {}",
            out.display()
        ));
        return Ok(Exit::Interrupted);
    }
    if timed_out {
        say(&format!(
            "enclose: gave up after --timeout {wall:.1} s; every process stopped; see {}",
            logs.display()
        ));
        return Ok(Exit::RunError);
    }
    let world_failed = matches!(world_code, Some(c) if Exit::of_code(c) != Some(Exit::Success));
    let verdict = match monitor_code.and_then(Exit::of_code) {
        _ if world_failed => Exit::RunError,
        Some(Exit::Success) => Exit::Success,
        Some(Exit::Failure) => Exit::Failure,
        _ => Exit::RunError,
    };
    say(&format!(
        "enclose: {} in {wall:.1} s; world {}; files: {}/{{report.json,report.md,plots.png,trajectory.csv,world.json,config.toml,logs/}}",
        match verdict {
            Exit::Success => "verdict PASS",
            Exit::Failure => "verdict FAIL",
            _ if world_failed => "the world failed",
            _ => "the monitor could not finish",
        },
        match world_code {
            Some(Some(0)) => "ok".to_string(),
            Some(c) => describe(c, None),
            None => "stopped".to_string(),
        },
        out.display()
    ));
    Ok(verdict)
}

fn describe(code: Option<i32>, signal: Option<i32>) -> String {
    match (code, signal) {
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(s)) => format!("signal {s}"),
        _ => "unknown status".to_string(),
    }
}

/// Follow the world's ticks from a thread of our own, as [`Event::Tick`]s: the process
/// faults act on them. The session lives as long as the launcher.
fn follow_ticks(children: &Children, swarm: &str, endpoint: &str, connect_wait: Duration) {
    let tx = children.sender();
    let zenoh = ZenohArgs {
        connect: vec![endpoint.to_string()],
        ..Default::default()
    };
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
        let joined =
            match enclose_core::session::join_run(&session, &keys, Instant::now() + connect_wait) {
                Ok(j) => j,
                Err(e) => return tracing::error!("the fault plan cannot follow the run: {e}"),
            };
        let _sub =
            match enclose_core::session::follow_ticks(&session, &keys, &joined, move |t, _| {
                let _ = tx.send(Event::Tick(t));
            }) {
                Ok(s) => s,
                Err(e) => return tracing::error!("the fault plan cannot follow the run: {e}"),
            };
        loop {
            std::thread::park();
        }
    });
}

/// The terminal view in a thread of its own, following the monitor's status; `q` in it
/// interrupts the run like Ctrl-C. Set the flag to close it.
fn start_tui(
    children: &Children,
    swarm: &str,
    endpoint: &str,
) -> Result<(Arc<AtomicBool>, std::thread::JoinHandle<()>)> {
    let zenoh = ZenohArgs {
        connect: vec![endpoint.to_string()],
        ..Default::default()
    };
    let (session, statuses) = crate::watch::follow(&zenoh, swarm)?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let tx = children.sender();
    let view = std::thread::spawn(move || {
        match crate::watch::show(&statuses, &flag) {
            Ok(true) => {
                let _ = tx.send(Event::Interrupt);
            }
            Ok(false) => {}
            Err(e) => tracing::warn!("the terminal view failed: {e:#}"),
        }
        drop(session);
    });
    Ok((stop, view))
}

/// Seconds since the Unix epoch, now.
fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
