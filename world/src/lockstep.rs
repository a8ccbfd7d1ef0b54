//! The lockstep clock: publish tick k's observations, wait for every live agent's command
//! of tick k, step. Through a router, a vanished token is checked with the router before
//! the tick goes on without an agent, and a router outage is ridden out within the tick
//! ([`crate::outage`]): the world never advances a tick without its agents.

use std::collections::VecDeque;
use std::time::Instant;

use anyhow::Result;
use enclose_core::config::Config;
use enclose_core::keys::Role;
use enclose_core::Vec2;

use crate::faults::{FaultPlan, Outgoing};
use crate::intake::worth_logging;
use crate::link::{Event, WorldLink};
use crate::outage::{RouterWatch, Verdict};
use crate::sim::Simulation;
use crate::summary::{Presence, WorldSummary};

/// Everything a tick works on.
pub(crate) struct Parts<'a> {
    pub(crate) config: &'a Config,
    pub(crate) link: &'a mut WorldLink,
    pub(crate) sim: &'a mut Simulation,
    pub(crate) plan: &'a mut FaultPlan,
    pub(crate) presence: &'a mut Presence,
    pub(crate) summary: &'a mut WorldSummary,
}

/// One agent's answer to a tick: velocity in its frame, the age of the observation it
/// answered (ticks) and when it arrived.
pub(crate) type Answer = Option<(Vec2, u64, Instant)>;

/// Compute what every agent senses at `tick`, pass it through the fault plan and publish
/// it. Returns, per agent, what went out (kept, to send again after a router outage),
/// whether an answer can come and how old the content is.
pub(crate) fn publish_observations(
    link: &mut WorldLink,
    sim: &mut Simulation,
    plan: &mut FaultPlan,
    tick: u64,
    last: bool,
) -> Result<Vec<Outgoing>> {
    link.set_tick(tick);
    sim.set_target_offset(plan.target_offset(tick));
    let outgoing = plan.outgoing(tick, sim.observe_all(tick, tick, last));
    for (k, o) in outgoing.iter().enumerate() {
        for obs in &o.messages {
            link.publish_obs(k, obs)?;
        }
    }
    Ok(outgoing)
}

/// After a router outage: send the tick's observations again to every live agent that has
/// not answered (an agent that had answered before the outage is not asked twice).
fn resend(
    link: &mut WorldLink,
    outgoing: &[Outgoing],
    answers: &[Answer],
    presence: &Presence,
) -> Result<()> {
    for (k, o) in outgoing.iter().enumerate() {
        if o.answer_expected && answers[k].is_none() && presence.agents[k] {
            for obs in &o.messages {
                link.publish_obs(k, obs)?;
            }
        }
    }
    Ok(())
}

/// Take one command for the tick.
fn take(
    answers: &mut [Answer],
    summary: &mut WorldSummary,
    outgoing: &[Outgoing],
    tick: u64,
    event: Event,
) {
    if let Event::Command {
        agent_id,
        command,
        received,
    } = event
    {
        if command.header.tick != tick {
            summary.stale += 1;
        } else if answers[agent_id].is_some() {
            summary.duplicates += 1;
        } else {
            answers[agent_id] = Some((
                Vec2::new(command.velocity[0], command.velocity[1]),
                outgoing[agent_id].age,
                received,
            ));
        }
    }
}

