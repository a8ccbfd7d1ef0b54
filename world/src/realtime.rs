//! The realtime clock: the world steps on the wall clock at 1/dt with the newest usable
//! command of each agent; an agent silent for `clock.agent_timeout` is stopped. Tick 0 is
//! primed: its observations go out and its commands come back (as in lockstep) before the
//! clock starts, so that no agent starts the run without a command.

use std::time::{Duration, Instant};

use crate::answers::{offer, Wanted};
use crate::error::WorldError;
use crate::faults::{Answer, Received};
use crate::link::{Event, Link};
use crate::world::World;

impl<L: Link> World<L> {
    /// Run every tick on the wall clock.
    pub(crate) fn realtime(&mut self) -> Result<(), WorldError> {
        let steps = self.config.clock.steps;
        let period = Duration::from_secs_f64(self.config.clock.dt_secs);
        // Each agent's newest command, by the tick it answers. Priming: tick 0's answers,
        // taken before the clock (and its faults on commands) starts. An external target is
        // read once for tick 0, here: its observations go out now and its state later, and
        // both must show the target the agents answered.
        self.refresh_target();
        self.sense_fleet(self.link.now());
        let mut newest = self.exchange(0, steps == 0)?.answers;
        let start = self.link.now();
        // A primed answer is as fresh as the clock: it answers the tick the clock starts
        // on. Aged from its arrival, the others' answers would time out while priming
        // waited for a slow agent, and every agent would miss the first ticks.
        for c in newest.iter_mut().flatten() {
            c.at = start;
        }
        for tick in 0..=steps {
            let last = tick == steps;
            self.pace(start + period * tick as u32, period);
            let incoming = self.drain(tick);
            if tick > 0 {
                self.refresh_target();
            }
            let now = self.link.now();
            for c in self.plan.deliver(tick, now, incoming) {
                offer(
                    &mut newest[c.agent_id],
                    c,
                    Wanted::Newest,
                    &mut self.summary,
                );
            }
            let mut answers = self.usable(tick, &newest, now);
            if tick > 0 {
                self.sense_fleet(now);
            }
            self.hold_stale(&mut answers);
            let applied = self.plan.apply(tick, answers);
            let velocities = self.publish_truth(tick, applied, last)?;
            if tick > 0 {
                self.publish_observations(tick, last)?;
            }
            self.step(tick, &velocities);
        }
        Ok(())
    }

    /// Wait for tick's `due` time; a tick started more than a `period` late is an overrun.
    fn pace(&mut self, due: Instant, period: Duration) {
        let now = self.link.now();
        if now < due {
            self.link.sleep_until(due);
        } else if now > due + period {
            self.summary.overruns += 1;
        }
    }

    /// Take every event waiting: liveliness goes into who is there, commands are returned in
    /// arrival order.
    fn drain(&mut self, tick: u64) -> Vec<Received> {
        let mut incoming = Vec::new();
        let now = self.link.now();
        while let Some(event) = self.link.next_event(now) {
            match event {
                Event::Command {
                    agent_id,
                    command,
                    received,
                } => incoming.push(self.take_in(agent_id, &command, received)),
                Event::Liveliness { role, id, present } => {
                    self.presence
                        .note(&mut self.summary, tick, role, id, present)
                }
            }
        }
        incoming
    }

    /// The answer each agent has for `tick`: its newest command unless it is older than the
    /// agent timeout (then the agent has missed the tick and stops).
    fn usable(
        &mut self,
        tick: u64,
        newest: &[Option<Received>],
        now: Instant,
    ) -> Vec<Option<Answer>> {
        let timeout = self.config.clock.agent_timeout;
        let mut answers = Vec::with_capacity(newest.len());
        for (k, c) in newest.iter().enumerate() {
            answers.push(match c {
                Some(c) if now.duration_since(c.at) <= timeout => Some(Answer {
                    input: c.input,
                    age: tick.saturating_sub(c.tick),
                }),
                _ => {
                    self.summary.missed[k] += 1;
                    None
                }
            });
        }
        answers
    }
}
