//! What every kind shares in its validation: the kind's name, the keys it takes, the window
//! in ticks, the agents hit. What a kind makes of its own options is its row of
//! [`KINDS`](super::KINDS).

use super::options::Options;
use super::raw::{RawFault, RunShape};
use super::{invalid, Fault, FaultError, KINDS};

impl RawFault {
    /// Validate entry `i` of `[[faults]]` for a run of shape `run`.
    pub(crate) fn validate(self, i: usize, run: &RunShape) -> Result<Fault, FaultError> {
        if self.kind == super::kinds::NETEM {
            return Err(invalid(i, "kind", super::kinds::netem_refused()));
        }
        let Some(spec) = KINDS.iter().find(|s| s.name == self.kind) else {
            let names: Vec<&str> = KINDS.iter().map(|s| s.name).collect();
            return Err(invalid(
                i,
                "kind",
                format!(
                    "`{}` is not a fault kind: use one of {}",
                    self.kind,
                    names.join(", ")
                ),
            ));
        };
        if let Some(extra) = self.given().into_iter().find(|k| !spec.keys.contains(k)) {
            return Err(invalid(
                i,
                extra,
                format!(
                    "is not used by kind `{}` (it takes {})",
                    self.kind,
                    if spec.keys.is_empty() {
                        "no options".to_string()
                    } else {
                        spec.keys.join(", ")
                    }
                ),
            ));
        }
        if !spec.hits_agents && self.agents.is_some() {
            return Err(invalid(i, "agents", spec.no_agents));
        }
        let start_tick = self.start_tick(i, run)?;
        let end_tick = self.end_tick(i, run, start_tick)?;
        let agents = if spec.hits_agents {
            self.agents(i, run)?
        } else {
            Vec::new()
        };
        let built = (spec.build)(&Options {
            raw: &self,
            i,
            run,
            start_tick,
            end_tick,
        })?;
        Ok(Fault {
            index: i,
            kind: built.kind,
            start_tick,
            end_tick: built.end_tick,
            agents,
        })
    }

    fn start_tick(&self, i: usize, run: &RunShape) -> Result<u64, FaultError> {
        if !(self.start.is_finite() && self.start >= 0.0) {
            return Err(invalid(i, "start", "must be >= 0 s"));
        }
        let start_tick = run.tick_of(self.start);
        if start_tick > run.steps {
            return Err(invalid(
                i,
                "start",
                format!(
                    "{} s is after the run's end ({} s)",
                    self.start,
                    run.steps as f64 * run.dt_secs
                ),
            ));
        }
        Ok(start_tick)
    }

    /// The first tick no longer hit, from `duration` or `end` (default: the run's end).
    fn end_tick(&self, i: usize, run: &RunShape, start_tick: u64) -> Result<u64, FaultError> {
        let end = match (self.duration, self.end) {
            (Some(_), Some(_)) => {
                return Err(invalid(i, "end", "give `duration` or `end`, not both"))
            }
            (Some(d), None) => {
                if !(d.is_finite() && d >= 0.0) {
                    return Err(invalid(i, "duration", "must be >= 0 s"));
                }
                run.tick_of(self.start + d)
            }
            (None, Some(e)) => {
                if !(e.is_finite() && e >= self.start) {
                    return Err(invalid(i, "end", "must be >= start"));
                }
                run.tick_of(e)
            }
            (None, None) => run.end(),
        };
        Ok(end.max(start_tick + 1).min(run.end()))
    }

    /// The agents hit: every agent when not given, sorted, each once.
    fn agents(&self, i: usize, run: &RunShape) -> Result<Vec<usize>, FaultError> {
        let Some(list) = &self.agents else {
            return Ok((0..run.n_agents).collect());
        };
        if list.is_empty() {
            return Err(invalid(i, "agents", "is empty: omit it to hit every agent"));
        }
        if let Some(bad) = list.iter().find(|&&k| k >= run.n_agents) {
            return Err(invalid(
                i,
                "agents",
                format!("agent {bad} does not exist (ids are 0..{})", run.n_agents),
            ));
        }
        let mut l = list.clone();
        l.sort_unstable();
        l.dedup();
        Ok(l)
    }
}
