//! World, agents and monitor started by hand, as a user spreads a run over machines: the same
//! run completes and the same files appear; a killed agent does not hang the world.

use std::time::Duration;

use crate::common::*;

#[test]
fn world_agents_and_monitor_by_hand_match_the_launcher() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "hand.toml",
        &three_agents(
            "hand",
            "rotating",
            0.3,
            400,
            "",
            "frames = \"random\"\nseed = 7",
        ),
    );
    let run = ByHand::new(dir.path(), "hand");
    let out = dir.path().join("out");
    let out_arg = out.to_str().unwrap();
    // Agents and the monitor first: they wait for the world.
    let mut agents = run.agents(&[0, 1, 2]);
    let mut mon = run.monitor(&["--out", out_arg]);
    let mut wor = run.world(&config, &["--out", out_arg]);
    let status = mon.wait(Duration::from_secs(120));
    assert_eq!(
        status.code(),
        Some(0),
        "monitor: {}",
        std::fs::read_to_string(dir.path().join("monitor.log")).unwrap()
    );
    assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(0));
    for a in &mut agents {
        assert_eq!(
            a.wait(Duration::from_secs(60)).code(),
            Some(0),
            "{} exits when the world leaves",
            a.name
        );
    }
    for f in ["trajectory.csv", "report.json", "world.json", "config.toml"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    assert_eq!(report(&out)["verdict"], "pass");
    // The launcher's run of the same config writes the same trajectory, byte for byte.
    let launched = dir.path().join("launched");
    assert!(run_config(&config, &launched, "hand-launched")
        .status
        .success());
    assert!(
        std::fs::read(out.join("trajectory.csv")).unwrap()
            == std::fs::read(launched.join("trajectory.csv")).unwrap()
    );
}

#[test]
fn a_killed_agent_times_out_is_counted_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "kill.toml",
        // The default command timeout (2 s): a live agent on a loaded machine answers well
        // within it; the killed one is waited for at most once (its token is gone in ms).
        &three_agents("kill", "fixed", 0.0, 3000, "", ""),
    );
    let run = ByHand::new(dir.path(), "kill");
    let out = dir.path().join("out");
    let out_arg = out.to_str().unwrap();
    let mut wor = run.world(&config, &["--out", out_arg]);
    let mut agents = run.agents(&[0, 1, 2]);
    let mut mon = run.monitor(&["--out", out_arg, "--progress-secs", "0.1"]);
    // Once the run is under way (the monitor reports progress), kill agent 1.
    let mut lines = mon.lines();
    let first = lines
        .find(|l| l.as_ref().is_ok_and(|l| l.starts_with("tick ")))
        .expect("progress")
        .unwrap();
    assert!(
        first.contains("missed 0") && first.contains("all invariants hold"),
        "{first}"
    );
    agents[1].kill();
    // Keep reading the monitor's stdout so it never blocks on a full pipe.
    let reader = std::thread::spawn(move || lines.map_while(Result::ok).collect::<Vec<_>>());
    assert_eq!(
        mon.wait(Duration::from_secs(120)).code(),
        Some(1),
        "the monitor's verdict is fail"
    );
    assert_eq!(
        wor.wait(Duration::from_secs(60)).code(),
        Some(0),
        "the world finishes the run"
    );
    let lines = reader.join().unwrap();
    assert!(
        lines.iter().any(|l| l.contains("verdict: FAIL")),
        "{lines:?}"
    );
    let r = report(&out);
    assert_eq!(r["verdict"], "fail");
    assert_eq!(r["complete"], true);
    let missed = r["transport"]["missed_per_agent"].as_array().unwrap();
    assert_eq!(missed[0], 0);
    assert!(
        missed[1].as_u64().unwrap() > 100,
        "agent 1 missed {:?} ticks",
        missed[1]
    );
    assert_eq!(missed[2], 0);
    assert_eq!(invariant(&r, "commands")["holds"], false);
    let world: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("world.json")).unwrap()).unwrap();
    let gone = world["liveliness"].as_array().unwrap();
    assert!(
        gone.iter()
            .any(|e| e["agent"] == 1 && e["present"] == false),
        "the world saw agent 1 go: {world}"
    );
    for k in [0, 2] {
        assert_eq!(agents[k].wait(Duration::from_secs(60)).code(), Some(0));
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("`commands` did NOT hold") && md.contains("- agent 1:"),
        "{md}"
    );
    let a1 = &r["transport"]["agents"][1];
    assert_eq!(
        a1["alive"], false,
        "the monitor saw agent 1's token go: {a1}"
    );
}

