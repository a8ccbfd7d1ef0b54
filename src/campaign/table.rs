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
            r.verdict,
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
        let held = rs.iter().filter(|r| r.liveness_held).count();
        let collided = rs.iter().filter(|r| r.collisions).count();
        let worst = rs
            .iter()
            .filter_map(|r| r.reconvergence_secs)
            .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))));
        let margin = rs
            .iter()
            .map(|r| r.min_safety_margin)
            .fold(f64::INFINITY, f64::min);
        let never = rs.iter().filter(|r| r.not_reconverged > 0).count();
        let _ = writeln!(
            md,
            "- {scenario}, {law} law: invariants held after recovery in {held} of {} seeds{}; {collided} with a collision (smallest safety margin {margin:.3}){}.",
            rs.len(),
            if never > 0 {
                format!(" ({never} never re-converged before the end)")
            } else {
                String::new()
            },
            worst.map_or(String::new(), |t| format!("; re-converged at most {t:.2} s after the fault"))
        );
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
            r.verdict,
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
