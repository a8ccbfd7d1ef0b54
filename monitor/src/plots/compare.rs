//! `compare.png` (`enclose compare`): the paper's Fig. 3 for two or more runs: gamma and
//! gamma_minus of every run over time on a log scale, each run's mean agent speed with the
//! target's, and each run's paths side by side below.

use std::path::Path;

use plotters::prelude::*;

use super::axes::{draw_err, log_lines, range, register_font, time_chart, Area, PlotError};
use super::paths::paths;
use crate::series::Series;

/// The colour of each run, in order, and its name for the title.
const COLOURS: [(RGBColor, &str); 4] = [
    (BLUE, "blue"),
    (RED, "red"),
    (GREEN, "green"),
    (MAGENTA, "magenta"),
];

fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()].0
}

/// `compare.png`: `title` (the runs' labels, in order), then the panels.
pub fn draw_compare(runs: &[(String, Series)], title: &str, path: &Path) -> Result<(), PlotError> {
    if runs.is_empty() || runs.iter().any(|(_, s)| s.t.is_empty()) {
        return Err(PlotError::Empty);
    }
    register_font()?;
    let root = BitMapBackend::new(path, (1800, 1200)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let key: Vec<String> = runs
        .iter()
        .enumerate()
        .map(|(i, (label, _))| format!("{label} ({})", COLOURS[i % COLOURS.len()].1))
        .collect();
    let root = root
        .titled(&format!("{title}: {}", key.join(", ")), ("sans-serif", 24))
        .map_err(draw_err)?;
    let (top, bottom) = root.split_vertically(560);
    let panels = top.split_evenly((1, 3));
    let pick_gamma = |s: &Series| s.gamma.clone();
    let pick_gm = |s: &Series| s.gamma_minus.clone();
    cost_of_runs(runs, &panels[0], "gamma (eq. 14)", &pick_gamma)?;
    cost_of_runs(runs, &panels[1], "gamma_minus (eq. 15)", &pick_gm)?;
    speeds_of_runs(runs, &panels[2])?;
    for ((label, s), area) in runs.iter().zip(bottom.split_evenly((1, runs.len())).iter()) {
        paths(s, area, &format!("paths of `{label}`: target dashed"))?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

fn cost_of_runs(
    runs: &[(String, Series)],
    area: &Area,
    caption: &str,
    pick: &dyn Fn(&Series) -> Vec<f64>,
) -> Result<(), PlotError> {
    let values: Vec<Vec<f64>> = runs.iter().map(|(_, s)| pick(s)).collect();
    let lines: Vec<(&[f64], &[f64], RGBColor)> = runs
        .iter()
        .zip(&values)
        .enumerate()
        .map(|(i, ((_, s), v))| (s.t.as_slice(), v.as_slice(), colour(i)))
        .collect();
    log_lines(area, caption, &lines)
}

/// Fig. 3, right: each run's agents' mean speed (its colour) and the target's (dashed).
fn speeds_of_runs(runs: &[(String, Series)], area: &Area) -> Result<(), PlotError> {
    let mean = |s: &Series| -> Vec<(f64, f64)> {
        s.t.iter()
            .zip(&s.speeds)
            .map(|(t, v)| (*t, v.iter().sum::<f64>() / v.len().max(1) as f64))
            .collect()
    };
    let means: Vec<Vec<(f64, f64)>> = runs.iter().map(|(_, s)| mean(s)).collect();
    let target = runs[0].1.target_speed();
    let yr = range(
        means
            .iter()
            .flatten()
            .chain(&target)
            .map(|p| p.1)
            .chain([0.0]),
    );
    let mut chart = time_chart(
        area,
        &runs[0].1,
        "mean agent speed; target (dashed)",
        "speed",
        yr,
    )?;
    for (i, m) in means.into_iter().enumerate() {
        chart
            .draw_series(LineSeries::new(m, colour(i).stroke_width(2)))
            .map_err(draw_err)?;
    }
    chart
        .draw_series(DashedLineSeries::new(target, 6, 4, BLACK.stroke_width(2)))
        .map_err(draw_err)?;
    Ok(())
}
