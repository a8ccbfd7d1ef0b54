//! Switching between Controller 1 and 2 at run time (Remark 5), `[[swarm.switch]]`.
//!
//! Remark 5: the team may switch between the laws at any time "seamlessly", because both
//! keep the optimal scale constant and equal. A [`Schedule`] maps the tick of an observation
//! to the controller in force: the run's law until the first switch, then each switch's law
//! and `dalpha` (the gain stays `swarm.gain`). Every agent applies it to its own
//! observation's tick, so all switch on the same tick with no communication; the monitor
//! uses the same function for its predictions. The switch at tick `k` changes the step from
//! `k` to `k + 1`: `alpha_o`'s rate changes there, and `s_o` stays what it was (for
//! `fixed` and `rotating-sampled`; the printed Controller 2 makes it grow as it always does).
//!
//! A [`Rule`] switches on what each agent measures instead (`[swarm.rule]`): the rule's law
//! while the target's estimated speed ([`crate::law::TargetEstimate`], in the agent's own
//! units) is below a threshold, the run's law otherwise and at the first tick. Noise-free
//! and metric, every agent estimates the same speed and all switch on the same tick; with
//! noise (or unknown scales, which change the units of the threshold) they may not.

use crate::control::{Controller, Variant};
use crate::law::{LawError, Promise, Sight, TargetEstimate};
use crate::pattern::Pattern;
use crate::Vec2;

/// One switch: from observation tick `tick` on, `controller`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Switch {
    /// The first observation tick the new law answers.
    pub tick: u64,
    /// The law from then on.
    pub controller: Controller,
}

/// The run's law and its switches, in increasing tick order.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    base: Controller,
    switches: Vec<Switch>,
}

impl Schedule {
    /// The run's law `base`, then `switches` (the config checks the ticks increase).
    pub fn new(base: Controller, switches: Vec<Switch>) -> Self {
        Self { base, switches }
    }

    /// The switches.
    pub fn switches(&self) -> &[Switch] {
        &self.switches
    }

    /// The controller in force for an observation of tick `tick`.
    pub fn controller_at(&self, tick: u64) -> Controller {
        self.switches
            .iter()
            .rev()
            .find(|s| s.tick <= tick)
            .map_or(self.base, |s| s.controller)
    }

    /// The controller of each stretch: the run's law, then every switch's.
    pub fn controllers(&self) -> impl Iterator<Item = Controller> + '_ {
        std::iter::once(self.base).chain(self.switches.iter().map(|s| s.controller))
    }

    /// The variant by name, for `[[swarm.switch]] law`: one of the paper's laws.
    pub fn variant(name: &str) -> Option<Variant> {
        [Variant::Fixed, Variant::Rotating, Variant::RotatingSampled]
            .into_iter()
            .find(|v| v.name() == name)
    }
}

/// The agent's law under a schedule: eq. (17) with the controller in force at the
/// observation's tick.
#[derive(Debug, Clone)]
pub struct Scheduled {
    /// The schedule.
    pub schedule: Schedule,
    /// The prescribed pattern.
    pub pattern: Pattern,
}

impl crate::law::Law for Scheduled {
    fn command(&mut self, sight: &Sight<'_>) -> Result<Vec2, LawError> {
        let fit = sight.fit.as_ref().map_err(|e| LawError::Fit(e.clone()))?;
        let controller = self.schedule.controller_at(sight.tick);
        Ok(controller.command(&self.pattern, sight.agent_id, fit, sight.target))
    }

    /// The run's law (the first stretch); the monitor reads the schedule from the config.
    fn promise(&self) -> Promise {
        Promise::Similarity(self.schedule.base)
    }
}

/// Switch on each agent's own measurements: `below` while the target's estimated speed is
/// below `speed`, the run's law otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rule {
    /// The run's law.
    pub base: Controller,
    /// The law while the target is slow.
    pub below: Controller,
    /// The threshold, length units per s (the agent's own units).
    pub speed: f64,
}

