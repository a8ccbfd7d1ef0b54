//! The launcher: determinism, bad configs, `enclose check`, Ctrl-C, realtime.

use std::time::Duration;

use crate::common::*;

#[test]
fn the_same_config_and_seed_give_byte_identical_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    // Random frames, noise, time-varying unknown scales and a random-walk target: every
    // random choice of the run, all from the seed.
    let text = three_agents("det", "fixed", 0.0, 300, "", "frames = \"random\"\nscales = \"unknown\"\nnoise_std = 0.01\nseed = 42")
        .replace("[swarm]", "[swarm]\nnormalise = [0, 2]")
        .replace("motion = \"sinusoid\"\nstart = [0.5, 0.3]\nvelocity = [0.0, 0.0]\namplitude = [0.5, 0.5]\nomega = [0.5, 1.0]\nphase = [0.0, 0.0]", "motion = \"random-walk\"\nstart = [0.5, 0.3]\nspeed = 0.3");
    let config = write_config(dir.path(), "det.toml", &text);
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    assert!(run_config(&config, &a, "det-a").status.success());
    assert!(run_config(&config, &b, "det-b").status.success());
    let ta = std::fs::read(a.join("trajectory.csv")).unwrap();
    let tb = std::fs::read(b.join("trajectory.csv")).unwrap();
    assert_eq!(ta.len(), tb.len());
    assert!(
        ta == tb,
        "trajectory.csv differs between two runs of the same config"
    );
    // And it is not trivially so: the seed matters.
    let c = dir.path().join("c");
    let other = write_config(
        dir.path(),
        "det2.toml",
        &text.replace("seed = 42", "seed = 43"),
    );
    assert!(run_config(&other, &c, "det-c").status.success());
    assert!(std::fs::read(c.join("trajectory.csv")).unwrap() != ta);
}

