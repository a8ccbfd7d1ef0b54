//! What every run promises of its transport: every command arrives, and the monitor sees
//! every tick. Judged over the run whenever a report is made.

use enclose_core::config::{ClockMode, Config};

use enclose_core::contracts::report::Reading;

use super::{Bound, Invariant, Invariants, Measured, RunView};

/// The liveness invariants of every run.
pub fn every_run(config: &Config) -> Invariants {
    Invariants::default()
        .over_the_run(Commands {
            faults_declared: !config.faults.is_empty(),
        })
        .over_the_run(Ticks {
            lockstep: config.clock.mode == ClockMode::Lockstep,
        })
}

/// Every agent's command arrives for every tick, outside the declared faults. Messages the
/// world rejected (bad bytes, replays, anything from outside the run) changed nothing it
/// applied: they are transport health, not a violation. A genuine command that could not
/// be used shows up here as a missed one. Measured: the commands missed.
#[derive(Debug)]
pub struct Commands {
    faults_declared: bool,
}

impl Invariant<RunView> for Commands {
    fn name(&self) -> &'static str {
        "commands"
    }
    fn prediction(&self) -> String {
        if self.faults_declared {
            "every agent's command arrives for every tick outside the declared faults (rejected messages are counted under transport)"
        } else {
            "every agent's command arrives for every tick (rejected messages are counted under transport)"
        }
        .into()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(0.0)
    }
    fn reading(&self) -> Reading {
        Reading::Count
    }
    fn measure(&self, run: &RunView) -> Measured {
        Measured::Value(run.commands_missed as f64)
    }
}

/// The monitor sees every tick up to the last. In realtime the truth is published with
/// congestion control Drop (the monitor never slows the swarm), so a lost state is
/// transport health (`ticks_missing`), not a violation: only the end must arrive.
/// Measured: the ticks lost, plus one if the last never came; completeness is only known
/// at the end, so until then only lost ticks count.
#[derive(Debug)]
pub struct Ticks {
    lockstep: bool,
}

impl Invariant<RunView> for Ticks {
    fn name(&self) -> &'static str {
        "ticks"
    }
    fn prediction(&self) -> String {
        if self.lockstep {
            "the monitor sees every tick up to the last"
        } else {
            "the monitor sees the last tick (realtime: lost ticks are reported under transport)"
        }
        .into()
    }
    fn bound(&self) -> Bound {
        Bound::AtMost(0.0)
    }
    fn reading(&self) -> Reading {
        Reading::Count
    }
    fn measure(&self, run: &RunView) -> Measured {
        let lost = if self.lockstep { run.ticks_missing } else { 0 };
        if run.finished || lost > 0 {
            Measured::Value((lost + u64::from(!run.complete)) as f64)
        } else {
            Measured::Nothing
        }
    }
}
