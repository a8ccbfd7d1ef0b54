//! Zenoh's low-latency transport (`[transport] lowlatency`, `--lowlatency`) end to end: it
//! changes nothing a lockstep run computes, it is really in use, and a process that
//! disagrees with the run refuses to join, naming the flag.

use std::time::Duration;

use crate::common::*;

/// Zenoh's own line for every transport it opens says which kind it is.
const ZENOH_TRANSPORT_LOG: &str = "info,zenoh_transport::unicast::manager=debug";

#[test]
fn lockstep_trajectories_are_byte_identical_with_and_without_lowlatency() {
    let dir = tempfile::tempdir().unwrap();
    let text = three_agents(
        "ll",
        "fixed",
        0.0,
        300,
        "",
        "frames = \"random\"\nscales = \"unknown\"\nnoise_std = 0.01\nseed = 42",
    );
    let default = write_config(dir.path(), "default.toml", &text);
    let low = write_config(
        dir.path(),
        "low.toml",
        &format!("{text}[transport]\nlowlatency = true\n"),
    );
    let (a, b) = (dir.path().join("default"), dir.path().join("low"));
    let run = |config: &std::path::Path, out: &std::path::Path, test: &str| {
        let mut cmd = enclose();
        cmd.arg("run").arg(config).arg("--out").arg(out);
        cmd.args(["--swarm", &swarm(test), "--timeout", "240"]);
        cmd.env("RUST_LOG", ZENOH_TRANSPORT_LOG);
        let o = run_with_timeout(cmd, Duration::from_secs(300));
        assert_eq!(o.status.code(), Some(0), "{o:?}");
    };
    run(&default, &a, "ll-default");
    run(&low, &b, "ll-low");
    // Each run used the transport it asked for, on every link the world opened.
    let opened = |out: &std::path::Path| {
        let log = std::fs::read_to_string(out.join("logs/world.log")).unwrap();
        let lines: Vec<String> = log
            .lines()
            .filter(|l| l.contains("New transport opened"))
            .map(str::to_string)
            .collect();
        assert!(lines.len() >= 4, "three agents and a monitor: {lines:?}");
        lines
    };
    assert!(opened(&a).iter().all(|l| l.contains("lowlatency: false")));
    assert!(opened(&b).iter().all(|l| l.contains("lowlatency: true")));
    let ta = std::fs::read(a.join("trajectory.csv")).unwrap();
    let tb = std::fs::read(b.join("trajectory.csv")).unwrap();
    assert!(ta.len() > 300 * 20, "{} bytes", ta.len());
    assert!(
        ta == tb,
        "trajectory.csv differs between the default and the low-latency transport"
    );
}

#[test]
fn a_process_that_disagrees_on_lowlatency_refuses_to_join_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let text = three_agents("llx", "fixed", 0.0, 50, "", "");
    let low = write_config(
        dir.path(),
        "low.toml",
        &format!("{text}[transport]\nlowlatency = true\n"),
    );
    let default = write_config(dir.path(), "default.toml", &text);

    // The world on a config that does not ask for it: a usage error, before any session.
    let mut world_cmd = world();
    world_cmd.arg(&default).arg("--lowlatency");
    world_cmd.args(["--listen", &format!("tcp/127.0.0.1:{}", free_port())]);
    let o = run_with_timeout(world_cmd, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("--lowlatency") && said.contains("[transport]"),
        "{said}"
    );

    // A low-latency run, and an agent started without the flag: Zenoh opens the link
    // anyway (on its default transport), so the agent must refuse when it joins.
    let by_hand = ByHand::new(dir.path(), "llx");
    let mut w = by_hand.world(&low, &[]);
    let mut agent_cmd = agent();
    agent_cmd.args(["--id", "0", "--connect", &by_hand.listen]);
    agent_cmd.args(["--swarm", &by_hand.swarm, "--wait-world", "60"]);
    let o = run_with_timeout(agent_cmd, Duration::from_secs(90));
    w.kill();
    assert!(!o.status.success(), "{o:?}");
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("without `--lowlatency`") && said.contains("[transport] lowlatency = true"),
        "{said}"
    );
}