/// `enclose run --agents-per-process 2` starts the three agents as two enclose-agent processes
/// (ids 0,1 and 2) and gives the trajectory one process per agent gives; with a fault that
/// pauses an agent's process it is refused before anything starts.
#[test]
fn agent_hosts_change_nothing_and_refuse_process_faults_on_agents() {
    let dir = tempfile::tempdir().unwrap();
    let text = three_agents(
        "hosts",
        "fixed",
        0.0,
        300,
        "",
        "frames = \"random\"\nseed = 7",
    );
    let config = write_config(dir.path(), "hosts.toml", &text);
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    assert!(run_config(&config, &one, "hosts-1").status.success());
    let mut cmd = enclose();
    cmd.arg("run").arg(&config).arg("--out").arg(&two).args([
        "--swarm",
        &swarm("hosts-2"),
        "--agents-per-process",
        "2",
    ]);
    let o = run_with_timeout(cmd, Duration::from_secs(300));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut agent_logs: Vec<String> = std::fs::read_dir(two.join("logs"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("agent-"))
        .collect();
    agent_logs.sort();
    assert_eq!(agent_logs, ["agent-0.log", "agent-2.log"]);
    let host = std::fs::read_to_string(two.join("logs/agent-0.log")).unwrap();
    assert_eq!(host.matches("agent joined").count(), 2, "{host}");
    assert!(
        std::fs::read(one.join("trajectory.csv")).unwrap()
            == std::fs::read(two.join("trajectory.csv")).unwrap(),
        "the hosts changed the trajectory"
    );
    let paused = write_config(
        dir.path(),
        "paused.toml",
        &format!(
            "{text}\n[[faults]]\nkind = \"pause\"\nstart = 1.0\nduration = 0.1\nagents = [1]\n"
        ),
    );
    let o = enclose()
        .arg("run")
        .arg(&paused)
        .args(["--agents-per-process", "2", "--out"])
        .arg(dir.path().join("refused"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--agents-per-process") && err.contains("[[faults]]"),
        "{err}"
    );
    assert!(!dir.path().join("refused/logs/world.log").exists());
}

#[test]
fn bad_configs_exit_2_naming_the_key_and_start_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let good = three_agents("bad", "fixed", 0.0, 10, "", "");
    let cases = [
        (
            "unknown key",
            good.replace("gain = 1.0", "gain = 1.0\ngian = 2.0"),
            "gian",
        ),
        (
            "wrong initial length",
            good.replace(", [0.4, 1.5]]", "]"),
            "swarm.initial",
        ),
        (
            "dalpha out of range",
            good.replace("law = \"fixed\"", "law = \"rotating\"")
                .replace("dalpha = 0", "dalpha = 2"),
            "swarm.dalpha",
        ),
        (
            "zero gain",
            good.replace("gain = 1.0", "gain = 0.0"),
            "swarm.gain",
        ),
        (
            "negative gain",
            good.replace("gain = 1.0", "gain = -1.0"),
            "swarm.gain",
        ),
        ("not toml", "name = \n".to_string(), "TOML parse error"),
    ];
    for (what, text, key) in cases {
        let config = write_config(dir.path(), "bad.toml", &text);
        let out = dir.path().join("out");
        let mut cmd = enclose();
        cmd.arg("run").arg(&config).arg("--out").arg(&out);
        let o = run_with_timeout(cmd, Duration::from_secs(30));
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {stderr}");
        assert!(
            stderr.contains(key),
            "{what}: stderr does not name `{key}`: {stderr}"
        );
        assert!(
            !out.exists(),
            "{what}: a bad config must change nothing, but {} was created",
            out.display()
        );
        let mut cmd = enclose();
        cmd.arg("check").arg(&config);
        let o = run_with_timeout(cmd, Duration::from_secs(30));
        assert_eq!(o.status.code(), Some(2), "check, {what}");
    }
    // Usage errors are exit 2 too.
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("run");
            c
        },
        Duration::from_secs(30),
    );
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn check_prints_the_theorem_5_5_condition() {
    let dir = tempfile::tempdir().unwrap();
    let ok = write_config(
        dir.path(),
        "ok.toml",
        &three_agents("ok", "fixed", 0.0, 10, "", ""),
    );
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("check").arg(&ok);
            c
        },
        Duration::from_secs(30),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}");
    assert!(stdout.contains("initial condition HOLDS"), "{stdout}");
    // Two agents swapped: the initial condition fails, and the pair is named.
    let swapped = three_agents("sw", "fixed", 0.0, 10, "", "").replace(
        "initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]",
        "initial = [[1.3, -0.1], [0.1, 0.2], [0.4, 1.5]]",
    );
    let bad = write_config(dir.path(), "sw.toml", &swapped);
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("check").arg(&bad);
            c
        },
        Duration::from_secs(30),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert!(stdout.contains("initial condition FAILS"), "{stdout}");
    assert!(stdout.contains("agent 0 - agent 1"), "{stdout}");
}

