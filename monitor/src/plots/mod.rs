//! `plots.png`: the panels of the paper's Fig. 2 for one run, drawn with plotters.
//!
//! Paths of agents and target with initial, final and intermediate positions (the final
//! formation joined by a dashed outline); velocity norms of agents and target; gamma and
//! gamma_minus on a log scale; alpha_o and s_o over time, each over each agent's own
//! estimate less the truth; the centroid-target distance; the effective control gain.

use std::path::Path;

use plotters::prelude::*;

use crate::series::Series;

mod axes;
mod compare;
mod paths;
mod sweep;

pub use axes::PlotError;
use axes::{color, deviation_range, draw_err, log_lines, range, register_font, time_chart, Area};
pub use compare::draw_compare;
use paths::paths;
pub use sweep::{draw_sweep, SweepFigure, SweepLine, SweepPanel, SweepPoint};

/// The agents' estimates less the truth at the same time (`truth` sampled at `t`):
/// what is left when both agree to rounding.
fn deviations(t: &[f64], truth: &[f64], estimates: &[Vec<(f64, f64)>]) -> Vec<Vec<(f64, f64)>> {
    estimates
        .iter()
        .map(|e| {
            e.iter()
                .filter_map(|&(te, v)| {
                    let i = t.partition_point(|&x| x < te).min(t.len().checked_sub(1)?);
                    // The nearest kept tick: estimates are kept at the truth's ticks.
                    let i = if i > 0 && (te - t[i - 1]).abs() < (t[i] - te).abs() {
                        i - 1
                    } else {
                        i
                    };
                    Some((te, v - truth.get(i)?))
                })
                .collect()
        })
        .collect()
}

/// What the figure says in words: its title, and what the theory claims of `s_o` and
/// `alpha_o`, measured (`report.json` `claims`), over their panels.
#[derive(Debug, Clone, Default)]
pub struct Titles {
    /// On top of the figure.
    pub main: String,
    /// Over the `s_o` panel: Lemma 5.1's claim, measured.
    pub scale: Option<String>,
    /// Over the `alpha_o` panel: Lemma 5.2's claim, measured.
    pub angle: Option<String>,
    /// The agents act with unequal gains: the gain panel shows their mean.
    pub unequal_gains: bool,
}

