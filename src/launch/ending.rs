//! How a run ends: the wait for the monitor's verdict (carrying out the process faults and
//! the restart policy on the way), the shutdown of what is left, and the verdict line.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Result;
use enclose_core::exit::Exit;

use super::running::Running;
use crate::process_faults::Process;
use crate::say::say;
use crate::supervisor::{Event, Lineup, Status};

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
pub(super) struct Waited {
    /// How the monitor ended, once it did by itself.
    monitor: Option<Status>,
    /// How the world ended, once it did.
    world: Option<Status>,
    /// Why the wait was cut short, if it was.
    cut: Option<Cut>,
    /// Monitors started again after one died without a verdict.
    monitor_restarts: u32,
}

/// Wait for the monitor's verdict (the world and the agents end on their own after it),
/// carrying out the process faults as they come due.
pub(super) fn wait(run: &mut Running, deadline: Option<Instant>) -> Waited {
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
                name,
            }) => {
                let tick = (!run.schedule.is_empty()).then_some(newest_tick);
                let replaced = run.revival.wants(status, waited.world.is_none())
                    && run.revival.revive(&mut run.sup, &name, status, tick);
                if !replaced {
                    waited.monitor = Some(status);
                }
            }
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
    waited.monitor_restarts = run.revival.used();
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
pub(super) fn shut_down(run: &mut Running, waited: &mut Waited) -> Result<()> {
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
pub(super) fn verdict(waited: &Waited, wall: Duration, lineup: &Lineup) -> Exit {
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
    let restarts = match waited.monitor_restarts {
        0 => String::new(),
        1 => "; the monitor died once and was started again (faults.json)".to_string(),
        n => format!("; the monitor died {n} times and was started again (faults.json)"),
    };
    say(&format!(
        "enclose: {} in {wall:.1} s; world {}{restarts}; files: {}",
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

#[cfg(test)]
mod tests {
    use super::*;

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
