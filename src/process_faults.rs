//! The processes of a run, and the launcher's part of fault injection: `crash`, `pause`,
//! `monitor-crash` and `router-restart` act on the real OS processes (SIGKILL,
//! SIGSTOP/SIGCONT, a fresh process started in place of a killed one), `link-loss` and
//! `partition` on the links of the agents' network-namespace hosts, at the ticks the config
//! names, as the world publishes them. Pure: the supervisor carries the actions out.
//!
//! The launcher follows the ticks through a Zenoh subscription to the world's state, so an
//! action lands a few ticks after its planned tick (the log in `faults.json` says which).
//! A router's restart, and a partition's healing, are timed on the wall clock instead:
//! while the router or an agent's link is down a lockstep world waits, and the ticks stop.

use std::time::{Duration, Instant};

use enclose_core::config::Config;
pub use enclose_core::contracts::faults::{Act, Done, Process};
use enclose_core::faults::FaultKind;

/// One planned action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Action {
    /// Planned tick.
    pub tick: u64,
    /// Index in `[[faults]]`.
    pub fault: usize,
    /// On what.
    pub process: Process,
    /// What.
    pub act: Act,
}

/// One planned action, and what follows it on the wall clock.
#[derive(Debug, Clone, Copy)]
struct Planned {
    action: Action,
    /// After this long, act so on the same process (the router's restart).
    then: Option<(Duration, Act)>,
}

/// Every process action of a run, in tick order.
#[derive(Debug, Clone, Default)]
pub struct Schedule {
    actions: Vec<Planned>,
    next: usize,
    /// Follow-ups armed by an action that came due: when, and what.
    armed: Vec<(Instant, Action)>,
}

impl Schedule {
    /// The launcher's actions for `config`'s faults. A resumption planned at the run's end
    /// happens at its last tick, so that no process is left stopped.
    pub fn new(config: &Config) -> Self {
        let last = config.clock.steps;
        let mut actions = Vec::new();
        for f in &config.faults {
            let mut push = |tick: u64, process: Process, act: Act, then| {
                let tick = tick.min(last);
                let action = Action {
                    tick,
                    fault: f.index,
                    process,
                    act,
                };
                actions.push(Planned { action, then });
            };
            match f.kind {
                FaultKind::Crash { restart_after } => {
                    for &k in &f.agents {
                        push(f.start_tick, Process::Agent(k), Act::Kill, None);
                        if restart_after.is_some() {
                            push(f.end_tick, Process::Agent(k), Act::Restart, None);
                        }
                    }
                }
                FaultKind::Pause => {
                    for &k in &f.agents {
                        push(f.start_tick, Process::Agent(k), Act::Stop, None);
                        push(f.end_tick, Process::Agent(k), Act::Continue, None);
                    }
                }
                FaultKind::MonitorCrash { .. } => {
                    push(f.start_tick, Process::Monitor, Act::Kill, None);
                    push(f.end_tick, Process::Monitor, Act::Restart, None);
                }
                // The restart is timed on the wall clock: while the router is down a
                // lockstep world waits, and the ticks stop.
                FaultKind::RouterRestart => {
                    let down = (f.end_tick - f.start_tick) as f64 * config.clock.dt_secs;
                    let then = (Duration::from_secs_f64(down), Act::Restart);
                    push(f.start_tick, Process::Router, Act::Kill, Some(then));
                }
                FaultKind::LinkLoss { percent } => {
                    for &k in &f.agents {
                        push(
                            f.start_tick,
                            Process::Agent(k),
                            Act::LossOn { percent },
                            None,
                        );
                        push(f.end_tick, Process::Agent(k), Act::LossOff, None);
                    }
                }
                // Healed on the wall clock, like the router's restart.
                FaultKind::Partition => {
                    let down = (f.end_tick - f.start_tick) as f64 * config.clock.dt_secs;
                    for &k in &f.agents {
                        let then = (Duration::from_secs_f64(down), Act::LinkUp);
                        push(f.start_tick, Process::Agent(k), Act::LinkDown, Some(then));
                    }
                }
                _ => {}
            }
        }
        // Stable: a kill and a restart planned for one tick keep their order.
        actions.sort_by_key(|p| p.action.tick);
        Self {
            actions,
            next: 0,
            armed: Vec::new(),
        }
    }

    /// Whether there is nothing to do.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Whether any action is on an agent's process (a crash or a pause of an agent) or its
    /// host's link, which needs one process per agent.
    pub fn acts_on_agents(&self) -> bool {
        self.actions
            .iter()
            .any(|p| matches!(p.action.process, Process::Agent(_)))
    }

    /// The actions due at `now` once `tick` has been seen, each once: first the follow-ups
    /// whose time has come (planned for `tick`), then the actions planned up to `tick`. An
    /// action with a follow-up arms it from `now`.
    pub fn due(&mut self, tick: u64, now: Instant) -> Vec<Action> {
        let mut due = Vec::new();
        self.armed.retain(|&(at, action)| {
            let ready = at <= now;
            if ready {
                due.push(Action { tick, ..action });
            }
            !ready
        });
        while self.next < self.actions.len() && self.actions[self.next].action.tick <= tick {
            let Planned { action, then } = self.actions[self.next];
            if let Some((after, act)) = then {
                self.armed.push((now + after, Action { act, ..action }));
            }
            due.push(action);
            self.next += 1;
        }
        due
    }

