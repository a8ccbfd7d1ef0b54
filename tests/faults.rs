//! Fault injection end to end: each fault kind on a real swarm of processes over Zenoh on
//! loopback, checking what the fault must do and what the monitor must say about it.

use std::path::Path;

use crate::common::*;
use serde_json::Value;

fn json(path: &Path) -> Value {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn fault(report: &Value, index: usize) -> &Value {
    &report["faults"][index]
}

fn tally(world: &Value, index: usize) -> u64 {
    world["faults"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["index"] == index)
        .unwrap_or_else(|| panic!("no tally for fault {index}: {world}"))["acted"]
        .as_u64()
        .unwrap()
}

/// No process panicked and every logged number was finite.
fn assert_clean_logs(out: &Path) {
    for entry in std::fs::read_dir(out.join("logs")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(!text.contains("panicked"), "{}: {text}", path.display());
    }
    let (_, rows) = trajectory(out);
    for row in &rows {
        // Positions (every column but alpha_o, s_o, gamma, gamma_minus) are finite.
        assert!(
            row[..row.len() - 4].iter().all(|v| v.is_finite()),
            "{row:?}"
        );
    }
}

#[test]
fn dropped_messages_suspend_the_checks_and_are_counted() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "drop",
        400,
        "",
        "[[faults]]\nkind = \"drop\"\nstart = 1.0\nduration = 1.0\nagents = [1]\non = \"obs\"\nprobability = 0.5\n\
         [[faults]]\nkind = \"drop\"\nstart = 1.0\nduration = 1.0\nagents = [2]\non = \"cmd\"\nprobability = 0.5\n",
    );
    let config = write_config(dir.path(), "drop.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "drop");
    let world = json(&out.join("world.json"));
    let (obs, cmd) = (tally(&world, 0), tally(&world, 1));
    // p = 0.5 over 100 ticks.
    assert!(
        (25..=75).contains(&obs) && (25..=75).contains(&cmd),
        "{obs} {cmd}"
    );
    // Lost on purpose, not missed: the world did not wait for them.
    assert_eq!(world_summary(&out).missed, [0, 0, 0, 0], "{world}");
    let f = fault(&r, 0);
    assert_eq!(f["commands_lost"].as_u64().unwrap(), obs + cmd, "{f}");
    assert_eq!(f["recovered_tick"], 200, "{f}");
    for name in ["scale", "angle", "centroid", "formation", "agreement-scale"] {
        let i = invariant(&r, name);
        assert_eq!(i["status"], "holds", "{name}: {i}");
        assert!(i["excused"].as_u64().unwrap() >= 90, "{name}: {i}");
        // Checked tightly outside the window (noise-free lockstep).
        assert!(i["checked"].as_u64().unwrap() >= 290, "{name}: {i}");
    }
    assert_eq!(invariant(&r, "commands")["status"], "holds");
    assert_clean_logs(&out);
}

#[test]
fn a_lockstep_delay_answers_old_observations_and_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "delay",
        400,
        "",
        "[[faults]]\nkind = \"delay\"\nstart = 1.0\nduration = 0.5\nagents = [0, 3]\non = \"obs\"\ndelay = 3\njitter = 2\n\
         [[faults]]\nkind = \"delay\"\nstart = 2.0\nduration = 0.5\nagents = [1]\non = \"cmd\"\ndelay = 4\n",
    );
    let config = write_config(dir.path(), "delay.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "delay");
    let world = json(&out.join("world.json"));
    assert_eq!(tally(&world, 0), 2 * 50, "{world}");
    assert_eq!(tally(&world, 1), 50, "{world}");
    // The monitor saw commands answering observations 3 to 5 ticks old (obs delay) and
    // 4 ticks old (command delay).
    let agents = &r["transport"]["agents"];
    let age = |k: usize| agents[k]["max_command_age"].as_u64().unwrap();
    assert!(
        (3..=5).contains(&age(0)) && (3..=5).contains(&age(3)),
        "{agents}"
    );
    assert_eq!(age(1), 4, "{agents}");
    assert_eq!(age(2), 0, "{agents}");
    for i in 0..2 {
        let f = fault(&r, i);
        assert_eq!(f["recovered_tick"], f["end_tick"], "{f}");
        assert!(f["reconvergence_secs"].as_f64().is_some(), "{f}");
    }
}

