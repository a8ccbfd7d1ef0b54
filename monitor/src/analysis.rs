//! The monitor's analysis of a whole run, with no I/O: the pipeline of the whole team
//! ([`Pipeline`]: each tick's facts, then the observers in order), and with
//! `[swarm.failover]` the run's failover ([`Failover`]), which starts a pipeline of the
//! survivors after each agreed exclusion. From the first agreed exclusion on, the whole
//! team's pipeline leaves the formation's fate to the survivors' ([`Pipeline::supersede`]).
//!
//! An [`Analyzer`] dereferences to its whole team's [`Pipeline`]: every reading of the
//! run's checks, health, series and summary is the whole team's, and only the three events
//! (a tick of truth, a telemetry, the end of the run) also go to the failover. The arrows
//! run one way: this module uses the failover, which uses pipelines, which use observers.

use std::ops::{Deref, DerefMut};

use enclose_core::config::Config;
use enclose_core::contracts::report::Takeover;
use enclose_core::wire::{State, Telemetry};

use crate::failover::Failover;
use crate::pipeline::Pipeline;
use crate::takeover::Recovery;
use crate::tick::TickRecord;

/// The monitor's running analysis of one run.
#[derive(Debug)]
pub struct Analyzer {
    team: Pipeline,
    /// Runs with `[swarm.failover]`: the exclusions and the survivors' own checks.
    failover: Option<Box<Failover>>,
    /// A monitor that took over from one that died: what it recovered.
    recovery: Option<Recovery>,
}

impl Analyzer {
    /// A fresh analysis for a validated config.
    pub fn new(config: Config) -> Self {
        Self {
            failover: Failover::of(&config).map(Box::new),
            team: Pipeline::new(config),
            recovery: None,
        }
    }

    /// This analysis takes over from a monitor that died, with what it `recovered`.
    pub fn took_over(&mut self, recovered: Recovery) {
        self.recovery = Some(recovered);
    }

    /// A successor's account of the ticks before it joined (none for a first monitor).
    pub fn takeover(&self) -> Option<Takeover> {
        let first_seen = self.team.first().map(|r| r.tick);
        self.recovery.map(|r| r.takeover(first_seen))
    }

    /// One agent's telemetry (already validated): counted now, checked against the truth of
    /// its tick once that tick has been seen; with failover, its exclusions gathered (an
    /// agreement hands the team's motion over to the survivors).
    pub fn telemetry(&mut self, t: &Telemetry) {
        if let Some(f) = &mut self.failover {
            f.telemetry(t);
            if let Some(tick) = f.first_agreed() {
                self.team.supersede(tick);
            }
        }
        self.team.telemetry(t);
    }

    /// Analyse one tick of truth (already validated against the run's limits).
    pub fn push(&mut self, state: &State) -> TickRecord {
        let record = self.team.push(state);
        if let Some(f) = &mut self.failover {
            f.state(state);
        }
        record
    }

    /// The run is over (the world left): checks decided at the end are decided now.
    pub fn mark_ended(&mut self) {
        self.team.mark_ended();
        if let Some(f) = &mut self.failover {
            f.mark_ended();
        }
    }

    /// The run's failover as followed so far (runs with `[swarm.failover]`).
    pub fn failover(&self) -> Option<&Failover> {
        self.failover.as_deref()
    }
}

impl Deref for Analyzer {
    type Target = Pipeline;

    fn deref(&self) -> &Pipeline {
        &self.team
    }
}

impl DerefMut for Analyzer {
    fn deref_mut(&mut self) -> &mut Pipeline {
        &mut self.team
    }
}

#[cfg(test)]
#[path = "analysis_tests.rs"]
mod tests;
