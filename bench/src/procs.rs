//! The processes of one run: started from the real binaries, killed if the bench drops
//! them, and sampled from `/proc` while they live (peak RSS, threads, CPU time).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};

/// Which kind of process, for the per-kind columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// enclose-world.
    World,
    /// enclose-agent or the Python agent.
    Agent,
    /// enclose-monitor.
    Monitor,
}

/// What `/proc` said about one process, last time it was read.
#[derive(Debug, Clone, Copy, Default)]
pub struct ProcStats {
    /// Peak resident set (VmHWM), KiB.
    pub hwm_kib: u64,
    /// Most threads seen at once.
    pub threads_max: u64,
    /// utime + stime, clock ticks.
    pub cpu_ticks: u64,
    /// Seconds from start to the last successful read.
    pub alive_secs: f64,
}

/// A process's stats and its CPU time over time (sampled every [`SAMPLE_EVERY`]).
#[derive(Debug, Default)]
struct Sampled {
    stats: ProcStats,
    cpu_history: Vec<(Instant, u64)>,
}

/// One running child.
pub struct Proc {
    /// Name for logs (`world`, `agent-3`, `monitor`).
    pub name: String,
    /// Kind.
    pub kind: Kind,
    child: Option<Child>,
    status: Option<ExitStatus>,
    sampled: Arc<Mutex<Sampled>>,
}

impl Proc {
    /// Its stats so far.
    pub fn stats(&self) -> ProcStats {
        self.sampled.lock().expect("stats lock").stats
    }

    /// CPU time (clock ticks) spent between the last sample at or before `from` and the
    /// first at or after `to` (so slightly more than the window, never less).
    pub fn cpu_ticks_between(&self, from: Instant, to: Instant) -> u64 {
        let s = self.sampled.lock().expect("stats lock");
        let h = &s.cpu_history;
        let start = h.iter().rev().find(|(t, _)| *t <= from).or(h.first());
        let end = h.iter().find(|(t, _)| *t >= to).or(h.last());
        match (start, end) {
            (Some(a), Some(b)) => b.1.saturating_sub(a.1),
            _ => 0,
        }
    }

