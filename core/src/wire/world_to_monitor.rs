//! World to monitor: the ground truth of one tick, and the agents' telemetry the world
//! relays from their commands.

use serde::{Deserialize, Serialize};

use super::{
    check_finite, check_last, check_len, check_tick, check_world_sender, flat, grown, Header,
    Limits, Message, Point, Telemetry, WireError,
};

/// A state relays at most this many telemetry entries per agent of the run (the world
/// keeps each agent's newest that many): an agent answers one observation per tick, and
/// may answer the one before late, so two per agent is every genuine case; the bound keeps
/// a state of 256 agents within one batch of the low-latency transport.
pub const RELAYED_PER_AGENT: usize = 2;

/// The truth at tick `header.tick` (t = tick * dt), with what the world did with the
/// commands of that tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct State {
    /// Sender is the world.
    pub header: Header,
    /// `t_k`, s.
    pub t: f64,
    /// The target's world-frame position.
    pub target: Point,
    /// Every agent's world-frame position at `t_k`.
    pub agents: Vec<Point>,
    /// The world-frame velocity applied to each agent over `[t_k, t_k+1)` (zero if missed).
    pub velocities: Vec<Point>,
    /// Each agent's true measurement scale `r_k(t_k)`.
    pub scales: Vec<f64>,
    /// Each agent's frame rotation `theta_k`, rad.
    pub frames: Vec<f64>,
    /// Agents whose command for this tick did not arrive in time (lockstep) or is stale
    /// past the agent timeout (realtime).
    pub missed: Vec<u32>,
    /// Age of the command applied to each agent, in ticks (0 in lockstep).
    pub command_age: Vec<u64>,
    /// Commands the world rejected so far (undecodable, invalid, wrong sender).
    pub rejected: u64,
    /// Unicycles (`swarm.model = "unicycle"`): each robot's world-frame heading at `t_k`,
    /// rad (`agents` are then the offset points the law runs on); empty for single
    /// integrators.
    pub headings: Vec<f64>,
    /// Unicycles: the robots whose inputs over `[t_k, t_k+1)` hit `v_max` or `omega_max`
    /// (what was applied is the clamped input).
    pub saturated: Vec<u32>,
    /// The telemetry of every command the world admitted since its previous state, in
    /// arrival order, each with its command's header (at most [`RELAYED_PER_AGENT`] per
    /// agent of the run). Absent in a recording of schema 3, where telemetry has a channel
    /// of its own.
    #[serde(default, deserialize_with = "grown")]
    #[cfg_attr(feature = "schema", schemars(with = "Vec<Telemetry>"))]
    pub telemetry: Vec<Telemetry>,
    /// The last tick of the run.
    pub last: bool,
}

