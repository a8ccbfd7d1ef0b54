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

use crate::control::{Controller, Variant};
use crate::law::{LawError, Promise, Sight};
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
