//! What every fault kind's options are read with ([`Options`]) and what reading them gives
//! ([`Built`]), shared by the kinds' table ([`super::kinds`]) and the kinds built elsewhere.

use super::raw::{RawFault, RunShape};
use super::{invalid, Channel, FaultError, FaultKind};

/// What a kind's options are validated with.
pub(super) struct Options<'a> {
    pub raw: &'a RawFault,
    pub i: usize,
    pub run: &'a RunShape,
    pub start_tick: u64,
    /// From `duration` or `end` (the run's end when neither is given).
    pub end_tick: u64,
}

/// A kind's options, validated, and its window's end.
pub(super) struct Built {
    pub kind: FaultKind,
    pub end_tick: u64,
}

impl Options<'_> {
    pub(super) fn with(&self, kind: FaultKind) -> Result<Built, FaultError> {
        Ok(Built {
            kind,
            end_tick: self.end_tick,
        })
    }

    pub(super) fn probability(&self) -> Result<f64, FaultError> {
        let p = self.raw.probability.unwrap_or(1.0);
        if !(0.0..=1.0).contains(&p) {
            return Err(invalid(
                self.i,
                "probability",
                format!("must be in [0, 1], got {p}"),
            ));
        }
        Ok(p)
    }

    pub(super) fn on(&self) -> Channel {
        self.raw.on.unwrap_or(Channel::Both)
    }

    pub(super) fn positive(&self, key: &str, v: Option<f64>) -> Result<f64, FaultError> {
        match v {
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => Err(invalid(self.i, key, format!("must be > 0, got {v}"))),
            None => Err(invalid(
                self.i,
                key,
                format!("is required by kind `{}`", self.raw.kind),
            )),
        }
    }

    /// A crash's restart: no window, an optional `restart_after` that ends it.
    pub(super) fn restart(&self) -> Result<(Option<f64>, u64), FaultError> {
        let raw = self.raw;
        if raw.duration.is_some() || raw.end.is_some() {
            return Err(invalid(
                self.i,
                if raw.duration.is_some() {
                    "duration"
                } else {
                    "end"
                },
                "a crash has no duration: give `restart_after` (s of run time) for a restart",
            ));
        }
        let restart = match raw.restart_after {
            Some(r) if r.is_finite() && r > 0.0 => Some(r),
            Some(r) => {
                return Err(invalid(
                    self.i,
                    "restart_after",
                    format!("must be > 0 s, got {r}"),
                ))
            }
            None => None,
        };
        let end = restart
            .map(|r| {
                self.run
                    .tick_of(raw.start + r)
                    .max(self.start_tick + 1)
                    .min(self.run.end())
            })
            .unwrap_or(self.run.end());
        Ok((restart, end))
    }
}