#[test]
fn an_agent_with_an_id_out_of_range_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "id.toml",
        &three_agents("id", "fixed", 0.0, 10, "startup_timeout_s = 20", ""),
    );
    let run = ByHand::new(dir.path(), "badid");
    let _world = run.world(&config, &["--no-monitor"]);
    let mut c = agent();
    c.args([
        "--id",
        "7",
        "--connect",
        &run.listen,
        "--swarm",
        &run.swarm,
        "--wait-world",
        "20",
    ]);
    let o = run_with_timeout(c, Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("--id 7 is out of range") && stderr.contains("3 agents"),
        "{stderr}"
    );
}

#[test]
fn the_world_names_the_agents_that_never_came() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "late.toml",
        &three_agents("late", "fixed", 0.0, 10, "startup_timeout_s = 5", ""),
    );
    let run = ByHand::new(dir.path(), "late");
    let mut wor = run.world(&config, &["--no-monitor"]);
    let _agents = run.agents(&[0, 2]);
    assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(1));
    let log = std::fs::read_to_string(dir.path().join("world.log")).unwrap();
    assert!(
        log.contains("start-up timed out") && log.contains("agents [1]"),
        "{log}"
    );
}

#[test]
fn one_agent_with_a_wrong_gain_breaks_the_invariants_and_the_monitor_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "wrong.toml",
        &three_agents(
            "wrong",
            "fixed",
            0.0,
            500,
            "",
            "frames = \"random\"\nseed = 11",
        ),
    );
    let run = ByHand::new(dir.path(), "wrong");
    let out = dir.path().join("out");
    let out_arg = out.to_str().unwrap();
    let mut wor = run.world(&config, &["--out", out_arg]);
    let mut agents = run.agents(&[0, 2]);
    let mut c = agent();
    c.args([
        "--id",
        "1",
        "--connect",
        &run.listen,
        "--swarm",
        &run.swarm,
        "--gain",
        "1.3",
    ]);
    agents.push(Proc::start("agent-1", c, &dir.path().join("agent-1.log")));
    let mut mon = run.monitor(&["--out", out_arg]);
    assert_eq!(mon.wait(Duration::from_secs(120)).code(), Some(1));
    assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(0));
    let r = report(&out);
    assert_eq!(r["verdict"], "fail");
    for name in ["scale", "angle", "centroid"] {
        let i = invariant(&r, name);
        assert_eq!(i["status"], "violated", "{name}: {i}");
        assert!(
            i["first_violation_tick"].as_u64().unwrap() <= 5,
            "{name} is caught at once: {i}"
        );
    }
    // Its estimates are still right (its fit is the same): only its motion is wrong.
    assert_eq!(invariant(&r, "agreement-scale")["status"], "holds");
    assert_eq!(invariant(&r, "commands")["status"], "holds");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.starts_with("# Run `wrong`: FAIL"), "{md}");
    assert!(md.contains("`scale` did NOT hold"), "{md}");
    // Not "outside the theory": a failure, and the report names the agent that departed.
    assert_eq!(r["law_preconditions"][0]["holds"], true);
    let off = r["summary"]["off_law"].as_array().unwrap();
    assert_eq!(off.len(), 1, "only agent 1 departed: {off:?}");
    assert_eq!(
        (off[0]["agent"].as_u64(), off[0]["first_tick"].as_u64()),
        (Some(1), Some(1))
    );
    assert!(
        md.contains("agent 1's commands do not match law `fixed`"),
        "{md}"
    );
    let log = std::fs::read_to_string(dir.path().join("agent-1.log")).unwrap();
    assert!(log.contains("running with overrides"), "{log}");
}

#[test]
fn a_monitor_that_joins_late_reports_from_where_it_joined() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "late.toml",
        &three_agents(
            "latemon",
            "rotating-sampled",
            0.5,
            6000,
            "",
            "frames = \"random\"\nseed = 2",
        ),
    );
    let run = ByHand::new(dir.path(), "latemon");
    let mut world = run.world_piped(&config, &["--no-monitor"]);
    let _agents = run.agents(&[0, 1, 2]);
    // Wait until the world has started ticking, then start the monitor.
    let mut log = std::io::BufReader::new(world.stderr.take().unwrap()).lines();
    assert!(
        log.by_ref()
            .map_while(Result::ok)
            .any(|l| l.contains("starting tick 0")),
        "the world never started"
    );
    let drain = std::thread::spawn(move || log.map_while(Result::ok).collect::<Vec<_>>());
    let out = dir.path().join("out");
    let mut mon = run.monitor(&["--out", out.to_str().unwrap()]);
    let code = mon.wait(Duration::from_secs(120)).code();
    let _ = world.wait();
    let world_log = drain.join().unwrap();
    let r = report(&out);
    assert_eq!(code, Some(0), "{r:#}\n{world_log:?}");
    let first = r["summary"]["first_tick"].as_u64().unwrap();
    assert!(first > 0, "the monitor joined after tick 0");
    assert_eq!(r["summary"]["last_tick"], 6000);
    assert_eq!(r["ticks"].as_u64().unwrap(), 6001 - first);
    assert_eq!(invariant(&r, "scale")["status"], "holds");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains(&format!("it joined at tick {first}")), "{md}");
}

