//! World to monitor: the ground truth of one tick.

use serde::{Deserialize, Serialize};

use super::{
    check_finite, check_last, check_len, check_world_sender, flat, Header, Limits, Message, Point,
    WireError,
};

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
    /// The last tick of the run.
    pub last: bool,
}

impl Message for State {
    const KIND: &'static str = "state";
    fn header(&self) -> &Header {
        &self.header
    }
    fn check(&self, limits: &Limits) -> Result<(), WireError> {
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
        Ok(())
    }
}
