//! What the world saw over a run (`world.json`), and who is there.

use std::collections::BTreeSet;

use enclose_core::keys::Role;
use serde::Serialize;

use crate::faults::FaultTally;

/// What the world saw over a run; written to `world.json`.
#[derive(Debug, Clone, Serialize)]
pub struct WorldSummary {
    /// Swarm name.
    pub swarm: String,
    /// Clock mode.
    pub mode: String,
    /// Ticks run (steps + 1 when complete).
    pub ticks: u64,
    /// Wall time from tick 0 to the last tick, s.
    pub wall_secs: f64,
    /// Ticks per wall-clock second.
    pub ticks_per_sec: f64,
    /// Missed commands per agent.
    pub missed: Vec<u64>,
    /// Commands rejected (undecodable, invalid, wrong sender).
    pub rejected: u64,
    /// Commands that arrived for a tick other than the current one (lockstep) or older than
    /// the newest one held (realtime).
    pub stale: u64,
    /// Second commands for a tick already answered.
    pub duplicates: u64,
    /// Realtime: ticks the world itself started late by more than one period.
    pub overruns: u64,
    /// Liveliness changes of agents during the run.
    pub liveliness: Vec<LivelinessChange>,
    /// Velocities refused by the integrator because they were not finite (always 0: the
    /// wire rejects such commands first).
    pub non_finite: u64,
    /// The world-side faults and how often each acted.
    pub faults: Vec<FaultTally>,
    /// External target positions rejected (not JSON `[x, y]` of finite numbers).
    pub target_rejected: u64,
    /// Times the world lost its Zenoh router (lockstep waits for it and for every agent to
    /// come back, then sends the tick's observations again): (tick, seconds until the swarm
    /// was whole again).
    pub router_outages: Vec<(u64, f64)>,
}

impl WorldSummary {
    /// An empty summary for a run of `n` agents.
    pub(crate) fn new(swarm: &str, mode: &str, n: usize) -> Self {
        Self {
            swarm: swarm.to_string(),
            mode: mode.to_string(),
            ticks: 0,
            wall_secs: 0.0,
            ticks_per_sec: 0.0,
            missed: vec![0; n],
            rejected: 0,
            stale: 0,
            duplicates: 0,
            overruns: 0,
            liveliness: Vec::new(),
            non_finite: 0,
            faults: Vec::new(),
            target_rejected: 0,
            router_outages: Vec::new(),
        }
    }

    /// Take a liveliness change into `presence`, and record an agent's.
    pub(crate) fn note_liveliness(
        &mut self,
        presence: &mut Presence,
        tick: u64,
        role: Role,
        id: usize,
        present: bool,
    ) {
        if presence.apply(role, id, present) && role == Role::Agent {
            self.liveliness.push(LivelinessChange {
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
}

/// An agent's liveliness token came or went during the run.
#[derive(Debug, Clone, Serialize)]
pub struct LivelinessChange {
    /// The tick the world was at.
    pub tick: u64,
    /// Agent id.
    pub agent: usize,
    /// Whether it appeared (true) or vanished.
    pub present: bool,
    /// When the world learnt of it, s since the Unix epoch (to compare with the launcher's
    /// `faults.json`).
    pub unix_secs: f64,
}

/// Seconds since the Unix epoch, now.
fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Who is there, as far as the world knows.
#[derive(Debug)]
pub(crate) struct Presence {
    pub(crate) agents: Vec<bool>,
    pub(crate) monitors: BTreeSet<usize>,
    pub(crate) injectors: BTreeSet<usize>,
}

impl Presence {
    /// Nobody yet, of a run of `n` agents.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            agents: vec![false; n],
            monitors: BTreeSet::new(),
            injectors: BTreeSet::new(),
        }
    }

    /// Take a token's appearance or disappearance; whether that changed anything.
    pub(crate) fn apply(&mut self, role: Role, id: usize, present: bool) -> bool {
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

    /// The agents whose token is not there.
    pub(crate) fn missing_agents(&self) -> Vec<usize> {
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
