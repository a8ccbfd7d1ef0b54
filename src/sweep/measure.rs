//! What the sweep measures of each cell: numbers read from its `report.json` through the
//! report's typed struct ([`Report`]), the same in sweep.csv, sweep.md and sweep.png.

use enclose_core::contracts::report::{InvariantStatus, Report, SAFETY_INVARIANTS};

/// One measured quantity: its column name, what it is, and how to read it off a report
/// (`None` when the report has nothing to say, e.g. no tick seen).
pub struct Quantity {
    /// Column name in sweep.csv and sweep.md.
    pub name: &'static str,
    /// What it is, for the panel's caption and sweep.md's key.
    pub what: &'static str,
    /// Drawn on a log scale when every value is positive (costs that span decades).
    pub log: bool,
    /// The value of one run.
    pub of: fn(&Report) -> Option<f64>,
}

/// `b - a` wrapped into (-pi, pi]: how far an angle turned, the short way.
fn turned(a: f64, b: f64) -> f64 {
    let d = (b - a).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// Every quantity the sweep tabulates, in column order.
pub const QUANTITIES: [Quantity; 14] = [
    Quantity {
        name: "gamma_minus_final",
        what: "gamma_minus (eq. 15) at the last tick",
        log: true,
        of: |r| r.summary.gamma_minus_final,
    },
    Quantity {
        name: "gamma_minus_ratio",
        what: "gamma_minus at the last tick over at the first",
        log: true,
        of: |r| Some(r.summary.gamma_minus_final? / r.summary.gamma_minus_initial?),
    },
    Quantity {
        name: "s_o_drift_rel",
        what: "s_o (eq. 11) at the last tick less at the first, over at the first",
        log: false,
        of: |r| {
            let (a, b) = (r.summary.s_o_initial?, r.summary.s_o_final?);
            Some((b - a) / a)
        },
    },
    Quantity {
        name: "alpha_o_drift_rad",
        what: "alpha_o (eq. 9) at the last tick less at the first, rad, in (-pi, pi]",
        log: false,
        of: |r| Some(turned(r.summary.alpha_o_initial?, r.summary.alpha_o_final?)),
    },
    Quantity {
        name: "centroid_distance_final",
        what: "distance from the agents' centroid to the target at the last tick",
        log: false,
        of: |r| r.summary.centroid_distance_final,
    },
    Quantity {
        name: "centroid_distance_max",
        what: "largest distance from the agents' centroid to the target",
        log: false,
        of: |r| Some(r.summary.centroid_distance_max),
    },
    Quantity {
        name: "min_agent_distance",
        what: "the closest two agents came",
        log: false,
        of: |r| r.summary.closest_agents.map(|c| c.distance),
    },
    Quantity {
        name: "min_target_distance",
        what: "the closest an agent came to the target",
        log: false,
        of: |r| r.summary.closest_target.map(|c| c.distance),
    },
    Quantity {
        name: "collision_checks_violated",
        what: "collision checks (agents, target) the run violated",
        log: false,
        of: |r| {
            let violated = r.invariants.iter().filter(|i| {
                i.status == InvariantStatus::Violated
                    && SAFETY_INVARIANTS.contains(&i.name.as_str())
            });
            Some(violated.count() as f64)
        },
    },
    Quantity {
        name: "missed_commands",
        what: "commands the monitor saw missed, all agents",
        log: false,
        of: |r| Some(r.transport.missed_per_agent.iter().sum::<u64>() as f64),
    },
    // What only a partial view measures (report.json `partial_view`): empty otherwise.
    Quantity {
        name: "gamma_minus_settled_secs",
        what:
            "partial views: when gamma_minus fell below 1 % of its start for good, s (empty: never)",
        log: false,
        of: |r| r.partial_view.as_ref()?.gamma_minus_settled_secs,
    },
    Quantity {
        name: "connected_fraction",
        what: "partial views: the share of ticks the sensing graph was strongly connected",
        log: false,
        of: |r| {
            let p = r.partial_view.as_ref()?;
            Some(p.graph.connected_ticks as f64 / p.ticks.max(1) as f64)
        },
    },
    Quantity {
        name: "s_o_spread_max",
        what: "partial views: the agents' estimates of s_o, largest (max - min) / median",
        log: false,
        of: |r| Some(r.partial_view.as_ref()?.s_o_spread_max),
    },
    Quantity {
        name: "alpha_o_spread_max_rad",
        what: "partial views: the agents' estimates of alpha_o, largest difference, rad",
        log: false,
        of: |r| Some(r.partial_view.as_ref()?.alpha_o_spread_max_rad),
    },
];

/// Every quantity of `report` (all `None` without one); a non-finite value is `None`.
pub fn measure(report: Option<&Report>) -> Vec<Option<f64>> {
    QUANTITIES
        .iter()
        .map(|q| report.and_then(q.of).filter(|v| v.is_finite()))
        .collect()
}

/// The smallest, the median and the largest of `values` (the finite ones), if any.
pub fn spread(values: impl Iterator<Item = f64>) -> Option<(f64, f64, f64)> {
    let mut v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    };
    Some((v[0], median, v[n - 1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_turn_the_short_way() {
        assert!((turned(3.0, -3.0) - (std::f64::consts::TAU - 6.0)).abs() < 1e-12);
        assert!((turned(0.1, 0.3) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn spread_is_min_median_max_of_the_finite() {
        assert_eq!(spread([3.0, 1.0, 2.0].into_iter()), Some((1.0, 2.0, 3.0)));
        assert_eq!(
            spread([4.0, f64::NAN, 1.0].into_iter()),
            Some((1.0, 2.5, 4.0))
        );
        assert_eq!(spread(std::iter::empty()), None);
    }

    #[test]
    fn no_report_measures_nothing() {
        assert!(measure(None).iter().all(Option::is_none));
        assert_eq!(measure(None).len(), QUANTITIES.len());
    }
}
