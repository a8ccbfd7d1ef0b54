//! `enclose campaign` end to end: a small matrix of real runs, tabulated.

use std::time::Duration;

use crate::common::*;

const BASE: &str = r#"name = "base"
[swarm]
law = "fixed"
gain = 1.0
dalpha = 0.2
pattern = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
initial = [[-1.3, -0.6], [0.9, -1.4], [1.6, 0.9], [-0.7, 1.2]]
[target]
motion = "static"
start = [0.1, -0.05]
[sensing]
frames = "random"
seed = 1
[clock]
dt = 0.01
steps = 1000
"#;

#[test]
fn a_campaign_runs_every_cell_and_tabulates_it() {
    let dir = tempfile::tempdir().unwrap();
    write_config(dir.path(), "base.toml", BASE);
    let campaign = write_config(
        dir.path(),
        "c.toml",
        r#"name = "small"
base = "base.toml"
laws = ["fixed", "rotating-sampled"]
seeds = [4, 5, 6]
steps = 300

[[scenario]]
name = "none"

[[scenario]]
name = "freeze"
faults = [{ kind = "freeze", start = 0.5, duration = 0.5, agents = [0] }]
"#,
    );
    let out = dir.path().join("out");
    let mut cmd = enclose();
    cmd.arg("campaign")
        .arg(&campaign)
        .arg("--out")
        .arg(&out)
        .args(["--seeds", "2"]);
    let o = run_with_timeout(cmd, Duration::from_secs(300));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // 2 scenarios x 2 laws x the first 2 seeds, in order, with progress lines.
    assert!(
        stdout.contains("[8/8] freeze, rotating-sampled, seed 5: PASS"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("campaign.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 8, "{csv}");
    assert!(
        rows.iter().all(|r| r[4] == "pass" && r[6] == "true"),
        "{csv}"
    );
    let seeds: Vec<&str> = rows.iter().map(|r| r[2]).collect();
    assert_eq!(seeds, ["4", "5", "4", "5", "4", "5", "4", "5"]);
    // Each freeze run re-converged some time after the fault; the fault-free ones have none.
    for r in &rows {
        let t = r[9];
        match r[0] {
            "freeze" => assert!(t.parse::<f64>().unwrap() > 0.0, "{r:?}"),
            _ => assert_eq!(t, "", "{r:?}"),
        }
    }
    let md = std::fs::read_to_string(out.join("campaign.md")).unwrap();
    assert!(
        md.contains("- freeze, fixed law: 2 of 2 seeds passed the verdict; invariants held after recovery in 2 of 2; 0 with a collision"),
        "{md}"
    );
    // The run folders are complete runs, without recordings (a campaign reads the reports),
    // and the campaign said first what it would write.
    assert!(out.join("001/report.json").exists() && out.join("008/world.json").exists());
    assert!(!out.join("001/recording.mcap").exists());
    let first = stdout.lines().next().unwrap_or_default();
    assert!(first.contains("MB (8 runs of"), "{first}");
}

#[test]
fn a_bad_campaign_is_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    write_config(dir.path(), "base.toml", BASE);
    let campaign = write_config(
        dir.path(),
        "c.toml",
        "name = \"bad\"\nbase = \"base.toml\"\nlaws = [\"fixed\"]\nseeds = [1]\n\
         [[scenario]]\nname = \"x\"\nfaults = [{ kind = \"freeze\", start = 0.5, probability = 0.2 }]\n",
    );
    let out = dir.path().join("out");
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("campaign").arg(&campaign).arg("--out").arg(&out);
            c
        },
        Duration::from_secs(60),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("faults[0].probability") && err.contains("scenario `x`"),
        "{err}"
    );
    assert!(!out.exists());
}

/// The exit code is the campaign's verdict: a run that fails its verdict makes it 1 (here
/// the safety radius is so large that the agents collide from the first tick), and the
/// failing run is named.
#[test]
fn a_campaign_with_a_failing_run_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    write_config(
        dir.path(),
        "base.toml",
        &format!("{BASE}[safety]\nagent_radius = 5.0\n"),
    );
    let campaign = write_config(
        dir.path(),
        "c.toml",
        "name = \"failing\"\nbase = \"base.toml\"\nlaws = [\"fixed\"]\nseeds = [1]\nsteps = 50\n\
         [[scenario]]\nname = \"none\"\n",
    );
    let out = dir.path().join("out");
    let mut cmd = enclose();
    cmd.arg("campaign").arg(&campaign).arg("--out").arg(&out);
    let o = run_with_timeout(cmd, Duration::from_secs(120));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("1 runs, 1 failed their verdict, 0 could not be carried out"),
        "{stdout}"
    );
    assert!(
        stdout.contains("not passed: none, fixed, seed 1: verdict fail (exit 1)"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("campaign.csv")).unwrap();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!((row[3], row[4]), ("1", "fail"), "{csv}");
    assert!(row[5].contains("agent-collisions"), "{csv}");
}

