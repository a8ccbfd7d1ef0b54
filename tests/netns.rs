//! Real separate hosts: Linux network namespaces joined by veth links to a bridge, the
//! router and the world in one, agents spread over two others, the monitor in a fourth,
//! each process bound to its namespace's address (no loopback shared between them).
//!
//! Needs root and iproute2. Where namespaces cannot be made the tests print `SKIPPED: ...`
//! on the terminal (past the harness's capture) and pass, unless `ENCLOSE_REQUIRE_NETNS=1`
//! (set by .ci/run where namespaces work), which turns that into a failure.

use std::io::Write;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use crate::common::*;

/// Four namespaces on one bridge (in a fifth), torn down on drop.
struct Hosts {
    hub: String,
    names: Vec<String>,
    subnet: u8,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let o = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip: {e}"))?;
    if o.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        ))
    }
}

impl Hosts {
    fn new(tag: u8) -> Result<Self, String> {
        let id = std::process::id() % 10_000;
        let hub = format!("ench{id}{tag}");
        let subnet = 100 + tag;
        let mut hosts = Hosts {
            hub: hub.clone(),
            names: Vec::new(),
            subnet,
        };
        ip(&["netns", "add", &hub])?;
        ip(&["-n", &hub, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &hub, "link", "set", "br0", "up"])?;
        for i in 1..=4u8 {
            let ns = format!("ens{id}{tag}{i}");
            ip(&["netns", "add", &ns])?;
            hosts.names.push(ns.clone());
            let (v, p) = (format!("ev{id}{tag}{i}"), format!("ep{id}{tag}{i}"));
            ip(&["link", "add", &v, "type", "veth", "peer", "name", &p])?;
            ip(&["link", "set", &v, "netns", &ns])?;
            ip(&["link", "set", &p, "netns", &hub])?;
            ip(&["-n", &hub, "link", "set", &p, "master", "br0"])?;
            ip(&["-n", &hub, "link", "set", &p, "up"])?;
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
            ip(&["-n", &ns, "link", "set", &v, "name", "eth0"])?;
            ip(&[
                "-n",
                &ns,
                "addr",
                "add",
                &format!("10.77.{subnet}.{i}/24"),
                "dev",
                "eth0",
            ])?;
            ip(&["-n", &ns, "link", "set", "eth0", "up"])?;
        }
        Ok(hosts)
    }

    fn addr(&self, host: usize) -> String {
        format!("10.77.{}.{}", self.subnet, host + 1)
    }

    /// `cmd` run inside namespace `host` (0: router + world, 1, 2: agents, 3: monitor).
    fn run(&self, host: usize, bin: &str, args: &[&str]) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.names[host], bin]).args(args);
        c
    }

    fn link(&self, host: usize, up: bool) {
        ip(&[
            "-n",
            &self.names[host],
            "link",
            "set",
            "eth0",
            if up { "up" } else { "down" },
        ])
        .unwrap();
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in self.names.iter().chain(std::iter::once(&self.hub)) {
            let _ = ip(&["netns", "del", ns]);
        }
    }
}

/// The hosts, or `None` with a loud message where they cannot be made.
fn hosts(tag: u8) -> Option<Hosts> {
    match Hosts::new(tag) {
        Ok(h) => Some(h),
        Err(e) => {
            let msg = format!(
                "network namespaces cannot be made here ({e}): the multi-host tests did NOT run"
            );
            if std::env::var("ENCLOSE_REQUIRE_NETNS").as_deref() == Ok("1") {
                panic!("{msg} (ENCLOSE_REQUIRE_NETNS=1)");
            }
            // Straight to the terminal: the test harness hides what a passing test prints
            // with `eprintln!`, and a skip must be seen.
            let _ = writeln!(std::io::stderr(), "SKIPPED: {msg}");
            None
        }
    }
}

const BIN: fn(&str) -> String = |name| match name {
    "enclose" => env!("CARGO_BIN_EXE_enclose").to_string(),
    "world" => env!("CARGO_BIN_EXE_enclose-world").to_string(),
    "agent" => env!("CARGO_BIN_EXE_enclose-agent").to_string(),
    _ => env!("CARGO_BIN_EXE_enclose-monitor").to_string(),
};

