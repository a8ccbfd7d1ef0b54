//! The realtime loop driven in-process through a fake link on a virtual clock: which
//! command each tick applied and how old it was, an agent stopped after the agent timeout,
//! and the command faults of the realtime clock (a wall-clock delay, a freeze) asked of the
//! same fault plan as in lockstep.

use std::time::Duration;

use crate::fake::{config, config_with_target, relayed, velocity_for, Agent, Fake};
use enclose_core::config::Config;
use enclose_core::contracts::world::WorldSummary;
use enclose_world::World;

const REALTIME: &str = "mode = \"realtime\"";

fn run(config: &Config, fake: Fake) -> (Fake, WorldSummary) {
    let mut world = World::new(config, "fake", true, fake);
    world.await_everyone().expect("everyone is there");
    world.run().expect("the run");
    world.await_monitor_leaving(Duration::from_secs(60));
    world.into_parts()
}

#[test]
fn each_tick_applies_the_newest_command_which_answers_the_tick_before() {
    let config = config(20, REALTIME, "");
    let (fake, summary) = run(&config, Fake::new(&[Agent::Answers; 3]));
    assert_eq!(summary.ticks, 21);
    assert_eq!(summary.missed, [0, 0, 0]);
    assert_eq!(
        (summary.overruns, summary.stale, summary.duplicates),
        (0, 0, 0)
    );
    for (t, state) in fake.states.iter().enumerate() {
        let t = t as u64;
        // Tick 0 is primed with its own answers; after that the newest command answers the
        // observation of the tick before.
        let answered = t.saturating_sub(1);
        for k in 0..3 {
            assert_eq!(state.velocities[k], velocity_for(answered, k), "tick {t}");
        }
        assert_eq!(state.command_age, [t - answered; 3]);
        assert!(state.missed.is_empty());
        assert_eq!(state.last, t == 20);
        // The telemetry of the commands taken since the last state: tick 0's, primed, then
        // each tick's drain (the answers to the tick before; none came during tick 0).
        let drained: Vec<(usize, u64)> = match t {
            0 => vec![(0, 0), (1, 0), (2, 0)],
            1 => vec![],
            _ => (0..3).map(|k| (k, t - 1)).collect(),
        };
        assert_eq!(relayed(state), drained, "tick {t}");
    }
    // Every tick's observations went out once, tick 0's before the clock started.
    for k in 0..3 {
        let ticks: Vec<u64> = fake
            .observations
            .iter()
            .filter(|(a, _)| *a == k)
            .map(|(_, o)| o.header.tick)
            .collect();
        assert_eq!(ticks, (0..=20).collect::<Vec<_>>());
    }
    // 20 periods of 10 ms on the (virtual) wall clock.
    assert_eq!(fake.elapsed(), 20 * Duration::from_millis(10));
    assert_eq!(summary.wall_secs, 0.2);
}

#[test]
fn an_agent_silent_past_the_agent_timeout_is_stopped() {
    let config = config(30, REALTIME, "");
    let agents = [Agent::Answers, Agent::PausesAt(8), Agent::Answers];
    let (fake, summary) = run(&config, Fake::new(&agents));
    // Agent 1's last command answers tick 7 and arrived at 70 ms: it is applied, older
    // every tick, while at most 50 ms old (up to tick 12), then the agent stops.
    for (t, state) in fake.states.iter().enumerate() {
        let t = t as u64;
        if (8..=12).contains(&t) {
            assert_eq!(state.velocities[1], velocity_for(7, 1), "tick {t}");
            assert_eq!(state.command_age[1], t - 7);
        }
        assert_eq!(state.missed.contains(&1), t > 12, "tick {t}");
    }
    assert_eq!(summary.missed, [0, 18, 0]);
}

#[test]
fn an_agent_that_never_answers_never_moves() {
    // (A command timeout shorter than the agent timeout: priming waits one for it, and
    // the others' tick-0 commands must still be fresh when the clock starts.)
    let clock = format!("{REALTIME}\ncommand_timeout_ms = 20");
    let config = config(10, &clock, "");
    let agents = [Agent::Answers, Agent::Silent, Agent::Answers];
    let (fake, summary) = run(&config, Fake::new(&agents));
    assert!(fake.states.iter().all(|s| s.missed == [1]));
    assert!(fake.states.iter().all(|s| s.velocities[1] == [0.0, 0.0]));
    assert_eq!(summary.missed, [0, 11, 0]);
    assert_eq!(
        fake.elapsed(),
        Duration::from_millis(20 + 100),
        "priming, then 10 ticks"
    );
}

