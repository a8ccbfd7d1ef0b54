//! One run of the swarm as real processes: a generated config, the world, the monitor and
//! n agents (ours or the Python reference agent), measured by the probe and `/proc`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use enclose_core::contracts::world::WorldSummary;

use crate::probe::{self, Heard, Probe};
use crate::procs::{clock_ticks_per_sec, Kind, ProcStats, Procs};
use crate::stats::{dist, Dist};
use crate::topology::{zenoh_flags, Endpoints, Topology};

/// The clock of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    /// Lockstep for this many steps.
    Lockstep {
        /// Steps (the run has steps + 1 ticks).
        steps: u64,
    },
    /// Realtime at `hz` for `secs`.
    Realtime {
        /// Target rate.
        hz: f64,
        /// Duration.
        secs: f64,
    },
}

/// Which agent program.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AgentProgram {
    /// enclose-agent.
    Ours,
    /// A Python agent of the kit (`python/examples/controller1.py`).
    Python { python: PathBuf, script: PathBuf },
    /// The same run with both: the odd agents are the kit's Python agent, the even ones
    /// `enclose-agent`, so their latencies are measured under the same load.
    Mixed { python: PathBuf, script: PathBuf },
}

impl AgentProgram {
    /// Name in the tables.
    pub fn name(&self) -> &'static str {
        match self {
            AgentProgram::Ours => "enclose-agent",
            AgentProgram::Python { .. } => "python",
            AgentProgram::Mixed { .. } => "python+enclose-agent",
        }
    }

    /// Whether agent `k` is a Python agent.
    pub fn is_python(&self, k: usize) -> bool {
        match self {
            AgentProgram::Ours => false,
            AgentProgram::Python { .. } => true,
            AgentProgram::Mixed { .. } => k % 2 == 1,
        }
    }

    /// Whether any agent is a Python agent.
    pub fn has_python(&self) -> bool {
        !matches!(self, AgentProgram::Ours)
    }
}

/// One run to measure.
#[derive(Debug, Clone)]
pub struct Spec {
    pub n: usize,
    /// Clock.
    pub clock: Clock,
    pub topology: Topology,
    /// Agent program.
    pub agent: AgentProgram,
    /// Extra environment for agent processes (e.g. `ZENOH_RUNTIME`).
    pub agent_env: Vec<(String, String)>,
    /// enclose-agent processes host this many agents each (`--id 0,1,..`; 1: one process
    /// per agent, as `enclose run` starts them).
    pub per_process: usize,
    /// What the monitor records (`none`, `truth`, `all`).
    pub record: &'static str,
    /// Extra environment for the world process.
    pub world_env: Vec<(String, String)>,
}

/// The binaries to start.
#[derive(Debug, Clone)]
pub struct Bins {
    /// enclose-world.
    pub world: PathBuf,
    /// enclose-agent.
    pub agent: PathBuf,
    /// enclose-monitor.
    pub monitor: PathBuf,
}

/// Per process kind: the largest peak RSS, the most threads, and the CPU share.
#[derive(Debug, Clone, Copy, Default)]
pub struct KindStats {
    /// Peak RSS, MiB (largest over the processes of the kind).
    pub rss_mib: f64,
    /// Threads (most at once, largest over the processes of the kind).
    pub threads: u64,
    /// CPU time over lifetime, averaged over the processes of the kind (1.0 = one core).
    pub cpu_share: f64,
}

/// What one run measured.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The spec.
    pub spec: Spec,
    /// The world's own account.
    pub world: WorldSummary,
    /// Lockstep: tick times, µs.
    pub tick_us: Option<Dist>,
    /// Realtime: observation-to-command latency, µs.
    pub latency_us: Option<Dist>,
    /// Realtime with [`AgentProgram::Mixed`]: the latency of the Python agents and of the
    /// `enclose-agent`s of the same run, µs.
    pub latency_by_program: Option<(Option<Dist>, Option<Dist>)>,
    /// Commands that missed their deadline (realtime) or never came (lockstep).
    pub late: u64,
    /// Command slots counted for `late`.
    pub slots: u64,
    /// World, agent, monitor.
    pub world_proc: KindStats,
    pub agent_proc: KindStats,
    /// Monitor.
    pub monitor_proc: KindStats,
    /// CPU time of every process of the run (world, agents, monitor) per tick, over the
    /// ticks the probe timed, µs.
    pub cpu_per_tick_us: Option<f64>,
    /// The monitor's verdict (`pass`, `fail`): under load, realtime runs miss commands.
    pub verdict: &'static str,
}

