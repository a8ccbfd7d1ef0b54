//! A bad network between hosts, through `enclose run` itself: `[network] hosts = "netns"`
//! puts the run on network-namespace hosts (one per agent, one for the world and the
//! monitor), and the fault kinds `link-loss` and `partition` act on the agents' links.
//! Lockstep keeps its exact trajectory through both (the world waits and asks again);
//! realtime misses the lossy or cut agents' commands, and the monitor counts them against
//! those agents only. Skipped loudly where namespaces cannot be made (`netns::netns_here`),
//! a failure under `ENCLOSE_REQUIRE_NETNS=1`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use enclose_core::contracts::faults::{Act, Done, FaultsLog, Process};

use crate::common::*;
use crate::netns::{ip, netns_here, CONFIG};

/// The lockstep config of `tests/netns.rs` on namespace hosts, `steps` long, with `faults`.
fn on_hosts(steps: u64, extra: &str, faults: &str) -> String {
    let base = CONFIG
        .replace("STEPS", &steps.to_string())
        .replace("command_timeout_ms = 1000\n", extra);
    format!("{base}[network]\nhosts = \"netns\"\n{faults}")
}

/// No command may time out in lockstep, however long TCP takes to get a packet through.
const PATIENT: &str = "command_timeout_ms = 60000\n";
/// Realtime, an agent's command usable for 100 ms.
const REALTIME: &str = "mode = \"realtime\"\nagent_timeout_ms = 100\n";

