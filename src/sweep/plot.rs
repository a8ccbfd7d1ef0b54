//! `sweep.png`: the rows turned into the monitor's sweep figure
//! ([`enclose_monitor::plots::draw_sweep`]): x the first swept key, one line per
//! combination of the others, min / median / max over the seeds.

use std::path::Path;

use enclose_monitor::plots::{
    draw_sweep, PlotError, SweepFigure, SweepLine, SweepPanel, SweepPoint,
};

use super::grid::{show, Axis};
use super::measure::{spread, QUANTITIES};
use super::table::by_combination;
use super::Row;

/// A swept value as a number on the x axis, if it is one.
fn as_number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// Draw the sweep's figure of `rows` into `path`.
pub fn draw(title: &str, axes: &[Axis], rows: &[Row], path: &Path) -> Result<(), PlotError> {
    let first = axes.first().ok_or(PlotError::Empty)?;
    let numeric = first.values.iter().all(|v| as_number(v).is_some());
    let x_of = |v: &toml::Value| -> f64 {
        match (numeric, as_number(v)) {
            (true, Some(x)) => x,
            _ => first.values.iter().position(|w| w == v).unwrap_or(0) as f64,
        }
    };
    let groups = by_combination(rows);
    // The lines: the distinct values of the other keys, in the grid's order.
    let mut others: Vec<&[toml::Value]> = Vec::new();
    for g in &groups {
        let rest = &g[0].values[1..];
        if !others.contains(&rest) {
            others.push(rest);
        }
    }
    let panels = QUANTITIES
        .iter()
        .enumerate()
        .map(|(k, q)| SweepPanel {
            quantity: q.name.to_string(),
            log: q.log,
            lines: others
                .iter()
                .map(|rest| SweepLine {
                    label: axes[1..]
                        .iter()
                        .zip(rest.iter())
                        .map(|(a, v)| format!("{}={}", a.key, show(v)))
                        .collect::<Vec<_>>()
                        .join(", "),
                    points: groups
                        .iter()
                        .filter(|g| &g[0].values[1..] == *rest)
                        .filter_map(|g| {
                            let (min, median, max) =
                                spread(g.iter().filter_map(|r| r.measured[k]))?;
                            Some(SweepPoint {
                                x: x_of(&g[0].values[0]),
                                min,
                                median,
                                max,
                            })
                        })
                        .collect(),
                })
                .collect(),
        })
        .collect();
    let figure = SweepFigure {
        title: format!("sweep of {title}: min, median, max over the seeds"),
        x_desc: first.key.clone(),
        x_names: (!numeric).then(|| first.values.iter().map(show).collect()),
        panels,
    };
    draw_sweep(&figure, path)
}
