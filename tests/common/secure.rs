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