/// Draw every panel into `path` (PNG).
pub fn draw(series: &Series, titles: &Titles, path: &Path) -> Result<(), PlotError> {
    if series.t.is_empty() {
        return Err(PlotError::Empty);
    }
    register_font()?;
    let root = BitMapBackend::new(path, (1800, 1150)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let root = root
        .titled(&titles.main, ("sans-serif", 26))
        .map_err(draw_err)?;
    let panels = root.split_evenly((2, 3));
    paths(
        series,
        &panels[0],
        "paths: agents (circles), target (square, dashed)",
    )?;
    if series.headings.is_empty() {
        speeds(series, &panels[1])?;
    } else {
        // Unicycles: their headings under the speeds.
        let (upper, lower) = panels[1].split_vertically(panels[1].dim_in_pixel().1 / 2);
        speeds(series, &upper)?;
        headings(series, &lower)?;
    }
    costs(series, &panels[2])?;
    angle(series, &panels[3], titles.angle.as_deref())?;
    scale(series, &panels[4], titles.scale.as_deref())?;
    tracking(series, &panels[5], titles.unequal_gains)?;
    root.present().map_err(draw_err)?;
    Ok(())
}

fn speeds(s: &Series, area: &Area) -> Result<(), PlotError> {
    let target = s.target_speed();
    let yr = range(
        s.speeds
            .iter()
            .flatten()
            .copied()
            .chain(target.iter().map(|p| p.1))
            .chain([0.0]),
    );
    let mut chart = time_chart(
        area,
        s,
        "velocity norms: agents (solid), target (dashed)",
        "speed",
        yr,
    )?;
    for k in 0..s.speeds[0].len() {
        chart
            .draw_series(LineSeries::new(
                s.t.iter().zip(&s.speeds).map(|(t, v)| (*t, v[k])),
                color(k).stroke_width(2),
            ))
            .map_err(draw_err)?;
    }
    chart
        .draw_series(DashedLineSeries::new(target, 6, 4, BLACK.stroke_width(2)))
        .map_err(draw_err)?;
    Ok(())
}

/// Unicycles: each robot's heading (world frame, unwrapped).
fn headings(s: &Series, area: &Area) -> Result<(), PlotError> {
    let yr = range(s.headings.iter().flatten().copied());
    let mut chart = time_chart(area, s, "robots' headings", "heading (rad)", yr)?;
    for k in 0..s.headings[0].len() {
        chart
            .draw_series(LineSeries::new(
                s.t.iter().zip(&s.headings).map(|(t, h)| (*t, h[k])),
                color(k).stroke_width(2),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
}

fn costs(s: &Series, area: &Area) -> Result<(), PlotError> {
    log_lines(
        area,
        "cost functions: gamma (blue), gamma_minus (red)",
        &[(&s.t, &s.gamma, BLUE), (&s.t, &s.gamma_minus, RED)],
    )
}

/// The truth over time (upper half) and each agent's own estimate less the truth (lower
/// half, colours): the estimates agree with the truth to rounding, so drawn over it they
/// would vanish under its line.
fn with_estimates(
    s: &Series,
    area: &Area,
    (name, claim): (&str, Option<&str>),
    y_desc: &str,
    truth: &[f64],
    estimates: &[Vec<(f64, f64)>],
) -> Result<(), PlotError> {
    let (upper, lower) = area.split_vertically(area.dim_in_pixel().1 / 2);
    // What the theory claims of it, measured, in a line over its panel.
    let upper = match claim {
        Some(claim) => {
            let (line, rest) = upper.split_vertically(20);
            line.draw(&Text::new(
                claim.to_string(),
                (12, 4),
                ("sans-serif", 14).into_font().color(&BLACK),
            ))
            .map_err(draw_err)?;
            rest
        }
        None => upper,
    };
    let yr = range(truth.iter().copied());
    let mut chart = time_chart(&upper, s, &format!("optimal {name}: truth"), y_desc, yr)?;
    chart
        .draw_series(LineSeries::new(
            s.t.iter().copied().zip(truth.iter().copied()),
            BLACK.stroke_width(2),
        ))
        .map_err(draw_err)?;
    let off = deviations(&s.t, truth, estimates);
    let (yr, within) = deviation_range(truth, off.iter().flatten().map(|p| p.1));
    let short = name.rsplit(' ').next().unwrap_or(name);
    let caption = match within {
        Some(r) => format!("each agent's own {short} less the truth: within {r:.0e} (rounding)"),
        None => format!("each agent's own {short} less the truth (colours)"),
    };
    let mut chart = time_chart(&lower, s, &caption, "deviation", yr)?;
    for (k, e) in off.into_iter().enumerate() {
        chart
            .draw_series(LineSeries::new(e, color(k).stroke_width(1)))
            .map_err(draw_err)?;
    }
    Ok(())
}

fn angle(s: &Series, area: &Area, claim: Option<&str>) -> Result<(), PlotError> {
    with_estimates(
        s,
        area,
        ("angle alpha_o", claim),
        "alpha_o (rad)",
        &s.alpha_o,
        &s.agent_alpha,
    )
}

fn scale(s: &Series, area: &Area, claim: Option<&str>) -> Result<(), PlotError> {
    with_estimates(s, area, ("scale s_o", claim), "s_o", &s.s_o, &s.agent_s)
}

fn tracking(s: &Series, area: &Area, unequal_gains: bool) -> Result<(), PlotError> {
    let (upper, lower) = area.split_vertically(area.dim_in_pixel().1 / 2);
    let yr = range(s.centroid_distance.iter().copied().chain([0.0]));
    let mut chart = time_chart(&upper, s, "centroid-target distance", "distance", yr)?;
    chart
        .draw_series(LineSeries::new(
            s.t.iter().copied().zip(s.centroid_distance.iter().copied()),
            BLACK.stroke_width(2),
        ))
        .map_err(draw_err)?;
    let yr = range(s.gain.iter().copied());
    let caption = if unequal_gains {
        "mean of the agents' unequal gains K_c r_k(t)"
    } else {
        "effective control gain K_c r(t)"
    };
    let mut chart = time_chart(&lower, s, caption, "gain (1/s)", yr)?;
    chart
        .draw_series(LineSeries::new(
            s.t.iter().copied().zip(s.gain.iter().copied()),
            BLUE.stroke_width(2),
        ))
        .map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The estimates less the truth: what is left is their disagreement, here 1e-15.
    #[test]
    fn deviations_are_the_estimates_less_the_truth() {
        let t = [0.0, 0.1, 0.2];
        let truth = [0.97, 0.97, 0.98];
        let est = vec![vec![(0.0, 0.97 + 1e-15), (0.2, 0.98)], vec![]];
        let d = deviations(&t, &truth, &est);
        assert_eq!(d[0].len(), 2);
        assert!((d[0][0].1 - 1e-15).abs() < 1e-16, "{d:?}");
        assert_eq!(d[0][1].1, 0.0);
        assert!(d[1].is_empty());
    }
}
