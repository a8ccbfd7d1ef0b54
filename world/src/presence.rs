//! Who is there, as far as the world knows: every agent's, monitor's and injector's
//! liveliness token, and the agents' comings and goings during the run for `world.json`.

use std::collections::BTreeSet;

use enclose_core::contracts::world::{LivelinessChange, WorldSummary};
use enclose_core::keys::Role;

/// Who is there, as far as the world knows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Presence {
    /// Each agent's token is there.
    pub agents: Vec<bool>,
    /// The monitors whose token is there.
    pub monitors: BTreeSet<usize>,
    /// The injectors whose token is there.
    pub injectors: BTreeSet<usize>,
}

impl Presence {
    /// Nobody yet, of a run of `n` agents.
    pub fn new(n: usize) -> Self {
        Self {
            agents: vec![false; n],
            monitors: BTreeSet::new(),
            injectors: BTreeSet::new(),
        }
    }

    /// Take a token's appearance or disappearance; whether that changed anything.
    pub fn apply(&mut self, role: Role, id: usize, present: bool) -> bool {
        match role {
            Role::Agent if id < self.agents.len() => {
                let changed = self.agents[id] != present;
                self.agents[id] = present;
                changed
            }
            Role::Monitor => toggle(&mut self.monitors, id, present),
            Role::Injector => toggle(&mut self.injectors, id, present),
            _ => false,
        }
    }

    /// During the run (at `tick`): take a liveliness change, and record an agent's in
    /// `summary`.
    pub fn note(
        &mut self,
        summary: &mut WorldSummary,
        tick: u64,
        role: Role,
        id: usize,
        present: bool,
    ) {
        if self.apply(role, id, present) && role == Role::Agent {
            summary.liveliness.push(LivelinessChange {
                tick,
                agent: id,
                present,
                unix_secs: unix_now(),
            });
            if present {
                tracing::info!(agent_id = id, tick, "agent is back");
            } else {
                tracing::warn!(
                    agent_id = id,
                    tick,
                    "agent is gone: its commands count as missed until it returns"
                );
            }
        }
    }

    /// The agents whose token is not there.
    pub fn missing_agents(&self) -> Vec<usize> {
        (0..self.agents.len())
            .filter(|&k| !self.agents[k])
            .collect()
    }
}

/// Add or remove `id`; whether that changed the set.
fn toggle(set: &mut BTreeSet<usize>, id: usize, present: bool) -> bool {
    if present {
        set.insert(id)
    } else {
        set.remove(&id)
    }
}

/// Seconds since the Unix epoch, now.
fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
