//! A run with a partial view, measured where the theory makes no claim (issue 27's item 3):
//! `s_o` and `alpha_o`'s drift and its rate, when gamma_minus settles below 1 % of its start
//! (or never), the spread of the agents' own estimates (each agent's fit of what it saw,
//! [`crate::views`]), and the sensing graph's connectivity over time. Collisions stay checks
//! (`agent-collisions`, `target-collisions`), and the centroid's distance to the target is in
//! the summary. The verdict does not depend on anything here.

use enclose_core::config::Config;
use enclose_core::contracts::partial_view::{PartialViewReport, SensingGraph};
use enclose_core::wrap_angle;

use crate::facts::Facts;
use crate::observer::{Decided, Observer};
use crate::views::TickViews;
use crate::words::num;

/// How far below its start gamma_minus must stay to count as settled.
pub const SETTLED_FRACTION: f64 = 0.01;

/// The measurements of a partial-view run so far.
#[derive(Debug, Clone)]
pub struct PartialView {
    reason: String,
    ticks: u64,
    /// `(t, s_o, gamma_minus)` at the first tick.
    first: Option<(f64, f64, f64)>,
    /// `(t, s_o)` at the newest.
    last: Option<(f64, f64)>,
    /// `alpha_o` at the newest tick, and its turn since the first, unwrapped.
    alpha: Option<(f64, f64)>,
    /// `(tick, t)` of the first tick below the settling bound since the newest one at or
    /// above it.
    settled_since: Option<(u64, f64)>,
    s_spread: Spread,
    alpha_spread: Spread,
    connected_ticks: u64,
    connected_from: Option<u64>,
    first_disconnected: Option<u64>,
    min_degree: Option<usize>,
    degree_sum: u64,
    agent_ticks: u64,
    alone: u64,
}

/// A spread's largest and newest values.
#[derive(Debug, Clone, Copy, Default)]
struct Spread {
    max: f64,
    last: f64,
}

impl Spread {
    /// A not-a-number (a degenerate fit) stays the largest.
    fn push(&mut self, v: f64) {
        self.last = v;
        self.max = if self.max.is_nan() || v.is_nan() {
            f64::NAN
        } else {
            self.max.max(v)
        };
    }
}

impl PartialView {
    /// The measurements of `config`'s run, if its view is partial.
    pub fn of(config: &Config) -> Option<Self> {
        let reason = config
            .law_preconditions()
            .into_iter()
            .find(|p| p.name == "full-visibility" && !p.holds)?
            .reason;
        Some(Self {
            reason,
            ticks: 0,
            first: None,
            last: None,
            alpha: None,
            settled_since: None,
            s_spread: Spread::default(),
            alpha_spread: Spread::default(),
            connected_ticks: 0,
            connected_from: None,
            first_disconnected: None,
            min_degree: None,
            degree_sum: 0,
            agent_ticks: 0,
            alone: 0,
        })
    }

    /// Measure one tick and what every agent saw at it.
    pub fn tick(&mut self, facts: &Facts, views: &TickViews) {
        let r = &facts.record;
        self.ticks += 1;
        let (_, _, gm0) = *self.first.get_or_insert((r.t, r.s_o, r.gamma_minus));
        self.last = Some((r.t, r.s_o));
        self.alpha = Some(match self.alpha {
            None => (r.alpha_o, 0.0),
            Some((prev, turned)) => (r.alpha_o, turned + wrap_angle(r.alpha_o - prev)),
        });
        if r.gamma_minus < SETTLED_FRACTION * gm0 {
            self.settled_since.get_or_insert((r.tick, r.t));
        } else {
            // Also where gamma_minus is not a number (a degenerate fit).
            self.settled_since = None;
        }
        let fits: Vec<(f64, f64)> = views
            .world
            .iter()
            .zip(&views.fitted)
            .filter(|(_, &fitted)| fitted)
            .map(|(f, _)| *f)
            .collect();
        self.s_spread.push(scale_spread(&fits));
        self.alpha_spread.push(angle_spread(&fits));
        if views.strongly_connected {
            self.connected_ticks += 1;
            self.connected_from.get_or_insert(r.tick);
        } else {
            self.connected_from = None;
            self.first_disconnected.get_or_insert(r.tick);
        }
        for &d in &views.degree {
            self.min_degree = Some(self.min_degree.map_or(d, |m| m.min(d)));
            self.degree_sum += d as u64;
            self.alone += u64::from(d == 0);
        }
        self.agent_ticks += views.degree.len() as u64;
    }