/// A ring of `n` agents starting rotated, scaled and perturbed, around a target on a slow
/// sinusoid; every agent in its own random frame. The ring's radius grows with n (at least
/// 1) so that neighbours stay over 4 agent radii apart and the collision checks hold.
pub fn config_toml(name: &str, n: usize, clock: Clock) -> String {
    let mut pattern = String::new();
    let mut initial = String::new();
    let radius = (0.04 * n as f64).max(1.0);
    for i in 0..n {
        let a = std::f64::consts::TAU * i as f64 / n as f64;
        let wobble = ((i as f64 * 12.9898).sin() * 43758.5453).fract() * 0.03;
        let sep = if i == 0 { "" } else { ", " };
        let _ = write!(
            pattern,
            "{sep}[{:.6}, {:.6}]",
            radius * a.cos(),
            radius * a.sin()
        );
        let b = a + 0.3;
        let _ = write!(
            initial,
            "{sep}[{:.6}, {:.6}]",
            1.2 * radius * b.cos() + 0.5 + wobble,
            1.2 * radius * b.sin() - 0.2 - wobble
        );
    }
    let (mode, dt, steps) = match clock {
        Clock::Lockstep { steps } => ("lockstep", 0.01, steps),
        Clock::Realtime { hz, secs } => ("realtime", 1.0 / hz, (hz * secs).round() as u64),
    };
    format!(
        r#"name = "{name}"

[swarm]
law = "fixed"
gain = 1.0
pattern = [{pattern}]
initial = [{initial}]

[target]
motion = "sinusoid"
start = [0.0, 0.0]
velocity = [0.0, 0.0]
amplitude = [0.2, 0.1]
omega = [0.5, 0.8]

[sensing]
frames = "random"
seed = 1

[clock]
mode = "{mode}"
dt = {dt}
steps = {steps}
startup_timeout_s = 60.0

[monitor]
record = "none"
"#
    )
}

/// Sum of the stats of the processes of one kind.
fn kind_stats(procs: &Procs, kind: Kind, ticks_per_sec: f64) -> KindStats {
    let of_kind: Vec<ProcStats> = procs
        .list
        .iter()
        .filter(|p| p.kind == kind)
        .map(|p| p.stats())
        .collect();
    let mut k = KindStats::default();
    for s in &of_kind {
        k.rss_mib = k.rss_mib.max(s.hwm_kib as f64 / 1024.0);
        k.threads = k.threads.max(s.threads_max);
        if s.alive_secs > 0.0 {
            k.cpu_share += s.cpu_ticks as f64 / ticks_per_sec / s.alive_secs;
        }
    }
    if !of_kind.is_empty() {
        k.cpu_share /= of_kind.len() as f64;
    }
    k
}

/// A run under way: its processes and the probe that hears it.
struct Started {
    swarm: String,
    run_dir: PathBuf,
    /// The run's output folder (world.json, the monitor's report).
    out: PathBuf,
    procs: Procs,
    probe: Probe,
    realtime: bool,
    /// How long the run lasts, s.
    run_secs: f64,
}

/// Run `spec` once in `dir` and measure it.
pub fn run(spec: &Spec, bins: &Bins, dir: &Path, router: Option<&str>) -> Result<Outcome> {
    let Started {
        swarm,
        run_dir,
        out,
        mut procs,
        probe,
        realtime,
        run_secs,
    } = start(spec, bins, dir, router)?;
    let started = Instant::now();
    // Generous: start-up of 64 processes on 2 cores, the run, the monitor's report.
    let timeout = Duration::from_secs_f64(120.0 + 3.0 * run_secs);
    let world_done = procs
        .get_mut("world")
        .context("world")?
        .wait(timeout)
        .and_then(|s| {
            anyhow::ensure!(s.success(), "the world exited with {s}");
            Ok(())
        });
    let heard = probe.finish()?;
    // The Python agent may miss the last observation (realtime drops) and wait forever:
    // it is stopped once the world is gone.
    if spec.agent.has_python() {
        std::thread::sleep(Duration::from_millis(500));
        for p in procs.list.iter_mut().filter(|p| p.kind == Kind::Agent) {
            p.kill();
        }
    }
    let rest = procs.wait_all(Duration::from_secs(60));
    procs.stop_sampling();
    world_done.with_context(|| format!("run {swarm}: logs in {}", run_dir.display()))?;
    if !spec.agent.has_python() {
        rest?;
    }
    tracing::debug!(secs = started.elapsed().as_secs_f64(), "run done");
    collect(spec, &heard, &procs, &out, realtime)
}

/// The start phase: the run's folder and config, then the world, the probe, the monitor and
/// the agents.
fn start(spec: &Spec, bins: &Bins, dir: &Path, router: Option<&str>) -> Result<Started> {
    static RUN: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let run_id = RUN.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let swarm = format!("bench-{}-{run_id}", std::process::id());
    let run_dir = dir.join(&swarm);
    std::fs::create_dir_all(&run_dir)?;
    let config_path = run_dir.join("config.toml");
    let mut config = config_toml(&swarm, spec.n, spec.clock);
    if spec.topology.lowlatency() {
        config.push_str("\n[transport]\nlowlatency = true\n");
    }
    std::fs::write(&config_path, config)?;
    let endpoints = Endpoints::new(spec.topology, &run_dir, router)?;
    let (realtime, expect_ticks, run_secs) = match spec.clock {
        Clock::Lockstep { steps } => (false, steps as usize + 1, steps as f64 * 0.05),
        Clock::Realtime { hz, secs } => (true, (hz * secs) as usize + 1, secs),
    };
    let out = run_dir.join("out");
    let mut procs = Procs::new(&run_dir.join("logs"))?;

    let mut world = Command::new(&bins.world);
    world
        .arg(&config_path)
        .args(["--swarm", &swarm])
        .args(zenoh_flags(&endpoints.world))
        .arg("--out")
        .arg(&out)
        .envs(spec.world_env.iter().map(|(k, v)| (k, v)));
    procs.spawn("world", Kind::World, world)?;
    let probe = Probe::open(
        &endpoints.client,
        &swarm,
        spec.n,
        realtime,
        realtime,
        expect_ticks,
    )?;
    spawn_monitor_and_agents(spec, bins, &swarm, &endpoints, &out, &mut procs)?;
    Ok(Started {
        swarm,
        run_dir,
        out,
        procs,
        probe,
        realtime,
        run_secs,
    })
}