/// `enclose agents --ids ..` starts a batch of agents for a world started elsewhere (here:
/// by hand, after them); they join, the run passes, and the batch exits 0 with the world.
#[test]
fn a_batch_of_agents_joins_a_world_started_later() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "batch.toml",
        &three_agents(
            "batch",
            "fixed",
            0.0,
            300,
            "",
            "frames = \"random\"\nseed = 4",
        ),
    );
    let run = ByHand::new(dir.path(), "batch");
    let out = dir.path().join("out");
    let out_arg = out.to_str().unwrap();
    let mut batch = {
        let mut c = enclose();
        c.args([
            "agents",
            "--ids",
            "0..2",
            "--swarm",
            &run.swarm,
            "--connect",
            &run.listen,
        ])
        .arg("--logs")
        .arg(dir.path().join("batch-logs"));
        Proc::start("agents", c, &dir.path().join("agents.log"))
    };
    let mut mon = run.monitor(&["--out", out_arg]);
    let mut wor = run.world(&config, &["--out", out_arg]);
    assert_eq!(mon.wait(Duration::from_secs(120)).code(), Some(0));
    assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(0));
    assert_eq!(batch.wait(Duration::from_secs(60)).code(), Some(0));
    for k in 0..3 {
        let log =
            std::fs::read_to_string(dir.path().join(format!("batch-logs/agent-{k}.log"))).unwrap();
        assert!(log.contains("agent joined"), "{log}");
    }
    // A bad id list is refused before anything starts.
    let o = enclose()
        .args(["agents", "--ids", "5..2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("empty range"));
}

/// `enclose agents --per-process 3` hosts the three agents in one enclose-agent process, each
/// with its own session: they join, the run passes with no command missed, and the lockstep
/// trajectory is the one three processes give.
#[test]
fn a_host_process_runs_several_agents_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut trajectories = Vec::new();
    for per_process in ["1", "3"] {
        let tag = format!("host{per_process}");
        let config = write_config(
            dir.path(),
            &format!("{tag}.toml"),
            &three_agents(&tag, "fixed", 0.0, 300, "", "frames = \"random\"\nseed = 4"),
        );
        let run = ByHand::new(dir.path(), &tag);
        let out = dir.path().join(&tag);
        let out_arg = out.to_str().unwrap();
        let logs = dir.path().join(format!("{tag}-logs"));
        let mut batch = {
            let mut c = enclose();
            c.args(["agents", "--ids", "0..2", "--per-process", per_process])
                .args(["--swarm", &run.swarm, "--connect", &run.listen])
                .arg("--logs")
                .arg(&logs);
            Proc::start("agents", c, &dir.path().join(format!("{tag}.log")))
        };
        let mut mon = run.monitor(&["--out", out_arg]);
        let mut wor = run.world(&config, &["--out", out_arg]);
        assert_eq!(mon.wait(Duration::from_secs(120)).code(), Some(0));
        assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(0));
        assert_eq!(batch.wait(Duration::from_secs(60)).code(), Some(0));
        let world: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("world.json")).unwrap()).unwrap();
        assert_eq!(world_summary(&out).missed, [0, 0, 0], "{world}");
        let logs: Vec<_> = std::fs::read_dir(&logs).unwrap().flatten().collect();
        if per_process == "3" {
            assert_eq!(logs.len(), 1, "one process, one log");
            let log = std::fs::read_to_string(logs[0].path()).unwrap();
            assert_eq!(log.matches("agent joined").count(), 3, "{log}");
        } else {
            assert_eq!(logs.len(), 3, "a process per agent");
        }
        trajectories.push(std::fs::read(out.join("trajectory.csv")).unwrap());
    }
    assert!(
        trajectories[0] == trajectories[1],
        "the host changed the trajectory"
    );
}
