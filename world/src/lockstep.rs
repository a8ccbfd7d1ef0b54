//! The lockstep clock: publish tick k's observations, wait for every live agent's command
//! of tick k, step. Through a router, a vanished token is checked with the router before
//! the tick goes on without an agent, and a router outage is ridden out within the tick
//! ([`crate::router`], [`crate::outage`]): the world never advances a tick without its agents.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use enclose_core::keys::Role;

use crate::answers::{offer, Wanted};
use crate::error::WorldError;
use crate::faults::{Answer, Outgoing, Received};
use crate::link::{Event, Link, LinkError};
use crate::router::Verdict;
use crate::world::World;
use enclose_node::intake::worth_logging;

/// One tick's exchange: what went out to each agent and what came back.
#[derive(Debug, Clone)]
pub(crate) struct Round {
    /// What went out to each agent: whether an answer can come, how old its content is.
    pub(crate) outgoing: Vec<Outgoing>,
    /// Each agent's command for the tick, as it came in (before any fault on commands).
    pub(crate) answers: Vec<Option<Received>>,
}

impl<L: Link> World<L> {
    /// Run every tick in lockstep.
    pub(crate) fn lockstep(&mut self) -> Result<(), WorldError> {
        let steps = self.config.clock.steps;
        for tick in 0..=steps {
            let last = tick == steps;
            self.refresh_target();
            let round = self.exchange(tick, last)?;
            self.count_missed(tick, &round);
            let now = self.link.now();
            let mut answers: Vec<Option<Answer>> = vec![None; round.answers.len()];
            let incoming = round.answers.iter().flatten().copied();
            for c in self.plan.deliver(tick, now, incoming) {
                answers[c.agent_id] = Some(Answer {
                    input: c.input,
                    age: round.outgoing[c.agent_id].age,
                });
            }
            let applied = self.plan.apply(tick, answers);
            let velocities = self.publish_truth(tick, applied, last)?;
            self.step(tick, &velocities);
        }
        Ok(())
    }

    /// An agent that could answer and did not has missed the tick.
    fn count_missed(&mut self, tick: u64, round: &Round) {
        for (k, a) in round.answers.iter().enumerate() {
            if a.is_none() && round.outgoing[k].answer_expected {
                self.summary.missed[k] += 1;
                if self.presence.agents[k] && worth_logging(self.summary.missed[k]) {
                    tracing::warn!(
                        agent_id = k,
                        tick,
                        "no command within {:?}: the agent does not move this tick",
                        self.config.clock.command_timeout
                    );
                }
            }
        }
    }

    /// Publish tick `tick`'s observations and wait until every live agent that can answer
    /// has answered them, or `clock.command_timeout` has passed.
    ///
    /// While it waits it asks again, after [`ASK_AGAIN_AFTER`] (or longer, see
    /// [`ASK_AGAIN_FACTOR`]) and then twice as long each time. Through a router, an agent
    /// whose token vanishes is still waited for until the router confirms it is gone, and a
    /// command timeout counts only if the router still answers; when the router is lost
    /// instead, the world waits for it and for every agent, asks again those that have not
    /// answered, and waits anew.
    pub(crate) fn exchange(&mut self, tick: u64, last: bool) -> Result<Round, WorldError> {
        let n = self.config.n_agents();
        let timeout = self.config.clock.command_timeout;
        let mut held: VecDeque<Event> = VecDeque::new();
        if self.router.as_ref().is_some_and(|r| !r.listed(&self.link)) {
            held = self.ride_out(tick)?;
        }
        let mut outgoing = self.publish_observations(tick, last)?;
        // An agent that (re)appears during the tick has not seen its observation: it is not
        // waited for until the next tick (unless an outage makes us send it again).
        let expected: Vec<bool> = outgoing.iter().map(|o| o.answer_expected).collect();
        let expecting = |w: &Self| -> Vec<bool> {
            (0..n)
                .map(|k| expected[k] && w.presence.agents[k])
                .collect()
        };
        let mut waiting = expecting(self);
        let mut answers: Vec<Option<Received>> = vec![None; n];
        let sent_at = self.link.now();
        let mut deadline = sent_at + timeout;
        let mut ask = Asking::from(sent_at, self.answer_time.first_ask());
        loop {
            let missing = (0..n)
                .filter(|&k| self.presence.agents[k] && waiting[k] && answers[k].is_none())
                .count();
            if missing == 0 {
                self.answer_time
                    .note(self.link.now().duration_since(sent_at));
                break;
            }
            let event = match held.pop_front() {
                Some(e) => Some(e),
                None => self.link.next_event_for(ask.at.min(deadline), missing),
            };
            let router_lost = match event {
                Some(Event::Command {
                    agent_id,
                    command,
                    received,
                }) => {
                    let c = self.take_in(agent_id, &command, received);
                    offer(
                        &mut answers[agent_id],
                        c,
                        Wanted::Tick(tick),
                        &mut self.summary,
                    );
                    false
                }
                Some(Event::Liveliness { role, id, present }) => {
                    self.liveliness_in_tick(tick, role, id, present)
                }
                None if self.link.now() < deadline => {
                    self.ask_again(tick, &mut outgoing, &answers)?;
                    ask.later(self.link.now());
                    false
                }
                // Timed out: the misses are real unless the router no longer answers.
                None => match &self.router {
                    Some(r) if !r.router_answers(&self.link) => true,
                    _ => break,
                },
            };
            if router_lost {
                held.extend(self.ride_out(tick)?);
                self.ask_again(tick, &mut outgoing, &answers)?;
                waiting = expecting(self);
                deadline = self.link.now() + timeout;
                ask = Asking::from(self.link.now(), self.answer_time.first_ask());
            }
        }
        Ok(Round { outgoing, answers })
    }