/// The collect phase, the run over: what the probe heard, what `/proc` saw of the processes,
/// the world's account in `out`.
fn collect(
    spec: &Spec,
    heard: &Heard,
    procs: &Procs,
    out: &Path,
    realtime: bool,
) -> Result<Outcome> {
    let world_json = read_world(&out.join("world.json"))?;
    let (late, slots) = probe::deadlines(heard, spec.n);
    let hz = clock_ticks_per_sec();
    let cpu_per_tick_us = cpu_per_tick_us(heard, procs, hz);
    Ok(Outcome {
        spec: spec.clone(),
        tick_us: if realtime {
            None
        } else {
            dist(probe::tick_times(heard, 5))
        },
        latency_us: if realtime {
            dist(probe::latencies(heard, |_| true))
        } else {
            None
        },
        latency_by_program: match (&spec.agent, realtime) {
            (AgentProgram::Mixed { .. }, true) => Some((
                dist(probe::latencies(heard, |k| spec.agent.is_python(k))),
                dist(probe::latencies(heard, |k| !spec.agent.is_python(k))),
            )),
            _ => None,
        },
        late,
        slots,
        world: world_json,
        world_proc: kind_stats(procs, Kind::World, hz),
        agent_proc: kind_stats(procs, Kind::Agent, hz),
        monitor_proc: kind_stats(procs, Kind::Monitor, hz),
        cpu_per_tick_us,
        verdict: procs.verdict(),
    })
}

/// The world's account of the run, `world.json`.
fn read_world(path: &Path) -> Result<WorldSummary> {
    serde_json::from_str(
        &std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?,
    )
    .with_context(|| format!("{} is not a world.json", path.display()))
}

/// The monitor (no recording, no progress lines), then every agent: ours, or the Python
/// kit's program where the spec says so.
fn spawn_monitor_and_agents(
    spec: &Spec,
    bins: &Bins,
    swarm: &str,
    endpoints: &Endpoints,
    out: &Path,
    procs: &mut Procs,
) -> Result<()> {
    let mut monitor = Command::new(&bins.monitor);
    monitor
        .args([
            "--swarm",
            swarm,
            "--record",
            spec.record,
            "--progress-secs",
            "3600",
        ])
        .args(zenoh_flags(&endpoints.client))
        .arg("--out")
        .arg(out);
    procs.spawn("monitor", Kind::Monitor, monitor)?;
    let hosts = matches!(spec.agent, AgentProgram::Ours) && spec.per_process > 1;
    let groups: Vec<Vec<usize>> = if hosts {
        let ids: Vec<usize> = (0..spec.n).collect();
        ids.chunks(spec.per_process)
            .map(<[usize]>::to_vec)
            .collect()
    } else {
        (0..spec.n).map(|k| vec![k]).collect()
    };
    for ids in groups {
        let k = ids[0];
        let mut agent = match &spec.agent {
            AgentProgram::Python { python, script } | AgentProgram::Mixed { python, script }
                if spec.agent.is_python(k) =>
            {
                let mut c = Command::new(python);
                c.arg(script);
                c
            }
            _ => Command::new(&bins.agent),
        };
        let list: Vec<String> = ids.iter().map(usize::to_string).collect();
        agent
            .args(["--id", &list.join(","), "--swarm", swarm])
            .args(zenoh_flags(&endpoints.client))
            .envs(spec.agent_env.iter().map(|(k, v)| (k, v)));
        procs.spawn(&format!("agent-{}", list.join("-")), Kind::Agent, agent)?;
    }
    Ok(())
}

/// CPU per tick of every process over the timed window (from the 6th state to the last),
/// at least a second long so that the 10 ms granularity of /proc does not dominate.
fn cpu_per_tick_us(heard: &Heard, procs: &Procs, hz: f64) -> Option<f64> {
    let timed: Vec<_> = heard.states.iter().filter(|s| s.0 >= 5).collect();
    match (timed.first(), timed.last()) {
        (Some(a), Some(b)) if (b.1 - a.1) >= Duration::from_secs(1) && b.0 > a.0 => {
            let ticks: u64 = procs
                .list
                .iter()
                .map(|p| p.cpu_ticks_between(a.1, b.1))
                .sum();
            Some(ticks as f64 / hz * 1e6 / (b.0 - a.0) as f64)
        }
        _ => None,
    }
}