/// `enclose check` on a campaign file checks it as one: every run's config and its base
/// (not `unknown field base`); a bad scenario is a usage error naming it.
/// `enclose check` says what Remark 5 adds to a run, checks the Remark 5 campaign, and
/// refuses a bad steering or schedule naming the key.
#[test]
fn check_describes_remark5_runs_and_names_bad_keys() {
    let check = |path: &std::path::Path| {
        let mut c = enclose();
        c.arg("check").arg(path);
        let o = run_with_timeout(c, Duration::from_secs(30));
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        (o.status.code(), text)
    };
    for (file, says) in [
        (
            "remark5-scale.toml",
            "Remark 5: agent 0 steers s_o to s_star = 1.5",
        ),
        (
            "remark5-switch.toml",
            "at tick 600 (t = 6 s) every agent switches to fixed",
        ),
        (
            "remark5-rule.toml",
            "while its estimate of the target's speed is below 0.15",
        ),
        (
            "campaigns/remark5.toml",
            "5 scenarios x 2 laws x 2 seeds = 20 runs",
        ),
    ] {
        let (code, text) = check(&repo().join("configs").join(file));
        assert_eq!(code, Some(0), "{file}: {text}");
        assert!(text.contains(says), "{file}: {text}");
    }
    let dir = tempfile::tempdir().unwrap();
    let scale = std::fs::read_to_string(repo().join("configs/remark5-scale.toml")).unwrap();
    let switch = std::fs::read_to_string(repo().join("configs/remark5-switch.toml")).unwrap();
    for (name, text, key) in [
        (
            "s_star",
            scale.replace("s_star = 1.5", "s_star = -1.0"),
            "swarm.steer.s_star",
        ),
        (
            "times",
            switch.replace("t = 6.0", "t = 2.0"),
            "swarm.switch[1].t",
        ),
        (
            "law",
            switch.replace("law = \"fixed\"\n\n", "law = \"spin\"\n\n"),
            "swarm.switch[1].law",
        ),
    ] {
        let (code, out) = check(&write_config(dir.path(), &format!("{name}.toml"), &text));
        assert_eq!(code, Some(2), "{name}: {out}");
        assert!(out.contains(&format!("`{key}`")), "{name}: {out}");
    }
}

#[test]
fn check_recognises_a_campaign_file() {
    let check = |path: &std::path::Path| {
        let mut c = enclose();
        c.arg("check").arg(path);
        run_with_timeout(c, Duration::from_secs(30))
    };
    let o = check(&repo().join("configs/campaigns/faults.toml"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("a campaign (run it with `enclose campaign"),
        "{stdout}"
    );
    assert!(stdout.contains("x 2 laws x 3 seeds"), "{stdout}");
    assert!(stdout.contains("fig2-example1.toml: valid"), "{stdout}");
    assert!(stdout.contains("initial condition HOLDS"), "{stdout}");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("base.toml"),
        three_agents("b", "fixed", 0.0, 10, "", ""),
    )
    .unwrap();
    let bad = write_config(
        dir.path(),
        "c.toml",
        "name = \"c\"\nbase = \"base.toml\"\nlaws = [\"fixed\"]\nseeds = [1]\n\n[[scenario]]\nname = \"late\"\nfaults = [{ kind = \"freeze\", start = 99.0, duration = 1.0 }]\n",
    );
    let o = check(&bad);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("scenario `late`"), "{stderr}");
    assert!(!stderr.contains("unknown field"), "{stderr}");
}

#[test]
fn ctrl_c_stops_every_child() {
    let dir = tempfile::tempdir().unwrap();
    let swarm = swarm("ctrlc");
    let config = write_config(
        dir.path(),
        "long.toml",
        &three_agents("long", "fixed", 0.0, 10_000_000, "", ""),
    );
    let mut cmd = enclose();
    cmd.arg("run")
        .arg(&config)
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(["--swarm", &swarm]);
    let mut launcher = Proc::start("enclose", cmd, &dir.path().join("launcher.log"));
    // Wait for the run to be under way: the monitor's first progress line.
    let mut lines = launcher.lines();
    let progress = lines
        .find(|l| l.as_ref().is_ok_and(|l| l.contains("tick ")))
        .expect("a progress line")
        .unwrap();
    assert!(progress.contains("ticks/s"), "{progress}");
    let children: Vec<u32> = processes_mentioning(&swarm)
        .into_iter()
        .filter(|&p| p != launcher.pid())
        .collect();
    assert_eq!(
        children.len(),
        5,
        "world, monitor and three agents are running: {children:?}"
    );
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(launcher.pid() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let status = launcher.wait(Duration::from_secs(30));
    assert_eq!(status.code(), Some(130));
    let left = processes_mentioning(&swarm);
    assert!(left.is_empty(), "processes outlived the run: {left:?}");
}

#[test]
fn a_realtime_run_completes_and_passes() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "rt.toml",
        &three_agents(
            "rt",
            "rotating-sampled",
            0.4,
            200,
            "mode = \"realtime\"",
            "frames = \"random\"\nseed = 5",
        ),
    );
    let out = dir.path().join("out");
    let r = run_passing(&config, &out, "rt");
    assert_eq!(r["mode"], "realtime");
    // Every tick either reached the monitor or is counted as lost (realtime drops rather than
    // waits: on a loaded machine a state may be lost, which the report says), and the last
    // one arrived.
    assert_eq!(r["complete"], true);
    let seen = r["ticks"].as_u64().unwrap();
    assert_eq!(
        seen + r["transport"]["ticks_missing"].as_u64().unwrap(),
        201,
        "{r}"
    );
    // How many the monitor saw is the machine's load, not a property: 179 of 201 under a
    // load of 13-16 on 2 cores, all of them idle. The verdict held over those it saw.
    assert!(seen >= 2, "{seen} of 201 ticks seen");
    let world: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("world.json")).unwrap()).unwrap();
    // Realtime: 200 ticks of 10 ms take about 2 s of wall time, not less.
    assert!(world["wall_secs"].as_f64().unwrap() >= 1.99, "{world}");
}

