//! A command as the world's loops take it in: typed once by the run's model
//! ([`enclose_core::input::Input`]), then kept as its agent's answer or counted stale or a
//! duplicate, in one place for both clocks. (The intake in Zenoh's callback,
//! [`crate::intake`], has already dropped replays of an older tick than an agent's newest.)

use std::time::Instant;

use enclose_core::contracts::world::WorldSummary;
use enclose_core::input::Input;
use enclose_core::wire::Command;

use crate::faults::Received;
use crate::link::Link;
use crate::world::World;

/// Which answers a clock keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Wanted {
    /// Lockstep: only answers to this tick; any other is stale.
    Tick(u64),
    /// Realtime: the newest answer, whichever tick it answers.
    Newest,
}

impl<L: Link> World<L> {
    /// Agent `agent_id`'s `command`, heard at `received`, as it enters the loops: its
    /// telemetry kept for the next state ([`crate::relay`]), its two floats typed by the
    /// run's model.
    pub(crate) fn take_in(
        &mut self,
        agent_id: usize,
        command: &Command,
        received: Instant,
    ) -> Received {
        self.relay.admit(command);
        Received {
            agent_id,
            tick: command.header.tick,
            input: Input::from_wire(&self.config.model, command.velocity),
            at: received,
        }
    }
}

/// Keep `c` in `held` as its agent's answer, unless the clock does not want its tick or
/// `held` answers a newer tick (both stale) or the same tick (a duplicate).
pub(crate) fn offer(
    held: &mut Option<Received>,
    c: Received,
    wanted: Wanted,
    summary: &mut WorldSummary,
) {
    let unwanted = matches!(wanted, Wanted::Tick(tick) if c.tick != tick);
    match held {
        _ if unwanted => summary.stale += 1,
        Some(h) if h.tick > c.tick => summary.stale += 1,
        Some(h) if h.tick == c.tick => summary.duplicates += 1,
        _ => *held = Some(c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::config::ClockMode;
    use enclose_core::Vec2;

    fn answer(tick: u64) -> Received {
        Received {
            agent_id: 0,
            tick,
            input: Input::Velocity(Vec2::new(tick as f64, 0.0)),
            at: Instant::now(),
        }
    }

    fn counts(s: &WorldSummary) -> (u64, u64) {
        (s.stale, s.duplicates)
    }

    #[test]
    fn lockstep_keeps_one_answer_to_its_tick() {
        let mut s = WorldSummary::new("t", ClockMode::Lockstep, 1);
        let mut held = None;
        offer(&mut held, answer(4), Wanted::Tick(5), &mut s);
        assert_eq!((held, counts(&s)), (None, (1, 0)), "an older tick is stale");
        offer(&mut held, answer(6), Wanted::Tick(5), &mut s);
        assert_eq!((held, counts(&s)), (None, (2, 0)), "so is a later one");
        let first = answer(5);
        offer(&mut held, first, Wanted::Tick(5), &mut s);
        offer(&mut held, answer(5), Wanted::Tick(5), &mut s);
        assert_eq!((held, counts(&s)), (Some(first), (2, 1)));
    }

    #[test]
    fn realtime_keeps_the_newest_answer() {
        let mut s = WorldSummary::new("t", ClockMode::Realtime, 1);
        let mut held = None;
        offer(&mut held, answer(4), Wanted::Newest, &mut s);
        let newer = answer(6);
        offer(&mut held, newer, Wanted::Newest, &mut s);
        assert_eq!((held, counts(&s)), (Some(newer), (0, 0)));
        offer(&mut held, answer(5), Wanted::Newest, &mut s);
        offer(&mut held, answer(6), Wanted::Newest, &mut s);
        assert_eq!((held, counts(&s)), (Some(newer), (1, 1)));
    }
}
