//! The launcher's part of fault injection: `crash`, `pause`, `monitor-crash` and
//! `router-restart` act on the
//! real OS processes (SIGKILL, SIGSTOP/SIGCONT, a fresh process started in place of a killed
//! one) at the ticks the config names, as the world publishes them.
//!
//! The launcher follows the ticks through a Zenoh subscription to the world's state, so an
//! action lands a few ticks after its planned tick (the log in `faults.json` says which).

use enclose_core::config::Config;
use enclose_core::faults::FaultKind;
use serde::Serialize;

/// A process a fault acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Process {
    /// Agent k.
    Agent(usize),
    /// The monitor.
    Monitor,
    /// The launcher's Zenoh router.
    Router,
}

/// What the launcher does to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Act {
    /// SIGKILL.
    Kill,
    /// Start a fresh process in its place.
    Restart,
    /// SIGSTOP.
    Stop,
    /// SIGCONT.
    Continue,
}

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

/// One action done, for `faults.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Done {
    /// Index in `[[faults]]`.
    pub fault: usize,
    /// On what.
    pub process: Process,
    /// What.
    pub act: Act,
    /// Planned tick.
    pub planned_tick: u64,
    /// The newest tick the launcher had seen when it acted.
    pub at_tick: u64,
    /// The child's name (`agent-3`, `agent-3.r1`, `monitor.r1`).
    pub child: String,
    /// Whether the action could be carried out (the process was there).
    pub ok: bool,
    /// When, s since the Unix epoch (to compare with the world's liveliness changes).
    pub unix_secs: f64,
}

/// Every process action of a run, in tick order.
#[derive(Debug, Clone, Default)]
pub struct Schedule {
    actions: Vec<Action>,
    next: usize,
}

impl Schedule {
    /// The launcher's actions for `config`'s faults. A resumption planned at the run's end
    /// happens at its last tick, so that no process is left stopped.
    pub fn new(config: &Config) -> Self {
        let last = config.clock.steps;
        let mut actions = Vec::new();
        for f in &config.faults {
            let mut push = |tick: u64, process: Process, act: Act| {
                actions.push(Action {
                    tick: tick.min(last),
                    fault: f.index,
                    process,
                    act,
                })
            };
            match f.kind {
                FaultKind::Crash { restart_after } => {
                    for &k in &f.agents {
                        push(f.start_tick, Process::Agent(k), Act::Kill);
                        if restart_after.is_some() {
                            push(f.end_tick, Process::Agent(k), Act::Restart);
                        }
                    }
                }
                FaultKind::Pause => {
                    for &k in &f.agents {
                        push(f.start_tick, Process::Agent(k), Act::Stop);
                        push(f.end_tick, Process::Agent(k), Act::Continue);
                    }
                }
                FaultKind::MonitorCrash { .. } => {
                    push(f.start_tick, Process::Monitor, Act::Kill);
                    push(f.end_tick, Process::Monitor, Act::Restart);
                }
                // The restart is timed on the wall clock by the launcher: while the
                // router is down a lockstep world waits, and the ticks stop.
                FaultKind::RouterRestart => push(f.start_tick, Process::Router, Act::Kill),
                _ => {}
            }
        }
        // Stable: a kill and a restart planned for one tick keep their order.
        actions.sort_by_key(|a| a.tick);
        Self { actions, next: 0 }
    }

    /// Whether there is nothing to do.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// The actions due once `tick` has been seen, each once.
    pub fn due(&mut self, tick: u64) -> Vec<Action> {
        let start = self.next;
        while self.next < self.actions.len() && self.actions[self.next].tick <= tick {
            self.next += 1;
        }
        self.actions[start..self.next].to_vec()
    }

    /// Actions not yet due.
    pub fn remaining(&self) -> &[Action] {
        &self.actions[self.next..]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_come_due_in_tick_order_once() {
        let config = Config::from_toml_str(
            r#"
name = "p"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[target]
motion = "static"
start = [0.5, 0.3]
[clock]
steps = 500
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
        )
        .unwrap();
        let mut s = Schedule::new(&config);
        assert!(s.due(99).is_empty());
        let a = s.due(120);
        assert_eq!(a.len(), 1);
        assert_eq!((a[0].process, a[0].act), (Process::Agent(0), Act::Kill));
        let b = s.due(1000);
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
        assert!(s.due(2000).is_empty() && s.remaining().is_empty());
    }
}