#[test]
fn a_world_that_cannot_start_ends_the_run_with_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "busy.toml",
        &three_agents("busy", "fixed", 0.0, 10, "", ""),
    );
    // Something else holds the port the world is told to listen on.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let swarm = swarm("busy");
    let mut cmd = enclose();
    cmd.arg("run")
        .arg(&config)
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(["--port", &port, "--swarm", &swarm]);
    let o = run_with_timeout(cmd, Duration::from_secs(60));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("the world failed"), "{stdout}");
    let log = std::fs::read_to_string(dir.path().join("out/logs/world.log")).unwrap();
    assert!(
        log.contains("Zenoh session"),
        "the world's log says why: {log}"
    );
    assert!(processes_mentioning(&swarm).is_empty());
}

#[test]
fn a_rotating_run_over_many_turns_has_no_angle_violation_from_wrapping() {
    let dir = tempfile::tempdir().unwrap();
    // dalpha = 1.4: tan = 5.8, about 0.058 rad per tick, 27 turns in 3000 ticks.
    let config = write_config(
        dir.path(),
        "turns.toml",
        &three_agents(
            "turns",
            "rotating-sampled",
            1.4,
            3000,
            "",
            "frames = \"random\"\nseed = 21",
        ),
    );
    let out = dir.path().join("out");
    let r = run_passing(&config, &out, "turns");
    assert_eq!(invariant(&r, "angle")["status"], "holds");
    assert_eq!(invariant(&r, "agreement-angle")["status"], "holds");
    let (header, rows) = trajectory(&out);
    let c = column(&header, "alpha_o");
    let mut turned = 0.0;
    for w in rows.windows(2) {
        turned += enclose_core::wrap_angle(w[1][c] - w[0][c]);
    }
    assert!(
        turned > 25.0 * std::f64::consts::TAU,
        "turned only {turned} rad"
    );
    let m = &r["monitor"];
    assert!(
        m["status_published"].as_u64().unwrap() > 0 && m["cpu_secs"].as_f64().unwrap() > 0.0,
        "{m}"
    );
}

/// `--tui` without a terminal (as here, and under CI) falls back to the plain lines.
#[test]
fn tui_without_a_terminal_falls_back_to_progress_lines() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "tui.toml",
        &three_agents("tui", "fixed", 0.0, 200, "", ""),
    );
    let out = dir.path().join("run");
    let mut cmd = enclose();
    cmd.arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .args(["--swarm", &swarm("tui"), "--tui"]);
    let o = run_with_timeout(cmd, Duration::from_secs(120));
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(0), "{stdout}{stderr}");
    assert!(stderr.contains("--tui needs a terminal"), "{stderr}");
    assert!(stdout.contains("verdict: PASS"), "{stdout}");
}

