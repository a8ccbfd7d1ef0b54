//! The run's network-namespace hosts (`[network] hosts = "netns"`): one Linux network
//! namespace for the router, the world and the monitor (`core`), one per agent process,
//! each with an `eth0` on one bridge in a namespace of its own (`hub`), each process
//! started inside its host by `ip netns exec` and bound to its host's address. The launcher
//! itself stays in the machine's namespace and reaches the run through a Unix socket that
//! the listening process (world or router) also listens on.
//!
//! Every name starts with `enclose-<launcher pid>-`: [`Hosts`] deletes its namespaces when
//! dropped (every exit path of `enclose run`: the end, Ctrl-C, an error, a panic), and
//! [`Hosts::new`] first deletes those of launchers that are gone (one killed by SIGKILL).
//! The faults on links ([`nemesis`]) act in an agent host's namespace.

mod nemesis;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

use anyhow::{anyhow, bail, Context, Result};

use crate::process_faults::{Act, Process};

/// Every name of ours starts with this, then the launcher's pid.
const PREFIX: &str = "enclose-";

/// The port the listening process takes on the core host.
const PORT: u16 = 7447;

/// The run's hosts, deleted on drop.
#[derive(Debug)]
pub struct Hosts {
    /// `enclose-<pid>-`.
    stem: String,
    hub: String,
    core: String,
    /// Agent host of each agent process, by its first id.
    agents: BTreeMap<usize, String>,
    /// Every namespace made so far, deleted on drop.
    made: Vec<String>,
    /// The Unix socket the launcher reaches the run through.
    socket: PathBuf,
}