/// Publish tick `tick`'s observations and wait until every live agent that can answer has
/// answered them, or `clock.command_timeout` has passed. Returns each agent's answer, and
/// whether one was expected (not when a fault held the observation back).
///
/// Through a router (`router`), an agent whose token vanishes is still waited for until
/// the router confirms it is gone, and a command timeout counts only if the router still
/// answers; when the router is lost instead, the world waits for it and for every agent,
/// sends the observations again to those that have not answered, and waits anew.
pub(crate) fn exchange(
    w: &mut Parts,
    tick: u64,
    last: bool,
    mut router: Option<&mut RouterWatch>,
) -> Result<(Vec<Answer>, Vec<bool>)> {
    let n = w.config.n_agents();
    let mut held: VecDeque<Event> = VecDeque::new();
    if let Some(r) = router.as_deref_mut() {
        if !r.listed() {
            held = r.ride_out(w.link, w.presence, w.summary, tick)?;
        }
    }
    let outgoing = publish_observations(w.link, w.sim, w.plan, tick, last)?;
    let expected: Vec<bool> = outgoing.iter().map(|o| o.answer_expected).collect();
    // An agent that (re)appears during the tick has not seen its observation: it is not
    // waited for until the next tick (unless an outage makes us send it again).
    let mut waiting: Vec<bool> = (0..n)
        .map(|k| expected[k] && w.presence.agents[k])
        .collect();
    let mut answers: Vec<Answer> = vec![None; n];
    let mut deadline = Instant::now() + w.config.clock.command_timeout;
    while (0..n).any(|k| w.presence.agents[k] && waiting[k] && answers[k].is_none()) {
        let event = match held.pop_front() {
            Some(e) => Some(e),
            None => w.link.next_event(deadline),
        };
        let router_lost = match event {
            Some(e @ Event::Command { .. }) => {
                take(&mut answers, w.summary, &outgoing, tick, e);
                false
            }
            Some(Event::Liveliness { role, id, present }) => {
                let vanished =
                    role == Role::Agent && !present && w.presence.agents.get(id) == Some(&true);
                match router.as_deref() {
                    Some(r) if vanished => match r.agent_vanished(id) {
                        // Still there as far as the router knows: keep waiting for it.
                        Verdict::AgentThere => false,
                        verdict => {
                            w.summary
                                .note_liveliness(w.presence, tick, role, id, present);
                            verdict == Verdict::RouterLost
                        }
                    },
                    _ => {
                        w.summary
                            .note_liveliness(w.presence, tick, role, id, present);
                        false
                    }
                }
            }
            // Timed out: the misses are real unless the router no longer answers.
            None => match router.as_deref() {
                Some(r) if !r.router_answers() => true,
                _ => break,
            },
        };
        if router_lost {
            let r = router
                .as_deref_mut()
                .expect("only a run through a router loses it");
            held.extend(r.ride_out(w.link, w.presence, w.summary, tick)?);
            resend(w.link, &outgoing, &answers, w.presence)?;
            for k in 0..n {
                waiting[k] = expected[k] && w.presence.agents[k];
            }
            deadline = Instant::now() + w.config.clock.command_timeout;
        }
    }
    Ok((answers, expected))
}

/// Run every tick in lockstep (`router`: the run goes through a router).
pub(crate) fn lockstep(w: &mut Parts, mut router: Option<RouterWatch>) -> Result<()> {
    let steps = w.config.clock.steps;
    for tick in 0..=steps {
        let last = tick == steps;
        crate::run::refresh_target(w.link, w.sim);
        let (answers, expected) = exchange(w, tick, last, router.as_mut())?;
        for (k, a) in answers.iter().enumerate() {
            if a.is_none() && expected[k] {
                w.summary.missed[k] += 1;
                if w.presence.agents[k] && worth_logging(w.summary.missed[k]) {
                    tracing::warn!(
                        agent_id = k,
                        tick,
                        "no command within {:?}: the agent does not move this tick",
                        w.config.clock.command_timeout
                    );
                }
            }
        }
        let applied = w.plan.apply(
            tick,
            answers
                .into_iter()
                .map(|a| a.map(|(u, age, _)| (u, age)))
                .collect(),
        );
        w.summary.duplicates += applied.duplicates;
        let missed: Vec<u32> = (0..applied.commands.len())
            .filter(|&k| applied.commands[k].is_none())
            .map(|k| k as u32)
            .collect();
        let velocities = w.sim.world_velocities(&applied.commands);
        let state = w.sim.state(
            tick,
            tick,
            &velocities,
            missed,
            applied.ages,
            w.link.dropped().rejected,
            last,
        );
        w.link.publish_state(&state)?;
        w.sim.step(&velocities);
        w.summary.ticks = tick + 1;
    }
    Ok(())
}
