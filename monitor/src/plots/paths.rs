//! The paths panel: agents and target with initial, final and intermediate positions, the
//! final formation joined by a dashed outline, and a legend from colour to agent.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::axes::{color, draw_err, range, Area, PlotError};
use crate::series::Series;

/// Agents named in a paths panel's legend (colour to id); the rest are said to be left out.
const LEGEND_AGENTS: usize = 12;

/// A map's chart: x and y in world units, on equal scales.
type Map<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The paths panel, under `caption`.
pub(super) fn paths(s: &Series, area: &Area, caption: &str) -> Result<(), PlotError> {
    let xs = s
        .agents
        .iter()
        .flatten()
        .map(|p| p.x)
        .chain(s.target.iter().map(|p| p.x));
    let ys = s
        .agents
        .iter()
        .flatten()
        .map(|p| p.y)
        .chain(s.target.iter().map(|p| p.y));
    let (xr, yr) = (range(xs), range(ys));
    // Equal scale on both axes, as a map should be.
    let span = (xr.end - xr.start).max(yr.end - yr.start);
    let (cx, cy) = ((xr.start + xr.end) / 2.0, (yr.start + yr.end) / 2.0);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(
            (cx - span / 2.0)..(cx + span / 2.0),
            (cy - span / 2.0)..(cy + span / 2.0),
        )
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("x")
        .y_desc("y")
        .draw()
        .map_err(draw_err)?;
    draw_paths(&mut chart, s)?;
    draw_marks(&mut chart, s, span)
}

/// Each agent's path and the target's (dashed), with the legend.
fn draw_paths<'a, 'b: 'a>(chart: &mut Map<'a, 'b>, s: &Series) -> Result<(), PlotError> {
    let n = s.agents[0].len();
    for k in 0..n {
        let c = color(k);
        let drawn = chart
            .draw_series(LineSeries::new(
                s.agents.iter().map(|a| (a[k].x, a[k].y)),
                c.stroke_width(2),
            ))
            .map_err(draw_err)?;
        if k < LEGEND_AGENTS {
            drawn
                .label(format!("agent {}", s.agent_id(k)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
                });
        }
    }
    chart
        .draw_series(DashedLineSeries::new(
            s.target.iter().map(|p| (p.x, p.y)),
            6,
            4,
            BLACK.stroke_width(2),
        ))
        .map_err(draw_err)?
        .label("target")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
    if n > LEGEND_AGENTS {
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(draw_err)?
            .label(format!("(agents {LEGEND_AGENTS}-{} not listed)", n - 1));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

/// Initial (hollow), intermediate (small) and final (filled) positions of the agents and the
/// target, and the final formation's dashed outline; `span` is the map's width.
fn draw_marks<'a, 'b: 'a>(chart: &mut Map<'a, 'b>, s: &Series, span: f64) -> Result<(), PlotError> {
    let n = s.agents[0].len();
    let last = s.t.len() - 1;
    let marks = [0, last / 4, last / 2, 3 * last / 4, last];
    for (m, &i) in marks.iter().enumerate() {
        let filled = m == marks.len() - 1;
        let size = if m == 0 || filled { 6 } else { 3 };
        for k in 0..n {
            let style = if filled || m != 0 {
                color(k).filled()
            } else {
                color(k).stroke_width(2)
            };
            chart
                .draw_series(std::iter::once(Circle::new(
                    (s.agents[i][k].x, s.agents[i][k].y),
                    size,
                    style,
                )))
                .map_err(draw_err)?;
        }
        let q = s.target[i];
        let d = span * 0.008 * if m == 0 || filled { 1.5 } else { 1.0 };
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(q.x - d, q.y - d), (q.x + d, q.y + d)],
                if filled {
                    BLACK.filled()
                } else {
                    BLACK.stroke_width(2)
                },
            )))
            .map_err(draw_err)?;
    }
    let mut outline: Vec<(f64, f64)> = s.agents[last].iter().map(|p| (p.x, p.y)).collect();
    outline.push(outline[0]);
    chart
        .draw_series(DashedLineSeries::new(
            outline,
            4,
            4,
            BLACK.mix(0.5).stroke_width(1),
        ))
        .map_err(draw_err)?;
    Ok(())
}
