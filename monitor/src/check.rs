//! One invariant over time: its error against a tolerance at every tick, the margin
//! (tolerance minus error) as a time series, its minimum and when, the first violation and
//! every violation interval, and a three-way status.
//!
//! Shaped after tokio-console's warnings: a check measures, keeps its own history, and
//! renders one line for the report.

use serde::Serialize;

/// Three-way verdict of one invariant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Checked and within tolerance every time.
    Holds,
    /// Out of tolerance at least once.
    Violated,
    /// Never checked (the run was too short, or every tick was excused).
    Unknown,
}

/// How many points a margin series keeps; past that, neighbours merge (keeping the smaller
/// margin) and each point covers twice the ticks.
const SERIES_POINTS: usize = 512;

/// The margin over time, decimated to at most [`SERIES_POINTS`] points, each the smallest
/// margin of the ticks it covers.
#[derive(Debug, Clone, Default, Serialize)]
pub struct MarginSeries {
    /// Ticks per point.
    pub ticks_per_point: u64,
    /// `(first tick covered, smallest margin)`.
    pub points: Vec<(u64, f64)>,
    #[serde(skip)]
    open: Option<(u64, f64, u64)>,
}

impl MarginSeries {
    fn push(&mut self, tick: u64, margin: f64) {
        if self.ticks_per_point == 0 {
            self.ticks_per_point = 1;
        }
        match &mut self.open {
            Some((_, m, count)) => {
                *m = m.min(margin);
                *count += 1;
            }
            None => self.open = Some((tick, margin, 1)),
        }
        if let Some((start, m, count)) = self.open {
            if count >= self.ticks_per_point {
                self.points.push((start, m));
                self.open = None;
            }
        }
        if self.points.len() >= SERIES_POINTS {
            self.points = self
                .points
                .chunks(2)
                .map(|c| (c[0].0, c.iter().map(|p| p.1).fold(f64::INFINITY, f64::min)))
                .collect();
            self.ticks_per_point *= 2;
        }
    }

    /// The points, with the partly filled last one.
    pub fn all_points(&self) -> Vec<(u64, f64)> {
        let mut p = self.points.clone();
        if let Some((start, m, _)) = self.open {
            p.push((start, m));
        }
        p
    }
}

/// One invariant as it goes into `report.json` and the live status.
#[derive(Debug, Clone, Serialize)]
pub struct InvariantReport {
    /// Short name.
    pub name: String,
    /// `holds`, `violated` or `unknown`.
    pub status: Status,
    /// `status == holds`.
    pub holds: bool,
    /// The worst error seen (for distances: the smallest distance).
    pub measured: f64,
    /// The tolerance (for distances: the smallest allowed distance).
    pub tolerance: f64,
    /// The newest error.
    pub current: f64,
    /// Smallest margin (tolerance minus error; for distances, distance minus allowed).
    pub min_margin: f64,
    /// Tick of the smallest margin.
    pub min_margin_tick: Option<u64>,
    /// What the theory predicts, in words.
    pub prediction: String,
    /// Tick of the worst value.
    pub worst_tick: Option<u64>,
    /// First tick at which it was violated.
    pub first_violation_tick: Option<u64>,
    /// Ticks at which it was violated.
    pub violations: u64,
    /// Every run of consecutive violated ticks, `[first, last]`.
    pub violation_intervals: Vec<(u64, u64)>,
    /// Ticks checked.
    pub checked: u64,
    /// Ticks not checked because a declared fault disturbed the motion.
    pub excused: u64,
    /// The margin over time (not in the live status).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin_series: Option<MarginSeries>,
}

/// Whether a larger or a smaller measured value is worse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    /// An error: must stay at or below the tolerance.
    AtMost,
    /// A distance: must stay at or above the bound.
    AtLeast,
}

/// One invariant's running record.
#[derive(Debug, Clone)]
pub struct Check {
    name: &'static str,
    prediction: String,
    tolerance: f64,
    sense: Sense,
    worst: f64,
    worst_tick: Option<u64>,
    current: f64,
    min_margin: f64,
    min_margin_tick: Option<u64>,
    first_violation: Option<u64>,
    violations: u64,
    intervals: Vec<(u64, u64)>,
    checked: u64,
    excused: u64,
    suspended: bool,
    series: MarginSeries,
}

impl Check {
    /// An error check: `error <= tolerance`.
    pub fn at_most(name: &'static str, prediction: String, tolerance: f64) -> Self {
        Self::new(name, prediction, tolerance, Sense::AtMost)
    }

    /// A distance check: `distance >= bound`.
    pub fn at_least(name: &'static str, prediction: String, bound: f64) -> Self {
        Self::new(name, prediction, bound, Sense::AtLeast)
    }

