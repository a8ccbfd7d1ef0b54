//! World to agent k: what agent k senses at one tick.

use serde::{Deserialize, Serialize};

use super::{
    check_finite, check_last, check_len, check_world_sender, flat, Header, Limits, Message, Point,
    WireError,
};

/// Agent k's measurements at tick `header.tick`, in its own frame and scale: the relative
/// position of every agent (its own entry zero) and of the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Observation {
    /// Sender is the world; `tick` is the tick being sensed.
    pub header: Header,
    /// `m_kj` for every agent j, in agent k's frame.
    pub agents: Vec<Point>,
    /// `m_k,target`, in agent k's frame.
    pub target: Point,
    /// The last tick of the run: the agent answers it and may then stop.
    pub last: bool,
}

impl Message for Observation {
    const KIND: &'static str = "observation";
    fn header(&self) -> &Header {
        &self.header
    }
    fn within_limits(&self, limits: &Limits) -> Result<(), WireError> {
        check_world_sender(&self.header)?;
        check_last(&self.header, self.last, limits)?;
        check_len("agents", self.agents.len(), limits.n_agents)?;
        check_finite("agents", flat(&self.agents))?;
        check_finite("target", self.target)
    }
}
