//! `plots.png`: the panels of the paper's Fig. 2 for one run, drawn with plotters.
//!
//! Paths of agents and target with initial, final and intermediate positions (the final
//! formation joined by a dashed outline); velocity norms of agents and target; gamma and
//! gamma_minus on a log scale; alpha_o and s_o over time, each over each agent's own
//! estimate less the truth; the centroid-target distance; the effective control gain.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::series::Series;

/// Why the plots were not drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No TrueType font to draw labels with.
    #[error("no font for the plot labels: set ENCLOSE_FONT to a .ttf file, or install one (Debian: apt-get install fonts-dejavu-core)")]
    NoFont,
    /// Nothing to plot.
    #[error("no ticks to plot")]
    Empty,
    /// Drawing failed.
    #[error("drawing the plots: {0}")]
    Draw(String),
}

const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

fn register_font() -> Result<(), PlotError> {
    static FONT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = FONT.get_or_init(|| {
        let from_env = std::env::var("ENCLOSE_FONT").ok();
        let candidates = from_env.iter().map(String::as_str).chain(FONT_PATHS);
        for path in candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    });
    if *ok {
        Ok(())
    } else {
        Err(PlotError::NoFont)
    }
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// A finite range around the values, padded, never empty. A series that is constant (to a
/// millionth of its size) gets a range of 2 % of its size around it, so that its axis has
/// distinct labels and its line stays in the middle; what it varies by then is the
/// business of a deviation panel.
fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let size = hi.abs().max(lo.abs());
    if hi - lo <= 1e-6 * size.max(1e-300) {
        let pad = if size > 0.0 { 0.01 * size } else { 1.0 };
        return (lo - pad)..(hi + pad);
    }
    let pad = (hi - lo) * 0.05;
    (lo - pad)..(hi + pad)
}

/// The axis of deviations from `truth`: around them, but never narrower than rounding,
/// `1e-12` of the truth's size (at least 1), so that a series flat to rounding is drawn
/// flat on an axis of round numbers rather than as its own noise (`2.3e-17`, `-5.1e-18`);
/// with the rounding level when every deviation is within it.
fn deviation_range(
    truth: &[f64],
    deviations: impl Iterator<Item = f64>,
) -> (std::ops::Range<f64>, Option<f64>) {
    let size = truth
        .iter()
        .filter(|v| v.is_finite())
        .fold(1.0f64, |m, v| m.max(v.abs()));
    let rounding = 10f64.powf((1e-12 * size).log10().ceil());
    let largest = deviations
        .filter(|d| d.is_finite())
        .fold(0.0f64, |m, d| m.max(d.abs()));
    if largest <= rounding {
        (-rounding..rounding, Some(rounding))
    } else {
        (range([-largest, largest].into_iter().chain([0.0])), None)
    }
}

/// A y label for an axis spanning `span`: as many decimals as tell the ticks apart, or
/// scientific notation for numbers far below 1.
fn y_label(v: f64, span: f64) -> String {
    // A key point at zero, up to the rounding of the axis's arithmetic.
    if v.abs() <= 1e-9 * span {
        return "0".into();
    }
    let size = v.abs().max(span);
    if !(1e-3..1e6).contains(&size) {
        return format!("{v:.1e}");
    }
    let decimals = (-(span / 10.0).log10()).ceil().clamp(0.0, 9.0) as usize;
    format!("{v:.decimals$}")
}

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

