//! A run whose folder fills up mid-run: the paper's Fig. 2 example 1 (8 agents, 2000 ticks,
//! about 34 MB with its recording) into a tmpfs of 4 MB. The monitor goes on checking, says
//! where the recording stopped, and the verdict and the exit code are the run's; what fits is
//! written, the report that does not is printed.
//!
//! Mounting the tmpfs needs root, as tests/netns.rs needs it for namespaces: elsewhere the
//! test prints `SKIPPED: ...` and passes, unless `ENCLOSE_REQUIRE_NETNS=1` (which `.ci/run`
//! sets where it is root).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::*;

/// A tmpfs mounted on a folder, unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, size: &str) -> Result<Tmpfs, String> {
        std::fs::create_dir_all(at).map_err(|e| e.to_string())?;
        let o = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(at)
            .output()
            .map_err(|e| format!("mount could not be started: {e}"))?;
        if !o.status.success() {
            return Err(String::from_utf8_lossy(&o.stderr).trim().to_string());
        }
        Ok(Tmpfs(at.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_stops_the_recording_not_the_checks() {
    let dir = tempfile::tempdir().unwrap();
    let small = match Tmpfs::mount(&dir.path().join("small"), "4m") {
        Ok(t) => t,
        Err(e) => {
            let msg =
                format!("a tmpfs cannot be mounted here ({e}): the full-disk test did NOT run");
            if std::env::var("ENCLOSE_REQUIRE_NETNS").as_deref() == Ok("1") {
                panic!("{msg} (ENCLOSE_REQUIRE_NETNS=1: this machine is meant to be root)");
            }
            let _ = writeln!(std::io::stderr(), "SKIPPED: {msg}");
            return;
        }
    };
    let out = small.0.join("run");
    let o = run_config(
        &repo().join("configs/fig2-example1.toml"),
        &out,
        "full-disk",
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    // The verdict and the exit code are the run's, not the disk's.
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(stdout.contains("verdict PASS"), "{stdout}");
    let monitor_log = std::fs::read_to_string(out.join("logs/monitor.log")).unwrap_or_default();
    let said = format!("{stdout}{stderr}{monitor_log}");
    assert!(
        said.contains("recording stopped at tick"),
        "nobody said where the recording stopped:\n{said}"
    );
    assert!(!said.contains("panicked"), "{said}");
    // What fitted was written; the report that did not is on stdout.
    assert!(out.join("config.toml").exists());
    if !out.join("report.md").exists() {
        assert!(
            stdout.contains("the report could not be written to disk"),
            "{stdout}"
        );
    }
    // trajectory.csv ends with a whole row.
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(csv.ends_with('\n'), "trajectory.csv ends in half a row");
    let (header, last) = (csv.lines().next().unwrap(), csv.lines().last().unwrap());
    assert_eq!(header.split(',').count(), last.split(',').count(), "{last}");
}
