//! Shared helpers of the end-to-end tests: the real binaries, a free loopback port and a
//! unique swarm name per test, processes that are killed when a test fails, and readers for
//! the files a run writes.
#![allow(dead_code)]

mod bootstrap;
pub mod secure;

// Each test binary uses one, the other or neither.
#[allow(unused_imports)]
pub use bootstrap::{node_modules, python};

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, ExitStatus, Output, Stdio};
use std::time::Duration;

use wait_timeout::ChildExt;

/// The launcher binary under test.
pub fn enclose() -> Command {
    Command::new(env!("CARGO_BIN_EXE_enclose"))
}

/// `enclose-world`.
pub fn world() -> Command {
    Command::new(env!("CARGO_BIN_EXE_enclose-world"))
}

/// `enclose-agent`.
pub fn agent() -> Command {
    Command::new(env!("CARGO_BIN_EXE_enclose-agent"))
}

/// `enclose-monitor`.
pub fn monitor() -> Command {
    Command::new(env!("CARGO_BIN_EXE_enclose-monitor"))
}

/// The repository root (for configs/).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A loopback port nobody is listening on right now.
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A swarm name no other test uses.
pub fn swarm(test: &str) -> String {
    format!("t-{test}-{}", std::process::id())
}

/// A child process that is killed (and reaped) when dropped, so a failing test leaves
/// nothing behind.
pub struct Proc {
    pub name: String,
    pub child: Option<Child>,
}

impl Proc {
    /// Start `cmd` with stdout piped and stderr into `log`.
    pub fn start(name: &str, mut cmd: Command, log: &Path) -> Self {
        let log = std::fs::File::create(log).unwrap();
        let child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e}"));
        Self {
            name: name.to_string(),
            child: Some(child),
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().unwrap().id()
    }

    /// Its stdout, line by line.
    pub fn lines(&mut self) -> std::io::Lines<BufReader<ChildStdout>> {
        BufReader::new(self.child.as_mut().unwrap().stdout.take().unwrap()).lines()
    }

    /// Wait for it to exit; panics (after killing it) if it takes longer than `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let child = self.child.as_mut().unwrap();
        match child.wait_timeout(timeout).unwrap() {
            Some(status) => {
                self.child = None;
                status
            }
            None => {
                let _ = child.kill();
                let _ = child.wait();
                self.child = None;
                panic!("{} did not exit within {timeout:?}", self.name);
            }
        }
    }

    /// SIGKILL it now and reap it.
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

/// Run a command to completion with a timeout, capturing its output.
pub fn run_with_timeout(mut cmd: Command, timeout: Duration) -> Output {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Drain both pipes on threads so a chatty child cannot block on a full pipe.
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut out, &mut v).ok();
        v
    });
    let t_err = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut err, &mut v).ok();
        v
    });
    let status = match child.wait_timeout(timeout).unwrap() {
        Some(s) => s,
        None => {
            let _ = child.kill();
            let _ = child.wait();
            panic!("command did not finish within {timeout:?}: {cmd:?}");
        }
    };
    Output {
        status,
        stdout: t_out.join().unwrap(),
        stderr: t_err.join().unwrap(),
    }
}

/// `enclose run CONFIG --out DIR` with a unique swarm; returns the output.
pub fn run_config(config: &Path, out: &Path, test: &str) -> Output {
    let mut cmd = enclose();
    cmd.arg("run").arg(config).arg("--out").arg(out).args([
        "--swarm",
        &swarm(test),
        "--timeout",
        "240",
    ]);
    run_with_timeout(cmd, Duration::from_secs(300))
}

/// `enclose run` that must pass: asserts exit code 0 (showing the launcher's output if not)
/// and returns the report.
pub fn run_passing(config: &Path, out: &Path, test: &str) -> serde_json::Value {
    let o = run_config(config, out, test);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    report(out)
}

/// Write a config file into `dir`.
pub fn write_config(dir: &Path, file: &str, text: &str) -> PathBuf {
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p
}

/// A three-agent config with the given law, steps and extra TOML appended to `[clock]`.
pub fn three_agents(
    name: &str,
    law: &str,
    dalpha: f64,
    steps: u64,
    clock_extra: &str,
    sensing: &str,
) -> String {
    format!(
        r#"name = "{name}"
[swarm]
law = "{law}"
gain = 1.0
dalpha = {dalpha}
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[target]
motion = "sinusoid"
start = [0.5, 0.3]
velocity = [0.0, 0.0]
amplitude = [0.5, 0.5]
omega = [0.5, 1.0]
phase = [0.0, 0.0]
[sensing]
{sensing}
[clock]
dt = 0.01
steps = {steps}
{clock_extra}
"#
    )
}

/// Four agents on a square around a static target, random frames, fixed law, lockstep,
/// `steps` ticks of 10 ms, then `extra` TOML (clock keys first, then `[[faults]]`).
pub fn square(name: &str, steps: u64, clock_extra: &str, faults: &str) -> String {
    format!(
        r#"name = "{name}"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
initial = [[-1.3, -0.6], [0.9, -1.4], [1.6, 0.9], [-0.7, 1.2]]
[target]
motion = "static"
start = [0.1, -0.05]
[sensing]
frames = "random"
seed = 5
[clock]
dt = 0.01
steps = {steps}
{clock_extra}
{faults}
"#
    )
}