    /// When the next armed follow-up is due.
    pub fn next_wake(&self) -> Option<Instant> {
        self.armed.iter().map(|&(at, _)| at).min()
    }

    /// Actions planned at a tick not yet seen.
    pub fn remaining(&self) -> impl Iterator<Item = &Action> {
        self.actions[self.next..].iter().map(|p| &p.action)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three agents, 500 steps of 0.01 s, and the given `[[faults]]`.
    fn with_faults(faults: &str) -> Config {
        let base = enclose_core::config::fixture::three_agents("p", 500);
        Config::from_toml_str(&format!("{base}{faults}")).unwrap()
    }

    #[test]
    fn actions_come_due_in_tick_order_once() {
        let config = with_faults(
            r#"
[[faults]]
kind = "pause"
start = 2.0
agents = [1]
[[faults]]
kind = "crash"
start = 1.0
restart_after = 0.5
agents = [0]
[[faults]]
kind = "monitor-crash"
start = 3.0
restart_after = 0.2
"#,
        );
        let mut s = Schedule::new(&config);
        let now = Instant::now();
        assert!(s.due(99, now).is_empty());
        let a = s.due(120, now);
        assert_eq!(a.len(), 1);
        assert_eq!((a[0].process, a[0].act), (Process::Agent(0), Act::Kill));
        let b = s.due(1000, now);
        let acts: Vec<(Process, Act, u64)> = b.iter().map(|a| (a.process, a.act, a.tick)).collect();
        assert_eq!(
            acts,
            vec![
                (Process::Agent(0), Act::Restart, 150),
                (Process::Agent(1), Act::Stop, 200),
                (Process::Monitor, Act::Kill, 300),
                (Process::Monitor, Act::Restart, 320),
                // Planned for the run's end: done at the last tick.
                (Process::Agent(1), Act::Continue, 500),
            ]
        );
        assert!(s.due(2000, now).is_empty() && s.remaining().next().is_none());
        assert_eq!(s.next_wake(), None);
    }

    /// The router's restart follows its kill after the fault's duration of wall time,
    /// whatever the ticks do meanwhile, and is planned for the newest tick seen then.
    #[test]
    fn the_router_comes_back_on_the_wall_clock() {
        let config = with_faults(
            r#"
[[faults]]
kind = "router-restart"
start = 1.0
duration = 0.5
"#,
        );
        let mut s = Schedule::new(&config);
        let t0 = Instant::now();
        assert_eq!(s.next_wake(), None);
        let kill = s.due(101, t0);
        assert_eq!(kill.len(), 1);
        assert_eq!(
            (kill[0].process, kill[0].act, kill[0].tick),
            (Process::Router, Act::Kill, 100)
        );
        let back = t0 + Duration::from_millis(500);
        assert_eq!(s.next_wake(), Some(back));
        assert!(s.due(101, back - Duration::from_millis(1)).is_empty());
        let restart = s.due(102, back);
        assert_eq!(restart.len(), 1);
        assert_eq!(
            (restart[0].process, restart[0].act, restart[0].tick),
            (Process::Router, Act::Restart, 102)
        );
        assert_eq!(s.next_wake(), None);
        assert!(s.due(500, back).is_empty() && s.remaining().next().is_none());
    }

    /// A loss is on and off at its window's ticks; a partition heals after its duration of
    /// wall time, for each agent hit.
    #[test]
    fn link_faults_act_on_each_agents_host() {
        let config = with_faults(
            r#"
[[faults]]
kind = "link-loss"
start = 1.0
duration = 1.0
percent = 10
agents = [0]
[[faults]]
kind = "partition"
start = 3.0
duration = 0.5
agents = [1, 2]
[network]
hosts = "netns"
"#,
        );
        let mut s = Schedule::new(&config);
        assert!(s.acts_on_agents());
        let t0 = Instant::now();
        let acts = |v: Vec<Action>| -> Vec<(Process, Act)> {
            v.iter().map(|a| (a.process, a.act)).collect()
        };
        assert_eq!(
            acts(s.due(150, t0)),
            vec![(Process::Agent(0), Act::LossOn { percent: 10 })]
        );
        assert_eq!(
            acts(s.due(300, t0)),
            vec![
                (Process::Agent(0), Act::LossOff),
                (Process::Agent(1), Act::LinkDown),
                (Process::Agent(2), Act::LinkDown),
            ]
        );
        let healed = t0 + Duration::from_millis(500);
        assert_eq!(s.next_wake(), Some(healed));
        assert!(s.due(300, healed - Duration::from_millis(1)).is_empty());
        assert_eq!(
            acts(s.due(301, healed)),
            vec![
                (Process::Agent(1), Act::LinkUp),
                (Process::Agent(2), Act::LinkUp)
            ]
        );
    }
}
