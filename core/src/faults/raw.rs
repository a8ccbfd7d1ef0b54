//! `[[faults]]` as written, and the run's shape it is validated against.

use serde::Deserialize;

use super::{Channel, Garbage};
use crate::clock::ClockMode;

/// `[[faults]]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFault {
    pub(super) kind: String,
    pub(super) start: f64,
    pub(super) duration: Option<f64>,
    pub(super) end: Option<f64>,
    pub(super) agents: Option<Vec<usize>>,
    pub(super) on: Option<Channel>,
    pub(super) probability: Option<f64>,
    pub(super) delay: Option<f64>,
    pub(super) jitter: Option<f64>,
    pub(super) noise_std: Option<f64>,
    pub(super) magnitude: Option<f64>,
    pub(super) offset: Option<[f64; 2]>,
    pub(super) restart_after: Option<f64>,
    pub(super) count: Option<u32>,
    pub(super) varieties: Option<Vec<Garbage>>,
    pub(super) law: Option<String>,
    pub(super) dalpha: Option<f64>,
    pub(super) velocity: Option<[f64; 2]>,
    pub(super) percent: Option<f64>,
}

/// The run's shape, as far as fault validation needs it.
pub(crate) struct RunShape {
    pub n_agents: usize,
    pub dt_secs: f64,
    pub steps: u64,
    pub mode: ClockMode,
}

impl RunShape {
    /// The tick of `secs` of run time.
    pub(super) fn tick_of(&self, secs: f64) -> u64 {
        (secs / self.dt_secs).round() as u64
    }

    /// The first tick after the run.
    pub(super) fn end(&self) -> u64 {
        self.steps + 1
    }
}

impl RawFault {
    /// The option keys given (besides `kind`, `start`, `duration`, `end`, `agents`).
    pub(super) fn given(&self) -> Vec<&'static str> {
        let opts: [(&'static str, bool); 14] = [
            ("on", self.on.is_some()),
            ("probability", self.probability.is_some()),
            ("delay", self.delay.is_some()),
            ("jitter", self.jitter.is_some()),
            ("noise_std", self.noise_std.is_some()),
            ("magnitude", self.magnitude.is_some()),
            ("offset", self.offset.is_some()),
            ("restart_after", self.restart_after.is_some()),
            ("count", self.count.is_some()),
            ("varieties", self.varieties.is_some()),
            ("law", self.law.is_some()),
            ("dalpha", self.dalpha.is_some()),
            ("velocity", self.velocity.is_some()),
            ("percent", self.percent.is_some()),
        ];
        opts.into_iter()
            .filter(|(_, p)| *p)
            .map(|(k, _)| k)
            .collect()
    }
}
