//! The launcher's child processes: spawned from the main thread with a parent-death signal
//! (so none outlives the launcher, even if it is killed), each watched by a thread that
//! reports its exit on one channel, with the monitor's stdout forwarded line by line.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::mpsc::{self, Receiver, Sender};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;

/// Something that happened to the children.
#[derive(Debug)]
pub enum Event {
    /// A child exited.
    Exited {
        /// Its name (`world`, `agent-3`, `monitor`).
        name: String,
        /// Exit code, if it exited normally.
        code: Option<i32>,
        /// Signal, if it was killed by one.
        signal: Option<i32>,
    },
    /// A line on a forwarded stdout.
    Line(String),
    /// Ctrl-C or SIGTERM reached the launcher.
    Interrupt,
    /// The world published this tick (only when someone follows the ticks).
    Tick(u64),
}

struct Running {
    name: String,
    pid: Pid,
    alive: bool,
}

/// Every child of one run.
pub struct Children {
    tx: Sender<Event>,
    rx: Receiver<Event>,
    running: Vec<Running>,
}

impl Children {
    /// No children yet; Ctrl-C now arrives as [`Event::Interrupt`].
    pub fn new() -> Result<Self> {
        let (tx, rx) = mpsc::channel();
        let interrupt = tx.clone();
        ctrlc::set_handler(move || {
            let _ = interrupt.send(Event::Interrupt);
        })
        .context("installing the Ctrl-C handler")?;
        Ok(Self {
            tx,
            rx,
            running: Vec::new(),
        })
    }

    /// Start `cmd` as child `name`, its stderr into `log`; with `forward`, each stdout line
    /// arrives as [`Event::Line`]. Call from the main thread (the parent-death signal is
    /// tied to the thread that forks).
    pub fn spawn(&mut self, name: &str, mut cmd: Command, log: &Path, forward: bool) -> Result<()> {
        let log_file = File::create(log).with_context(|| format!("creating {}", log.display()))?;
        cmd.stdin(Stdio::null())
            .stderr(log_file)
            .stdout(if forward {
                Stdio::piped()
            } else {
                Stdio::null()
            });
        #[allow(unsafe_code)]
        // SAFETY: between fork and exec we only call prctl(2), which is async-signal-safe.
        unsafe {
            cmd.pre_exec(|| {
                nix::sys::prctl::set_pdeathsig(Signal::SIGKILL).map_err(std::io::Error::from)
            });
        }
        let mut child = cmd
            .spawn()
            .with_context(|| format!("starting {name} ({:?})", cmd.get_program()))?;
        let pid = Pid::from_raw(child.id() as i32);
        if let Some(stdout) = child.stdout.take() {
            let tx = self.tx.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    let _ = tx.send(Event::Line(line));
                }
            });
        }
        let tx = self.tx.clone();
        let owned = name.to_string();
        std::thread::spawn(move || {
            let status = child.wait();
            let (code, signal) = match status {
                Ok(s) => (s.code(), s.signal()),
                Err(_) => (None, None),
            };
            let _ = tx.send(Event::Exited {
                name: owned,
                code,
                signal,
            });
        });
        self.running.push(Running {
            name: name.to_string(),
            pid,
            alive: true,
        });
        Ok(())
    }

    /// The next event, or `None` at `deadline`.
    pub fn next(&mut self, deadline: Option<Instant>) -> Option<Event> {
        let event = match deadline {
            Some(d) => self
                .rx
                .recv_timeout(d.saturating_duration_since(Instant::now()))
                .ok(),
            None => self.rx.recv().ok(),
        };
        if let Some(Event::Exited { name, .. }) = &event {
            if let Some(r) = self.running.iter_mut().find(|r| &r.name == name) {
                r.alive = false;
            }
        }
        event
    }

    /// A sender for events from elsewhere (the tick follower).
    pub fn sender(&self) -> Sender<Event> {
        self.tx.clone()
    }

    /// Send `signal` to the running child `name`; false if there is none.
    pub fn signal(&self, name: &str, signal: Signal) -> bool {
        self.running
            .iter()
            .find(|r| r.alive && r.name == name)
            .is_some_and(|r| kill(r.pid, signal).is_ok())
    }

    /// Names of children still running.
    pub fn alive(&self) -> Vec<String> {
        self.running
            .iter()
            .filter(|r| r.alive)
            .map(|r| r.name.clone())
            .collect()
    }

    /// Send `signal` to every child still running.
    pub fn signal_all(&self, signal: Signal) {
        for r in self.running.iter().filter(|r| r.alive) {
            let _ = kill(r.pid, signal);
        }
    }

    /// SIGTERM every child still running, wait up to `grace` for them, then SIGKILL the
    /// rest and wait for those too. Returns the names that needed SIGKILL. Lines that
    /// arrive meanwhile go to `on_line`.
    pub fn stop_all(&mut self, grace: Duration, on_line: &mut dyn FnMut(String)) -> Vec<String> {
        self.signal_all(Signal::SIGTERM);
        let deadline = Instant::now() + grace;
        while !self.alive().is_empty() {
            match self.next(Some(deadline)) {
                Some(Event::Line(l)) => on_line(l),
                Some(_) => {}
                None => break,
            }
        }
        let stubborn = self.alive();
        if !stubborn.is_empty() {
            self.signal_all(Signal::SIGKILL);
            let deadline = Instant::now() + Duration::from_secs(5);
            while !self.alive().is_empty() && self.next(Some(deadline)).is_some() {}
        }
        stubborn
    }
}