#[test]
fn duplicates_are_absorbed_and_reordered_observations_never_answered_late() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "dup",
        400,
        "",
        "[[faults]]\nkind = \"duplicate\"\nstart = 0.5\nduration = 1.0\nagents = [0]\non = \"obs\"\n\
         [[faults]]\nkind = \"reorder\"\nstart = 2.0\nduration = 1.0\nagents = [2]\nprobability = 0.3\n",
    );
    let config = write_config(dir.path(), "dup.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "dup");
    let world = json(&out.join("world.json"));
    assert_eq!(tally(&world, 0), 100);
    assert!(tally(&world, 1) > 10, "{world}");
    // Agent 0 rejected exactly the duplicates; the duplicate window suspends nothing, so
    // the invariants held through it. Nothing ever answered an old tick.
    let rejected = &r["transport"]["rejected_observations_per_agent"];
    assert_eq!(rejected[0], 100, "{r}");
    assert_eq!(world["stale"], 0, "{world}");
    assert_eq!(fault(&r, 0)["suspends_checks"], false);
    let scale = invariant(&r, "scale");
    assert!(scale["checked"].as_u64().unwrap() >= 390 - 100, "{scale}");
    assert_eq!(scale["status"], "holds");
}

#[test]
fn a_frozen_agent_does_not_move_and_the_formation_reconverges() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "freeze",
        600,
        "",
        "[[faults]]\nkind = \"freeze\"\nstart = 1.0\nduration = 1.0\nagents = [2]\n",
    );
    let config = write_config(dir.path(), "freeze.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "freeze");
    let (header, rows) = trajectory(&out);
    let (x, y) = (column(&header, "agent2_x"), column(&header, "agent2_y"));
    for row in &rows[100..=200] {
        assert_eq!((row[x], row[y]), (rows[100][x], rows[100][y]));
    }
    assert_ne!(rows[99][x], rows[100][x]);
    assert_ne!(rows[201][x], rows[200][x]);
    let f = fault(&r, 0);
    assert_eq!(f["commands_lost"], 100, "{f}");
    let t = f["reconvergence_secs"].as_f64().expect("re-converged");
    assert!(t > 0.0 && t < 4.0, "{f}");
    assert!(f["peak_formation_error"].as_f64().unwrap() > 0.01, "{f}");
}

#[test]
fn noise_bursts_and_outliers_suspend_the_checks_which_then_hold_again() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "noisy",
        400,
        "",
        "[[faults]]\nkind = \"noise-burst\"\nstart = 0.5\nduration = 0.5\nnoise_std = 0.05\n\
         [[faults]]\nkind = \"outlier\"\nstart = 2.0\nduration = 0.5\nprobability = 0.2\nmagnitude = 1.0\nagents = [1, 3]\n",
    );
    let config = write_config(dir.path(), "noisy.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "noisy");
    let world = json(&out.join("world.json"));
    assert_eq!(tally(&world, 0), 4 * 50);
    assert!((5..=40).contains(&tally(&world, 1)), "{world}");
    for name in ["scale", "agreement-scale", "agreement-angle"] {
        let i = invariant(&r, name);
        assert_eq!(i["status"], "holds", "{i}");
        assert!(i["excused"].as_u64().unwrap() > 0, "{i}");
        // Back to the noise-free tolerance after the windows.
        assert!(i["tolerance"].as_f64().unwrap() < 1e-8, "{i}");
    }
    // The burst moved s_o: the trajectory shows it changing inside the window only.
    let (header, rows) = trajectory(&out);
    let s = column(&header, "s_o");
    assert!((rows[70][s] / rows[40][s] - 1.0).abs() > 1e-6);
    assert!((rows[399][s] / rows[300][s] - 1.0).abs() < 1e-12);
}

