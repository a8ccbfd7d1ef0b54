//! The command lines of the four binaries, as a user meets them: a bad value is a usage error
//! (exit 2) that names the flag and changes nothing, and `--help` says what each does. No
//! process here gets as far as Zenoh.

use std::process::Command;
use std::time::Duration;

use crate::common::*;

/// Run `cmd` (it must end within 30 s): exit code and stderr.
fn outcome(cmd: Command) -> (Option<i32>, String) {
    let o = run_with_timeout(cmd, Duration::from_secs(30));
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `--help` of `cmd`.
fn help(mut cmd: Command) -> String {
    cmd.arg("--help");
    let o = run_with_timeout(cmd, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(0));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn durations_and_rates_that_are_not_positive_and_finite_are_usage_errors_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let config = repo().join("configs/fig2-example1.toml");
    let out = dir.path().join("never");
    let cases: Vec<(Command, &str)> = vec![
        (
            {
                let mut c = enclose();
                c.arg("run").arg(&config).arg("--out").arg(&out);
                c.arg("--timeout=-5");
                c
            },
            "--timeout",
        ),
        (
            {
                let mut c = enclose();
                c.args(["run", "--timeout", "nan"]).arg(&config);
                c.arg("--out").arg(&out);
                c
            },
            "--timeout",
        ),
        (
            {
                let mut c = enclose();
                c.args(["run", "--timeout", "0"]).arg(&config);
                c.arg("--out").arg(&out);
                c
            },
            "--timeout",
        ),
        (
            {
                let mut c = enclose();
                c.args([
                    "campaign",
                    "configs/campaigns/faults.toml",
                    "--run-timeout=-1",
                ]);
                c.arg("--out").arg(&out);
                c
            },
            "--run-timeout",
        ),
        (
            {
                let mut c = enclose();
                c.args(["agents", "--ids", "0..2", "--wait-world", "inf"]);
                c.arg("--logs").arg(&out);
                c
            },
            "--wait-world",
        ),
        (
            {
                let mut c = agent();
                c.args(["--id", "0", "--wait-world=-1"]);
                c
            },
            "--wait-world",
        ),
        (
            {
                let mut c = monitor();
                c.arg("--status-hz=-2").arg("--out").arg(&out);
                c
            },
            "--status-hz",
        ),
        (
            {
                let mut c = monitor();
                c.arg("--progress-secs").arg("1e300").arg("--out").arg(&out);
                c
            },
            "--progress-secs",
        ),
    ];
    for (cmd, flag) in cases {
        let shown = format!("{cmd:?}");
        let (code, stderr) = outcome(cmd);
        assert_eq!(code, Some(2), "{shown}: {stderr}");
        assert!(stderr.contains(flag), "{shown}: {stderr}");
        assert!(!stderr.contains("panicked"), "{shown}: {stderr}");
    }
    assert!(!out.exists(), "a refused command wrote {}", out.display());
}

#[test]
fn counts_that_must_be_at_least_one_are_usage_errors_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("secure");
    let mut c = enclose();
    c.args(["secure-config", "--agents=0", "--out"]).arg(&out);
    let (code, stderr) = outcome(c);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("--agents"), "{stderr}");
    assert!(!out.exists(), "a deployment with no agents was written");
    let mut c = enclose();
    c.args([
        "campaign",
        "configs/campaigns/faults.toml",
        "--seeds",
        "0",
        "--out",
    ])
    .arg(dir.path().join("campaign"));
    let (code, stderr) = outcome(c);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("--seeds"), "{stderr}");
}

#[test]
fn the_help_says_what_each_binary_writes_and_reads() {
    let check = help({
        let mut c = enclose();
        c.arg("check");
        c
    });
    assert!(check.contains("campaign file"), "{check}");
    let monitor = help(monitor());
    for file in [
        "trajectory.csv",
        "report.json",
        "report.md",
        "plots.png",
        "recording.mcap",
        "config.toml",
    ] {
        assert!(monitor.contains(file), "{file} not in:\n{monitor}");
    }
    let agents = help({
        let mut c = enclose();
        c.arg("agents");
        c
    });
    let per_process = agents
        .split("--per-process")
        .nth(1)
        .and_then(|rest| rest.split("\n  -").next())
        .unwrap_or_default();
    assert_eq!(per_process.matches("[default: 1]").count(), 1, "{agents}");
    // Rustdoc link markup has no place in --help.
    for (name, text) in [
        ("enclose-agent", help(agent())),
        ("enclose-monitor", monitor),
    ] {
        assert!(!text.contains("[`"), "{name}:\n{text}");
    }
}
