//! Agent k to the world (its command) and to the monitor (its telemetry).

use serde::{Deserialize, Serialize};

use super::{check_agent_sender, check_finite, Header, Limits, Message, Point, WireError};

/// Agent k's velocity command for tick `header.tick`, in its own frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Command {
    /// Sender is the agent; `tick` is the tick of the observation it answers.
    pub header: Header,
    /// `u_k` in agent k's frame (eq. 17).
    pub velocity: Point,
}

impl Message for Command {
    const KIND: &'static str = "command";
    fn header(&self) -> &Header {
        &self.header
    }
    fn check(&self, limits: &Limits) -> Result<(), WireError> {
        check_agent_sender(&self.header, limits)?;
        check_finite("velocity", self.velocity)
    }
}

/// What agent k computed at tick `header.tick`, for the monitor: its own estimate of the
/// optimal similarity (in its own frame and scale) and its health counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Telemetry {
    /// Sender is the agent.
    pub header: Header,
    /// `alpha_o` in the agent's frame, rad: the world's plus the agent's frame rotation.
    pub alpha_o: f64,
    /// `s_o` as the agent sees it: the world's times the agent's (effective) scale.
    pub s_o: f64,
    /// Observations this agent rejected so far (undecodable or invalid).
    pub rejected: u64,
    /// Observations it could not compute a command from (degenerate fit).
    pub degenerate: u64,
}

impl Message for Telemetry {
    const KIND: &'static str = "telemetry";
    fn header(&self) -> &Header {
        &self.header
    }
    fn check(&self, limits: &Limits) -> Result<(), WireError> {
        check_agent_sender(&self.header, limits)?;
        check_finite("alpha_o", [self.alpha_o])?;
        check_finite("s_o", [self.s_o])
    }
}
