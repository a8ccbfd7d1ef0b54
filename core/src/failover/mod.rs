//! Failover without communication (issue 25; ARCHITECTURE.md, "Failover"): each agent finds
//! a failed teammate from its own observations alone, leaves it out, and encloses the target
//! again with the survivors, and every agent does so on the same tick because every agent
//! computes the same numbers.
//!
//! - [`predict`]: the command the law gives each teammate, as one agent sees it (section 6:
//!   the law is frame-covariant).
//! - [`units`]: the coordinates failures are detected in, and the unit between a command's
//!   numbers and the motion it causes in them.
//! - [`robust`]: one tick's fit of the windowed residuals: whose error is whose.
//! - [`team`]: the survivors and the pattern they re-form by (`keep`, `respread`).
//! - [`clear`]: how the survivors keep clear of the robots they excluded.
//! - [`Failover`]: one agent's state from tick to tick: the windows, the persistence of each
//!   residual above the threshold, the exclusions, the reduced team's law.

pub mod clear;
pub mod predict;
pub mod robust;
pub mod settings;
pub mod team;
pub mod units;
mod watch;
mod window;

pub use settings::Settings;
pub use team::{Rule, Team, TeamError};
pub use watch::{Answer, Excluded, Failover, Setup};

use crate::config::Config;
use crate::control::Controller;
use crate::law::{Law, LawConfigError, LawSpec};
use crate::pattern::Pattern;
use crate::schedule::{Schedule, Scheduled};
use crate::sensing::ScaleSpec;
use units::{Coordinates, Unit};

/// The law a team runs, for any pattern the survivors re-form to: the run's law, or its
/// schedule of switches (known to every agent, so every agent predicts each teammate with
/// the law in force at the observation's tick).
#[derive(Debug, Clone)]
pub enum TeamLaw {
    /// The run's law.
    Spec(LawSpec),
    /// The run's law and its switches (`[[swarm.switch]]`).
    Scheduled(Schedule),
}

impl TeamLaw {
    /// The law for a team forming `pattern`.
    pub fn build(&self, pattern: &Pattern) -> Result<Box<dyn Law>, LawConfigError> {
        match self {
            TeamLaw::Spec(spec) => spec.with_pattern(pattern)?.build(),
            TeamLaw::Scheduled(schedule) => Ok(Box::new(Scheduled {
                schedule: schedule.clone(),
                pattern: pattern.clone(),
            })),
        }
    }

    /// The paper's controller in force for an observation of `tick`.
    pub fn controller_at(&self, tick: u64) -> Option<Controller> {
        match self {
            TeamLaw::Spec(spec) => spec.controller(),
            TeamLaw::Scheduled(schedule) => Some(schedule.controller_at(tick)),
        }
    }
}

impl Failover {
    /// Agent `agent_id`'s failover in the run `config`, if the run has `[swarm.failover]`.
    pub fn of(config: &Config, agent_id: usize) -> Option<Result<Self, LawConfigError>> {
        let settings = config.failover?;
        let law = match &config.schedule {
            Some(schedule) => TeamLaw::Scheduled(schedule.clone()),
            None => TeamLaw::Spec(config.law.clone()),
        };
        let scales = &config.sensing.scales;
        Some(Self::new(Setup {
            agent_id,
            settings,
            pattern: &config.pattern,
            law,
            dt_secs: config.clock.dt_secs,
            mode: config.clock.mode,
            noise_std: config.sensing.noise_std,
            coordinates: Coordinates::for_scales(scales),
            unit: match scales {
                ScaleSpec::Unit => Unit::known(1.0),
                _ => Unit::estimated(),
            },
            metres_per_measurement: match scales {
                ScaleSpec::Unit => 1.0,
                ScaleSpec::Given(v) => 1.0 / v[agent_id],
                // Not known (and then the config keeps the clearance off).
                ScaleSpec::Unknown { .. } => f64::NAN,
            },
        }))
    }
}
