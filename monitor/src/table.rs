//! The invariants as a markdown table (report.md, and its "Failover" section's survivors'
//! checks): name, status, the worst value against the bound as its reading says, the smallest
//! margin, and where it was violated.

use std::fmt::Write;

use enclose_core::contracts::report::{InvariantReport, Reading};

use crate::words::num;

/// One row per invariant.
pub fn table(md: &mut String, invariants: &[InvariantReport]) {
    let _ = writeln!(
        md,
        "| invariant | status | measured | bound | smallest margin | violated at |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for i in invariants {
        let (measured, bound) = measured_and_bound(i);
        let margin = match i.reading {
            // A count's margin is the count again.
            Some(Reading::Count) => "-".to_string(),
            _ if i.checked == 0 => "-".to_string(),
            Some(_) => num(i.min_margin),
            None => format!("{:.3e}", i.min_margin),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {measured} | {bound} | {margin} | {} |",
            i.name,
            i.status.name(),
            if i.violation_intervals.is_empty() {
                "-".to_string()
            } else {
                intervals(i)
            }
        );
    }
}

/// The measured value and the bound, as the reading says: `max 1.01e-15`, `<= 1.00e-9`;
/// `min 0.522`, `>= 0.100`; `0`, `at most 0`. `-` for a value never measured.
fn measured_and_bound(i: &InvariantReport) -> (String, String) {
    let seen = i.checked > 0 && i.measured.is_finite();
    let value = |prefix: &str, v: f64| {
        if seen {
            format!("{prefix}{}", num(v))
        } else {
            "-".into()
        }
    };
    match i.reading {
        Some(Reading::Error) => (
            value("max ", i.measured),
            format!("<= {}", num(i.tolerance)),
        ),
        Some(Reading::Distance) => (
            value("min ", i.measured),
            format!(">= {}", num(i.tolerance)),
        ),
        Some(Reading::Count) => (
            value("", i.measured),
            format!("at most {}", num(i.tolerance)),
        ),
        None => (
            format!("{:.3e}", i.measured),
            format!("{:.3e}", i.tolerance),
        ),
    }
}

/// The first five violation intervals, and how many more.
pub(crate) fn intervals(i: &InvariantReport) -> String {
    let shown: Vec<String> = i
        .violation_intervals
        .iter()
        .take(5)
        .map(|(a, b)| {
            if a == b {
                format!("{a}")
            } else {
                format!("{a}-{b}")
            }
        })
        .collect();
    let more = i.violation_intervals.len().saturating_sub(5);
    format!(
        "{}{}",
        shown.join(", "),
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        }
    )
}
