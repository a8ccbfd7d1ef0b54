//! `sweep.png` (`enclose sweep`): one panel per measured quantity against the first swept
//! value, the median over the seeds joined by a line with the min-max range as a bar, one
//! line per combination of the other swept values.

use std::path::Path;

use plotters::prelude::*;

use super::axes::{color, draw_err, range, register_font, y_label, Area, PlotError};

/// One point of a line: the swept value and the spread over the seeds there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    /// The swept value (its index for values that are not numbers).
    pub x: f64,
    /// Smallest over the seeds.
    pub min: f64,
    /// Median over the seeds.
    pub median: f64,
    /// Largest over the seeds.
    pub max: f64,
}

/// One line of a panel: the points at one combination of the other swept values.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepLine {
    /// `sensing.noise_std=0.01`, or empty with one swept key.
    pub label: String,
    /// In the order of the swept values.
    pub points: Vec<SweepPoint>,
}

/// One quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPanel {
    /// Its name, the panel's caption.
    pub quantity: String,
    /// On a log scale (drawn as log10) when every value is positive.
    pub log: bool,
    /// Its lines.
    pub lines: Vec<SweepLine>,
}

/// The whole figure.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepFigure {
    /// On top.
    pub title: String,
    /// The first swept key, the x axis.
    pub x_desc: String,
    /// The values' names, when they are not numbers (the x of each is its index).
    pub x_names: Option<Vec<String>>,
    /// The panels, in order.
    pub panels: Vec<SweepPanel>,
}

/// Draw `figure` into `path` (PNG), three panels to a row.
pub fn draw_sweep(figure: &SweepFigure, path: &Path) -> Result<(), PlotError> {
    if figure.panels.is_empty() {
        return Err(PlotError::Empty);
    }
    register_font()?;
    let rows = figure.panels.len().div_ceil(3);
    let root = BitMapBackend::new(path, (1800, 120 + 420 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let root = root
        .titled(&figure.title, ("sans-serif", 24))
        .map_err(draw_err)?;
    let areas = root.split_evenly((rows, 3));
    for (panel, area) in figure.panels.iter().zip(areas.iter()) {
        draw_panel(figure, panel, area)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

fn draw_panel(figure: &SweepFigure, panel: &SweepPanel, area: &Area) -> Result<(), PlotError> {
    let points = || panel.lines.iter().flat_map(|l| l.points.iter());
    let log = panel.log && points().all(|p| p.min > 0.0);
    let y = |v: f64| if log { v.log10() } else { v };
    let xr = range(points().map(|p| p.x));
    let yr = range(points().flat_map(|p| [y(p.min), y(p.max)]));
    let caption = if log {
        format!("log10 {}", panel.quantity)
    } else {
        panel.quantity.clone()
    };
    let mut chart = ChartBuilder::on(area)
        .caption(&caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(xr.clone(), yr.clone())
        .map_err(draw_err)?;
    let span = yr.end - yr.start;
    let names = figure.x_names.clone();
    let x_label = move |v: &f64| match &names {
        Some(n) if (v - v.round()).abs() < 1e-9 && *v >= 0.0 => {
            n.get(v.round() as usize).cloned().unwrap_or_default()
        }
        Some(_) => String::new(),
        None => y_label(*v, xr.end - xr.start),
    };
    chart
        .configure_mesh()
        .x_desc(&figure.x_desc)
        .x_label_formatter(&x_label)
        .y_label_formatter(&|v| y_label(*v, span))
        .draw()
        .map_err(draw_err)?;
    for (k, line) in panel.lines.iter().enumerate() {
        let c = color(k);
        let median: Vec<(f64, f64)> = line.points.iter().map(|p| (p.x, y(p.median))).collect();
        let drawn = chart
            .draw_series(LineSeries::new(median.clone(), c.stroke_width(2)))
            .map_err(draw_err)?;
        if !line.label.is_empty() {
            drawn.label(&line.label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
            });
        }
        chart
            .draw_series(median.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(draw_err)?;
        chart
            .draw_series(line.points.iter().map(|p| {
                PathElement::new(vec![(p.x, y(p.min)), (p.x, y(p.max))], c.stroke_width(1))
            }))
            .map_err(draw_err)?;
    }
    if panel.lines.iter().any(|l| !l.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}
