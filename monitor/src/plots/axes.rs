//! The plots' common parts: the font, the axes' ranges and labels, a time chart, lines on
//! a log scale, the agents' colours.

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

pub(super) fn register_font() -> Result<(), PlotError> {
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

pub(super) fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// A finite range around the values, padded, never empty. A series that is constant (to a
/// millionth of its size) gets a range of 2 % of its size around it, so that its axis has
/// distinct labels and its line stays in the middle; what it varies by then is the
/// business of a deviation panel.
pub(super) fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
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
pub(super) fn deviation_range(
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
pub(super) fn y_label(v: f64, span: f64) -> String {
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

pub(super) fn color(k: usize) -> RGBColor {
    let c = Palette99::pick(k).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

pub(super) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

pub(super) fn time_chart<'a, 'b>(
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

/// Lines `(t, value, colour)` on a log scale, non-finite and tiny values at a floor.
pub(super) fn log_lines(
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
}
