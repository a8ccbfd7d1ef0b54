//! The processes of one run, owned by one [`Supervisor`]: who they are and how each is
//! started ([`Lineup`]), their current names (a restarted agent is `agent-K.rN`, the
//! monitor `monitor.rN`, the router `router.rN`), the one path by which any of them is
//! started again, and the process faults carried out on them, which `faults.json` records.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use enclose_core::contracts::faults::{FaultsLog, NotDone, Revived};
use enclose_core::exit::Exit;
use nix::sys::signal::Signal;

use crate::children::{self, Children};
use crate::netns::Hosts;
use crate::process_faults::{Act, Action, Done, Process};

/// The binaries a run starts.
#[derive(Debug, Clone)]
pub struct Binaries {
    /// `enclose` itself (for `enclose router` and `enclose inject`).
    pub enclose: PathBuf,
    /// `enclose-world`.
    pub world: PathBuf,
    /// `enclose-agent`.
    pub agent: PathBuf,
    /// `enclose-monitor`.
    pub monitor: PathBuf,
}

/// Who takes part in a run and how each process is started.
#[derive(Debug, Clone)]
pub struct Lineup {
    /// What to start.
    pub binaries: Binaries,
    /// The run's config file, for the world.
    pub config: PathBuf,
    /// Agents 0..n_agents.
    pub n_agents: usize,
    /// Whether the run has a router of the launcher's own.
    pub local_router: bool,
    /// Whether the run has an injector (it declares `garbage` faults).
    pub injector: bool,
    /// Whether the world is a client of a router (ours or one there) instead of listening.
    pub via_router: bool,
    /// The swarm name of the keys.
    pub swarm: String,
    /// Where the world (or the router) listens and everyone else connects.
    pub endpoint: String,
    /// The run's folder.
    pub out: PathBuf,
    /// Its `logs/`, one log per process.
    pub logs: PathBuf,
    /// Every process on Zenoh's low-latency transport (`[transport] lowlatency`): each of
    /// ours is given `--lowlatency`; a program of the user's is not (it must be told).
    pub lowlatency: bool,
    /// Agents run by a program of the user's (`--agent K=PROGRAM`) instead of
    /// `enclose-agent`: the program and its arguments.
    pub programs: std::collections::BTreeMap<usize, Vec<String>>,
    /// Where the monitor serves the run live to Foxglove, if it does.
    pub foxglove: Option<std::net::SocketAddr>,
    /// Agents per enclose-agent process (1: one each). A host is `Process::Agent` of its
    /// first id and runs ids `k..k + per_process`.
    pub per_process: usize,
    /// The network-namespace hosts every process is started in (`[network] hosts =
    /// "netns"`), deleted when the last holder lets go.
    pub netns: Option<Arc<Hosts>>,
}

impl Lineup {
    /// Every process of the run in the order it starts: the router (ours), the world, the
    /// monitor, the injector, then the agents.
    fn processes(&self) -> Vec<Process> {
        let mut all = Vec::new();
        if self.local_router {
            all.push(Process::Router);
        }
        all.extend([Process::World, Process::Monitor]);
        if self.injector {
            all.push(Process::Injector);
        }
        all.extend(
            (0..self.n_agents)
                .step_by(self.per_process.max(1))
                .map(Process::Agent),
        );
        all
    }

    /// The command that starts `process`, and whether its stdout is forwarded (the
    /// monitor's progress lines).
    fn command(&self, process: Process) -> (Command, bool) {
        let (mut c, forwarded) = self.command_without_transport(process);
        let ours = !matches!(process, Process::Agent(k) if self.programs.contains_key(&k));
        if self.lowlatency && ours {
            c.arg("--lowlatency");
        }
        match &self.netns {
            Some(hosts) => {
                if process == self.listener() {
                    c.args(["--listen", &hosts.launcher_endpoint()]);
                }
                (hosts.wrap(process, &c), forwarded)
            }
            None => (c, forwarded),
        }
    }

