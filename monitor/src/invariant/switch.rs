//! What switching between Controller 1 and 2 promises (Remark 5, `[[swarm.switch]]`,
//! `enclose_core::schedule`): the switch is seamless. At a switch at tick `k` the step from
//! `k - 1` to `k` is still the old law's and the step from `k` to `k + 1` already the new
//! law's: `s_o` moves by each law's own factor (1 for `fixed` and `rotating-sampled`, so it
//! is constant across the switch) and `alpha_o`'s rate changes at exactly that tick. Both are
//! measured on those two steps only, in lockstep (in realtime a command answers an older
//! tick, and the one-step `scale` and `angle` checks, which follow each agent's law in force,
//! hold instead).
//!
//! Under a rule (`[swarm.rule]`) each agent decides on its own measurements; which law it
//! ran is read from its applied command. The theory's seamless switch needs all agents to
//! switch on the same tick: `rule-unanimous` counts the agents off the majority at each
//! step (its violation intervals are the ticks they split), and `rule-scale` measures what
//! a split costs: `s_o`'s change over the step against the majority law's own factor.

use enclose_core::schedule::Schedule;
use enclose_core::wrap_angle;

use super::{Bound, Invariant, Invariants, Measured, TickView};
use crate::invariant::motion::predicted;
use crate::step::{Prediction, RuledStep};

/// The two checks of a schedule's switches.
pub fn seamless(schedule: &Schedule, scale_rel: f64, angle_rad: f64) -> Invariants {
    let ticks: Vec<u64> = schedule.switches().iter().map(|s| s.tick).collect();
    Invariants::default()
        .every_tick(SwitchScale {
            ticks: ticks.clone(),
            tolerance: scale_rel,
        })
        .every_tick(SwitchTurn {
            ticks,
            tolerance: angle_rad,
        })
}

/// The step into `v`'s tick, if it is one of the two steps around a switch.
fn around_a_switch<'a>(ticks: &[u64], v: &'a TickView<'_>) -> Result<&'a Prediction, Measured> {
    if !ticks.iter().any(|&k| v.tick == k || v.tick == k + 1) {
        return Err(Measured::Nothing);
    }
    predicted(v.step)
}

/// `s_o(k) / s_o(k-1)` against the own factor of the law the step ran.
fn own_scale_error(v: &TickView<'_>, p: &Prediction) -> f64 {
    (v.record.s_o / p.previous_similarity.0 - p.own_step.scale_factor).abs()
}

/// `s_o` across each switch: `s_o(k+1) / s_o(k)` is the factor of the law in force at `k`
/// (1 for `fixed` and `rotating-sampled`). Measured: its error, on the two steps around
/// each switch.
#[derive(Debug)]
pub struct SwitchScale {
    ticks: Vec<u64>,
    tolerance: f64,
}

impl Invariant<TickView<'_>> for SwitchScale {
    fn name(&self) -> &'static str {
        "switch-scale"
    }
    fn prediction(&self) -> String {
        format!(
            "s_o does not jump at the switches (ticks {:?}): each step moves it by the law in force's own factor, 1 for fixed and rotating-sampled (Remark 5)",
            self.ticks
        )
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match around_a_switch(&self.ticks, v) {
            Ok(p) => Measured::Value(own_scale_error(v, p)),
            Err(m) => m,
        }
    }
}

/// `alpha_o`'s rate changes at exactly each switch tick: the step into the switch tick
/// turns by the old law's angle, the step out of it by the new law's. Measured: the turn's
/// error on those two steps.
#[derive(Debug)]
pub struct SwitchTurn {
    ticks: Vec<u64>,
    tolerance: f64,
}

impl Invariant<TickView<'_>> for SwitchTurn {
    fn name(&self) -> &'static str {
        "switch-turn"
    }
    fn prediction(&self) -> String {
        format!(
            "alpha_o's rate changes at exactly the switch ticks {:?}: the old law's turn into each, the new law's out of it (Remark 5)",
            self.ticks
        )
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match around_a_switch(&self.ticks, v) {
            Ok(p) => Measured::Value(
                wrap_angle(v.record.alpha_o - p.previous_similarity.1 - p.own_step.turn_rad).abs(),
            ),
            Err(m) => m,
        }
    }
}

/// The two checks of a rule (lockstep).
pub fn ruled(scale_rel: f64) -> Invariants {
    Invariants::default()
        .every_tick(RuleUnanimous)
        .every_tick(RuleScale {
            tolerance: scale_rel,
        })
}

/// The agents' choices over the step into `v`'s tick, under a rule.
fn choices<'a>(v: &'a TickView<'_>) -> Result<(&'a Prediction, RuledStep), Measured> {
    let p = predicted(v.step)?;
    p.ruled.map(|r| (p, r)).ok_or(Measured::Nothing)
}

/// Every agent runs the same law at every step: the agents off the majority, 0.
#[derive(Debug)]
pub struct RuleUnanimous;