/// `enclose run --router ENDPOINT` through an `enclose router` started separately: every
/// process, the world included, is a client of it.
#[test]
fn a_run_goes_through_a_router_started_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut router = {
        let mut c = enclose();
        c.args(["router", "--listen", &endpoint]);
        Proc::start("router", c, &dir.path().join("router.log"))
    };
    let mut lines = router.lines();
    let line = lines.next().unwrap().unwrap();
    assert!(
        line.contains("listening on") && line.contains(&endpoint),
        "{line}"
    );
    // And how to connect to it.
    let hint = lines.next().unwrap().unwrap();
    assert!(hint.contains(&format!("--router {endpoint}")), "{hint}");
    drop(lines);
    let config = write_config(
        dir.path(),
        "via.toml",
        &three_agents("via", "fixed", 0.0, 200, "", ""),
    );
    let out = dir.path().join("run");
    let mut cmd = enclose();
    cmd.arg("run").arg(&config).arg("--out").arg(&out).args([
        "--swarm",
        &swarm("via"),
        "--router",
        &endpoint,
    ]);
    let o = run_with_timeout(cmd, Duration::from_secs(120));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("through the router there"), "{stdout}");
    // The first line says how to watch this run live: its swarm, through the router.
    let first = stdout.lines().next().unwrap_or_default();
    let watch = format!(
        "`enclose watch --swarm {} --connect {endpoint}`",
        swarm("via")
    );
    assert!(first.contains(&watch), "{first}");
    let world = std::fs::read_to_string(out.join("logs/world.log")).unwrap();
    assert!(
        world.contains("connected through a Zenoh router"),
        "{world}"
    );
    router.kill();
}

/// A run shorter than the monitor's progress period still shows a progress line (the end's),
/// its tick rate counts from the first tick (not from the wait for it), and the files line
/// names what the run wrote, recording.mcap included.
#[test]
fn a_short_run_shows_a_progress_line_and_every_file_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "short.toml",
        &three_agents("short", "fixed", 0.0, 50, "", ""),
    );
    let out = dir.path().join("out");
    let o = run_config(&config, &out, "short");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}");
    let progress = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("tick 50/50 (100%)"))
        .unwrap_or_else(|| panic!("no progress line of the last tick in\n{stdout}"));
    let rate: f64 = progress
        .split_whitespace()
        .zip(progress.split_whitespace().skip(1))
        .find(|(_, unit)| *unit == "ticks/s")
        .map(|(n, _)| n.parse().unwrap())
        .unwrap();
    let world: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("world.json")).unwrap()).unwrap();
    let world_rate = world["ticks_per_sec"].as_f64().unwrap();
    // The same ticks over nearly the same wall time: within a factor of 2 of the world's
    // own count (counting the start-up wait, it was a tenth of it or less).
    assert!(
        rate > world_rate / 2.0 && rate < world_rate * 2.0,
        "monitor {rate} ticks/s, world {world_rate}\n{stdout}"
    );
    let files = stdout
        .lines()
        .find(|l| l.contains("files: "))
        .unwrap_or_else(|| panic!("no files line in\n{stdout}"));
    for f in [
        "report.json",
        "report.md",
        "recording.mcap",
        "trajectory.csv",
        "world.json",
        "config.toml",
        "logs/",
    ] {
        assert!(files.contains(f), "{f} missing from {files}");
        assert!(
            out.join(f).exists(),
            "{files} names {f}, which is not there"
        );
    }
    assert!(!files.contains("faults.json"), "{files}");
}

/// `enclose check CONFIG | head -0`: the reader closes the pipe before check writes (it
/// is closed as soon as the process is spawned, before the config is even read); check's
/// lines are dropped, not a panic (`println!` panics on a closed pipe).
#[test]
fn check_into_a_closed_pipe_does_not_panic() {
    let mut child = enclose()
        .arg("check")
        .arg(repo().join("configs/fig2-example1.toml"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
}
