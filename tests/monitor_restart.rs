//! A monitor that dies unplanned (SIGKILL from outside the launcher, as an OOM killer or a
//! user would) is replaced by the launcher's restart policy (`[monitor] restart`, on by
//! default): the run goes on, the successor writes the report from where it joined, and
//! faults.json names what died and what took its place. With `restart = "never"` the run
//! ends as before: exit 3, "the monitor could not finish".

use std::path::Path;
use std::time::Duration;

use enclose_core::contracts::faults::FaultsLog;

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
    // The successor's report: complete to the last tick, from a tick after the kill.
    let r = report(&out);
    let first = r["summary"]["first_tick"].as_u64().unwrap();
    assert!(
        first > killed_at,
        "joined at {first}, killed at {killed_at}"
    );
    assert!(r["complete"] == true, "{}", r["summary"]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains(&format!("it joined at tick {first}")), "{md}");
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
