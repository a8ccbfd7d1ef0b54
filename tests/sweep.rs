//! `enclose sweep` end to end: a 2 x 2 grid of real runs over two seeds, two at a time,
//! tabulated and plotted; a bad key and a bad value refused before any run.

use std::path::Path;
use std::time::Duration;

use enclose_core::config::Config;
use enclose_core::contracts::report::Report;

use crate::common::*;

/// A CSV line split on its commas (the test's values hold none).
fn fields(line: &str) -> Vec<&str> {
    line.split(',').collect()
}

/// The csv's number in `column` of `row`, none when empty.
fn number(header: &[&str], row: &[&str], column: &str) -> Option<f64> {
    let k = header.iter().position(|h| *h == column).unwrap();
    (!row[k].is_empty()).then(|| row[k].parse().unwrap())
}

#[test]
fn a_sweep_runs_the_grid_and_tabulates_each_cell_from_its_report() {
    let dir = tempfile::tempdir().unwrap();
    let (o, out) = sweep(
        dir.path(),
        &[
            "--set",
            "swarm.gain=0.5,2",
            "--set",
            "sensing.noise_std=0,0.01",
            "--seeds",
            "2",
            "--jobs",
            "2",
        ],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("[8/8] cell"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header = fields(lines.next().unwrap());
    assert_eq!(
        header[..4],
        ["swarm.gain", "sensing.noise_std", "seed", "verdict"]
    );
    let rows: Vec<Vec<&str>> = lines.map(fields).collect();
    assert_eq!(rows.len(), 8, "{csv}");
    let grid: Vec<(&str, &str, &str)> = rows.iter().map(|r| (r[0], r[1], r[2])).collect();
    let mut expected = Vec::new();
    for gain in ["0.5", "2"] {
        for noise in ["0", "0.01"] {
            for seed in ["0", "1"] {
                expected.push((gain, noise, seed));
            }
        }
    }
    assert_eq!(grid, expected, "{csv}");
    for r in &rows {
        let cell = Path::new(r[r.len() - 1]);
        let report: Report =
            serde_json::from_str(&std::fs::read_to_string(cell.join("report.json")).unwrap())
                .unwrap();
        // The run is the cell's: its config has the swept values and the seed.
        let ran = Config::from_toml_str(&report.config).unwrap();
        assert_eq!(ran.sensing.noise_std, r[1].parse::<f64>().unwrap());
        assert_eq!(report.seed, r[2].parse::<u64>().unwrap());
        assert!(
            report.config.contains(&format!("gain = {}", r[0])),
            "{}",
            report.config
        );
        assert_eq!(r[3], report.verdict.word(), "{csv}");
        assert_eq!(
            number(&header, r, "exit"),
            Some(if report.verdict.word() == "pass" {
                0.0
            } else {
                1.0
            })
        );
        // The numbers are the report's, exactly.
        let s = &report.summary;
        assert_eq!(number(&header, r, "gamma_minus_final"), s.gamma_minus_final);
        assert_eq!(
            number(&header, r, "centroid_distance_final"),
            s.centroid_distance_final
        );
        assert_eq!(
            number(&header, r, "min_agent_distance"),
            s.closest_agents.map(|c| c.distance)
        );
        assert_eq!(
            number(&header, r, "s_o_drift_rel"),
            Some((s.s_o_final.unwrap() - s.s_o_initial.unwrap()) / s.s_o_initial.unwrap())
        );
        assert_eq!(
            number(&header, r, "missed_commands"),
            Some(report.transport.missed_per_agent.iter().sum::<u64>() as f64)
        );
    }
    // A higher gain contracts gamma_minus faster over the same 50 steps.
    let gm = |k: usize| number(&header, &rows[k], "gamma_minus_ratio").unwrap();
    assert!(gm(4) < gm(0), "{csv}");
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(md.contains("- `swarm.gain` = 0.5, 2"), "{md}");
    assert_eq!(
        md.lines()
            .filter(|l| l.starts_with("| 0.5 |") || l.starts_with("| 2 |"))
            .count(),
        4,
        "{md}"
    );
    let png = std::fs::read(out.join("sweep.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let img = image::load_from_memory(&png).unwrap();
    assert_eq!(img.width(), 1800);
}

/// `enclose sweep` of the test's base config (four agents, 50 lockstep steps) into
/// `DIR/out`, with `args`; the output and the out folder.
fn sweep(dir: &Path, args: &[&str]) -> (std::process::Output, std::path::PathBuf) {
    let config = write_config(dir, "base.toml", &square("sweep-base", 50, "", ""));
    let out = dir.join("out");
    let mut cmd = enclose();
    cmd.arg("sweep")
        .arg(&config)
        .args(args)
        .arg("--out")
        .arg(&out);
    (run_with_timeout(cmd, Duration::from_secs(300)), out)
}

/// `enclose sweep` with `set`, which must be refused with exit 2 naming `named`, before
/// any run: no out folder.
fn refused(set: &str, named: &str) {
    let dir = tempfile::tempdir().unwrap();
    let (o, out) = sweep(
        dir.path(),
        &["--set", "swarm.gain=0.5,1", "--set", set, "--seeds", "2"],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(named), "{stderr}");
    assert!(stderr.contains("nothing was run"), "{stderr}");
    assert!(!out.exists(), "{} was created", out.display());
}

#[test]
fn a_bad_key_is_refused_by_name_before_any_run() {
    refused("sensing.noise_stdd=0,0.01", "sensing.noise_stdd=0");
}

#[test]
fn a_bad_value_is_refused_by_name_before_any_run() {
    refused("sensing.noise_std=0,-0.5", "sensing.noise_std=-0.5");
}
