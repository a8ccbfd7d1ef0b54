//! The run's summary numbers (report.json `summary`): the first and the newest tick, the
//! extremes over the run (closest pairs, the centroid's largest distance, the target's
//! top speed), the ring at the newest tick, the ticks whose step could not be predicted, and
//! Theorem 5.5's preconditions at the first tick. [`Extremes`] is the observer that keeps
//! them; [`summary`] puts them with what other observers found (the tolerances, the agents
//! off the law, the ticks a router restart hid).

use enclose_core::collision::safety_condition;
use enclose_core::config::Config;
use enclose_core::contracts::report::{
    Closest, OffLaw, Preconditions, RingSummary, Summary, Tolerances,
};
use enclose_core::ring::Ring;

use crate::facts::Facts;
use crate::observer::{Decided, Observer};
use crate::step::Step;
use crate::tick::TickRecord;

/// What the summary keeps of the run from its first tick on.
#[derive(Debug, Clone)]
pub struct Extremes {
    /// The first tick's record.
    pub first: TickRecord,
    /// The newest tick's record.
    pub last: TickRecord,
    closest_agents: Option<Closest>,
    closest_target: Option<Closest>,
    max_centroid_distance: f64,
    max_target_speed: f64,
    /// The team as a ring around the target at the newest tick.
    pub ring: Option<Ring>,
    /// Ticks whose prediction needed a tick older than the history kept (not checked).
    ticks_unchecked: u64,
}

impl Extremes {
    /// From the run's first tick (which it then observes like any other).
    pub fn start(first: &TickRecord) -> Self {
        Self {
            first: first.clone(),
            last: first.clone(),
            closest_agents: None,
            closest_target: None,
            max_centroid_distance: 0.0,
            max_target_speed: 0.0,
            ring: None,
            ticks_unchecked: 0,
        }
    }
}

impl Observer for Extremes {
    fn name(&self) -> &'static str {
        "summary"
    }

    fn on_tick(&mut self, f: &Facts, decided: &Decided<'_>) {
        self.max_centroid_distance = self.max_centroid_distance.max(f.record.centroid_distance);
        self.ring = Some(f.ring);
        match decided.step {
            Step::Unpredicted => self.ticks_unchecked += 1,
            // A predicted (or free) step follows the tick seen before.
            Step::Predicted(_) | Step::Free => {
                if let Some(speed) = f.target_speed {
                    self.max_target_speed = self.max_target_speed.max(speed);
                }
            }
            Step::Anchored | Step::Disturbed => {}
        }
        if let Some(c) = f.closest_agents {
            if self.closest_agents.is_none_or(|o| c.distance < o.distance) {
                self.closest_agents = Some(c);
            }
        }
        if let Some(c) = f.closest_target {
            if self.closest_target.is_none_or(|o| c.distance < o.distance) {
                self.closest_target = Some(c);
            }
        }
        self.last = f.record.clone();
    }
}

/// Theorem 5.5's preconditions at the first tick, for the paper's gain `K_c` (none for a
/// law without one, or a degenerate start).
pub fn preconditions(config: &Config, first: &TickRecord) -> Option<Preconditions> {
    let (r, r_t) = (config.safety.agent_radius, config.safety.target_radius);
    let c = config.law.controller()?;
    let c = safety_condition(
        &config.pattern,
        &first.agents,
        first.target,
        c.gain_per_sec(),
        r,
        r_t,
    )
    .ok()?;
    Some(Preconditions {
        tick: first.tick,
        initial_holds: c.initial_holds(),
        min_margin: c.min_margin(),
        failing_pairs: c.failing_pairs().map(|p| (p.i, p.j, p.margin)).collect(),
        target_speed_bound: c.target_speed_bound,
    })
}

/// What the other observers add to the summary.
#[derive(Debug, Clone, Copy)]
pub struct Others<'a> {
    /// The run's tolerances.
    pub tol: &'a Tolerances,
    /// Theorem 5.5 at the first tick.
    pub preconditions: Option<&'a Preconditions>,
    /// The agents found off the law.
    pub off_law: &'a [OffLaw],
}

