//! The sweep's tables: `sweep.csv` (one row per cell) and `sweep.md` (min / median / max over
//! the seeds of each quantity, one line per combination of the swept values).

use std::fmt::Write as _;

use super::grid::{show, Axis};
use super::measure::{spread, QUANTITIES};
use super::Row;

/// A number as sweep.csv writes it: Rust's shortest text that reads back to the same `f64`;
/// empty when there is none.
fn number(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

/// A value as a CSV field: quoted when it holds a comma or a quote.
fn field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// `sweep.csv`: the swept values, the seed, the verdict, the exit code, whether the run was
/// carried out, every quantity, the wall time and the cell's folder.
pub fn csv(axes: &[Axis], rows: &[Row]) -> String {
    let mut head: Vec<String> = axes.iter().map(|a| field(&a.key)).collect();
    head.extend(["seed", "verdict", "exit", "carried_out"].map(String::from));
    head.extend(QUANTITIES.iter().map(|q| q.name.to_string()));
    head.extend(["wall_secs", "dir"].map(String::from));
    let mut s = head.join(",") + "\n";
    for r in rows {
        let mut line: Vec<String> = r.values.iter().map(|v| field(&show(v))).collect();
        line.push(r.seed.to_string());
        line.push(r.verdict.to_string());
        line.push(r.exit.map_or("signal".into(), |c| c.to_string()));
        line.push(r.carried_out.to_string());
        line.extend(r.measured.iter().map(|&v| number(v)));
        line.push(format!("{:.2}", r.wall_secs));
        line.push(field(&r.dir.display().to_string()));
        let _ = writeln!(s, "{}", line.join(","));
    }
    s
}

/// A number for a person: 4 significant digits.
fn short(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&v.abs()) {
        let decimals = (3 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// The rows of each combination of swept values, in the grid's order.
pub fn by_combination(rows: &[Row]) -> Vec<Vec<&Row>> {
    let mut groups: Vec<Vec<&Row>> = Vec::new();
    for r in rows {
        match groups.iter_mut().find(|g| g[0].values == r.values) {
            Some(g) => g.push(r),
            None => groups.push(vec![r]),
        }
    }
    groups
}

/// `sweep.md`: what was swept, then one line per combination: its values, its seeds'
/// verdicts, and min / median / max over its seeds of every quantity.
pub fn markdown(title: &str, axes: &[Axis], rows: &[Row]) -> String {
    let mut s = format!("# Sweep of {title}\n\n");
    for a in axes {
        let values: Vec<String> = a.values.iter().map(show).collect();
        let _ = writeln!(s, "- `{}` = {}", a.key, values.join(", "));
    }
    let _ = writeln!(
        s,
        "\nEach cell is min / median / max over the seeds of the runs carried out; `-` where no run measured it.\n"
    );
    let mut head: Vec<String> = axes.iter().map(|a| format!("`{}`", a.key)).collect();
    head.push("passed".into());
    head.extend(QUANTITIES.iter().map(|q| q.name.to_string()));
    let _ = writeln!(s, "| {} |", head.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(head.len()));
    for group in by_combination(rows) {
        let mut line: Vec<String> = group[0].values.iter().map(show).collect();
        let passed = group.iter().filter(|r| r.verdict == "pass").count();
        line.push(format!("{passed} of {}", group.len()));
        for (k, _) in QUANTITIES.iter().enumerate() {
            let values = group.iter().filter_map(|r| r.measured[k]);
            line.push(match spread(values) {
                Some((lo, mid, hi)) => format!("{} / {} / {}", short(lo), short(mid), short(hi)),
                None => "-".into(),
            });
        }
        let _ = writeln!(s, "| {} |", line.join(" | "));
    }
    let _ = writeln!(s, "\nThe quantities (from each cell's report.json):\n");
    for q in &QUANTITIES {
        let _ = writeln!(s, "- `{}`: {}", q.name, q.what);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_exactly_and_fields_are_quoted() {
        let v = 0.1 + 0.2;
        assert_eq!(number(Some(v)).parse::<f64>().unwrap(), v);
        assert_eq!(number(None), "");
        assert_eq!(field("[1, 2]"), "\"[1, 2]\"");
        assert_eq!(short(0.012346), "0.01235");
        assert_eq!(short(1234567.0), "1.235e6");
    }
}
