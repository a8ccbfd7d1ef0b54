//! The campaign's tables: `campaign.csv` (one row per run) and `campaign.md` (a summary line
//! per scenario and law, then the runs).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::Row;

/// A count, or `unknown` where the file it comes from was not there.
fn count(n: Option<u64>, unknown: &str) -> String {
    n.map_or(unknown.to_string(), |n| n.to_string())
}

pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from("scenario,law,seed,exit,verdict,violated,liveness_held_after_recovery,collisions,min_safety_margin,reconvergence_secs,faults_not_reconverged,messages_lost,rejected,missed_ticks,process_actions,injected,unchanged,wall_secs,dir\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{:.6},{},{},{},{},{},{},{},{},{:.2},{}",
            r.scenario,
            r.law,
            r.seed,
            r.exit.map_or("signal".into(), |c| c.to_string()),
            r.verdict_word(),
            r.violated.join(" "),
            r.liveness_held,
            r.collisions,
            r.min_safety_margin,
            r.reconvergence_secs
                .map_or(String::new(), |t| format!("{t:.2}")),
            r.not_reconverged,
            count(r.lost, ""),
            count(r.rejected, ""),
            count(r.missed, ""),
            r.process_actions,
            r.injected,
            r.unchanged
                .as_ref()
                .map_or(String::new(), |u| u.holds().to_string()),
            r.wall_secs,
            r.dir.display()
        );
    }
    s
}

/// `n` and the noun, plural unless `n` is 1.
pub fn count_of(n: usize, noun: &str) -> String {
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

/// One scenario and law over its seeds, in words: the verdicts, whether the invariants held
/// once the fault was over (and where it never was), collisions, re-convergence.
fn summary(rs: &[&Row]) -> String {
    let n = rs.len();
    let passed = rs.iter().filter(|r| r.passed()).count();
    let mut parts = vec![format!(
        "{passed} of {} passed the verdict",
        count_of(n, "seed")
    )];
    // Seeds whose every fault ended and recovered: the liveness checks resumed in them.
    let recovered: Vec<&&Row> = rs.iter().filter(|r| r.not_recovered == 0).collect();
    if !recovered.is_empty() {
        let held = recovered.iter().filter(|r| r.liveness_held).count();
        let never = recovered.iter().filter(|r| r.not_reconverged > 0).count();
        parts.push(format!(
            "invariants held after recovery in {held} of {}{}",
            recovered.len(),
            if never > 0 {
                format!(" ({never} never re-converged before the end)")
            } else {
                String::new()
            }
        ));
    }
    let lasting = n - recovered.len();
    if lasting > 0 {
        parts.push(format!(
            "in {lasting} of {n} the fault never recovered (it lasted to the end of the run): nothing to re-converge from, the liveness checks stayed unknown, safety was checked throughout"
        ));
    }
    let collided = rs.iter().filter(|r| r.collisions).count();
    let margin = rs
        .iter()
        .map(|r| r.min_safety_margin)
        .fold(f64::INFINITY, f64::min);
    parts.push(format!(
        "{collided} with a collision (smallest safety margin {margin:.3})"
    ));
    let worst = rs
        .iter()
        .filter_map(|r| r.reconvergence_secs)
        .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))));
    if let Some(t) = worst {
        parts.push(format!("re-converged at most {t:.2} s after the fault"));
    }
    parts.join("; ")
}

/// The runs that were not run for want of network-namespace hosts, for campaign.md (empty
/// when every run ran).
pub fn not_run(runs: &[String]) -> String {
    if runs.is_empty() {
        return String::new();
    }
    let mut md = format!(
        "\n**{} runs NOT RUN**: they need network-namespace hosts (`[network] hosts = \"netns\"`: root, iproute2, nftables), which cannot be made here:\n\n",
        runs.len()
    );
    for r in runs {
        let _ = writeln!(md, "- {r}");
    }
    md
}

pub fn markdown(name: &str, rows: &[Row]) -> String {
    let mut md = format!("# Campaign `{name}`: {} runs\n\n", rows.len());
    let mut groups: BTreeMap<(String, String), Vec<&Row>> = BTreeMap::new();
    for r in rows {
        groups
            .entry((r.scenario.clone(), r.law.clone()))
            .or_default()
            .push(r);
    }
    for ((scenario, law), rs) in &groups {
        let _ = writeln!(md, "- {scenario}, {law} law: {}.", summary(rs));
        for r in rs {
            if let Some(u) = &r.unchanged {
                let _ = writeln!(md, "  - seed {}: {}", r.seed, u.describe());
            }
        }
    }
    md.push_str("\n| scenario | law | seed | verdict | violated | min safety margin | re-convergence (s) | lost | rejected | missed | process actions |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.3} | {} | {} | {} | {} | {} |",
            r.scenario,
            r.law,
            r.seed,
            r.verdict_word(),
            if r.violated.is_empty() {
                "-".to_string()
            } else {
                r.violated.join(", ")
            },
            r.min_safety_margin,
            r.reconvergence_secs.map_or(
                if r.not_reconverged > 0 {
                    "never".to_string()
                } else {
                    "-".to_string()
                },
                |t| format!("{t:.2}")
            ),
            count(r.lost, "?"),
            count(r.rejected, "?"),
            count(r.missed, "?"),
            r.process_actions
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::contracts::report::Verdict;

    /// A passing run with nothing to say but what is given.
    fn row(verdict: Verdict, not_recovered: usize, liveness_held: bool) -> Row {
        Row {
            scenario: "crash".into(),
            law: "fixed".into(),
            seed: 1,
            exit: Some(0),
            verdict: Some(verdict),
            violated: Vec::new(),
            liveness_held,
            collisions: false,
            min_safety_margin: 0.25,
            reconvergence_secs: None,
            not_reconverged: not_recovered,
            not_recovered,
            lost: Some(0),
            rejected: Some(0),
            missed: Some(0),
            process_actions: 1,
            injected: 0,
            problems: Vec::new(),
            unchanged: None,
            wall_secs: 1.0,
            dir: "001".into(),
        }
    }

    /// A crash for good passes its verdict with nothing to recover from: the summary says
    /// so, not "held after recovery in 0 of 1".
    #[test]
    fn a_fault_that_never_recovered_is_said_as_such() {
        let r = row(Verdict::Pass, 1, false);
        let s = summary(&[&r]);
        assert_eq!(
            s,
            "1 of 1 seed passed the verdict; in 1 of 1 the fault never recovered (it lasted to the end of the run): nothing to re-converge from, the liveness checks stayed unknown, safety was checked throughout; 0 with a collision (smallest safety margin 0.250)"
        );
        let (held, lasting) = (row(Verdict::Pass, 0, true), row(Verdict::Pass, 1, false));
        let s = summary(&[&held, &lasting]);
        assert!(s.starts_with("2 of 2 seeds passed the verdict; invariants held after recovery in 1 of 1; in 1 of 2 the fault never recovered"), "{s}");
    }

    #[test]
    fn counts_are_plural_unless_one() {
        assert_eq!(count_of(1, "law"), "1 law");
        assert_eq!(count_of(0, "seed"), "0 seeds");
        assert_eq!(count_of(3, "run"), "3 runs");
    }
}