    /// Wait for it to exit, at most `timeout`; kill it past that and say so.
    pub fn wait(&mut self, timeout: Duration) -> Result<ExitStatus> {
        let deadline = Instant::now() + timeout;
        let Some(child) = self.child.as_mut() else {
            return self
                .status
                .with_context(|| format!("{} was killed", self.name));
        };
        loop {
            if let Some(status) = child.try_wait()? {
                self.child = None;
                self.status = Some(status);
                return Ok(status);
            }
            if Instant::now() >= deadline {
                self.kill();
                bail!("{} did not exit within {timeout:?} (killed)", self.name);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// SIGKILL and reap, if still running.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

/// What the sampler reads: (pid, start, where its stats go).
type Watched = Arc<Mutex<Vec<(u32, Instant, Arc<Mutex<Sampled>>)>>>;

/// Every process of a run, with the thread that samples them.
pub struct Procs {
    /// The processes, in start order.
    pub list: Vec<Proc>,
    logs: PathBuf,
    stop: Arc<AtomicBool>,
    watched: Watched,
    sampler: Option<std::thread::JoinHandle<()>>,
}

/// How often `/proc` is read.
const SAMPLE_EVERY: Duration = Duration::from_millis(25);

impl Procs {
    /// No processes yet; logs go to `logs/<name>.log`.
    pub fn new(logs: &Path) -> Result<Self> {
        std::fs::create_dir_all(logs).with_context(|| format!("creating {}", logs.display()))?;
        let stop = Arc::new(AtomicBool::new(false));
        let watched: Watched = Arc::default();
        let (s, w) = (stop.clone(), watched.clone());
        let sampler = std::thread::Builder::new()
            .name("proc-sampler".into())
            .spawn(move || {
                while !s.load(Ordering::Relaxed) {
                    let list = w.lock().expect("watch lock").clone();
                    for (pid, started, sampled) in list {
                        if let Some(read) = read_proc(pid) {
                            let mut s = sampled.lock().expect("stats lock");
                            let st = &mut s.stats;
                            st.hwm_kib = st.hwm_kib.max(read.hwm_kib);
                            st.threads_max = st.threads_max.max(read.threads_max);
                            st.cpu_ticks = st.cpu_ticks.max(read.cpu_ticks);
                            st.alive_secs = started.elapsed().as_secs_f64();
                            let cpu = st.cpu_ticks;
                            s.cpu_history.push((Instant::now(), cpu));
                        }
                    }
                    std::thread::sleep(SAMPLE_EVERY);
                }
            })
            .context("starting the /proc sampler")?;
        Ok(Self {
            list: Vec::new(),
            logs: logs.to_path_buf(),
            stop,
            watched,
            sampler: Some(sampler),
        })
    }

    /// Start `cmd` as `name`, stdout and stderr into its log.
    pub fn spawn(&mut self, name: &str, kind: Kind, mut cmd: Command) -> Result<()> {
        let log_path = self.logs.join(format!("{name}.log"));
        let log =
            File::create(&log_path).with_context(|| format!("creating {}", log_path.display()))?;
        let child = cmd
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log)
            .spawn()
            .with_context(|| format!("starting {name}: {cmd:?}"))?;
        let sampled = Arc::new(Mutex::new(Sampled::default()));
        self.watched.lock().expect("watch lock").push((
            child.id(),
            Instant::now(),
            sampled.clone(),
        ));
        self.list.push(Proc {
            name: name.to_string(),
            kind,
            child: Some(child),
            status: None,
            sampled,
        });
        Ok(())
    }

    /// The monitor's verdict from its exit code, once it has exited: pass (0), fail (1).
    pub fn verdict(&self) -> &'static str {
        let monitor = self.list.iter().find(|p| p.kind == Kind::Monitor);
        match monitor.and_then(|m| m.status).and_then(|s| s.code()) {
            Some(0) => "pass",
            Some(1) => "fail",
            _ => "-",
        }
    }

    /// The process called `name`.
    pub fn get_mut(&mut self, name: &str) -> Option<&mut Proc> {
        self.list.iter_mut().find(|p| p.name == name)
    }

    /// Wait for every process to exit, in start order, each within `timeout`. The
    /// monitor's exit code 1 is its verdict (fail), not a failure to run.
    pub fn wait_all(&mut self, timeout: Duration) -> Result<()> {
        let mut failed = Vec::new();
        for p in &mut self.list {
            match p.wait(timeout) {
                Ok(s) if s.success() => {}
                Ok(s) if p.kind == Kind::Monitor && s.code() == Some(1) => {}
                Ok(s) => failed.push(format!("{} exited with {s}", p.name)),
                Err(e) => failed.push(format!("{e:#}")),
            }
        }
        if !failed.is_empty() {
            bail!("{} (logs in {})", failed.join("; "), self.logs.display());
        }
        Ok(())
    }

    /// Stop sampling; the stats stay readable.
    pub fn stop_sampling(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.sampler.take() {
            let _ = h.join();
        }
    }
}

impl Drop for Procs {
    fn drop(&mut self) {
        self.stop_sampling();
    }
}

/// VmHWM and Threads from `/proc/<pid>/status`, utime + stime from `/proc/<pid>/stat`.
/// `None` once the process is gone (or a zombie, whose memory counters are gone).
fn read_proc(pid: u32) -> Option<ProcStats> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|v| v.parse::<u64>().ok())
    };
    let hwm_kib = field("VmHWM:")?;
    let threads_max = field("Threads:")?;
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name (which may hold spaces) start at field 3 (`state`);
    // utime and stime are fields 14 and 15.
    let after = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = after.split_whitespace().collect();
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some(ProcStats {
        hwm_kib,
        threads_max,
        cpu_ticks: utime + stime,
        alive_secs: 0.0,
    })
}

/// Clock ticks per second of `/proc/<pid>/stat` (`getconf CLK_TCK`; 100 if unknown).
pub fn clock_ticks_per_sec() -> f64 {
    Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(100.0)
}

/// A loopback TCP port nobody is listening on right now.
pub fn free_port() -> Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}
