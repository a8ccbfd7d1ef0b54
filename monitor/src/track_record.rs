//! An invariant's track record: its value against a bound at every tick, the margin (how
//! far inside the bound) as a time series, its minimum and when, the first violation and
//! every violation interval, and a three-way status. (`enclose check`, the launcher's
//! command that validates a config, is another thing.)
//!
//! Shaped after tokio-console's warnings: an invariant ([`crate::invariant`]) measures, its
//! track record keeps the history and renders it for the report.

use enclose_core::contracts::report::{InvariantReport, InvariantStatus, MarginSeries, Reading};

/// What a measured value must stay within.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// An error: at most this. The margin is `bound - value`.
    AtMost(f64),
    /// A distance: at least this. The margin is `value - bound`.
    AtLeast(f64),
}

impl Bound {
    /// The bound itself (report.json `tolerance`).
    pub fn value(self) -> f64 {
        match self {
            Bound::AtMost(b) | Bound::AtLeast(b) => b,
        }
    }

    /// What a value under this bound is, unless said otherwise: an error, or a distance.
    pub fn reading(self) -> Reading {
        match self {
            Bound::AtMost(_) => Reading::Error,
            Bound::AtLeast(_) => Reading::Distance,
        }
    }
}

/// What an invariant found in one view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measured {
    /// A value, compared with the bound (NaN counts as a violation, never as the best).
    Value(f64),
    /// A declared fault took the motion outside the theory: not checked, and `unknown`
    /// until a value comes again.
    Excused,
    /// Nothing to compare here (no prediction for this step; not decided yet).
    Nothing,
}

/// How many points a margin series keeps; past that, neighbours merge (keeping the smaller
/// margin) and each point covers twice the ticks.
const SERIES_POINTS: usize = 512;

/// The margin over time, decimated to at most [`SERIES_POINTS`] points, each the smallest
/// margin of the ticks it covers.
#[derive(Debug, Clone, Default)]
struct Decimated {
    ticks_per_point: u64,
    points: Vec<(u64, f64)>,
    /// The point being filled: `(first tick, smallest margin, values)`.
    open: Option<(u64, f64, u64)>,
}

impl Decimated {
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

    /// The series, with the partly filled last point.
    fn series(&self) -> MarginSeries {
        let mut points = self.points.clone();
        if let Some((start, m, _)) = self.open {
            points.push((start, m));
        }
        MarginSeries {
            ticks_per_point: self.ticks_per_point,
            points,
        }
    }
}

/// One invariant's running record.
#[derive(Debug, Clone)]
pub struct TrackRecord {
    name: &'static str,
    prediction: String,
    bound: Bound,
    reading: Reading,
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
    /// Suspended by a declared fault since this tick (none: not suspended).
    suspended_since: Option<u64>,
    series: Decimated,
}

impl TrackRecord {
    /// A fresh record of the invariant `name`, read as its bound says ([`Bound::reading`]).
    pub fn new(name: &'static str, prediction: String, bound: Bound) -> Self {
        Self {
            name,
            prediction,
            bound,
            reading: bound.reading(),
            worst: match bound {
                Bound::AtMost(_) => 0.0,
                Bound::AtLeast(_) => f64::INFINITY,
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
            suspended_since: None,
            series: Decimated::default(),
        }
    }

    /// The same, its value read as `reading` (a count, say).
    pub fn read_as(mut self, reading: Reading) -> Self {
        self.reading = reading;
        self
    }

    /// The check's name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Take what the invariant found at `tick`: a value resumes the check (if a fault had
    /// suspended it) and is observed; an excuse suspends it; nothing changes nothing.
    pub fn track(&mut self, tick: u64, measured: Measured) {
        match measured {
            Measured::Value(v) => {
                self.resume();
                self.observe(tick, v);
            }
            Measured::Excused => self.excuse(tick),
            Measured::Nothing => {}
        }
    }

    /// A declared fault is active: the check is not made at `tick`, and its live status is
    /// `unknown` (unless it was already violated) until [`TrackRecord::resume`].
    pub fn excuse(&mut self, tick: u64) {
        self.excused += 1;
        self.suspended_since.get_or_insert(tick);
    }

    /// The fault is over: the check is made again.
    pub fn resume(&mut self) {
        self.suspended_since = None;
    }

    /// Record the value at `tick`. A NaN counts as a violation, never as the best value.
    pub fn observe(&mut self, tick: u64, value: f64) {
        let (margin, worse) = match self.bound {
            Bound::AtMost(bound) => {
                let v = if value.is_nan() { f64::INFINITY } else { value };
                (bound - v, v > self.worst)
            }
            Bound::AtLeast(bound) => {
                let v = if value.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    value
                };
                (v - bound, v < self.worst)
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
    pub fn status(&self) -> InvariantStatus {
        if self.violations > 0 {
            InvariantStatus::Violated
        } else if self.checked == 0 || self.suspended_since.is_some() {
            InvariantStatus::Unknown
        } else {
            InvariantStatus::Holds
        }
    }

    /// The report; with `series`, the margin time series too. `first_violation_t` is left
    /// to the caller, who knows `dt`.
    pub fn report(&self, series: bool) -> InvariantReport {
        let status = self.status();
        InvariantReport {
            name: self.name.to_string(),
            status,
            holds: status == InvariantStatus::Holds,
            measured: self.worst,
            tolerance: self.bound.value(),
            current: self.current,
            min_margin: self.min_margin,
            min_margin_tick: self.min_margin_tick,
            prediction: self.prediction.clone(),
            worst_tick: self.worst_tick,
            first_violation_tick: self.first_violation,
            first_violation_t: None,
            violations: self.violations,
            violation_intervals: self.intervals.clone(),
            checked: self.checked,
            excused: self.excused,
            margin_series: series.then(|| self.series.series()),
            reading: Some(self.reading),
            unchecked_from_tick: self.suspended_since,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_margins_and_status() {
        let mut c = TrackRecord::new("x", "small".into(), Bound::AtMost(1.0));
        assert_eq!(c.status(), InvariantStatus::Unknown);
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
        assert_eq!(r.status, InvariantStatus::Violated);
        assert_eq!(r.violation_intervals, vec![(1, 2), (4, 5)]);
        assert_eq!(r.first_violation_tick, Some(1));
        assert_eq!(r.min_margin, f64::NEG_INFINITY);
        assert_eq!(r.violations, 4);
        let mut d = TrackRecord::new("dist", "apart".into(), Bound::AtLeast(0.1));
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
    fn an_excuse_suspends_until_a_value_comes() {
        let mut c = TrackRecord::new("x", String::new(), Bound::AtMost(1.0));
        c.track(0, Measured::Value(0.5));
        c.track(1, Measured::Excused);
        c.track(2, Measured::Excused);
        let r = c.report(false);
        assert_eq!(
            (r.status, r.excused, r.unchecked_from_tick),
            (InvariantStatus::Unknown, 2, Some(1))
        );
        c.track(3, Measured::Nothing);
        assert_eq!(c.status(), InvariantStatus::Unknown);
        c.track(4, Measured::Value(0.5));
        let r = c.report(false);
        assert_eq!(
            (r.status, r.checked, r.unchecked_from_tick),
            (InvariantStatus::Holds, 2, None)
        );
    }

    #[test]
    fn long_series_are_decimated_keeping_minima() {
        let mut c = TrackRecord::new("x", String::new(), Bound::AtMost(10.0));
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