fn color(k: usize) -> RGBColor {
    let c = Palette99::pick(k).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Agents named in a paths panel's legend (colour to id); the rest are said to be left out.
const LEGEND_AGENTS: usize = 12;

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
    paths(series, &panels[0])?;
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

fn paths(s: &Series, area: &Area) -> Result<(), PlotError> {
    let n = s.agents[0].len();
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
        .caption(
            "paths: agents (circles), target (square, dashed)",
            ("sans-serif", 18),
        )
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
    for k in 0..n {
        let c = color(k);
        let drawn = chart
            .draw_series(LineSeries::new(
                s.agents.iter().map(|a| (a[k].x, a[k].y)),
                c.stroke_width(2),
            ))
            .map_err(draw_err)?;
        if k < LEGEND_AGENTS {
            drawn.label(format!("agent {k}")).legend(move |(x, y)| {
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
    // Initial (hollow), intermediate (small) and final (filled) positions.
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

fn time_chart<'a, 'b>(
    area: &'a Area<'b>,
    s: &Series,
    caption: &str,
    y_desc: &str,
    yr: std::ops::Range<f64>,
) -> Result<
    ChartContext<
        'a,
        BitMapBackend<'b>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    PlotError,
> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(s.t[0]..*s.t.last().unwrap() + 1e-9, yr.clone())
        .map_err(draw_err)?;
    let span = yr.end - yr.start;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(y_desc)
        .y_label_formatter(&|v| y_label(*v, span))
        .draw()
        .map_err(draw_err)?;
    // Declared fault windows, shaded.
    let (t0, t1) = (s.t[0], *s.t.last().unwrap());
    chart
        .draw_series(s.fault_windows.iter().map(|&(a, b)| {
            Rectangle::new(
                [(a.max(t0), yr.start), (b.min(t1).max(a.max(t0)), yr.end)],
                RGBAColor(255, 140, 0, 0.18).filled(),
            )
        }))
        .map_err(draw_err)?;
    Ok(chart)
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

/// Lines `(t, value, colour)` on a log scale, non-finite and tiny values at a floor.
fn log_lines(
    area: &Area,
    caption: &str,
    lines: &[(&[f64], &[f64], RGBColor)],
) -> Result<(), PlotError> {
    let floor = 1e-30;
    let clamp = |v: f64| if v.is_finite() { v.max(floor) } else { floor };
    let all = || {
        lines
            .iter()
            .flat_map(|(_, v, _)| v.iter())
            .map(|v| clamp(*v))
    };
    let lo = all().fold(f64::INFINITY, f64::min);
    let hi = all().fold(floor, f64::max);
    let t0 = lines
        .iter()
        .filter_map(|(t, _, _)| t.first())
        .copied()
        .fold(f64::INFINITY, f64::min);
    let t1 = lines
        .iter()
        .filter_map(|(t, _, _)| t.last())
        .copied()
        .fold(t0, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1 + 1e-9, (lo * 0.5..hi * 2.0).log_scale())
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("cost")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(draw_err)?;
    for (t, v, colour) in lines {
        chart
            .draw_series(LineSeries::new(
                t.iter().zip(v.iter()).map(|(t, v)| (*t, clamp(*v))),
                colour.stroke_width(2),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A constant series (s_o, alpha_o, the gain of a noise-free run) gets a range its
    /// labels tell apart, not five labels of the same number.
    #[test]
    fn a_constant_series_has_distinct_labels() {
        for value in [0.970106, 0.779871, 1.0, 0.0, -2.5] {
            let r = range([value; 100].into_iter());
            assert!(r.start < value && value < r.end, "{value}: {r:?}");
            let span = r.end - r.start;
            let labels: Vec<String> = (0..=4)
                .map(|i| y_label(r.start + span * f64::from(i) / 4.0, span))
                .collect();
            let mut distinct = labels.clone();
            distinct.dedup();
            assert_eq!(distinct.len(), 5, "{value}: {labels:?}");
        }
        // Deviations at rounding level read in scientific notation.
        assert_eq!(y_label(2.5e-16, 1e-15), "2.5e-16");
        assert_eq!(y_label(-3e-28, 2e-12), "0");
    }

    /// Deviations flat to rounding get an axis of rounding's size, not of their own noise;
    /// real ones an axis around them, symmetric about zero.
    #[test]
    fn a_deviation_flat_to_rounding_gets_a_round_axis() {
        let truth = [0.97, 0.97];
        let (r, within) = deviation_range(&truth, [2.3e-17, -5.1e-18].into_iter());
        assert_eq!((r, within), (-1e-12..1e-12, Some(1e-12)));
        let (r, within) = deviation_range(&[150.0], [1e-16].into_iter());
        assert_eq!(within, Some(1e-9), "{r:?}");
        let (r, within) = deviation_range(&truth, [3e-3, -1e-3].into_iter());
        assert!(within.is_none() && r.start < -3e-3 && r.end > 3e-3, "{r:?}");
    }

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