    /// The process everyone else connects to: our router, else the world.
    fn listener(&self) -> Process {
        if self.local_router {
            Process::Router
        } else {
            Process::World
        }
    }

    /// Where the launcher itself (its tick follower, its terminal view) reaches the run:
    /// on netns hosts through the listener's Unix socket, else at the run's endpoint.
    pub fn launcher_endpoint(&self) -> String {
        self.netns
            .as_ref()
            .map_or_else(|| self.endpoint.clone(), |h| h.launcher_endpoint())
    }

    fn command_without_transport(&self, process: Process) -> (Command, bool) {
        let b = &self.binaries;
        let (swarm, endpoint) = (self.swarm.as_str(), self.endpoint.as_str());
        match process {
            Process::Router => {
                let mut c = Command::new(&b.enclose);
                c.args(["router", "--listen", endpoint]);
                (c, false)
            }
            Process::World => {
                let mut c = Command::new(&b.world);
                c.arg(&self.config).args(["--swarm", swarm]);
                if self.via_router {
                    c.args(["--mode", "client", "--connect", endpoint]);
                } else {
                    c.args(["--listen", endpoint]);
                }
                c.arg("--out").arg(&self.out);
                (c, false)
            }
            Process::Monitor => {
                let mut c = Command::new(&b.monitor);
                c.args(["--swarm", swarm, "--connect", endpoint])
                    .arg("--out")
                    .arg(&self.out);
                if let Some(addr) = self.foxglove {
                    c.arg("--foxglove").arg(addr.to_string());
                }
                (c, true)
            }
            Process::Injector => {
                let mut c = Command::new(&b.enclose);
                c.args(["inject", "--swarm", swarm, "--connect", endpoint])
                    .arg("--out")
                    .arg(&self.out);
                (c, false)
            }
            Process::Agent(k) => {
                let mut c = match self.programs.get(&k) {
                    Some(program) => {
                        let mut c = Command::new(&program[0]);
                        c.args(&program[1..]);
                        c
                    }
                    None => Command::new(&b.agent),
                };
                let last = (k + self.per_process.max(1)).min(self.n_agents);
                let ids: Vec<String> = (k..last).map(|i| i.to_string()).collect();
                c.args([
                    "--id",
                    &ids.join(","),
                    "--swarm",
                    swarm,
                    "--connect",
                    endpoint,
                ]);
                (c, false)
            }
        }
    }
}

/// How a process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Status {
    /// Its exit code, if it exited normally.
    pub code: Option<i32>,
    /// The signal, if one killed it.
    pub signal: Option<i32>,
}

impl Status {
    /// Its code read as ours.
    pub fn exit(self) -> Option<Exit> {
        Exit::of_code(self.code)
    }

    /// Whether it ended well.
    pub fn ok(self) -> bool {
        self.exit() == Some(Exit::Success)
    }

    /// `exit code 3`, `signal 9`.
    pub fn describe(self) -> String {
        match (self.code, self.signal) {
            (Some(c), _) => format!("exit code {c}"),
            (None, Some(s)) => format!("signal {s}"),
            _ => "unknown status".to_string(),
        }
    }
}

/// Something that happened to the run.
#[derive(Debug)]
pub enum Event {
    /// A process exited that the fault plan did not kill.
    Exited {
        /// Which.
        process: Process,
        /// Under which name (`agent-3.r1`).
        name: String,
        /// How.
        status: Status,
    },
    /// A line on the monitor's stdout.
    Line(String),
    /// Ctrl-C or SIGTERM reached the launcher, or `q` in the terminal view.
    Interrupt,
    /// The world published this tick (only when someone follows the ticks).
    Tick(u64),
}

/// Every process of one run.
pub struct Supervisor {
    lineup: Lineup,
    children: Children,
    /// The current name of each process.
    names: BTreeMap<Process, String>,
    /// Every name ever started, and whose it is.
    whose: HashMap<String, Process>,
    /// Restarts so far, of any process: the N of the next `.rN`.
    restarts: usize,
    /// Names the fault plan killed: their exits are no news.
    killed: HashSet<String>,
    /// The process faults carried out, for `faults.json`.
    done: Vec<Done>,
    /// The processes started again after they died unplanned, for `faults.json`.
    revived: Vec<Revived>,
}

