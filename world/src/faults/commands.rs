//! The plan's half on commands: which of those that came in reach the world, and when
//! ([`FaultPlan::deliver`]), and which is applied to each agent ([`FaultPlan::apply`]). See
//! [the plan](super).

use std::time::{Duration, Instant};

use enclose_core::config::ClockMode;
use enclose_core::faults::{FaultKind, MAX_DELAY_TICKS};
use rand::Rng;

use super::{Answer, Applied, FaultPlan, Received};

/// A command's fate on arrival (realtime).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Arrival {
    /// Use it.
    Accept,
    /// Lost.
    Drop,
    /// Usable only after this long.
    Delay(Duration),
    /// Delivered twice: used once, the copy counts as a duplicate.
    Duplicate,
}

impl FaultPlan {
    /// Of the commands that came in at `tick` (`incoming`, in arrival order), those that
    /// reach the world by `now`, in order. Lockstep: all of them, unchanged (its command
    /// faults act in [`apply`](Self::apply)). Realtime: each may be lost, delivered twice or
    /// held back for a wall-clock delay; a held one comes out of a later call, once `now`
    /// has reached its due time, stamped with it.
    pub fn deliver(
        &mut self,
        tick: u64,
        now: Instant,
        incoming: impl IntoIterator<Item = Received>,
    ) -> Vec<Received> {
        if self.mode == ClockMode::Lockstep || self.faults.is_empty() {
            return incoming.into_iter().collect();
        }
        let mut out = Vec::new();
        for c in incoming {
            match self.arrival(tick, c.agent_id) {
                Arrival::Drop => {}
                Arrival::Delay(d) => {
                    self.in_transit[c.agent_id].push(Received { at: c.at + d, ..c })
                }
                Arrival::Duplicate => out.extend([c, c]),
                Arrival::Accept => out.push(c),
            }
        }
        for held in &mut self.in_transit {
            held.retain(|c| {
                let due = c.at <= now;
                if due {
                    out.push(*c);
                }
                !due
            });
        }
        out
    }

    /// The commands applied at `tick`, from the answer the world holds for each agent (its
    /// velocity and the age of the observation it answers), after the faults that act on
    /// applied commands. Lockstep: every command fault, in declared order (a delay applies
    /// the answer of `d` ticks before, `d` ticks older; a drop loses it; a duplicate is
    /// counted; a freeze applies nothing). Realtime: a freeze (the others acted in
    /// [`deliver`](Self::deliver)).
    pub fn apply(&mut self, tick: u64, answers: Vec<Option<Answer>>) -> Applied {
        let mut applied = Applied {
            commands: vec![None; self.n],
            ages: vec![0; self.n],
            suppressed: vec![false; self.n],
            duplicates: 0,
        };
        for (k, answer) in answers.into_iter().enumerate() {
            let c = if self.faults.is_empty() {
                answer
            } else {
                self.apply_to(tick, k, answer, &mut applied)
            };
            applied.suppressed[k] = answer.is_some() && c.is_none();
            if let Some(c) = c {
                applied.commands[k] = Some(c.input);
                applied.ages[k] = c.age;
            }
        }
        applied
    }

    /// The command applied to agent k at `tick`, from its `answer`, after the faults that
    /// hit it (duplicates counted into `applied`).
    fn apply_to(
        &mut self,
        tick: u64,
        k: usize,
        answer: Option<Answer>,
        applied: &mut Applied,
    ) -> Option<Answer> {
        let lockstep = self.mode == ClockMode::Lockstep;
        if lockstep {
            let history = &mut self.answered[k];
            if history.len() > MAX_DELAY_TICKS as usize {
                history.pop_front();
            }
            history.push_back(answer);
        }
        let mut c = answer;
        for i in 0..self.faults.len() {
            if !self.faults[i].hits(tick, k) {
                continue;
            }
            match self.faults[i].kind.clone() {
                FaultKind::Delay { on, delay, jitter } if lockstep && on.cmd() => {
                    let d = self.delay_ticks(delay, jitter) as usize;
                    if d == 0 {
                        continue;
                    }
                    self.tallies[i].acted += 1;
                    let h = &self.answered[k];
                    c = if d < h.len() {
                        h[h.len() - 1 - d].map(|a| Answer {
                            age: a.age + d as u64,
                            ..a
                        })
                    } else {
                        None
                    };
                }
                FaultKind::Drop { on, probability }
                    if lockstep && on.cmd() && c.is_some() && self.bernoulli(probability) =>
                {
                    c = None;
                    self.tallies[i].acted += 1;
                }
                FaultKind::Duplicate { on, probability }
                    if lockstep && on.cmd() && c.is_some() && self.bernoulli(probability) =>
                {
                    applied.duplicates += 1;
                    self.tallies[i].acted += 1;
                }
                FaultKind::Freeze => {
                    c = None;
                    self.tallies[i].acted += 1;
                }
                _ => {}
            }
        }
        c
    }

