//! One measurement of the suite, as the tables show it.

use crate::scenario::{Clock, KindStats, Outcome};
use crate::stats::Dist;
use crate::topology::Topology;

/// One measurement.
#[derive(Debug, Clone)]
pub struct Row {
    /// `floor`, `lockstep`, `realtime`, `topology`.
    pub section: &'static str,
    pub topology: Topology,
    /// `enclose-agent`, `python`, or `zenoh` for the floor.
    pub agent: &'static str,
    /// Agents (0 for the floor).
    pub n: usize,
    /// Target rate, Hz (realtime).
    pub rate_hz: Option<f64>,
    /// Ticks run.
    pub ticks: u64,
    /// Achieved ticks per second.
    pub ticks_per_sec: f64,
    /// Tick time (lockstep), latency (realtime) or round trip (floor), µs.
    pub time_us: Option<Dist>,
    /// The floor's p50 this row is compared with, µs.
    pub floor_p50_us: Option<f64>,
    /// Late or missing commands, and the slots counted.
    pub late: (u64, u64),
    /// World ticks started late by more than a period (realtime).
    pub overruns: u64,
    /// World, agent, monitor process stats.
    pub procs: Option<[KindStats; 3]>,
    /// CPU of all the run's processes per tick, µs.
    pub cpu_per_tick_us: Option<f64>,
    /// The monitor's verdict.
    pub verdict: &'static str,
    /// The machine's 1-minute load average when the row was measured (shared machines).
    pub load: f64,
}

/// The 1-minute load average now.
fn load_now() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(f64::NAN)
}

impl Row {
    /// A floor measurement.
    pub fn floor(topology: Topology, d: &Dist) -> Self {
        Self {
            section: "floor",
            topology,
            agent: "zenoh",
            n: 0,
            rate_hz: None,
            ticks: d.count as u64,
            ticks_per_sec: 1e6 / d.mean,
            time_us: Some(*d),
            floor_p50_us: Some(d.p50),
            late: (0, 0),
            overruns: 0,
            procs: None,
            cpu_per_tick_us: None,
            verdict: "-",
            load: load_now(),
        }
    }

    /// A run of the swarm.
    pub fn run(section: &'static str, o: &Outcome, floor: Option<&Dist>) -> Self {
        let rate_hz = match o.spec.clock {
            Clock::Realtime { hz, .. } => Some(hz),
            Clock::Lockstep { .. } => None,
        };
        Self {
            section,
            topology: o.spec.topology,
            agent: o.spec.agent.name(),
            n: o.spec.n,
            rate_hz,
            ticks: o.world.ticks,
            ticks_per_sec: o.world.ticks_per_sec,
            time_us: o.tick_us.or(o.latency_us),
            floor_p50_us: floor.map(|f| f.p50),
            late: (o.late, o.slots),
            overruns: o.world.overruns,
            procs: Some([o.world_proc, o.agent_proc, o.monitor_proc]),
            cpu_per_tick_us: o.cpu_per_tick_us,
            verdict: o.verdict,
            load: load_now(),
        }
    }

    /// One program's half of a mixed run (`AgentProgram::Mixed`): `agent` names it and
    /// `latency` is its agents' latency; the rest is the run's.
    pub fn part(o: &Outcome, agent: &'static str, latency: Option<Dist>) -> Self {
        Self {
            agent,
            time_us: latency,
            ..Self::run("realtime", o, None)
        }
    }

    pub(super) fn ratio(&self) -> Option<f64> {
        Some(self.time_us?.p50 / self.floor_p50_us?)
    }

    pub(super) fn late_pct(&self) -> f64 {
        if self.late.1 == 0 {
            0.0
        } else {
            100.0 * self.late.0 as f64 / self.late.1 as f64
        }
    }
}