#[test]
fn priming_that_waits_past_the_agent_timeout_leaves_the_others_tick_0_answers_fresh() {
    // Priming waits 500 ms for the silent agent, ten agent timeouts: the others' tick-0
    // answers are as old as the clock's start, not as their arrival.
    let clock = format!("{REALTIME}\ncommand_timeout_ms = 500");
    let config = config(10, &clock, "");
    let agents = [Agent::Answers, Agent::Silent, Agent::Answers];
    let (fake, summary) = run(&config, Fake::new(&agents));
    assert!(
        fake.states.iter().all(|s| s.missed == [1]),
        "{:?}",
        fake.states.iter().map(|s| &s.missed).collect::<Vec<_>>()
    );
    assert_eq!(fake.states[0].velocities[0], velocity_for(0, 0));
    assert_eq!(summary.missed, [0, 11, 0]);
    assert_eq!(fake.elapsed(), Duration::from_millis(500 + 100));
}

#[test]
fn realtime_command_faults_go_through_the_fault_plan_in_wall_time() {
    let faults = "[[faults]]\nkind = \"delay\"\nstart = 0.1\nduration = 0.1\nagents = [1]\non = \"cmd\"\ndelay = 25\n\
                  [[faults]]\nkind = \"freeze\"\nstart = 0.1\nduration = 0.1\nagents = [2]\n";
    let config = config(30, REALTIME, faults);
    let (fake, summary) = run(&config, Fake::new(&[Agent::Answers; 3]));
    for (t, state) in fake.states.iter().enumerate() {
        let t = t as u64;
        // Agent 1: the commands that arrive in ticks 10 to 19 are held 25 ms, so from tick
        // 12 each is usable two ticks after it arrived, three ticks old.
        if (12..20).contains(&t) {
            assert_eq!(state.velocities[1], velocity_for(t - 3, 1), "tick {t}");
            assert_eq!(state.command_age[1], 3);
        }
        // Agent 2 answered but is frozen: not missed, not moved.
        let frozen = (10..20).contains(&t);
        assert_eq!(state.missed.contains(&2), frozen, "tick {t}");
        if frozen {
            assert_eq!(state.velocities[2], [0.0, 0.0]);
        }
    }
    assert_eq!(fake.states[20].command_age[1], 1, "the fault is over");
    // The last two held commands came after newer ones.
    assert_eq!(summary.stale, 2);
    assert_eq!(summary.missed, [0, 0, 0]);
    let acted: Vec<u64> = summary.faults.iter().map(|f| f.acted).collect();
    assert_eq!(acted, [10, 10]);
}

/// An external target that moves while tick 0 is primed: tick 0's state shows the target its
/// observations showed (the monitor predicts the first step from that state), and so does
/// every later tick's.
#[test]
fn an_external_target_is_the_same_in_each_ticks_observations_and_state() {
    let target = "motion = \"external\"\nstart = [0.5, 0.3]";
    let config = config_with_target(10, REALTIME, "", target);
    let fake = Fake::new(&[Agent::Answers; 3]).with_moving_external_target();
    let (fake, _) = run(&config, fake);
    let mut targets = Vec::new();
    for state in &fake.states {
        let tick = state.header.tick;
        for (k, obs) in fake
            .observations
            .iter()
            .filter(|(_, o)| o.header.tick == tick)
        {
            // Aligned frames, unit scales, no noise: the agent senses target - itself.
            let agent = state.agents[*k];
            let sensed = [state.target[0] - agent[0], state.target[1] - agent[1]];
            assert_eq!(obs.target, sensed, "tick {tick}, agent {k}");
        }
        targets.push(state.target[0]);
    }
    assert!(
        targets.windows(2).all(|w| w[1] > w[0]),
        "the target moved every tick: {targets:?}"
    );
}