/// The target drops out of s_o, alpha_o and gamma_minus, and the centroid law predicts the
/// chase: nothing is suspended, and the centroid is back within 1 % of the jump after about
/// ln(0.01) / ln(1 - K dt) = 458 ticks. But a jump is a target of unbounded speed, outside
/// Theorem 5.5: here the formation sweeps an agent through the target's disk, and the
/// monitor, which checks safety throughout, says so.
#[test]
fn a_target_jump_is_chased_as_the_theory_predicts_and_breaks_collision_safety() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "jump",
        1200,
        "",
        "[[faults]]\nkind = \"target-jump\"\nstart = 6.0\noffset = [2.0, 1.0]\n",
    );
    let config = write_config(dir.path(), "jump.toml", &text);
    let out = dir.path().join("run");
    let o = run_config(&config, &out, "jump");
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let r = report(&out);
    for i in r["invariants"].as_array().unwrap() {
        assert_eq!(i["excused"], 0, "{i}");
        if i["name"] != "target-collisions" {
            assert_eq!(i["status"], "holds", "{i}");
        }
    }
    let hit = invariant(&r, "target-collisions");
    assert_eq!(hit["status"], "violated", "{hit}");
    assert!(hit["first_violation_tick"].as_u64().unwrap() > 600, "{hit}");
    let s = &r["summary"];
    assert!(
        s["max_target_speed"].as_f64().unwrap()
            > s["preconditions"]["target_speed_bound"].as_f64().unwrap(),
        "{s}"
    );
    let f = fault(&r, 0);
    let t = f["reconvergence_secs"].as_f64().expect("re-converged");
    assert!((t - 4.58).abs() <= 0.011, "{f}");
    let (header, rows) = trajectory(&out);
    let tx = column(&header, "target_x");
    assert!((rows[600][tx] - rows[599][tx] - 2.0).abs() < 1e-12);
}

#[test]
fn a_crashed_agent_is_restarted_and_rejoins() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "crash",
        500,
        "command_timeout_ms = 500",
        "[[faults]]\nkind = \"crash\"\nstart = 1.0\nrestart_after = 0.5\nagents = [1]\n",
    );
    let config = write_config(dir.path(), "crash.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "crash");
    let world = json(&out.join("world.json"));
    let done = json(&out.join("faults.json"));
    let acts: Vec<&str> = done["done"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| {
            assert_eq!(d["ok"], true, "{d}");
            d["act"].as_str().unwrap()
        })
        .collect();
    assert_eq!(acts, ["kill", "restart"]);
    let changes = world["liveliness"].as_array().unwrap();
    let gone = changes
        .iter()
        .find(|c| c["agent"] == 1 && c["present"] == false)
        .unwrap_or_else(|| panic!("{world}"));
    let back = changes
        .iter()
        .find(|c| c["agent"] == 1 && c["present"] == true)
        .unwrap_or_else(|| panic!("{world}"));
    // Loss and return seen through liveliness: within a second of the kill and the
    // restart on loopback (the note reports the measured times).
    let kill_at = done["done"][0]["unix_secs"].as_f64().unwrap();
    let restart_at = done["done"][1]["unix_secs"].as_f64().unwrap();
    let lost_after = gone["unix_secs"].as_f64().unwrap() - kill_at;
    let back_after = back["unix_secs"].as_f64().unwrap() - restart_at;
    eprintln!("liveliness: loss seen {lost_after:.4} s after SIGKILL, return {back_after:.4} s after the restart");
    assert!((0.0..1.0).contains(&lost_after), "{lost_after}");
    assert!((0.0..5.0).contains(&back_after), "{back_after}");
    let f = fault(&r, 0);
    assert!(f["recovered_tick"].as_u64().unwrap() >= 150, "{f}");
    assert!(f["reconvergence_secs"].as_f64().is_some(), "{f}");
    assert!(out.join("logs/agent-1.r1.log").exists());
    assert!(
        r["transport"]["agents"][1]["liveliness"]
            .as_array()
            .unwrap()
            .len()
            >= 2
    );
}