    /// Realtime: the fate of agent k's command arriving at `tick`.
    fn arrival(&mut self, tick: u64, k: usize) -> Arrival {
        let mut fate = Arrival::Accept;
        for i in 0..self.faults.len() {
            if !self.faults[i].hits(tick, k) {
                continue;
            }
            match self.faults[i].kind.clone() {
                FaultKind::Drop { on, probability } if on.cmd() && self.bernoulli(probability) => {
                    self.tallies[i].acted += 1;
                    return Arrival::Drop;
                }
                FaultKind::Delay { on, delay, jitter } if on.cmd() => {
                    let ms = delay
                        + if jitter > 0.0 {
                            self.rng.random_range(0.0..=jitter)
                        } else {
                            0.0
                        };
                    self.tallies[i].acted += 1;
                    fate = Arrival::Delay(Duration::from_secs_f64(ms / 1000.0));
                }
                FaultKind::Duplicate { on, probability }
                    if on.cmd() && fate == Arrival::Accept && self.bernoulli(probability) =>
                {
                    self.tallies[i].acted += 1;
                    fate = Arrival::Duplicate;
                }
                _ => {}
            }
        }
        fate
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::config;
    use super::*;
    use enclose_core::input::Input;
    use enclose_core::Vec2;

    fn velocity(x: f64, y: f64) -> Input {
        Input::Velocity(Vec2::new(x, y))
    }

    #[test]
    fn commands_are_frozen_or_delayed() {
        let mut plan = FaultPlan::new(&config(
            "[[faults]]\nkind = \"freeze\"\nstart = 0.0\nagents = [0]\n\
             [[faults]]\nkind = \"delay\"\nstart = 0.0\nagents = [1]\non = \"cmd\"\ndelay = 2",
        ));
        let mut last = None;
        for tick in 0..4u64 {
            let answer = Answer {
                input: velocity(tick as f64, 0.0),
                age: 0,
            };
            last = Some(plan.apply(tick, vec![Some(answer); 3]));
        }
        let a = last.unwrap();
        assert_eq!(a.commands[0], None);
        assert!(a.suppressed[0]);
        assert_eq!(a.commands[1], Some(velocity(1.0, 0.0)));
        assert_eq!(a.ages[1], 2);
        assert_eq!(a.commands[2], Some(velocity(3.0, 0.0)));
    }

    /// Realtime: `deliver` loses, doubles and holds back commands in wall time, `apply`
    /// only freezes; lockstep: `deliver` lets everything through.
    #[test]
    fn both_clocks_ask_deliver_then_apply() {
        let faults = "[[faults]]\nkind = \"drop\"\nstart = 0.0\nagents = [0]\non = \"cmd\"\nprobability = 1.0\n\
             [[faults]]\nkind = \"duplicate\"\nstart = 0.0\nagents = [1]\non = \"cmd\"\nprobability = 1.0\n\
             [[faults]]\nkind = \"delay\"\nstart = 0.0\nagents = [2]\non = \"cmd\"\ndelay = 3\n";
        let t0 = Instant::now();
        let command = |agent_id: usize| Received {
            agent_id,
            tick: 4,
            input: velocity(1.0, agent_id as f64),
            at: t0,
        };
        let incoming = || (0..3).map(command);
        let realtime = config(&format!("mode = \"realtime\"\n{faults}"));
        let mut plan = FaultPlan::new(&realtime);
        let ms = Duration::from_millis;
        let now = plan.deliver(5, t0 + ms(1), incoming());
        assert_eq!(now, [command(1), command(1)]);
        assert_eq!(plan.deliver(6, t0 + ms(2), []), []);
        let held = Received {
            at: t0 + ms(3),
            ..command(2)
        };
        assert_eq!(plan.deliver(7, t0 + ms(3), []), [held]);
        let answer = Some(Answer {
            input: velocity(1.0, 0.0),
            age: 1,
        });
        let applied = plan.apply(7, vec![answer; 3]);
        assert_eq!(applied.commands, [Some(velocity(1.0, 0.0)); 3]);
        assert_eq!(applied.duplicates, 0);

        let mut plan = FaultPlan::new(&config(faults));
        assert_eq!(
            plan.deliver(5, t0, incoming()),
            incoming().collect::<Vec<_>>()
        );
        let applied = plan.apply(5, vec![answer; 3]);
        assert_eq!(applied.commands[0], None, "dropped when applied");
        assert_eq!(applied.duplicates, 1);
    }
}
