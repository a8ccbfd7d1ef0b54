//! A monitor that dies unplanned (SIGKILL from outside the launcher, as an OOM killer or a
//! user would) is replaced by the launcher's restart policy (`[monitor] restart`, on by
//! default): the run goes on, the successor recovers the ticks it missed from the world's
//! ring of recent states and writes a report of every tick with the outage named, and
//! faults.json names what died and what took its place. An outage longer than the ring is
//! declared, and fails the verdict. With `restart = "never"` the run ends as before: exit 3,
//! "the monitor could not finish".

use std::path::Path;
use std::time::Duration;

use enclose_core::contracts::faults::FaultsLog;
use enclose_core::contracts::report::Report;

use crate::common::*;

/// A run of fixed wall time, so that a kill on its first progress line always falls in the
/// middle of it, whatever the build.
const REALTIME: &str = "mode = \"realtime\"";

/// Start `enclose run`, SIGKILL its monitor on the first progress line at tick 50 or later,
/// read the launcher's stdout to its end; its exit code, its stdout and the killed tick.
fn run_and_kill_the_monitor(config: &Path, out: &Path, test: &str) -> (Option<i32>, String, u64) {
    let swarm = swarm(test);
    let mut cmd = enclose();
    cmd.arg("run")
        .arg(config)
        .arg("--out")
        .arg(out)
        .args(["--swarm", &swarm, "--timeout", "120"]);
    let log = out.with_extension("launcher.log");
    let mut launcher = Proc::start("enclose run", cmd, &log);
    let mut seen = Vec::new();
    let mut killed_at = None;
    for line in launcher.lines() {
        let line = line.unwrap();
        if killed_at.is_none() {
            if let Some(tick) = progress_tick(&line).filter(|&t| t >= 50) {
                kill_monitor_of(&swarm);
                killed_at = Some(tick);
            }
        }
        seen.push(line);
    }
    let status = launcher.wait(Duration::from_secs(60));
    let stdout = seen.join("\n");
    let killed_at = killed_at.unwrap_or_else(|| panic!("no progress line to kill on:\n{stdout}"));
    (status.code(), stdout, killed_at)
}

/// `N` of a forwarded progress line `  tick N/M ...`.
fn progress_tick(line: &str) -> Option<u64> {
    let rest = line.trim_start().strip_prefix("tick ")?;
    rest.split('/').next()?.parse().ok()
}

/// SIGKILL the one enclose-monitor of `swarm`.
fn kill_monitor_of(swarm: &str) {
    let monitors: Vec<u32> = processes_mentioning(swarm)
        .into_iter()
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains("enclose-monitor"))
        })
        .collect();
    assert_eq!(monitors.len(), 1, "monitors of {swarm}: {monitors:?}");
    let pid = nix::unistd::Pid::from_raw(monitors[0] as i32);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGKILL).unwrap();
}

#[test]
fn a_monitor_killed_from_outside_is_replaced_and_its_successor_reports() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "revive.toml",
        &square("revive", 400, REALTIME, ""),
    );
    let out = dir.path().join("run");
    let (code, stdout, killed_at) = run_and_kill_the_monitor(&config, &out, "revive");
    // A verdict, whichever it is: on a machine loaded enough a realtime run may miss
    // commands and fail its checks, which is not what this test is about.
    assert!(
        matches!(code, Some(0 | 1)),
        "exit {code:?}: {stdout}\n{}",
        failing_checks(&out)
    );
    assert!(
        stdout.contains("the monitor died once and was started again"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(out.join("faults.json")).unwrap();
    let log: FaultsLog = serde_json::from_str(&text).unwrap();
    assert!(log.done.is_empty(), "{text}");
    assert_eq!(log.revived.len(), 1, "{text}");
    let revived = &log.revived[0];
    assert_eq!(
        (revived.died.as_str(), revived.status.as_str()),
        ("monitor", "signal 9")
    );
    assert_eq!(revived.successor, "monitor.r1");
    assert!(out.join("logs/monitor.r1.log").exists());
    // The successor's report: every tick from 0, those before it joined recovered.
    let r = typed_report(&out);
    let takeover = r.takeover.as_ref().expect("a successor's report says so");
    let recovered = takeover.recovered.expect("states recovered from the world");
    assert_eq!(takeover.lost, None, "{takeover:?}");
    assert_eq!(recovered.first, 0, "{takeover:?}");
    assert!(
        recovered.last >= killed_at,
        "recovered {recovered:?}, killed at {killed_at}"
    );
    assert_eq!(takeover.ring_ticks, 1000, "10 s of ticks of 0.01 s");
    assert!(r.complete, "{:?}", r.summary);
    assert_eq!(r.summary.first_tick, Some(0));
    // Realtime states are droppable on the way (counted as missing); none of the ring's.
    assert_eq!(
        r.ticks + r.transport.ticks_missing,
        401,
        "{:?}",
        r.transport
    );
    let seen = trajectory_ticks(&out);
    let recovered_rows: Vec<u64> = seen
        .iter()
        .copied()
        .take_while(|&t| t <= recovered.last)
        .collect();
    assert_eq!(recovered_rows, (0..=recovered.last).collect::<Vec<_>>());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("Ticks {} (", recovered.words()))
            && md.contains("Every tick from 0 was checked"),
        "{md}"
    );
}

#[test]
fn an_outage_longer_than_the_worlds_ring_is_declared_and_fails_the_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let text = square("shortring", 400, REALTIME, "[monitor]\nrecovery_ticks = 20");
    let config = write_config(dir.path(), "shortring.toml", &text);
    let out = dir.path().join("run");
    let (code, stdout, killed_at) = run_and_kill_the_monitor(&config, &out, "shortring");
    assert_eq!(code, Some(1), "{stdout}");
    let r = typed_report(&out);
    let takeover = r.takeover.as_ref().expect("a successor's report says so");
    assert_eq!(takeover.ring_ticks, 20);
    let recovered = takeover.recovered.expect("the ring's last 20 states");
    assert_eq!(recovered.ticks(), 20, "{takeover:?}");
    assert!(
        recovered.last > killed_at,
        "{takeover:?}, killed at {killed_at}"
    );
    let lost = takeover
        .lost
        .expect("the ticks before the ring are declared");
    assert_eq!((lost.first, lost.last + 1), (0, recovered.first));
    assert_eq!(r.summary.first_tick, Some(recovered.first));
    assert!(r.complete, "to the last tick, but not whole");
    let phrase = format!("ticks {} not checked", lost.words());
    assert!(r.headline().contains(&phrase), "{}", r.headline());
    assert!(stdout.contains(&phrase), "{stdout}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("were checked by no monitor"), "{md}");
}

/// The ticks of trajectory.csv's rows, in order.
fn trajectory_ticks(out: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

/// `report.json` of a run folder as the monitor's own type reads it.
fn typed_report(out: &Path) -> Report {
    let text = std::fs::read_to_string(out.join("report.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn with_restart_never_a_killed_monitor_ends_the_run_with_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let text = square("norevive", 300, REALTIME, "[monitor]\nrestart = \"never\"");
    let config = write_config(dir.path(), "norevive.toml", &text);
    let out = dir.path().join("run");
    let (code, stdout, _) = run_and_kill_the_monitor(&config, &out, "norevive");
    assert_eq!(code, Some(3), "{stdout}");
    assert!(stdout.contains("the monitor could not finish"), "{stdout}");
    assert!(!out.join("logs/monitor.r1.log").exists());
    assert!(
        !out.join("faults.json").exists(),
        "nothing was done or revived"
    );
}