impl Supervisor {
    /// Start every process of `lineup`, the monitor only if not `hold_monitor` (then
    /// [`Supervisor::start_monitor`] starts it); Ctrl-C now arrives as [`Event::Interrupt`].
    pub fn start(lineup: Lineup, hold_monitor: bool) -> Result<Self> {
        let mut s = Self {
            children: Children::new()?,
            names: BTreeMap::new(),
            whose: HashMap::new(),
            restarts: 0,
            killed: HashSet::new(),
            done: Vec::new(),
            revived: Vec::new(),
            lineup,
        };
        for process in s.lineup.processes() {
            if !(hold_monitor && process == Process::Monitor) {
                s.spawn(process, process.base_name())?;
            }
        }
        Ok(s)
    }

    /// Start the monitor held back by [`Supervisor::start`].
    pub fn start_monitor(&mut self) -> Result<()> {
        self.spawn(Process::Monitor, Process::Monitor.base_name())
    }

    /// Who takes part and how.
    pub fn lineup(&self) -> &Lineup {
        &self.lineup
    }

    /// The current name of `process`.
    pub fn name(&self, process: Process) -> &str {
        self.names.get(&process).map_or("", String::as_str)
    }

    /// Start `process` as `name`, its stderr into `logs/<name>.log`; from now on `name` is
    /// the process's.
    fn spawn(&mut self, process: Process, name: String) -> Result<()> {
        let (cmd, forward) = self.lineup.command(process);
        self.spawn_command(process, name, cmd, forward)
    }

    /// Start `process` as `name` by `cmd`.
    fn spawn_command(
        &mut self,
        process: Process,
        name: String,
        cmd: Command,
        forward: bool,
    ) -> Result<()> {
        let log = self.lineup.logs.join(format!("{name}.log"));
        self.names.insert(process, name.clone());
        self.whose.insert(name.clone(), process);
        self.children.spawn(&name, cmd, &log, forward)
    }

    /// The one restart path, for every process: a fresh one in its place, named
    /// `<base>.rN` with N counting every restart of the run. A monitor started in a dead one's place asks the world for the ticks it missed
    /// (`--successor`), planned or not.
    fn restart(&mut self, process: Process) -> Result<()> {
        self.restarts += 1;
        let name = format!("{}.r{}", process.base_name(), self.restarts);
        let (mut cmd, forward) = self.lineup.command(process);
        if process == Process::Monitor {
            cmd.arg("--successor");
        }
        self.spawn_command(process, name, cmd, forward)
    }

    /// Start `process` again after its child `died` ended unplanned with `status` (the
    /// restart policy's call, not the fault plan's), and record it; the successor's name.
    pub fn revive(
        &mut self,
        process: Process,
        died: &str,
        status: Status,
        tick: Option<u64>,
    ) -> Result<String> {
        self.restart(process)?;
        let successor = self.name(process).to_string();
        self.revived.push(Revived {
            process,
            died: died.to_string(),
            status: status.describe(),
            successor: successor.clone(),
            at_tick: tick,
            unix_secs: unix_now(),
        });
        Ok(successor)
    }