    /// What has been measured so far (none before the first tick).
    pub fn report(&self) -> Option<PartialViewReport> {
        let ((t0, s0, _), (t1, s1)) = (self.first?, self.last?);
        let secs = t1 - t0;
        let per_sec = |v: f64| if secs > 0.0 { v / secs } else { f64::NAN };
        let s_o_drift_rel = s1 / s0 - 1.0;
        let alpha_o_drift_rad = self.alpha.map_or(f64::NAN, |(_, turned)| turned);
        Some(PartialViewReport {
            reason: self.reason.clone(),
            ticks: self.ticks,
            secs,
            s_o_drift_rel,
            s_o_drift_rel_per_sec: per_sec(s_o_drift_rel),
            alpha_o_drift_rad,
            alpha_o_drift_rad_per_sec: per_sec(alpha_o_drift_rad),
            gamma_minus_settled_tick: self.settled_since.map(|(tick, _)| tick),
            gamma_minus_settled_secs: self.settled_since.map(|(_, t)| t - t0),
            s_o_spread_max: self.s_spread.max,
            s_o_spread_final: self.s_spread.last,
            alpha_o_spread_max_rad: self.alpha_spread.max,
            alpha_o_spread_final_rad: self.alpha_spread.last,
            graph: SensingGraph {
                connected_ticks: self.connected_ticks,
                connected_from_tick: self.connected_from,
                first_disconnected_tick: self.first_disconnected,
                min_degree: self.min_degree.unwrap_or(0),
                mean_degree: self.degree_sum as f64 / self.agent_ticks.max(1) as f64,
                alone_agent_ticks: self.alone,
            },
        })
    }
}

impl Observer for PartialView {
    fn name(&self) -> &'static str {
        "partial-view"
    }

    fn on_tick(&mut self, facts: &Facts, decided: &Decided<'_>) {
        if let Some(views) = decided.views {
            self.tick(facts, views);
        }
    }
}

/// `report.md`'s paragraph of a partial-view run: what it did where the theory makes no
/// claim, and the sensing graph.
pub fn words(p: &PartialViewReport) -> String {
    let settled = match (p.gamma_minus_settled_tick, p.gamma_minus_settled_secs) {
        (Some(tick), Some(secs)) => format!(
            "gamma_minus fell below 1 % of its start for good at tick {tick} ({secs:.2} s in)"
        ),
        _ => "gamma_minus never stayed below 1 % of its start".to_string(),
    };
    let g = &p.graph;
    let graph = match (g.first_disconnected_tick, g.connected_from_tick) {
        (None, _) => "strongly connected at every tick".to_string(),
        (Some(first), Some(from)) => format!(
            "not strongly connected from tick {first}, and strongly connected again from tick {from} to the end ({} of {} ticks connected)",
            g.connected_ticks, p.ticks
        ),
        (Some(first), None) => format!(
            "not strongly connected from tick {first}, nor at the end ({} of {} ticks connected)",
            g.connected_ticks, p.ticks
        ),
    };
    format!(
        "**Partial view, measured** (the theory makes no claim here, so these are measurements, not checks): over {:.2} s, s_o moved {} ({}/s) and alpha_o turned {} rad ({} rad/s); {settled}. The agents' own estimates spread by up to {} in s_o (max - min over the median; {} at the end) and {} rad in alpha_o ({} at the end). The sensing graph (who sees whom) was {graph}; each agent saw {:.2} teammates on average, never fewer than {}, and was alone on {} agent-ticks.\n",
        p.secs,
        crate::words::percent(p.s_o_drift_rel),
        crate::words::percent(p.s_o_drift_rel_per_sec),
        num(p.alpha_o_drift_rad),
        num(p.alpha_o_drift_rad_per_sec),
        num(p.s_o_spread_max),
        num(p.s_o_spread_final),
        num(p.alpha_o_spread_max_rad),
        num(p.alpha_o_spread_final_rad),
        g.mean_degree,
        g.min_degree,
        g.alone_agent_ticks,
    )
}

/// `(max - min) / median` of the fits' scales; 0 with fewer than two fits.
fn scale_spread(fits: &[(f64, f64)]) -> f64 {
    if fits.len() < 2 {
        return 0.0;
    }
    let mut s: Vec<f64> = fits.iter().map(|f| f.1).collect();
    if s.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let median = if s.len() % 2 == 1 {
        s[s.len() / 2]
    } else {
        (s[s.len() / 2 - 1] + s[s.len() / 2]) / 2.0
    };
    (s[s.len() - 1] - s[0]) / median
}

/// The largest wrapped difference between two fits' angles, rad; 0 with fewer than two.
fn angle_spread(fits: &[(f64, f64)]) -> f64 {
    let mut largest: f64 = 0.0;
    for (i, a) in fits.iter().enumerate() {
        for b in &fits[i + 1..] {
            let d = wrap_angle(a.0 - b.0).abs();
            if !d.is_finite() {
                return f64::NAN;
            }
            largest = largest.max(d);
        }
    }
    largest
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreads_of_agreeing_fits_are_zero_and_of_split_ones_their_range() {
        let same = [(0.3, 2.0), (0.3, 2.0), (0.3, 2.0)];
        assert_eq!((scale_spread(&same), angle_spread(&same)), (0.0, 0.0));
        let split = [(3.1, 1.0), (-3.1, 2.0), (3.0, 4.0)];
        assert!((scale_spread(&split) - 1.5).abs() < 1e-12);
        // 3.1 and -3.1 are 0.083 apart across pi; 3.0 and -3.1 0.183.
        assert!((angle_spread(&split) - (2.0 * std::f64::consts::PI - 6.1)).abs() < 1e-12);
        assert_eq!(scale_spread(&[(0.0, 1.0)]), 0.0);
    }

    #[test]
    fn a_spread_keeps_its_largest_and_newest_values() {
        let mut s = Spread::default();
        for v in [0.1, 0.4, 0.2] {
            s.push(v);
        }
        assert_eq!((s.max, s.last), (0.4, 0.2));
    }
}