/// Start a run spread over the hosts; returns the monitor (its stdout has the progress).
fn start(h: &Hosts, dir: &Path, config: &Path, swarm: &str) -> (Vec<Proc>, Proc) {
    let router_ep = format!("tcp/{}:7447", h.addr(0));
    let mut procs = Vec::new();
    let mut router = Proc::start(
        "router",
        h.run(0, &BIN("enclose"), &["router", "--listen", &router_ep]),
        &dir.join("router.log"),
    );
    let line = router.lines().next().unwrap().unwrap();
    assert!(line.contains("listening"), "{line}");
    procs.push(router);
    let out = dir.join("out");
    let out_s = out.to_str().unwrap();
    procs.push(Proc::start(
        "world",
        h.run(
            0,
            &BIN("world"),
            &[
                config.to_str().unwrap(),
                "--mode",
                "client",
                "--connect",
                &router_ep,
                "--swarm",
                swarm,
                "--out",
                out_s,
            ],
        ),
        &dir.join("world.log"),
    ));
    for k in 0..4usize {
        let host = 1 + k % 2;
        procs.push(Proc::start(
            &format!("agent-{k}"),
            h.run(
                host,
                &BIN("agent"),
                &[
                    "--id",
                    &k.to_string(),
                    "--connect",
                    &router_ep,
                    "--swarm",
                    swarm,
                ],
            ),
            &dir.join(format!("agent-{k}.log")),
        ));
    }
    let monitor = Proc::start(
        "monitor",
        h.run(
            3,
            &BIN("monitor"),
            &[
                "--connect",
                &router_ep,
                "--swarm",
                swarm,
                "--out",
                out_s,
                "--progress-secs",
                "0.2",
            ],
        ),
        &dir.join("monitor.log"),
    );
    (procs, monitor)
}

const CONFIG: &str = r#"name = "hosts"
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
seed = 3
[clock]
dt = 0.01
steps = STEPS
# Long enough that no live agent of a loaded machine misses it; a cut link costs it per tick.
command_timeout_ms = 1000
"#;

#[test]
fn a_run_spread_over_four_hosts_passes() {
    let Some(h) = hosts(1) else { return };
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(dir.path(), "hosts.toml", &CONFIG.replace("STEPS", "400"));
    let (mut procs, mut monitor) = start(&h, dir.path(), &config, &swarm("hosts"));
    let code = monitor.wait(Duration::from_secs(120)).code();
    assert_eq!(code, Some(0), "see {}", dir.path().display());
    let r = report(&dir.path().join("out"));
    assert_eq!(r["verdict"], "pass");
    assert_eq!(r["complete"], true);
    let world = procs[1].wait(Duration::from_secs(60));
    assert!(world.success());
    // The processes really were on other hosts: the world's log names the router's address.
    let log = std::fs::read_to_string(dir.path().join("world.log")).unwrap();
    assert!(log.contains("connected through a Zenoh router"), "{log}");
    for p in procs.iter_mut() {
        p.kill();
    }
}

/// One agent host's link goes down for three seconds mid-run: its agents' commands stop, and the
/// monitor reports the missed commands against those agents only.
#[test]
fn a_cut_link_is_reported_by_the_monitor() {
    let Some(h) = hosts(2) else { return };
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(dir.path(), "cut.toml", &CONFIG.replace("STEPS", "1500"));
    let (mut procs, mut monitor) = start(&h, dir.path(), &config, &swarm("cut"));
    // Wait for the run to be under way, then cut host 2 (agents 1 and 3).
    let mut lines = monitor.lines();
    let started = Instant::now();
    loop {
        let line = lines.next().expect("monitor progress").unwrap();
        if line.contains("tick ") || started.elapsed() > Duration::from_secs(60) {
            break;
        }
    }
    // Three times the world's command timeout: whatever tick the cut lands on, both agents
    // of the host miss at least two (a cut as long as the timeout may cost one agent nothing).
    h.link(2, false);
    std::thread::sleep(Duration::from_millis(3000));
    h.link(2, true);
    drop(lines);
    let code = monitor.wait(Duration::from_secs(180)).code();
    let logs = |name: &str| std::fs::read_to_string(dir.path().join(name)).unwrap_or_default();
    assert!(
        dir.path().join("out/report.json").exists(),
        "no report; monitor: {}\nworld: {}",
        logs("monitor.log"),
        logs("world.log")
    );
    let r = report(&dir.path().join("out"));
    assert_eq!(code, Some(1), "{}", r["invariants"]);
    let commands = invariant(&r, "commands");
    assert_eq!(commands["status"], "violated", "{commands}");
    let missed = &r["transport"]["missed_per_agent"];
    assert!(
        missed[1].as_u64().unwrap() > 0 && missed[3].as_u64().unwrap() > 0,
        "{missed}"
    );
    assert_eq!(missed[0], 0, "{missed}");
    assert_eq!(missed[2], 0, "{missed}");
    eprintln!("link cut for 3 s: missed per agent {missed}");
    for p in procs.iter_mut() {
        p.kill();
    }
}