impl Rule {
    /// The law for an estimated target speed (none at the first tick: the run's law).
    pub fn controller_for(&self, target_speed: Option<f64>) -> Controller {
        match target_speed {
            Some(v) if v < self.speed => self.below,
            _ => self.base,
        }
    }
}

/// The agent's law under a [`Rule`]: it estimates the target's speed from its own
/// observations and commands, and runs the law the rule gives.
#[derive(Debug, Clone)]
pub struct Ruled {
    /// The rule.
    pub rule: Rule,
    /// The prescribed pattern.
    pub pattern: Pattern,
    /// What it saw and did last tick.
    pub estimate: TargetEstimate,
}

impl crate::law::Law for Ruled {
    fn command(&mut self, sight: &Sight<'_>) -> Result<Vec2, LawError> {
        let fit = sight.fit.as_ref().map_err(|e| LawError::Fit(e.clone()))?;
        let speed = self.estimate.velocity(sight).map(|v| v.norm());
        let controller = self.rule.controller_for(speed);
        let u = controller.command(&self.pattern, sight.agent_id, fit, sight.target);
        self.estimate.answered(sight, u);
        Ok(u)
    }

    /// The run's law; the monitor reads the rule from the config.
    fn promise(&self) -> Promise {
        Promise::Similarity(self.rule.base)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::Law;
    use crate::pattern_fit::fit;

    #[test]
    fn the_controller_in_force_changes_at_each_switch_tick() {
        let c = |v, da| Controller::new(v, 1.0, da, 0.01).unwrap();
        let (fixed, rot) = (c(Variant::Fixed, 0.0), c(Variant::RotatingSampled, 0.5));
        let s = Schedule::new(
            fixed,
            vec![
                Switch {
                    tick: 100,
                    controller: rot,
                },
                Switch {
                    tick: 250,
                    controller: fixed,
                },
            ],
        );
        let at: Vec<Controller> = [0, 99, 100, 249, 250, 900]
            .iter()
            .map(|k| s.controller_at(*k))
            .collect();
        assert_eq!(at, [fixed, fixed, rot, rot, fixed, fixed]);
        assert_eq!(s.controllers().count(), 3);
        assert_eq!(Schedule::variant("rotating"), Some(Variant::Rotating));
        assert_eq!(Schedule::variant("encircle"), None);
        let rule = Rule {
            base: fixed,
            below: rot,
            speed: 0.2,
        };
        assert_eq!(rule.controller_for(None), fixed);
        assert_eq!(rule.controller_for(Some(0.1)), rot);
        assert_eq!(rule.controller_for(Some(0.3)), fixed);
    }

    /// The scheduled law is the controller in force, bit for bit.
    #[test]
    fn the_scheduled_law_runs_the_controller_in_force() {
        let pattern = Pattern::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(1.0, 1.5),
        ])
        .unwrap();
        let fixed = Controller::new(Variant::Fixed, 1.0, 0.0, 0.01).unwrap();
        let rot = Controller::new(Variant::RotatingSampled, 1.0, 0.5, 0.01).unwrap();
        let mut law = Scheduled {
            schedule: Schedule::new(
                fixed,
                vec![Switch {
                    tick: 5,
                    controller: rot,
                }],
            ),
            pattern: pattern.clone(),
        };
        let rel = [
            Vec2::new(0.0, 0.0),
            Vec2::new(2.2, 0.1),
            Vec2::new(0.9, 1.7),
        ];
        let f = fit(&pattern, &rel);
        let target = Vec2::new(1.0, 0.4);
        for (tick, c) in [(4, fixed), (5, rot)] {
            let u = law
                .command(&Sight {
                    seen: None,
                    agent_id: 0,
                    tick,
                    dt_secs: 0.01,
                    agents: &rel,
                    target,
                    fit: &f,
                })
                .unwrap();
            assert_eq!(u, c.command(&pattern, 0, f.as_ref().unwrap(), target));
        }
        assert_ne!(
            fixed.command(&pattern, 0, f.as_ref().unwrap(), target),
            rot.command(&pattern, 0, f.as_ref().unwrap(), target)
        );
    }
}