/// A crash without restart: the checks it suspends are `unknown` to the end, not failed.
/// The pass says which were not checked, from when and why, in report.md's first line and in
/// the monitor's verdict line, which lists nothing as failed; each such check says up to which
/// tick it held.
#[test]
fn a_permanent_crash_passes_saying_what_was_not_checked_after_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "deadagent",
        400,
        "command_timeout_ms = 300",
        "[[faults]]\nkind = \"crash\"\nstart = 2.0\nagents = [2]\n",
    );
    let config = write_config(dir.path(), "dead.toml", &text);
    let out = dir.path().join("run");
    let o = run_config(&config, &out, "deadagent");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}");
    let r = report(&out);
    let unknown: Vec<&str> = r["invariants"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| i["status"] == "unknown")
        .map(|i| i["name"].as_str().unwrap())
        .collect();
    assert!(
        unknown.contains(&"scale") && unknown.contains(&"formation"),
        "{unknown:?}"
    );
    let nc = &r["not_checked"];
    assert_eq!(nc["because"], "crash of agent 2", "{nc}");
    assert_eq!(nc["after_tick"], 200, "{nc}");
    let headline = format!(
        "PASS, with {} not checked after 2.00 s: crash of agent 2",
        unknown.join(", ")
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.starts_with(&format!("# Run `deadagent`: {headline}\n")),
        "{md}"
    );
    let verdict = stdout
        .lines()
        .find(|l| l.contains("verdict: PASS"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(
        verdict.contains(&headline) && !verdict.contains("failed:"),
        "{verdict}"
    );
    let scale = invariant(&r, "scale");
    assert_eq!(scale["unchecked_from_tick"], 201, "{scale}");
    assert!(
        md.contains("- `scale` held up to tick 200 (2.00 s) and was not checked after it"),
        "{md}"
    );
}

#[test]
fn a_paused_agent_stalls_then_catches_up() {
    paused_agent("pause", "");
}

/// The same on Zenoh's low-latency transport: a stalled agent must not wedge it either.
#[test]
fn a_paused_agent_stalls_then_catches_up_on_the_lowlatency_transport() {
    paused_agent("pause-ll", "[transport]\nlowlatency = true\n");
}

/// A pause of agent 3 for 6 ticks; `extra` TOML appended to the config.
fn paused_agent(name: &str, extra: &str) {
    let dir = tempfile::tempdir().unwrap();
    // A paused agent costs one command timeout per tick: 500 ms (long enough for the live
    // agents of a loaded machine), over the 6 ticks of the pause.
    let text = square(
        name,
        400,
        "command_timeout_ms = 500",
        "[[faults]]\nkind = \"pause\"\nstart = 1.0\nduration = 0.06\nagents = [3]\n",
    );
    let config = write_config(dir.path(), "pause.toml", &format!("{text}{extra}"));
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, name);
    let world = json(&out.join("world.json"));
    // The world timed out on agent 3 (alive, but stopped) while it was paused: the launcher
    // stops it a few ticks after tick 100 and continues it once it sees tick 106.
    let missed = world_summary(&out).missed;
    assert!((1..=12).contains(&missed[3]), "{world}");
    assert_eq!(missed[0], 0);
    // The same process went on: no liveliness change, no restart.
    assert!(
        world["liveliness"].as_array().unwrap().is_empty(),
        "{world}"
    );
    let f = fault(&r, 0);
    assert!(f["recovered_tick"].as_u64().is_some(), "{f}");
}