    fn new(name: &'static str, prediction: String, tolerance: f64, sense: Sense) -> Self {
        Self {
            name,
            prediction,
            tolerance,
            sense,
            worst: match sense {
                Sense::AtMost => 0.0,
                Sense::AtLeast => f64::INFINITY,
            },
            worst_tick: None,
            current: 0.0,
            min_margin: f64::INFINITY,
            min_margin_tick: None,
            first_violation: None,
            violations: 0,
            intervals: Vec::new(),
            checked: 0,
            excused: 0,
            suspended: false,
            series: MarginSeries::default(),
        }
    }

    /// A declared fault is active: the check is not made at this tick, and its live status
    /// is `unknown` (unless it was already violated) until [`Check::resume`].
    pub fn excuse(&mut self) {
        self.excused += 1;
        self.suspended = true;
    }

    /// The fault is over: the check is made again.
    pub fn resume(&mut self) {
        self.suspended = false;
    }

    /// The check's name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Record the value at `tick`. A NaN counts as a violation, never as the best value.
    pub fn observe(&mut self, tick: u64, value: f64) {
        let (margin, worse) = match self.sense {
            Sense::AtMost => {
                let v = if value.is_nan() { f64::INFINITY } else { value };
                (self.tolerance - v, v > self.worst)
            }
            Sense::AtLeast => {
                let v = if value.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    value
                };
                (v - self.tolerance, v < self.worst)
            }
        };
        self.checked += 1;
        self.current = value;
        if self.worst_tick.is_none() || worse {
            self.worst = value;
            self.worst_tick = Some(tick);
        }
        if margin < self.min_margin || self.min_margin_tick.is_none() {
            self.min_margin = margin;
            self.min_margin_tick = Some(tick);
        }
        self.series.push(tick, margin);
        if margin < 0.0 {
            self.violations += 1;
            self.first_violation.get_or_insert(tick);
            match self.intervals.last_mut() {
                // Several values may share a tick (one per agent).
                Some((_, end)) if *end == tick || *end + 1 == tick => *end = tick,
                _ => self.intervals.push((tick, tick)),
            }
        }
    }

    /// The status so far.
    pub fn status(&self) -> Status {
        if self.violations > 0 {
            Status::Violated
        } else if self.checked == 0 || self.suspended {
            Status::Unknown
        } else {
            Status::Holds
        }
    }

    /// The report; with `series`, the margin time series too.
    pub fn report(&self, series: bool) -> InvariantReport {
        let status = self.status();
        InvariantReport {
            name: self.name.to_string(),
            status,
            holds: status == Status::Holds,
            measured: self.worst,
            tolerance: self.tolerance,
            current: self.current,
            min_margin: self.min_margin,
            min_margin_tick: self.min_margin_tick,
            prediction: self.prediction.clone(),
            worst_tick: self.worst_tick,
            first_violation_tick: self.first_violation,
            violations: self.violations,
            violation_intervals: self.intervals.clone(),
            checked: self.checked,
            excused: self.excused,
            margin_series: series.then(|| MarginSeries {
                points: self.series.all_points(),
                ..self.series.clone()
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_margins_and_status() {
        let mut c = Check::at_most("x", "small".into(), 1.0);
        assert_eq!(c.status(), Status::Unknown);
        for (tick, e) in [
            (0, 0.5),
            (1, 2.0),
            (2, 3.0),
            (3, 0.1),
            (4, 1.5),
            (5, f64::NAN),
        ] {
            c.observe(tick, e);
        }
        let r = c.report(true);
        assert_eq!(r.status, Status::Violated);
        assert_eq!(r.violation_intervals, vec![(1, 2), (4, 5)]);
        assert_eq!(r.first_violation_tick, Some(1));
        assert_eq!(r.min_margin, f64::NEG_INFINITY);
        assert_eq!(r.violations, 4);
        let mut d = Check::at_least("dist", "apart".into(), 0.1);
        d.observe(0, 1.0);
        d.observe(1, 0.4);
        let r = d.report(false);
        assert!(
            r.holds
                && r.measured == 0.4
                && (r.min_margin - 0.3).abs() < 1e-12
                && r.margin_series.is_none()
        );
    }

    #[test]
    fn long_series_are_decimated_keeping_minima() {
        let mut c = Check::at_most("x", String::new(), 10.0);
        for tick in 0..10_000u64 {
            c.observe(tick, if tick == 7_777 { 9.5 } else { 1.0 });
        }
        let s = c.report(true).margin_series.unwrap();
        assert!(s.points.len() <= SERIES_POINTS);
        assert!(
            s.points.iter().any(|p| (p.1 - 0.5).abs() < 1e-12),
            "the smallest margin survives decimation"
        );
    }
}