impl Message for State {
    const KIND: &'static str = "state";
    fn header(&self) -> &Header {
        &self.header
    }
    fn within_limits(&self, limits: &Limits) -> Result<(), WireError> {
        check_world_sender(&self.header)?;
        check_last(&self.header, self.last, limits)?;
        let n = limits.n_agents;
        check_len("agents", self.agents.len(), n)?;
        check_len("velocities", self.velocities.len(), n)?;
        check_len("scales", self.scales.len(), n)?;
        check_len("frames", self.frames.len(), n)?;
        check_len("command_age", self.command_age.len(), n)?;
        check_finite("t", [self.t])?;
        check_finite("target", self.target)?;
        check_finite("agents", flat(&self.agents))?;
        check_finite("velocities", flat(&self.velocities))?;
        check_finite("scales", self.scales.iter().copied())?;
        check_finite("frames", self.frames.iter().copied())?;
        if !self.headings.is_empty() {
            check_len("headings", self.headings.len(), n)?;
        }
        check_finite("headings", self.headings.iter().copied())?;
        for (field, ids) in [("missed", &self.missed), ("saturated", &self.saturated)] {
            if let Some(&k) = ids.iter().find(|&&k| k as usize >= n) {
                return Err(WireError::WrongLength {
                    field,
                    expected: n,
                    got: k as usize,
                });
            }
        }
        let max = RELAYED_PER_AGENT * n;
        if self.telemetry.len() > max {
            return Err(WireError::TooMany {
                field: "telemetry",
                max,
                got: self.telemetry.len(),
            });
        }
        for t in &self.telemetry {
            check_tick(&t.header, limits)?;
            t.within_limits(limits)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{decode, encode, Exclusion, NodeId, RunKey};

    const LIMITS: Limits = Limits {
        n_agents: 3,
        steps: 10,
    };
    const KEY: RunKey = RunKey([7; 16]);
    const ON: &str = "enclose/t/state";

    fn relayed(k: u32, tick: u64) -> Telemetry {
        Telemetry {
            header: Header::new(NodeId::Agent(k), tick, tick),
            alpha_o: 0.5,
            s_o: 1.5,
            rejected: 0,
            degenerate: 0,
            exclusions: vec![Exclusion {
                agent: (k + 1) % 3,
                tick: tick.saturating_sub(1),
            }],
        }
    }

    fn state(telemetry: Vec<Telemetry>) -> State {
        State {
            header: Header::new(NodeId::World, 4, 4),
            t: 0.04,
            target: [0.0, 0.0],
            agents: vec![[0.0, 0.0]; 3],
            velocities: vec![[0.0, 0.0]; 3],
            scales: vec![1.0; 3],
            frames: vec![0.0; 3],
            missed: vec![],
            command_age: vec![0; 3],
            rejected: 0,
            headings: vec![],
            saturated: vec![],
            telemetry,
            last: false,
        }
    }

    fn open(s: &State) -> Result<State, WireError> {
        decode::<State>(&encode(s, &KEY, ON).unwrap(), &KEY, ON, &LIMITS)
    }

    #[test]
    fn a_state_relays_valid_telemetry_in_order() {
        let s = state(vec![relayed(2, 4), relayed(0, 3), relayed(0, 4)]);
        assert_eq!(open(&s).unwrap(), s);
        let full = state((0..6).map(|i| relayed(i % 3, 4)).collect());
        assert_eq!(open(&full).unwrap().telemetry.len(), 6);
    }

    #[test]
    fn a_state_with_a_bad_relayed_entry_is_rejected() {
        let out_of_range = state(vec![relayed(0, 4), relayed(3, 4)]);
        assert!(matches!(
            open(&out_of_range),
            Err(WireError::WrongSender { .. })
        ));
        let from_the_world = Telemetry {
            header: Header::new(NodeId::World, 4, 4),
            ..relayed(0, 4)
        };
        assert!(matches!(
            open(&state(vec![from_the_world])),
            Err(WireError::WrongSender { .. })
        ));
        for (field, nan) in [
            (
                "alpha_o",
                Telemetry {
                    alpha_o: f64::NAN,
                    ..relayed(1, 4)
                },
            ),
            (
                "s_o",
                Telemetry {
                    s_o: f64::INFINITY,
                    ..relayed(1, 4)
                },
            ),
        ] {
            assert_eq!(open(&state(vec![nan])), Err(WireError::NotFinite(field)));
        }
        assert_eq!(
            open(&state(vec![relayed(1, 11)])),
            Err(WireError::TickOutOfRange {
                tick: 11,
                steps: 10
            })
        );
        let unsorted = Telemetry {
            exclusions: vec![
                Exclusion { agent: 2, tick: 1 },
                Exclusion { agent: 0, tick: 1 },
            ],
            ..relayed(1, 4)
        };
        assert!(matches!(
            open(&state(vec![unsorted])),
            Err(WireError::Exclusions(_))
        ));
        let too_many = state((0..7).map(|i| relayed(i % 3, 4)).collect());
        assert_eq!(
            open(&too_many),
            Err(WireError::TooMany {
                field: "telemetry",
                max: 6,
                got: 7
            })
        );
    }
}