    /// A token came or went during the tick's exchange. Through a router, a live agent's
    /// vanished token is checked with the router first: while the router still holds it,
    /// the agent is still waited for. Returns whether the router is lost.
    fn liveliness_in_tick(&mut self, tick: u64, role: Role, id: usize, present: bool) -> bool {
        let vanished =
            role == Role::Agent && !present && self.presence.agents.get(id) == Some(&true);
        let verdict = match &self.router {
            Some(r) if vanished => Some(r.agent_vanished(&self.link, id)),
            _ => None,
        };
        // Still there as far as the router knows: keep waiting for it.
        if verdict == Some(Verdict::AgentThere) {
            return false;
        }
        self.presence
            .note(&mut self.summary, tick, role, id, present);
        verdict == Some(Verdict::RouterLost)
    }

    /// Send tick `tick`'s observation again, once, with its `seq` one higher (the agent then
    /// tells it from a copy of the first), to every live agent that can answer and has not:
    /// while waiting ([`ASK_AGAIN_AFTER`]) and after a router outage.
    fn ask_again(
        &mut self,
        tick: u64,
        outgoing: &mut [Outgoing],
        answers: &[Option<Received>],
    ) -> Result<(), LinkError> {
        for (k, o) in outgoing.iter_mut().enumerate() {
            if o.answer_expected && answers[k].is_none() && self.presence.agents[k] {
                // One message, whatever the faults made of the first send (a duplicate
                // fault doubled it, a reorder released an older one with it).
                if let Some(obs) = o.messages.iter_mut().find(|m| m.header.tick == tick) {
                    obs.header.seq += 1;
                    self.summary.asked_again += 1;
                    self.link.publish_observation(k, obs)?;
                }
            }
        }
        Ok(())
    }
}

/// When the exchange asks again next, and how long it waits after that.
struct Asking {
    at: Instant,
    wait: Duration,
}

impl Asking {
    /// The first ask, `wait` from `now`.
    fn from(now: Instant, wait: Duration) -> Self {
        Self {
            at: now + wait,
            wait,
        }
    }

    /// Asked at `now`: the next ask waits twice as long.
    fn later(&mut self, now: Instant) {
        self.wait = self.wait.saturating_mul(2);
        self.at = now + self.wait;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ask_again::{AnswerTime, ASK_AGAIN_AFTER};

    #[test]
    fn the_first_ask_waits_longer_when_ticks_are_slow() {
        let ms = Duration::from_millis;
        let mut t = AnswerTime::default();
        assert_eq!(t.first_ask(), ASK_AGAIN_AFTER, "nothing measured yet");
        t.note(ms(1));
        assert_eq!(t.first_ask(), ASK_AGAIN_AFTER, "fast ticks: the floor");
        // A loaded machine: ticks of 30 ms pull the average up, 1/8 at a time.
        for _ in 0..100 {
            t.note(ms(30));
        }
        let first = t.first_ask();
        assert!(first > ms(110) && first <= ms(120), "{first:?}");
        let mut ask = Asking::from(Instant::now(), first);
        let at = ask.at;
        ask.later(at);
        assert_eq!(ask.wait, first * 2);
    }
}