impl Invariant<TickView<'_>> for RuleUnanimous {
    fn name(&self) -> &'static str {
        "rule-unanimous"
    }
    fn prediction(&self) -> String {
        "every agent's rule, on its own measurements, picks the same law at every tick (Remark 5: the switch is seamless only if all switch together)".into()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(0.0)
    }
    fn reading(&self) -> enclose_core::contracts::report::Reading {
        enclose_core::contracts::report::Reading::Count
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match choices(v) {
            Ok((_, r)) => Measured::Value(r.below.min(r.agents - r.below) as f64),
            Err(m) => m,
        }
    }
}

/// `s_o` moves by the majority law's own factor (1 for `fixed` and `rotating-sampled`) at
/// every step; a split moves it. Measured: the relative error.
#[derive(Debug)]
pub struct RuleScale {
    tolerance: f64,
}

impl Invariant<TickView<'_>> for RuleScale {
    fn name(&self) -> &'static str {
        "rule-scale"
    }
    fn prediction(&self) -> String {
        "s_o moves by the law in force's own factor at every step, switches included (constant for fixed and rotating-sampled); a split costs its departure".into()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(self.tolerance)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        match choices(v) {
            Ok((p, _)) => Measured::Value(own_scale_error(v, p)),
            Err(m) => m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::step::Step;
    use crate::tick::TickRecord;
    use enclose_core::control::{Controller, Variant};
    use enclose_core::schedule::Switch;
    use enclose_core::Vec2;
    use nalgebra::Complex;

    fn record(tick: u64, s_o: f64, alpha_o: f64) -> TickRecord {
        TickRecord {
            tick,
            t: tick as f64 * 0.01,
            target: Vec2::zeros(),
            agents: vec![Vec2::zeros(); 3],
            alpha_o,
            s_o,
            gamma: 0.0,
            gamma_minus: 0.0,
            centroid_distance: 0.0,
            headings: Vec::new(),
        }
    }

    /// A step into `tick` from `(1, 0.2)` that ran `law`, with the agents' choices `ruled`.
    fn step(law: &Controller, ruled: Option<RuledStep>) -> Step {
        Step::Predicted(Prediction {
            z_drift: Complex::new(0.0, 0.0),
            previous_centroid: Vec2::zeros(),
            previous_target: Vec2::zeros(),
            dcentroid: Vec2::zeros(),
            gamma_minus: 0.0,
            steered_s_o: None,
            own_step: law.step_prediction(1.0),
            lemma_turn_rad: law.lemma_turn_rad(1.0),
            previous_similarity: (1.0, 0.2),
            ruled,
        })
    }

    fn measure(rule: &dyn for<'v> Invariant<TickView<'v>>, r: &TickRecord, s: &Step) -> Measured {
        rule.measure(&TickView {
            tick: r.tick,
            record: r,
            z: Complex::new(1.0, 0.0),
            centroid: Vec2::zeros(),
            closest_agents: None,
            closest_target: None,
            step: s,
        })
    }

    /// A team that switched one tick late (still not turning out of the switch tick) is
    /// caught; one that switched on time is not; ticks away from a switch are not measured.
    #[test]
    fn a_late_switch_violates_switch_turn() {
        let fixed = Controller::new(Variant::Fixed, 1.0, 0.0, 0.01).unwrap();
        let rot = Controller::new(Variant::RotatingSampled, 1.0, 0.5, 0.01).unwrap();
        let schedule = Schedule::new(
            fixed,
            vec![Switch {
                tick: 100,
                controller: rot,
            }],
        );
        let phi = 0.01 * 0.5f64.tan();
        let turn = SwitchTurn {
            ticks: schedule.switches().iter().map(|s| s.tick).collect(),
            tolerance: 1e-9,
        };
        let into_101 = step(&schedule.controller_at(100), None);
        let on_time = measure(&turn, &record(101, 1.0, 0.2 + phi), &into_101);
        let late = measure(&turn, &record(101, 1.0, 0.2), &into_101);
        assert!(
            matches!(on_time, Measured::Value(v) if v < 1e-15),
            "{on_time:?}"
        );
        assert!(
            matches!(late, Measured::Value(v) if (v - phi).abs() < 1e-15),
            "{late:?}"
        );
        let away = measure(&turn, &record(50, 1.0, 0.2), &step(&fixed, None));
        assert_eq!(away, Measured::Nothing);
    }

    #[test]
    fn a_split_counts_the_agents_off_the_majority() {
        let fixed = Controller::new(Variant::Fixed, 1.0, 0.0, 0.01).unwrap();
        let split = RuledStep {
            below: 2,
            agents: 5,
            majority: fixed,
            truth_below: false,
        };
        let s = step(&fixed, Some(split));
        let m = measure(&RuleUnanimous, &record(7, 1.0, 0.2), &s);
        assert_eq!(m, Measured::Value(2.0));
        let cost = measure(&RuleScale { tolerance: 1e-9 }, &record(7, 1.001, 0.2), &s);
        assert!(
            matches!(cost, Measured::Value(v) if (v - 1e-3).abs() < 1e-12),
            "{cost:?}"
        );
    }
}