/// `ip ARGS`, its stderr in the error.
pub(crate) fn ip(args: &[&str]) -> Result<()> {
    let o = Command::new("ip")
        .args(args)
        .output()
        .context("starting `ip` (install iproute2)")?;
    if !o.status.success() {
        bail!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    Ok(())
}

impl Hosts {
    /// A core host and one host per agent process (`first_ids`: each one's first agent id),
    /// on one bridge; the leftovers of launchers that are gone deleted first.
    pub fn new(first_ids: &[usize]) -> Result<Self> {
        sweep_leftovers();
        let stem = format!("{PREFIX}{}-", std::process::id());
        let socket = std::env::temp_dir().join(format!("{stem}zenoh.sock"));
        let _ = std::fs::remove_file(&socket);
        let mut hosts = Hosts {
            hub: format!("{stem}hub"),
            core: format!("{stem}core"),
            agents: first_ids
                .iter()
                .map(|&k| (k, format!("{stem}agent-{k}")))
                .collect(),
            made: Vec::new(),
            socket,
            stem,
        };
        hosts.build().map_err(|e| {
            anyhow!(
                "`[network] hosts = \"netns\"`: the network-namespace hosts cannot be made here ({e:#}): run `enclose run` as root on Linux with iproute2 (and nftables for `link-loss`), or drop `[network]` to run on loopback"
            )
        })?;
        tracing::info!(
            "network-namespace hosts: {} (core {}) and {} agent hosts",
            hosts.core,
            hosts.core_addr(),
            hosts.agents.len()
        );
        Ok(hosts)
    }

    fn build(&mut self) -> Result<()> {
        let hub = self.hub.clone();
        ip(&["netns", "add", &hub])?;
        self.made.push(hub.clone());
        ip(&["-n", &hub, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &hub, "link", "set", "br0", "up"])?;
        let hosts: Vec<String> = std::iter::once(self.core.clone())
            .chain(self.agents.values().cloned())
            .collect();
        for (h, ns) in hosts.iter().enumerate() {
            ip(&["netns", "add", ns])?;
            self.made.push(ns.clone());
            let port = format!("p{h}");
            ip(&[
                "-n", &hub, "link", "add", &port, "type", "veth", "peer", "name", "eth0", "netns",
                ns,
            ])?;
            ip(&["-n", &hub, "link", "set", &port, "master", "br0"])?;
            ip(&["-n", &hub, "link", "set", &port, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
            let addr = format!("{}/16", address(h));
            ip(&["-n", ns, "addr", "add", &addr, "dev", "eth0"])?;
            ip(&["-n", ns, "link", "set", "eth0", "up"])?;
        }
        Ok(())
    }

    /// The core host's address.
    pub fn core_addr(&self) -> String {
        address(0)
    }

    /// Where the listening process (the world, or the router) listens for the others.
    pub fn endpoint(&self) -> String {
        format!("tcp/{}:{PORT}", self.core_addr())
    }

    /// Where the listening process also listens for the launcher (its tick follower and
    /// terminal view), from this machine's own namespace.
    pub fn launcher_endpoint(&self) -> String {
        format!("unixsock-stream/{}", self.socket.display())
    }

    /// The namespace `process` runs in.
    fn namespace(&self, process: Process) -> &str {
        match process {
            Process::Agent(k) => self.agents.get(&k).unwrap_or(&self.core),
            _ => &self.core,
        }
    }

    /// `cmd`, started inside `process`'s host.
    pub fn wrap(&self, process: Process, cmd: &Command) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", self.namespace(process)])
            .arg(cmd.get_program())
            .args(cmd.get_args());
        for (k, v) in cmd.get_envs() {
            match v {
                Some(v) => c.env(k, v),
                None => c.env_remove(k),
            };
        }
        if let Some(dir) = cmd.get_current_dir() {
            c.current_dir(dir);
        }
        c
    }

    /// The agent host of the process whose first id is `k`.
    fn agent(&self, k: usize) -> Result<&str> {
        self.agents
            .get(&k)
            .map(String::as_str)
            .ok_or_else(|| anyhow!("agent {k} has no host of its own"))
    }

    /// `percent` % of the packets in and out of agent `k`'s host dropped from now on.
    pub fn loss_on(&self, k: usize, percent: u8) -> Result<()> {
        nemesis::loss_on(self.agent(k)?, percent)
    }

    /// The loss on agent `k`'s host removed; the packets it dropped, both ways.
    pub fn loss_off(&self, k: usize) -> Result<u64> {
        nemesis::loss_off(self.agent(k)?)
    }

    /// Agent `k`'s host's link up or down.
    pub fn link(&self, k: usize, up: bool) -> Result<()> {
        let ns = self.agent(k)?;
        ip(&[
            "-n",
            ns,
            "link",
            "set",
            "eth0",
            if up { "up" } else { "down" },
        ])
    }

    /// Carry out a fault's `act` on agent `k`'s link: for `loss-off`, the packets dropped.
    pub fn act(&self, k: usize, act: Act) -> Result<Option<u64>> {
        match act {
            Act::LossOn { percent } => self.loss_on(k, percent).map(|()| None),
            Act::LossOff => self.loss_off(k).map(Some),
            Act::LinkDown => self.link(k, false).map(|()| None),
            Act::LinkUp => self.link(k, true).map(|()| None),
            other => bail!("{other:?} is not an act on a link"),
        }
    }

    /// The name every namespace of this run starts with.
    pub fn stem(&self) -> &str {
        &self.stem
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in self.made.iter().rev() {
            if let Err(e) = ip(&["netns", "del", ns]) {
                tracing::warn!("could not delete network namespace {ns}: {e:#}");
            }
        }
        let _ = std::fs::remove_file(&self.socket);
    }
}

/// `Ok` when network-namespace hosts (and the loss's nftables) can be made here, else why
/// not: a namespace made and deleted at once, and `nft --version`.
pub fn available() -> Result<(), String> {
    let probe = format!("{PREFIX}{}-probe", std::process::id());
    let made = ip(&["netns", "add", &probe]);
    let _ = ip(&["netns", "del", &probe]);
    made.map_err(|e| format!("network namespaces cannot be made ({e:#}): run as root"))?;
    match Command::new("nft").arg("--version").output() {
        Ok(o) if o.status.success() => Ok(()),
        _ => Err("nft is not there: apt-get install nftables".into()),
    }
}

/// The address of host `h` (0: core) on the bridge's 10.77.0.0/16.
fn address(h: usize) -> String {
    format!("10.77.{}.{}", h / 250, h % 250 + 1)
}

/// Delete the namespaces (and sockets) of launchers that are no longer running.
fn sweep_leftovers() {
    let Ok(o) = Command::new("ip").args(["netns", "list"]).output() else {
        return;
    };
    let mut gone = Vec::new();
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        let name = line.split_whitespace().next().unwrap_or("");
        if let Some(pid) = leftover_pid(name) {
            if !std::path::Path::new(&format!("/proc/{pid}")).exists() {
                gone.push((name.to_string(), pid));
            }
        }
    }
    for (name, pid) in gone {
        tracing::warn!("deleting network namespace {name}, left by enclose run {pid} (gone)");
        let _ = ip(&["netns", "del", &name]);
        let sock = std::env::temp_dir().join(format!("{PREFIX}{pid}-zenoh.sock"));
        let _ = std::fs::remove_file(sock);
    }
}

/// The launcher pid in one of our namespaces' names (`enclose-<pid>-...`).
fn leftover_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix(PREFIX)?;
    let (pid, _) = rest.split_once('-')?;
    pid.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_addresses() {
        assert_eq!(leftover_pid("enclose-4242-agent-3"), Some(4242));
        assert_eq!(leftover_pid("enclose-4242-hub"), Some(4242));
        assert_eq!(leftover_pid("ens1231"), None);
        assert_eq!(leftover_pid("enclose-x-hub"), None);
        assert_eq!(address(0), "10.77.0.1");
        assert_eq!(address(251), "10.77.1.2");
    }
}