/// `report.json` of a run folder.
pub fn report(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("report.json"))
        .unwrap_or_else(|e| panic!("reading {}/report.json: {e}", dir.display()));
    serde_json::from_str(&text).unwrap()
}

/// `world.json` of a run folder, as the world's own type reads it.
pub fn world_summary(dir: &Path) -> enclose_core::contracts::world::WorldSummary {
    let text = std::fs::read_to_string(dir.join("world.json"))
        .unwrap_or_else(|e| panic!("reading {}/world.json: {e}", dir.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}/world.json: {e}", dir.display()))
}

/// One invariant of a report, by name.
pub fn invariant<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["invariants"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["name"] == name)
        .unwrap_or_else(|| panic!("no invariant {name}"))
}

/// `trajectory.csv` of a run folder: header names and rows of numbers.
pub fn trajectory(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|f| f.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

/// The column of a header name.
pub fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Pids of live processes whose command line mentions `needle`.
pub fn processes_mentioning(needle: &str) -> Vec<u32> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() {
            continue;
        }
        if let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) {
            let cmdline = String::from_utf8_lossy(&cmdline);
            // Zombies have an empty cmdline; they are gone as far as a user can tell.
            if cmdline.contains(needle) {
                found.push(pid);
            }
        }
    }
    found
}

/// One run's processes started by hand, on `listen`, under a unique swarm.
pub struct ByHand {
    pub dir: PathBuf,
    pub listen: String,
    pub swarm: String,
}

impl ByHand {
    /// A fresh loopback endpoint and swarm name for test `test`, logs into `dir`.
    pub fn new(dir: &Path, test: &str) -> Self {
        Self {
            dir: dir.to_path_buf(),
            listen: format!("tcp/127.0.0.1:{}", free_port()),
            swarm: swarm(test),
        }
    }

    /// `enclose-world CONFIG --listen .. --swarm .. EXTRA..`.
    pub fn world(&self, config: &Path, extra: &[&str]) -> Proc {
        let mut c = world();
        c.arg(config)
            .args(["--listen", &self.listen, "--swarm", &self.swarm])
            .args(extra);
        Proc::start("world", c, &self.dir.join("world.log"))
    }

    /// The world with its stderr piped (to read its log as it happens).
    pub fn world_piped(&self, config: &Path, extra: &[&str]) -> Child {
        let mut c = world();
        c.arg(config)
            .args(["--listen", &self.listen, "--swarm", &self.swarm])
            .args(extra);
        c.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    }

    /// `enclose-agent --id K --connect .. --swarm ..` for each id.
    pub fn agents(&self, ids: &[usize]) -> Vec<Proc> {
        ids.iter()
            .map(|k| {
                let mut c = agent();
                c.args([
                    "--id",
                    &k.to_string(),
                    "--connect",
                    &self.listen,
                    "--swarm",
                    &self.swarm,
                ]);
                Proc::start(
                    &format!("agent-{k}"),
                    c,
                    &self.dir.join(format!("agent-{k}.log")),
                )
            })
            .collect()
    }

    /// `enclose-monitor --connect .. --swarm .. EXTRA..`.
    pub fn monitor(&self, extra: &[&str]) -> Proc {
        let mut c = monitor();
        c.args(["--connect", &self.listen, "--swarm", &self.swarm])
            .args(extra);
        Proc::start("monitor", c, &self.dir.join("monitor.log"))
    }
}

/// Check that `path` is a PNG of the expected size with real content: many colours, and
/// more than a few pixels that are not background.
pub fn assert_plot(path: &Path) {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{} is not a readable PNG: {e}", path.display()))
        .to_rgb8();
    assert_eq!(img.dimensions(), (1800, 1150), "{}", path.display());
    let mut colours = std::collections::HashSet::new();
    let mut ink = 0usize;
    for p in img.pixels() {
        colours.insert(p.0);
        if p.0 != [255, 255, 255] {
            ink += 1;
        }
    }
    assert!(
        colours.len() > 50,
        "{}: only {} colours",
        path.display(),
        colours.len()
    );
    let total = (img.width() * img.height()) as usize;
    assert!(
        ink > total / 50 && ink < total * 9 / 10,
        "{}: {ink} of {total} pixels drawn",
        path.display()
    );
}

/// What a failed run's `report.json` says went wrong, for an assertion message:
/// the verdict, whether the run was complete, and each invariant that does not hold.
pub fn failing_checks(out: &Path) -> String {
    let Ok(text) = std::fs::read_to_string(out.join("report.json")) else {
        return format!("no report.json in {}", out.display());
    };
    let report: enclose_core::contracts::report::Report = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(e) => return format!("report.json does not parse: {e}"),
    };
    let failing: Vec<String> = report
        .invariants
        .iter()
        .filter(|i| !i.holds)
        .map(|i| {
            format!(
                "{} ({}): measured {:e}, tolerance {:e}, {} violations, first at tick {:?}",
                i.name, i.prediction, i.measured, i.tolerance, i.violations, i.first_violation_tick
            )
        })
        .collect();
    format!(
        "verdict {:?}, {} ticks, complete {}; failing: [{}]",
        report.verdict,
        report.ticks,
        report.complete,
        failing.join("; ")
    )
}

/// The last 40 lines of a log file.
pub fn tail(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_else(|e| format!("({e})"));
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(40)..].join("\n")
}