/// The summary numbers of the report (before the first tick, `seen` is none), with the
/// ticks not seen while a declared router restart cut the monitor off.
pub fn summary(seen: Option<(&Extremes, Others<'_>)>, ticks_missing_excused: u64) -> Summary {
    let e = seen.map(|s| s.0);
    let (f, l) = (e.map(|e| &e.first), e.map(|e| &e.last));
    let others = seen.map(|s| s.1);
    Summary {
        first_tick: f.map(|r| r.tick),
        last_tick: l.map(|r| r.tick),
        s_o_initial: f.map(|r| r.s_o),
        s_o_final: l.map(|r| r.s_o),
        alpha_o_initial: f.map(|r| r.alpha_o),
        alpha_o_final: l.map(|r| r.alpha_o),
        gamma_initial: f.map(|r| r.gamma),
        gamma_final: l.map(|r| r.gamma),
        gamma_minus_initial: f.map(|r| r.gamma_minus),
        gamma_minus_final: l.map(|r| r.gamma_minus),
        centroid_distance_final: l.map(|r| r.centroid_distance),
        centroid_distance_max: e.map_or(0.0, |e| e.max_centroid_distance),
        closest_agents: e.and_then(|e| e.closest_agents),
        closest_target: e.and_then(|e| e.closest_target),
        max_target_speed: e.map_or(0.0, |e| e.max_target_speed),
        preconditions: others.and_then(|o| o.preconditions.cloned()),
        tolerances: others.map(|o| *o.tol),
        off_law: others.map_or(Vec::new(), |o| o.off_law.to_vec()),
        ring_final: e.and_then(|e| e.ring).map(|r| RingSummary {
            radius_mean: r.radius_mean,
            radius_min: r.radius_min,
            radius_max: r.radius_max,
            gap_error_max: r.gap_error_max,
            angular_speed: r.angular_speed,
        }),
        ticks_unchecked: e.map_or(0, |e| e.ticks_unchecked),
        ticks_missing_in_router_restarts: ticks_missing_excused,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{config, facts_at};

    fn observe(e: &mut Extremes, f: &Facts, step: &Step) {
        let decided = crate::fixture::quiet(step);
        e.on_tick(f, &decided);
    }

    #[test]
    fn the_extremes_keep_the_closest_and_the_fastest_over_predicted_steps() {
        let first = facts_at(0);
        let mut e = Extremes::start(&first.record);
        observe(&mut e, &first, &Step::Anchored);
        let mut near = facts_at(1);
        near.closest_agents.as_mut().unwrap().distance = 0.1;
        near.target_speed = Some(2.0);
        observe(&mut e, &near, &Step::Free);
        // An unpredicted step counts, and its target speed is not the law's to report.
        let mut far = facts_at(2);
        far.target_speed = Some(9.0);
        far.record.centroid_distance = 7.0;
        observe(&mut e, &far, &Step::Unpredicted);
        let tol = crate::tolerance::for_run(&config(), 1.0, 1.0);
        let others = Others {
            tol: &tol,
            preconditions: None,
            off_law: &[],
        };
        let s = summary(Some((&e, others)), 3);
        assert_eq!((s.first_tick, s.last_tick), (Some(0), Some(2)));
        assert_eq!(
            s.closest_agents.map(|c| (c.tick, c.distance)),
            Some((1, 0.1))
        );
        assert_eq!(s.max_target_speed, 2.0);
        assert_eq!(s.centroid_distance_max, 7.0);
        assert_eq!(s.ticks_unchecked, 1);
        assert_eq!(s.ticks_missing_in_router_restarts, 3);
        assert!(s.ring_final.is_some());
    }

    #[test]
    fn before_the_first_tick_the_summary_is_empty() {
        let s = summary(None, 0);
        assert_eq!(
            (s.first_tick, s.tolerances, s.ring_final),
            (None, None, None)
        );
        assert!(s.off_law.is_empty());
    }

    #[test]
    fn theorem_5_5_is_checked_at_the_first_tick_for_the_papers_laws() {
        let p = preconditions(&config(), &facts_at(0).record).unwrap();
        assert_eq!(p.tick, 0);
        assert_eq!(p.initial_holds, p.failing_pairs.is_empty());
    }
}