    /// Carry out `action` with `tick` the newest tick seen, and record it.
    pub fn carry_out(&mut self, action: Action, tick: u64) {
        let child = self.name(action.process).to_string();
        // The act's time is taken before it is done: whoever sees its effect (the world,
        // the monitor) sees it at this time or later.
        let unix_secs = unix_now();
        let mut dropped = None;
        let ok = match action.act {
            Act::LossOn { .. } | Act::LossOff | Act::LinkDown | Act::LinkUp => {
                match self.on_link(action) {
                    Ok(n) => {
                        dropped = n;
                        true
                    }
                    Err(e) => {
                        tracing::error!("fault {}: {:?}: {e:#}", action.fault, action.act);
                        false
                    }
                }
            }
            Act::Kill => {
                self.killed.insert(child.clone());
                self.children.signal(&child, Signal::SIGKILL)
            }
            Act::Stop => self.children.signal(&child, Signal::SIGSTOP),
            Act::Continue => self.children.signal(&child, Signal::SIGCONT),
            Act::Restart => match self.restart(action.process) {
                Ok(()) => true,
                Err(e) => {
                    tracing::error!("could not restart {}: {e:#}", action.process.base_name());
                    false
                }
            },
        };
        let line = format!(
            "fault {}: {:?} {child} at tick {tick} (planned {})",
            action.fault, action.act, action.tick
        );
        if ok {
            tracing::info!("{line}");
        } else {
            tracing::warn!("{line}: the process was not there");
        }
        self.done.push(Done {
            fault: action.fault,
            process: action.process,
            act: action.act,
            planned_tick: action.tick,
            at_tick: tick,
            child: self.name(action.process).to_string(),
            ok,
            unix_secs,
            dropped,
        });
    }

    /// A fault's act on an agent's link, on the run's hosts.
    fn on_link(&self, action: Action) -> Result<Option<u64>> {
        let (Some(hosts), Process::Agent(k)) = (&self.lineup.netns, action.process) else {
            anyhow::bail!("a link fault needs `[network] hosts = \"netns\"` and an agent");
        };
        hosts.act(k, action.act)
    }

    /// The next event, or `None` at `deadline`. The exit of a process the fault plan
    /// killed is no event.
    pub fn next(&mut self, deadline: Option<Instant>) -> Option<Event> {
        loop {
            let event = match self.children.next(deadline)? {
                children::Event::Exited { name, code, signal } => match self.whose.get(&name) {
                    Some(&process) if !self.killed.contains(&name) => Event::Exited {
                        process,
                        name,
                        status: Status { code, signal },
                    },
                    _ => {
                        tracing::debug!("{name} exited as the fault plan said");
                        continue;
                    }
                },
                children::Event::Line(line) => Event::Line(line),
                children::Event::Interrupt => Event::Interrupt,
                children::Event::Tick(tick) => Event::Tick(tick),
            };
            return Some(event);
        }
    }

    /// A sender for events from elsewhere (the tick follower, the terminal view).
    pub fn sender(&self) -> Sender<children::Event> {
        self.children.sender()
    }

    /// Names of the processes still running but the router (ours never leaves by itself).
    pub fn alive_but_router(&self) -> Vec<String> {
        self.children
            .alive()
            .into_iter()
            .filter(|name| self.whose.get(name) != Some(&Process::Router))
            .collect()
    }

    /// SIGCONT to every process still running: none is left stopped by a pause.
    pub fn resume_all(&self) {
        self.children.signal_all(Signal::SIGCONT);
    }

    /// Stop every process still running (SIGTERM, after `grace` SIGKILL); the names that
    /// needed SIGKILL.
    pub fn stop_all(&mut self, grace: Duration, on_line: &mut dyn FnMut(String)) -> Vec<String> {
        self.children.stop_all(grace, on_line)
    }

    /// Write `faults.json` (what was done, what of the plan was not, what was started again)
    /// if anything was done.
    pub fn write_faults<'a>(
        &self,
        path: &Path,
        not_done: impl Iterator<Item = &'a Action>,
    ) -> Result<()> {
        if self.done.is_empty() && self.revived.is_empty() {
            return Ok(());
        }
        let log = FaultsLog {
            done: self.done.clone(),
            not_done: not_done
                .map(|a| NotDone {
                    fault: a.fault,
                    process: a.process,
                    act: a.act,
                    planned_tick: a.tick,
                })
                .collect(),
            revived: self.revived.clone(),
        };
        let text = serde_json::to_string_pretty(&log)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
    }
}

/// Seconds since the Unix epoch, now.
fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