#[test]
fn the_monitor_is_killed_and_its_successor_recovers_the_ticks_it_missed() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "moncrash",
        600,
        "",
        "[[faults]]\nkind = \"monitor-crash\"\nstart = 1.0\nrestart_after = 0.5\n",
    );
    let config = write_config(dir.path(), "moncrash.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "moncrash");
    // Lockstep: no state is dropped on the way, and the world's ring (1000 ticks by
    // default) holds the whole run: every tick is checked, those it missed recovered.
    assert_eq!(r["summary"]["first_tick"], 0, "{}", r["summary"]);
    assert_eq!(r["ticks"], 601);
    assert!(r["complete"] == true);
    let recovered = &r["takeover"]["recovered"];
    assert_eq!(recovered["first"], 0, "{}", r["takeover"]);
    assert!(
        recovered["last"].as_u64().unwrap() >= 150,
        "{}",
        r["takeover"]
    );
    assert!(r["takeover"]["lost"].is_null(), "{}", r["takeover"]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("Every tick from 0 was checked"), "{md}");
    assert!(out.join("logs/monitor.r1.log").exists());
    // The killed monitor's recording, torn, was kept apart by its successor and repaired:
    // a stock reader reads it to its end, and the successor's own recording is whole.
    for name in ["recording.part-1.mcap", "recording.mcap"] {
        let bytes = std::fs::read(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let read: Result<usize, _> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .try_fold(0, |n, m| m.map(|_| n + 1));
        assert!(read.is_ok(), "{name}: {read:?}");
    }
}

/// Every variety of bad bytes on the real keys: nobody panics, and the world and the agents
/// reject exactly what the injector sent.
#[test]
fn garbage_on_the_wire_is_rejected_and_counted_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "garbage",
        300,
        "",
        "[[faults]]\nkind = \"garbage\"\nstart = 0.5\nduration = 1.5\ncount = 4\nagents = [0, 2]\n",
    );
    let config = write_config(dir.path(), "garbage.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "garbage");
    let world = json(&out.join("world.json"));
    let sent = json(&out.join("inject.json"));
    assert_eq!(sent["rounds"], 4, "{sent}");
    assert_eq!(sent["skipped"], 0, "{sent}");
    // 2 agents x 4 rounds x (8 generated varieties + 1 mutated) on the command keys, a
    // mutated one sometimes moved to another agent's key.
    assert_eq!(sent["cmd_invalid"], 2 * 4 * 9, "{sent}");
    assert_eq!(sent["cmd_replays"], 2 * 4, "{sent}");
    assert_eq!(world["rejected"], sent["cmd_invalid"], "{world}");
    assert_eq!(world["stale"], sent["cmd_replays"], "{world}");
    assert_eq!(world["non_finite"], 0);
    let rejected = &r["transport"]["rejected_observations_per_agent"];
    for k in 0..4 {
        let sent_k = sent["obs_per_agent"][k.to_string()].as_u64().unwrap_or(0);
        assert_eq!(rejected[k].as_u64(), Some(sent_k), "agent {k}: {r}");
    }
    // The monitor rejected every mutated state; the telemetry it relays was all fresh.
    let by_topic = &r["transport"]["rejected_by_monitor_per_topic"];
    assert_eq!(by_topic["state"], sent["state"], "{by_topic} {sent}");
    assert_eq!(by_topic["telemetry"], 0, "{by_topic} {sent}");
    assert_eq!(sent["state"], 4, "{sent}");
    // Nothing got through: the invariants held, unsuspended, right through the window.
    for i in r["invariants"].as_array().unwrap() {
        assert_eq!(i["excused"], 0, "{i}");
    }
    assert_clean_logs(&out);
}

