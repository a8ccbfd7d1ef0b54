//! The lockstep loop driven in-process through a fake link: what the world published, which
//! commands it applied, what it counted, with agents that answer, never answer, vanish or
//! flap, and a router that is lost and comes back (or not).

use std::time::Duration;

use crate::fake::{config, relayed, velocity_for, Agent, Fake, Router};
use enclose_core::config::Config;
use enclose_core::contracts::world::WorldSummary;
use enclose_world::{RouterGone, StartupError, World, WorldError, ASK_AGAIN_AFTER};

/// Start-up, every tick, the monitor's leaving: the fake and the world's account.
fn run(config: &Config, fake: Fake) -> (Fake, WorldSummary, Result<(), WorldError>) {
    let mut world = World::new(config, "fake", true, fake);
    world.await_everyone().expect("everyone is there");
    let result = world.run();
    world.await_monitor_leaving(Duration::from_secs(60));
    assert!(world.presence().monitors.is_empty(), "the monitor left");
    let (fake, summary) = world.into_parts();
    (fake, summary, result)
}

/// The observations agent k was sent, by tick.
fn sent_to(fake: &Fake, k: usize) -> Vec<u64> {
    fake.observations
        .iter()
        .filter(|(a, _)| *a == k)
        .map(|(_, o)| o.header.tick)
        .collect()
}

#[test]
fn every_answer_is_applied_on_its_own_tick_and_the_last_tick_says_so() {
    let config = config(20, "", "");
    let (fake, summary, result) = run(&config, Fake::new(&[Agent::Answers; 3]));
    result.unwrap();
    assert_eq!(summary.ticks, 21);
    assert_eq!(summary.missed, [0, 0, 0]);
    assert_eq!((summary.stale, summary.duplicates), (0, 0));
    assert_eq!(fake.states.len(), 21);
    for (t, state) in fake.states.iter().enumerate() {
        let t = t as u64;
        assert_eq!(state.header.tick, t);
        assert_eq!(state.last, t == 20, "tick {t}");
        assert!(state.missed.is_empty() && state.command_age == [0, 0, 0]);
        for k in 0..3 {
            // Aligned frames: the world-frame velocity is the command itself.
            assert_eq!(state.velocities[k], velocity_for(t, k), "tick {t}");
        }
        // Each state relays the telemetry of the tick's commands, the last tick's included.
        assert_eq!(relayed(state), [(0, t), (1, t), (2, t)], "tick {t}");
    }
    // q(t_k+1) = q(t_k) + dt u_k.
    for w in fake.states.windows(2) {
        for k in 0..3 {
            for c in 0..2 {
                let stepped = w[0].agents[k][c] + config.clock.dt_secs * w[0].velocities[k][c];
                assert_eq!(w[1].agents[k][c], stepped);
            }
        }
    }
    for k in 0..3 {
        assert_eq!(sent_to(&fake, k), (0..=20).collect::<Vec<_>>());
    }
    let last: Vec<bool> = fake.observations.iter().map(|(_, o)| o.last).collect();
    assert_eq!(
        last.iter().filter(|l| **l).count(),
        3,
        "only tick 20's are last"
    );
    assert!(fake
        .observations
        .iter()
        .all(|(_, o)| o.last == (o.header.tick == 20)));
    assert_eq!(fake.manifest_tick.get(), 20);
    assert_eq!(fake.elapsed(), Duration::ZERO, "nobody was waited for");
}

#[test]
fn a_silent_agent_is_waited_for_a_command_timeout_and_missed_every_tick() {
    let config = config(10, "", "");
    let agents = [Agent::Answers, Agent::Silent, Agent::Answers];
    let (fake, summary, result) = run(&config, Fake::new(&agents));
    result.unwrap();
    assert_eq!(summary.missed, [0, 11, 0]);
    for (t, state) in fake.states.iter().enumerate() {
        assert_eq!(state.missed, [1]);
        assert_eq!(state.velocities[1], [0.0, 0.0]);
        assert_eq!(state.velocities[2], velocity_for(t as u64, 2));
    }
    assert_eq!(fake.elapsed(), 11 * config.clock.command_timeout);
    // Asked again after 25 ms and 25 + 50 ms; the next ask would come after the 100 ms
    // command timeout.
    assert_eq!(ASK_AGAIN_AFTER, Duration::from_millis(25));
    assert_eq!(summary.asked_again, 2 * 11);
    let to_1: Vec<(u64, u64)> = fake
        .observations
        .iter()
        .filter(|(a, _)| *a == 1)
        .map(|(_, o)| (o.header.tick, o.header.seq))
        .collect();
    let asked: Vec<(u64, u64)> = (0..=10)
        .flat_map(|t| [(t, t), (t, t + 1), (t, t + 2)])
        .collect();
    assert_eq!(to_1, asked);
}