/// `enclose run` of `text` into `dir/out`; the output, the run's folder, and the namespaces'
/// stem the launcher said it used (every one of them must be gone once it has returned).
fn run(dir: &Path, name: &str, text: &str) -> (Output, PathBuf) {
    let config = write_config(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    let o = run_config(&config, &out, name);
    let said = String::from_utf8_lossy(&o.stdout).into_owned();
    let stem = said
        .split("network-namespace hosts ")
        .nth(1)
        .and_then(|rest| rest.split('*').next())
        .unwrap_or_else(|| panic!("the launcher did not say its hosts: {said}"));
    let left: Vec<String> = namespaces()
        .into_iter()
        .filter(|n| n.starts_with(stem))
        .collect();
    assert!(left.is_empty(), "namespaces left behind: {left:?}");
    (o, out)
}

fn namespaces() -> Vec<String> {
    let o = Command::new("ip").args(["netns", "list"]).output().unwrap();
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

fn faults_log(out: &Path) -> FaultsLog {
    let text = std::fs::read_to_string(out.join("faults.json")).expect("faults.json");
    serde_json::from_str(&text).unwrap()
}

fn done(log: &FaultsLog, act: fn(&Act) -> bool) -> Vec<&Done> {
    log.done.iter().filter(|d| act(&d.act)).collect()
}

fn exit_of(o: &Output) -> Option<i32> {
    o.status.code()
}

fn said(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Lockstep through 10 % loss on two agents' links, both ways, for the whole run, and
/// through a partition of one agent's link that heals after a second: not one command is
/// missed and the trajectory is the fault-free run's, byte for byte. The launcher deleted
/// a leftover namespace of a launcher that is gone, and its own at the end.
#[test]
fn lockstep_keeps_its_exact_trajectory_through_link_loss_and_a_partition() {
    if !netns_here() {
        return;
    }
    // A leftover of a launcher that is gone (a pid that just ended).
    let mut gone = Command::new("true").spawn().unwrap();
    let dead = gone.id();
    gone.wait().unwrap();
    let leftover = format!("enclose-{dead}-hub");
    ip(&["netns", "add", &leftover]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (clean, clean_out) = run(dir.path(), "clean", &on_hosts(150, PATIENT, ""));
    assert_eq!(exit_of(&clean), Some(0), "{}", said(&clean));
    assert!(
        !namespaces().contains(&leftover),
        "the leftover {leftover} is still there"
    );
    let loss = "[[faults]]\nkind = \"link-loss\"\nstart = 0.0\npercent = 10\nagents = [1, 3]\n";
    let (lossy, lossy_out) = run(dir.path(), "lossy", &on_hosts(150, PATIENT, loss));
    assert_eq!(exit_of(&lossy), Some(0), "{}", said(&lossy));
    let cut = "[[faults]]\nkind = \"partition\"\nstart = 0.5\nduration = 1.0\nagents = [2]\n";
    let (healed, healed_out) = run(dir.path(), "healed", &on_hosts(150, PATIENT, cut));
    assert_eq!(exit_of(&healed), Some(0), "{}", said(&healed));

    let trajectory = |out: &Path| std::fs::read(out.join("trajectory.csv")).unwrap();
    let (clean_t, clean_w) = (trajectory(&clean_out), world_summary(&clean_out));
    for out in [&lossy_out, &healed_out] {
        let w = world_summary(out);
        assert_eq!(w.missed.iter().sum::<u64>(), 0, "{:?}", w.missed);
        assert!(
            trajectory(out) == clean_t,
            "{}: the trajectory changed",
            out.display()
        );
    }
    let log = faults_log(&lossy_out);
    let on = done(&log, |a| matches!(a, Act::LossOn { percent: 10 }));
    let off = done(&log, |a| *a == Act::LossOff);
    let hit: Vec<Process> = on.iter().map(|d| d.process).collect();
    assert_eq!(hit, vec![Process::Agent(1), Process::Agent(3)]);
    assert!(on.iter().chain(&off).all(|d| d.ok), "{:?}", log.done);
    let dropped: u64 = off.iter().filter_map(|d| d.dropped).sum();
    assert!(dropped > 20, "the loss dropped only {dropped} packets");

    let log = faults_log(&healed_out);
    let down = done(&log, |a| *a == Act::LinkDown);
    let up = done(&log, |a| *a == Act::LinkUp);
    assert_eq!((down.len(), up.len()), (1, 1), "{:?}", log.done);
    assert!(down[0].ok && up[0].ok, "{:?}", log.done);
    let cut_secs = up[0].unix_secs - down[0].unix_secs;
    assert!(cut_secs >= 0.99, "the link was down only {cut_secs:.2} s");
    let (lw, hw) = (world_summary(&lossy_out), world_summary(&healed_out));
    eprintln!(
        "lockstep on netns hosts: 10 % loss on agents 1, 3: {dropped} packets dropped, \
         asked again {} times (fault-free {}), {:.0} ticks/s (fault-free {:.0}); partition \
         of agent 2 for {cut_secs:.2} s: asked again {}, {:.0} ticks/s",
        lw.asked_again,
        clean_w.asked_again,
        lw.ticks_per_sec,
        clean_w.ticks_per_sec,
        hw.asked_again,
        hw.ticks_per_sec
    );
}

/// The missed commands of each agent, from report.json.
fn missed(out: &Path) -> Vec<u64> {
    let r = report(out);
    r["transport"]["missed_per_agent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_u64().unwrap())
        .collect()
}

/// Realtime through 20 % loss on agent 1's link for 4 s, then a one-second partition of
/// agent 3's. Linux recovers most lost segments within a few round trips (its tail-loss
/// probe), far under the agent timeout: a command is missed only when a retransmission is
/// lost too and TCP waits its 200 ms minimum timeout. At 10 % that is about one stall a
/// second, and a 4 s window missed nothing in 1 run of 46; at 20 % about four times as many. TCP's retransmits and the cut hold those agents' commands past the agent
/// timeout, so they miss ticks, and the monitor counts the missed commands against them
/// alone, inside the declared faults.
#[test]
fn realtime_misses_commands_on_the_lossy_and_the_cut_agents_only() {
    if !netns_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Apart in time, so that the monitor's count of the commands lost inside each (every
    // agent's, at the ticks it follows the fault) is that fault's.
    let faults = "[[faults]]\nkind = \"link-loss\"\nstart = 0.0\nduration = 4.0\npercent = 20\nagents = [1]\n\
                  [[faults]]\nkind = \"partition\"\nstart = 5.0\nduration = 1.0\nagents = [3]\n";
    let (o, out) = run(dir.path(), "rtbad", &on_hosts(700, REALTIME, faults));
    let m = missed(&out);
    let log = faults_log(&out);
    assert!(
        m[1] > 0 && m[3] >= 50,
        "missed per agent {m:?}\n{:?}\n{}",
        log.done,
        said(&o)
    );
    assert_eq!((m[0], m[2]), (0, 0), "missed per agent {m:?}");
    let r = report(&out);
    let lost = |i: usize| r["faults"][i]["commands_lost"].as_u64().unwrap();
    assert!(lost(0) > 0 && lost(1) >= 50, "{}", r["faults"]);
    // The verdict is the monitor's, per the config's policy, and the exit code says it.
    let verdict = r["verdict"].as_str().unwrap();
    assert_eq!(
        exit_of(&o),
        Some(if verdict == "pass" { 0 } else { 1 }),
        "{}",
        said(&o)
    );
    assert!(log.done.iter().all(|d| d.ok), "{:?}", log.done);
    let violated: Vec<&str> = r["invariants"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| i["status"] == "violated")
        .filter_map(|i| i["name"].as_str())
        .collect();
    eprintln!(
        "realtime on netns hosts: 20 % loss on agent 1 for 4 s, 1 s partition of agent 3: \
         missed per agent {m:?}, lost inside the faults {} and {}; verdict {verdict} \
         (violated {violated:?})",
        lost(0),
        lost(1)
    );
}

/// `enclose check` of `text`, which must refuse it (exit 2): what it said.
fn refused(dir: &Path, name: &str, text: &str) -> String {
    let config = write_config(dir, name, text);
    let o = enclose().arg("check").arg(&config).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    err
}

/// Off the hosts, a link fault is refused before anything runs, by its index and the key
/// to set; and `netem` is refused by name, with what to use instead.
#[test]
fn link_faults_off_the_hosts_and_netem_are_refused_at_check() {
    let dir = tempfile::tempdir().unwrap();
    let base = CONFIG.replace("STEPS", "100");
    let off = base.clone()
        + "[[faults]]\nkind = \"drop\"\nstart = 0.1\n\
           [[faults]]\nkind = \"partition\"\nstart = 0.2\nduration = 0.1\nagents = [0]\n";
    let err = refused(dir.path(), "off.toml", &off);
    assert!(
        err.contains("faults[1].kind") && err.contains("[network] hosts = \"netns\""),
        "{err}"
    );
    let netem = base + "[[faults]]\nkind = \"netem\"\nstart = 0.1\n";
    let err = refused(dir.path(), "netem.toml", &netem);
    assert!(
        err.contains("sch_netem") && err.contains("link-loss"),
        "{err}"
    );
}

/// Where namespaces cannot be made (here: inside a user namespace of our own, where root is
/// nobody), `enclose run` stops before anything starts, naming `[network]` and the fix, and
/// the campaign names every run it could not run and fails only when the hosts are required.
#[test]
fn without_hosts_a_run_stops_and_the_campaign_says_what_did_not_run() {
    let unprivileged = |program: &Path| {
        let mut c = Command::new("unshare");
        c.arg("--user").arg(program);
        c
    };
    if !Command::new("unshare")
        .args(["--user", "true"])
        .status()
        .is_ok_and(|s| s.success())
    {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: `unshare --user` is not available here: the test of a run without hosts did NOT run"
        );
        return;
    }
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_enclose"));
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(dir.path(), "n.toml", &on_hosts(50, PATIENT, ""));
    let mut run = unprivileged(&bin);
    run.arg("run")
        .arg(&config)
        .arg("--out")
        .arg(dir.path().join("n"));
    let o = run_with_timeout(run, std::time::Duration::from_secs(60));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("[network] hosts = \"netns\"") && err.contains("drop `[network]`"),
        "{err}"
    );
    let campaign = repo().join("configs/campaigns/bad-network.toml");
    for (required, code) in [("0", 0), ("1", 3)] {
        let mut c = unprivileged(&bin);
        c.arg("campaign")
            .arg(&campaign)
            .args(["--seeds", "1", "--out"])
            .arg(dir.path().join(format!("c{required}")))
            .env("ENCLOSE_REQUIRE_NETNS", required);
        let o = run_with_timeout(c, std::time::Duration::from_secs(60));
        let said = String::from_utf8_lossy(&o.stdout);
        assert_eq!(o.status.code(), Some(code), "{said}");
        assert!(said.contains("4 runs NOT RUN"), "{said}");
    }
}
