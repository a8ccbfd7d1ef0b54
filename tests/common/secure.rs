//! The secure deployment's pieces for the tests that run through it (`tests/security.rs`,
//! `tests/failover.rs`): `enclose secure-config` and a router started from its files.

use std::path::Path;

use super::{enclose, Proc};

/// `enclose secure-config` for `agents` agents of `swarm` at `endpoint`, into `dir`.
pub fn secure_config(dir: &Path, swarm: &str, endpoint: &str, agents: usize, extra: &[&str]) {
    let o = enclose()
        .args(["secure-config", "--agents", &agents.to_string()])
        .args(["--swarm", swarm, "--endpoint", endpoint])
        .args(extra)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `enclose router --zenoh-config router.json5`, started in `dir`, once it listens.
pub fn start_router(dir: &Path) -> Proc {
    let mut c = enclose();
    c.args(["router", "--zenoh-config", "router.json5"])
        .current_dir(dir);
    let mut router = Proc::start("router", c, &dir.join("router.log"));
    let line = match router.lines().next() {
        Some(Ok(line)) => line,
        other => panic!(
            "the router said nothing ({other:?}); its log:\n{}",
            std::fs::read_to_string(dir.join("router.log")).unwrap_or_default()
        ),
    };
    assert!(line.contains("listening"), "{line}");
    router
}

/// One run's processes, each a client with its own config of `dir` (`world.json5`,
/// `agent-K.json5`, `monitor.json5`) and `flags`, writing into `out`.
pub struct SecureSwarm {
    pub world: Proc,
    pub agents: Vec<Proc>,
    pub monitor: Proc,
}

/// Start the world of `config`, `agents` agents and the monitor of `swarm` through the
/// secure files of `dir`, logs in `dir`.
pub fn start_swarm(
    dir: &Path,
    swarm: &str,
    config: &Path,
    agents: usize,
    out: &Path,
    flags: &[&str],
) -> SecureSwarm {
    let cfg = |name: &str| dir.join(format!("{name}.json5")).display().to_string();
    let mut w = super::world();
    w.arg(config)
        .args(["--swarm", swarm, "--zenoh-config", &cfg("world"), "--out"])
        .arg(out)
        .args(flags);
    let world = Proc::start("world", w, &dir.join("world.log"));
    let agents = (0..agents)
        .map(|k| {
            let mut c = super::agent();
            c.args(["--id", &k.to_string(), "--swarm", swarm])
                .args(["--zenoh-config", &cfg(&format!("agent-{k}"))])
                .args(flags);
            let log = dir.join(format!("agent-{k}.log"));
            Proc::start(&format!("agent-{k}"), c, &log)
        })
        .collect();
    let mut m = super::monitor();
    m.args(["--swarm", swarm, "--zenoh-config", &cfg("monitor"), "--out"])
        .arg(out)
        .args(flags);
    let monitor = Proc::start("monitor", m, &dir.join("monitor.log"));
    SecureSwarm {
        world,
        agents,
        monitor,
    }
}