#[test]
fn a_command_lost_on_the_way_is_asked_for_again_and_applied_on_its_own_tick() {
    let config = config(10, "", "");
    let agents = [Agent::Answers, Agent::LosesFirstAt(4), Agent::Answers];
    let (fake, summary, result) = run(&config, Fake::new(&agents));
    result.unwrap();
    assert_eq!(summary.missed, [0, 0, 0]);
    assert_eq!(summary.asked_again, 1);
    assert_eq!(
        fake.elapsed(),
        ASK_AGAIN_AFTER,
        "one ask's wait, no timeout"
    );
    // Only agent 1, only tick 4, with the seq one higher.
    let asks: Vec<(usize, u64, u64)> = fake
        .observations
        .iter()
        .filter(|(_, o)| o.header.seq != o.header.tick)
        .map(|(a, o)| (*a, o.header.tick, o.header.seq))
        .collect();
    assert_eq!(asks, [(1, 4, 5)]);
    assert_eq!(fake.states[4].velocities[1], velocity_for(4, 1));
    assert!(fake.states.iter().all(|s| s.missed.is_empty()));
}

#[test]
fn a_vanished_agent_is_not_waited_for_and_counts_as_missed_until_the_end() {
    let config = config(10, "", "");
    let agents = [Agent::Answers, Agent::VanishesAt(5), Agent::Answers];
    let (fake, summary, result) = run(&config, Fake::new(&agents));
    result.unwrap();
    assert_eq!(summary.missed, [0, 6, 0]);
    assert_eq!(summary.liveliness.len(), 1);
    let gone = &summary.liveliness[0];
    assert_eq!((gone.tick, gone.agent, gone.present), (5, 1, false));
    assert_eq!(fake.states[4].missed, Vec::<u32>::new());
    assert_eq!(fake.states[5].missed, [1]);
    assert_eq!(
        fake.elapsed(),
        Duration::ZERO,
        "no command timeout was waited"
    );
}

#[test]
fn through_a_router_a_vanished_token_counts_only_once_the_router_confirms_it() {
    let config = config(10, "", "");
    let agents = [Agent::Answers, Agent::VanishesAt(5), Agent::FlapsAt(3)];
    let (fake, summary, result) = run(&config, Fake::through(&agents, Router::steady()));
    result.unwrap();
    // Agent 1 is gone (the router no longer holds its token); agent 2's token flapped but
    // the router still held it, so it was waited for, answered, and never counted gone.
    assert_eq!(summary.missed, [0, 6, 0]);
    let changes: Vec<(u64, usize, bool)> = summary
        .liveliness
        .iter()
        .map(|c| (c.tick, c.agent, c.present))
        .collect();
    assert_eq!(changes, [(5, 1, false)]);
    assert_eq!(fake.states[3].velocities[2], velocity_for(3, 2));
    assert!(summary.router_outages.is_empty());
    assert_eq!(fake.elapsed(), Duration::ZERO);
}

#[test]
fn a_lost_router_is_ridden_out_and_the_tick_sent_again_to_who_had_not_answered() {
    let config = config(12, "", "");
    let router = Router::losing(7, 1, Some(Duration::from_millis(500)));
    let (fake, summary, result) = run(&config, Fake::through(&[Agent::Answers; 3], router));
    result.unwrap();
    assert_eq!(summary.missed, [0, 0, 0], "no command missed");
    assert_eq!(summary.router_outages, [(7, 0.5)]);
    // Agents 1 and 2 lost tick 7's observation with the router and got it again; agent 0
    // had answered and was not asked twice.
    // (Asking again while the router was down lost those observations too.)
    assert!(fake.lost.contains(&(1, 7)) && fake.lost.contains(&(2, 7)));
    assert!(
        fake.lost.iter().all(|l| [(1, 7), (2, 7)].contains(l)),
        "{:?}",
        fake.lost
    );
    for k in 0..3 {
        assert_eq!(sent_to(&fake, k), (0..=12).collect::<Vec<_>>(), "agent {k}");
    }
    assert!(fake.states.iter().all(|s| s.missed.is_empty()));
    for k in 0..3 {
        assert_eq!(fake.states[7].velocities[k], velocity_for(7, k));
    }
    // Every agent was seen to go and come back, at tick 7.
    assert_eq!(summary.liveliness.len(), 6);
    assert!(summary.liveliness.iter().all(|c| c.tick == 7));
    assert_eq!(summary.ticks, 13);
}