/// A campaign file that cannot be read as one exits 2, before anything runs.
#[test]
fn a_malformed_campaign_file_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    write_config(dir.path(), "base.toml", BASE);
    let cases = [
        ("syntax", "name = \"bad\nbase = \"base.toml\"\n", "invalid campaign"),
        (
            "unknown-key",
            "name = \"bad\"\nbase = \"base.toml\"\nlaws = [\"fixed\"]\nseeds = [1]\nsedes = [2]\n\
             [[scenario]]\nname = \"none\"\n",
            "sedes",
        ),
        (
            "no-base",
            "name = \"bad\"\nbase = \"missing.toml\"\nlaws = [\"fixed\"]\nseeds = [1]\n\
             [[scenario]]\nname = \"none\"\n",
            "`base`: cannot read",
        ),
        (
            "no-scenario",
            "name = \"bad\"\nbase = \"base.toml\"\nlaws = [\"fixed\"]\nseeds = [1]\nscenario = []\n",
            "at least one law, one seed and one [[scenario]]",
        ),
    ];
    for (name, text, says) in cases {
        let campaign = write_config(dir.path(), &format!("{name}.toml"), text);
        let out = dir.path().join(name);
        let mut cmd = enclose();
        cmd.arg("campaign").arg(&campaign).arg("--out").arg(&out);
        let o = run_with_timeout(cmd, Duration::from_secs(60));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(says), "{name}: {err}");
        assert!(!out.exists(), "{name}");
    }
}

/// `enclose campaign --help` says what its exit codes mean.
#[test]
fn campaign_help_names_the_exit_codes() {
    let mut cmd = enclose();
    cmd.args(["campaign", "--help"]);
    let o = run_with_timeout(cmd, Duration::from_secs(30));
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{help}");
    assert!(
        help.contains("1 a run failed its verdict") && help.contains("2 bad campaign file"),
        "{help}"
    );
}

