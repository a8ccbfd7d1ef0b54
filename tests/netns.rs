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

use enclose_core::contracts::invariant::SAFETY_INVARIANTS;

use crate::common::*;

/// Four namespaces on one bridge (in a fifth), torn down on drop.
struct Hosts {
    hub: String,
    names: Vec<String>,
    subnet: u8,
}

pub(crate) fn ip(args: &[&str]) -> Result<(), String> {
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

/// A nemesis on one host's link: every packet in or out of it dropped with probability
/// `percent` %, by nftables' random number in the host's namespace (the kernel here has no
/// `sch_netem`, so no delay, jitter, duplication or reordering: loss, and `Hosts::link`'s
/// partition, are what it can do). Removed on drop.
struct Loss<'a> {
    hosts: &'a Hosts,
    host: usize,
}

impl<'a> Loss<'a> {
    fn on(hosts: &'a Hosts, host: usize, percent: u32) -> Result<Self, String> {
        let rules = format!(
            "table inet nemesis {{\n\
             chain egress {{ type filter hook output priority 0; numgen random mod 100 < {percent} counter drop; }}\n\
             chain ingress {{ type filter hook input priority 0; numgen random mod 100 < {percent} counter drop; }}\n\
             }}\n"
        );
        let mut nft = Command::new("ip")
            .args(["netns", "exec", &hosts.names[host], "nft", "-f", "-"])
            .stdin(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .map_err(|e| format!("nft could not be started (apt-get install nftables): {e}"))?;
        nft.stdin
            .take()
            .unwrap()
            .write_all(rules.as_bytes())
            .unwrap();
        let o = nft.wait_with_output().map_err(|e| e.to_string())?;
        if !o.status.success() {
            return Err(format!(
                "nft: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ));
        }
        Ok(Self { hosts, host })
    }

    /// Packets dropped so far, both ways.
    fn dropped(&self) -> u64 {
        let o = Command::new("ip")
            .args(["netns", "exec", &self.hosts.names[self.host]])
            .args(["nft", "list", "table", "inet", "nemesis"])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        text.split("packets ")
            .skip(1)
            .filter_map(|rest| rest.split_whitespace().next()?.parse::<u64>().ok())
            .sum()
    }
}

impl Drop for Loss<'_> {
    fn drop(&mut self) {
        let _ = Command::new("ip")
            .args(["netns", "exec", &self.hosts.names[self.host]])
            .args(["nft", "delete", "table", "inet", "nemesis"])
            .status();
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
            skip(&e);
            None
        }
    }
}

/// Say loudly that the multi-host tests did not run because of `why`, or fail under
/// `ENCLOSE_REQUIRE_NETNS=1`.
fn skip(why: &str) {
    let msg =
        format!("network namespaces cannot be made here ({why}): the multi-host tests did NOT run");
    if std::env::var("ENCLOSE_REQUIRE_NETNS").as_deref() == Ok("1") {
        panic!("{msg} (ENCLOSE_REQUIRE_NETNS=1)");
    }
    // Straight to the terminal: the test harness hides what a passing test prints
    // with `eprintln!`, and a skip must be seen.
    let _ = writeln!(std::io::stderr(), "SKIPPED: {msg}");
}

/// Whether network namespaces (and nftables, for the loss) can be made here; if not, the
/// test says so loudly and returns (see [`skip`]).
pub(crate) fn netns_here() -> bool {
    static PROBES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let probe = format!("enclose-probe-{}-{n}", std::process::id());
    let made = ip(&["netns", "add", &probe]);
    let _ = ip(&["netns", "del", &probe]);
    let nft = Command::new("nft").arg("--version").output();
    match (made, nft) {
        (Ok(()), Ok(o)) if o.status.success() => true,
        (Err(e), _) => {
            skip(&e);
            false
        }
        _ => {
            skip("nft not found: apt-get install nftables");
            false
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

/// Four agents around a static target, `STEPS` steps of 0.01 s, in lockstep.
pub(crate) const CONFIG: &str = r#"name = "hosts"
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

/// Lockstep across hosts through 10 % packet loss on both agent hosts' links, both ways, for
/// the whole run: Zenoh's TCP retransmits and the world waits, and asks again, so not one
/// command is missed and the trajectory is the lossless run's, byte for byte.
#[test]
fn lockstep_keeps_its_exact_trajectory_through_ten_percent_loss() {
    // No command may time out, however long TCP takes to get a packet through.
    let config_text = CONFIG
        .replace("STEPS", "150")
        .replace("command_timeout_ms = 1000", "command_timeout_ms = 60000");
    let run = |tag: u8, percent: Option<u32>| {
        let h = hosts(tag)?;
        let dir = tempfile::tempdir().unwrap();
        let config = write_config(dir.path(), "loss.toml", &config_text);
        let nemesis: Vec<Loss> = match percent {
            Some(p) => [1, 2]
                .into_iter()
                .map(|host| Loss::on(&h, host, p).unwrap_or_else(|e| panic!("{e}")))
                .collect(),
            None => Vec::new(),
        };
        let (mut procs, mut monitor) =
            start(&h, dir.path(), &config, &swarm(&format!("loss{tag}")));
        let code = monitor.wait(Duration::from_secs(240)).code();
        let dropped: u64 = nemesis.iter().map(Loss::dropped).sum();
        let out = dir.path().join("out");
        assert_eq!(
            code,
            Some(0),
            "loss {percent:?}: see {}",
            dir.path().display()
        );
        assert!(procs[1].wait(Duration::from_secs(60)).success());
        for p in procs.iter_mut() {
            p.kill();
        }
        let trajectory = std::fs::read(out.join("trajectory.csv")).unwrap();
        Some((trajectory, world_summary(&out), dropped))
    };
    let Some((clean, clean_world, _)) = run(3, None) else {
        return;
    };
    let (lossy, lossy_world, dropped) = run(4, Some(10)).unwrap();
    assert!(dropped > 20, "the nemesis dropped only {dropped} packets");
    assert_eq!(
        lossy_world.missed.iter().sum::<u64>(),
        0,
        "{:?}",
        lossy_world.missed
    );
    assert!(clean == lossy, "the trajectory changed under loss");
    eprintln!(
        "10 % loss on both agent hosts: {dropped} packets dropped; asked again {} times \
         (lossless {}); {:.0} ticks/s (lossless {:.0})",
        lossy_world.asked_again,
        clean_world.asked_again,
        lossy_world.ticks_per_sec,
        clean_world.ticks_per_sec
    );
}

/// Realtime across hosts through 10 % loss on one agent host's link: TCP's retransmits hold
/// that host's commands past the agent timeout, so its agents miss ticks and stop, and the
/// monitor counts the missed commands against them alone. Safety and the agents'
/// agreement hold; the motion checks break where the theory says they must (a stopped agent
/// is not moving by the law).
#[test]
fn realtime_through_loss_misses_commands_on_the_lossy_host_only() {
    let Some(h) = hosts(5) else { return };
    let dir = tempfile::tempdir().unwrap();
    let text = CONFIG.replace("STEPS", "400").replace(
        "command_timeout_ms = 1000",
        "mode = \"realtime\"\nagent_timeout_ms = 100",
    );
    let config = write_config(dir.path(), "rtloss.toml", &text);
    let nemesis = Loss::on(&h, 2, 10).unwrap_or_else(|e| panic!("{e}"));
    let (mut procs, mut monitor) = start(&h, dir.path(), &config, &swarm("rtloss"));
    let code = monitor.wait(Duration::from_secs(120)).code();
    let dropped = nemesis.dropped();
    for p in procs.iter_mut() {
        p.kill();
    }
    let r = report(&dir.path().join("out"));
    let missed = &r["transport"]["missed_per_agent"];
    let on = |k: usize| missed[k].as_u64().unwrap();
    assert!(dropped > 20, "the nemesis dropped only {dropped} packets");
    assert!(on(1) + on(3) > 0, "{missed}");
    assert_eq!((on(0), on(2)), (0, 0), "{missed}");
    assert_eq!(code, Some(1), "{}", r["invariants"]);
    let violated: Vec<&str> = r["invariants"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| i["status"] == "violated")
        .map(|i| i["name"].as_str().unwrap())
        .collect();
    // A stopped agent does not move by the law, so the motion checks may break from its
    // first missed tick (the theory needs every command); what must not break is safety,
    // nor the agents' agreement on what they see.
    assert!(violated.contains(&"commands"), "{violated:?}");
    let kept = SAFETY_INVARIANTS
        .into_iter()
        .chain(["agreement-scale", "agreement-angle"]);
    for name in kept {
        assert!(!violated.contains(&name), "{name} broke: {violated:?}");
    }
    eprintln!(
        "10 % loss on host 2 in realtime: {dropped} packets dropped, missed per agent \
         {missed}, violated {violated:?}"
    );
}