#[test]
fn a_router_that_does_not_come_back_ends_the_run() {
    let config = config(12, "", "");
    let router = Router::losing(4, 0, None);
    let (fake, summary, result) = run(&config, Fake::through(&[Agent::Answers; 3], router));
    match result {
        Err(WorldError::RouterGone(RouterGone { tick, waited })) => {
            assert_eq!((tick, waited), (4, config.clock.startup_timeout))
        }
        other => panic!("expected the router gone, got {other:?}"),
    }
    assert_eq!(fake.states.len(), 4, "ticks 0 to 3 ran");
    assert_eq!(summary.ticks, 4);
}

#[test]
fn command_faults_act_where_the_commands_are_applied() {
    let faults = "[[faults]]\nkind = \"freeze\"\nstart = 0.05\nduration = 0.05\nagents = [0]\n\
                  [[faults]]\nkind = \"delay\"\nstart = 0.05\nduration = 0.05\nagents = [1]\non = \"cmd\"\ndelay = 2\n";
    let config = config(12, "", faults);
    let (fake, summary, result) = run(&config, Fake::new(&[Agent::Answers; 3]));
    result.unwrap();
    // A frozen agent answered: it is not missed, but nothing is applied for ticks 5 to 9.
    assert_eq!(summary.missed, [0, 0, 0]);
    for (t, s) in fake.states.iter().enumerate() {
        let t = t as u64;
        // What is relayed is what came in, before the faults on commands.
        assert_eq!(relayed(s), [(0, t), (1, t), (2, t)], "tick {t}");
        let window = (5..10).contains(&t);
        assert_eq!(s.missed.contains(&0), window, "tick {t}");
        if window {
            // Agent 1 gets the command of two ticks before, two ticks older.
            assert_eq!(s.velocities[1], velocity_for(t - 2, 1), "tick {t}");
            assert_eq!(s.command_age[1], 2);
        } else {
            assert_eq!(s.velocities[1], velocity_for(t, 1), "tick {t}");
        }
    }
    let acted: Vec<u64> = summary.faults.iter().map(|f| f.acted).collect();
    assert_eq!(acted, [5, 5]);
}

#[test]
fn world_side_faults_repeat_from_the_seed() {
    let faults = "[[faults]]\nkind = \"drop\"\nstart = 0.03\nduration = 0.05\nprobability = 0.3\n\
         [[faults]]\nkind = \"delay\"\nstart = 0.05\nduration = 0.05\nagents = [1]\ndelay = 1\njitter = 3\n\
         [[faults]]\nkind = \"reorder\"\nstart = 0.1\nduration = 0.05\nprobability = 0.3\n\
         [[faults]]\nkind = \"duplicate\"\nstart = 0.12\nduration = 0.05\nprobability = 0.5\n\
         [[faults]]\nkind = \"outlier\"\nstart = 0.15\nduration = 0.05\nprobability = 0.3\nmagnitude = 0.5\n\
         [[faults]]\nkind = \"noise-burst\"\nstart = 0.2\nduration = 0.03\nnoise_std = 0.02\n\
         [[faults]]\nkind = \"drop\"\nstart = 0.22\nduration = 0.05\non = \"cmd\"\nprobability = 0.5\n";
    let faulty = config(30, "", faults);
    let once = || run(&faulty, Fake::new(&[Agent::Answers; 3]));
    let (a, sa, ra) = once();
    let (b, sb, rb) = once();
    ra.unwrap();
    rb.unwrap();
    assert_eq!(a.states, b.states);
    assert_eq!(a.observations, b.observations);
    assert_eq!((sa.faults, sa.missed), (sb.faults, sb.missed));
    let (clean, ..) = run(&config(30, "", ""), Fake::new(&[Agent::Answers; 3]));
    assert_ne!(clean.states, a.states, "the faults did something");
    assert_eq!(clean.states[..3], a.states[..3], "not before the first one");
}

#[test]
fn the_world_names_the_agents_that_never_came() {
    let config = config(5, "", "");
    let agents = [Agent::Answers, Agent::Absent, Agent::Answers];
    let mut world = World::new(&config, "fake", true, Fake::new(&agents));
    match world.await_everyone() {
        Err(e @ StartupError::TimedOut { .. }) => {
            let text = e.to_string();
            assert!(text.contains("agents [1]"), "{text}");
            assert!(text.contains("--swarm fake"), "{text}");
        }
        other => panic!("expected a start-up timeout, got {other:?}"),
    }
    assert_eq!(world.link().elapsed(), config.clock.startup_timeout);

    let mut fake = Fake::new(&[Agent::Answers; 3]);
    fake.unmatched = vec![2];
    let mut world = World::new(&config, "fake", true, fake);
    assert!(matches!(world.await_everyone(), Err(StartupError::Unmatched(u)) if u == [2]));
}