/// A scenario marked `unchanged` runs with its faults and without (a twin): garbage on the
/// wire changes nothing and every message is accounted for; a fault that does change the run
/// (a target jump) fails the cell as `unchanged`, so the check can fail.
#[test]
fn unchanged_scenarios_are_compared_with_a_twin_run_without_their_faults() {
    let dir = tempfile::tempdir().unwrap();
    write_config(dir.path(), "base.toml", BASE);
    let campaign = write_config(
        dir.path(),
        "c.toml",
        r#"name = "twins"
base = "base.toml"
laws = ["fixed"]
seeds = [2]
steps = 300

[[scenario]]
name = "garbage"
unchanged = true
faults = [{ kind = "garbage", start = 0.5, duration = 1.0, count = 6 }]

[[scenario]]
name = "jump"
unchanged = true
faults = [{ kind = "target-jump", start = 1.0, offset = [0.3, 0.0] }]
"#,
    );
    let out = dir.path().join("out");
    let mut cmd = enclose();
    cmd.arg("campaign").arg(&campaign).arg("--out").arg(&out);
    let o = run_with_timeout(cmd, Duration::from_secs(300));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{stdout}");
    let csv = std::fs::read_to_string(out.join("campaign.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let garbage = rows.iter().find(|r| r[0] == "garbage").unwrap();
    let jump = rows.iter().find(|r| r[0] == "jump").unwrap();
    assert_eq!(garbage[col("verdict")], "pass", "{csv}");
    assert_eq!(garbage[col("unchanged")], "true", "{csv}");
    assert!(
        garbage[col("injected")].parse::<u64>().unwrap() > 100,
        "{csv}"
    );
    // `rejected` counts each message once, by the process it was for: all but the replays,
    // which the world counts stale.
    let sent: enclose_core::contracts::inject::Sent = serde_json::from_str(
        &std::fs::read_to_string(std::path::Path::new(garbage[col("dir")]).join("inject.json"))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(
        garbage[col("rejected")].parse::<u64>().unwrap(),
        sent.messages - sent.cmd_replays,
        "{csv}"
    );
    assert_eq!(jump[col("verdict")], "fail", "{csv}");
    assert_eq!(jump[col("unchanged")], "false", "{csv}");
    assert!(jump[col("violated")].contains("unchanged"), "{csv}");
    let md = std::fs::read_to_string(out.join("campaign.md")).unwrap();
    assert!(
        md.contains("unchanged: same trajectory byte for byte"),
        "{md}"
    );
    assert!(md.contains("CHANGED: the trajectory differs"), "{md}");
    assert!(out.join("001/twin/trajectory.csv").exists());
}

/// An `unchanged` scenario whose flood ends too close to the last tick (its counts are read
/// there) is warned about before anything runs, with the tick to end it by; one that leaves
/// the drain is not.
#[test]
fn a_flood_that_leaves_no_drain_in_an_unchanged_scenario_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    write_config(dir.path(), "base.toml", BASE);
    let campaign = |end: f64| {
        format!(
            "name = \"drain\"\nbase = \"base.toml\"\nlaws = [\"fixed\", \"rotating\"]\nseeds = [1, 2]\nsteps = 800\n\
             [[scenario]]\nname = \"flood\"\nunchanged = true\n\
             faults = [{{ kind = \"garbage\", start = 0.5, end = {end}, count = 100 }}]\n"
        )
    };
    for (end, warned) in [(7.9, true), (3.0, false)] {
        let file = write_config(dir.path(), &format!("c{end}.toml"), &campaign(end));
        let mut cmd = enclose();
        cmd.arg("check").arg(&file);
        let o = run_with_timeout(cmd, Duration::from_secs(60));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "end {end}: {err}");
        let said = err.matches("scenario `flood`: faults[0]").count();
        assert_eq!(
            said,
            usize::from(warned),
            "said once, if at all; end {end}: {err}"
        );
        assert_eq!(err.contains("ticks to drain"), warned, "end {end}: {err}");
        if warned {
            assert!(err.contains("injects until tick 790 of 800"), "{err}");
            assert!(err.contains("end it by 3.000 s"), "{err}");
        }
    }
}

/// The campaign knows `[law]`: a law with parameters of its own (`encircle`) runs with the
/// campaign's `[law.encircle]` and a scenario's keys over it, without the base's
/// `swarm.gain`; the paper's law keeps the gain and gets no `[law]`. Every run passes.
#[test]
fn a_campaign_runs_encircle_with_its_law_table() {
    let dir = tempfile::tempdir().unwrap();
    write_config(dir.path(), "base.toml", BASE);
    let campaign = write_config(
        dir.path(),
        "c.toml",
        "name = \"laws\"\nbase = \"base.toml\"\nlaws = [\"fixed\", \"encircle\"]\nseeds = [1]\n\
         [law.encircle]\nradius = 1.5\nomega = 0.3\nk_radius = 1.0\nk_phase = 1.0\n\
         [[scenario]]\nname = \"none\"\n\
         [[scenario]]\nname = \"slow-phase\"\nlaw.encircle = { k_phase = 0.5 }\n",
    );
    let out = dir.path().join("out");
    let mut cmd = enclose();
    cmd.arg("campaign").arg(&campaign).arg("--out").arg(&out);
    let o = run_with_timeout(cmd, Duration::from_secs(600));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let config = |cell: &str| -> toml::Table {
        toml::from_str(&std::fs::read_to_string(out.join(cell).join("run.toml")).unwrap()).unwrap()
    };
    // Cells in order: none/fixed, none/encircle, slow-phase/fixed, slow-phase/encircle.
    for (cell, k_phase) in [("002", 1.0), ("004", 0.5)] {
        let c = config(cell);
        assert_eq!(c["swarm"]["law"].as_str(), Some("encircle"));
        assert!(c["swarm"].get("gain").is_none() && c["swarm"].get("dalpha").is_none());
        assert_eq!(c["law"]["k_phase"].as_float(), Some(k_phase), "{cell}");
        assert_eq!(c["law"]["radius"].as_float(), Some(1.5));
        assert_eq!(report(&out.join(cell))["verdict"], "pass", "{cell}");
    }
    for cell in ["001", "003"] {
        let c = config(cell);
        assert_eq!(c["swarm"]["law"].as_str(), Some("fixed"));
        assert_eq!(c["swarm"]["gain"].as_float(), Some(1.0));
        assert!(c.get("law").is_none(), "{cell}: {c}");
    }
    // Without the table, `enclose check` names what the encircle runs lack.
    let bare = write_config(
        dir.path(),
        "bare.toml",
        "name = \"bare\"\nbase = \"base.toml\"\nlaws = [\"fixed\", \"encircle\"]\nseeds = [1]\n\
         [[scenario]]\nname = \"none\"\n",
    );
    let mut cmd = enclose();
    cmd.arg("check").arg(&bare);
    let o = run_with_timeout(cmd, Duration::from_secs(60));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("law encircle") && err.contains("swarm.gain"),
        "{err}"
    );
}