/// Realtime: a paused agent goes silent past its timeout and is stopped (velocity 0);
/// delayed commands are applied late and predicted from their age.
#[test]
fn realtime_faults_stop_a_silent_agent_and_delay_commands() {
    let dir = tempfile::tempdir().unwrap();
    // The agent timeout is 200 ms (20 ticks), long enough that no live agent of a loaded
    // machine is taken for a silent one; the pause lasts 80 ticks.
    let text = square(
        "rt",
        300,
        "mode = \"realtime\"\nagent_timeout_ms = 200",
        "[[faults]]\nkind = \"pause\"\nstart = 0.8\nduration = 0.8\nagents = [0]\n\
         [[faults]]\nkind = \"delay\"\nstart = 1.8\nduration = 0.5\nagents = [2]\non = \"cmd\"\ndelay = 40\n",
    );
    let config = write_config(dir.path(), "rt.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "rt");
    let world = json(&out.join("world.json"));
    // Stopped from 20 ticks into the pause until it answers again: about 60 ticks.
    assert!(world_summary(&out).missed[0] >= 30, "{world}");
    let (header, rows) = trajectory(&out);
    let x = column(&header, "agent0_x");
    assert!(rows.len() > 170, "{} rows, 301 expected", rows.len());
    // Stopped for a stretch of the pause: some run of 10 ticks with no motion at all.
    assert!(
        rows[80..170]
            .windows(10)
            .any(|w| w.iter().all(|row| row[x] == w[0][x])),
        "agent 0 never stood still during its pause"
    );
    let agents = &r["transport"]["agents"];
    assert!(
        agents[2]["max_command_age"].as_u64().unwrap() >= 4,
        "{agents}"
    );
}

/// World-side faults come from the seed: the same faulty config gives the same bytes.
#[test]
fn world_side_faults_are_reproducible_from_the_seed() {
    let dir = tempfile::tempdir().unwrap();
    let faults = "[[faults]]\nkind = \"drop\"\nstart = 0.3\nduration = 0.5\nprobability = 0.3\n\
         [[faults]]\nkind = \"delay\"\nstart = 0.5\nduration = 0.5\nagents = [1]\ndelay = 1\njitter = 3\n\
         [[faults]]\nkind = \"reorder\"\nstart = 1.0\nduration = 0.5\nprobability = 0.3\n\
         [[faults]]\nkind = \"duplicate\"\nstart = 1.2\nduration = 0.5\nprobability = 0.5\n\
         [[faults]]\nkind = \"outlier\"\nstart = 1.5\nduration = 0.5\nprobability = 0.3\nmagnitude = 0.5\n\
         [[faults]]\nkind = \"noise-burst\"\nstart = 2.0\nduration = 0.3\nnoise_std = 0.02\n";
    let config = write_config(dir.path(), "rep.toml", &square("rep", 300, "", faults));
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run_passing(&config, &a, "rep-a");
    run_passing(&config, &b, "rep-b");
    let ta = std::fs::read(a.join("trajectory.csv")).unwrap();
    assert!(
        ta == std::fs::read(b.join("trajectory.csv")).unwrap(),
        "trajectories differ"
    );
    let (wa, wb) = (json(&a.join("world.json")), json(&b.join("world.json")));
    assert_eq!(wa["faults"], wb["faults"]);
    // And the faults did something: the run differs from the fault-free one.
    let clean = write_config(dir.path(), "clean.toml", &square("rep", 300, "", ""));
    let c = dir.path().join("c");
    run_passing(&clean, &c, "rep-c");
    assert!(std::fs::read(c.join("trajectory.csv")).unwrap() != ta);
}

/// The launcher's own router is killed and restarted: every process loses every other, the
/// lockstep world waits for the swarm to be whole again, and the run goes on.
#[test]
fn a_router_restart_is_ridden_out_by_every_process() {
    let dir = tempfile::tempdir().unwrap();
    let text = square(
        "router",
        400,
        "",
        "[[faults]]\nkind = \"router-restart\"\nstart = 1.0\nduration = 0.5\n",
    );
    let config = write_config(dir.path(), "router.toml", &text);
    let out = dir.path().join("run");
    let r = run_passing(&config, &out, "router");
    let done = json(&out.join("faults.json"));
    let acts: Vec<(&str, &str)> = done["done"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| {
            assert_eq!(d["ok"], true, "{d}");
            (d["act"].as_str().unwrap(), d["child"].as_str().unwrap())
        })
        .collect();
    assert_eq!(acts, [("kill", "router"), ("restart", "router.r1")]);
    let down = done["done"][1]["unix_secs"].as_f64().unwrap()
        - done["done"][0]["unix_secs"].as_f64().unwrap();
    assert!((0.45..1.5).contains(&down), "router down {down} s");
    let world = json(&out.join("world.json"));
    let outages = world["router_outages"].as_array().unwrap();
    assert_eq!(outages.len(), 1, "{world}");
    let whole_after = outages[0][1].as_f64().unwrap();
    eprintln!("router down {down:.3} s; swarm whole again {whole_after:.3} s after the loss");
    assert!(
        whole_after >= down - 0.05 && whole_after < down + 3.0,
        "{world}"
    );
    // Every agent was seen to go and to come back.
    let changes = world["liveliness"].as_array().unwrap();
    for k in 0..4 {
        assert!(
            changes
                .iter()
                .any(|c| c["agent"] == k && c["present"] == false),
            "{world}"
        );
        assert!(
            changes
                .iter()
                .any(|c| c["agent"] == k && c["present"] == true),
            "{world}"
        );
    }
    // The monitor rode it out too and saw the run to its end.
    assert_eq!(r["complete"], true);
    assert_eq!(invariant(&r, "ticks")["status"], "holds");
    assert!(fault(&r, 0)["recovered_tick"].as_u64().is_some());
    assert!(out.join("logs/router.r1.log").exists());
}
