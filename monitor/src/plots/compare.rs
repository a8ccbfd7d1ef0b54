//! `compare.png` (`enclose compare`): the paper's Fig. 3 for two or more runs.

use std::path::Path;

use plotters::prelude::*;

use super::axes::{draw_err, log_lines, register_font, Area, PlotError};
use super::paths::paths;
use crate::series::Series;

/// `compare.png` (`enclose compare`): gamma and gamma_minus of every run over time on a log
/// scale, as the paper's Fig. 3, over each run's paths side by side.
pub fn draw_compare(runs: &[(String, Series)], title: &str, path: &Path) -> Result<(), PlotError> {
    if runs.is_empty() || runs.iter().any(|(_, s)| s.t.is_empty()) {
        return Err(PlotError::Empty);
    }
    register_font()?;
    let root = BitMapBackend::new(path, (1600, 1200)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(draw_err)?;
    let (top, bottom) = root.split_vertically(560);
    let costs = top.split_evenly((1, 2));
    let pick_gamma = |s: &Series| s.gamma.clone();
    let pick_gm = |s: &Series| s.gamma_minus.clone();
    cost_of_runs(runs, &costs[0], "gamma (eq. 14)", &pick_gamma)?;
    cost_of_runs(runs, &costs[1], "gamma_minus (eq. 15)", &pick_gm)?;
    for ((_, s), area) in runs.iter().zip(bottom.split_evenly((1, runs.len())).iter()) {
        paths(s, area)?;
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
    const COLOURS: [RGBColor; 4] = [BLUE, RED, GREEN, BLACK];
    const NAMES: [&str; 4] = ["blue", "red", "green", "black"];
    let values: Vec<Vec<f64>> = runs.iter().map(|(_, s)| pick(s)).collect();
    let labels: Vec<String> = runs
        .iter()
        .enumerate()
        .map(|(i, (label, _))| format!("{label} ({})", NAMES[i % 4]))
        .collect();
    let lines: Vec<(&[f64], &[f64], RGBColor)> = runs
        .iter()
        .zip(&values)
        .enumerate()
        .map(|(i, ((_, s), v))| (s.t.as_slice(), v.as_slice(), COLOURS[i % 4]))
        .collect();
    log_lines(area, &format!("{caption}: {}", labels.join(", ")), &lines)
}
