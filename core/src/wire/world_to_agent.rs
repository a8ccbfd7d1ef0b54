//! World to agent k: what agent k senses at one tick.

use serde::{Deserialize, Serialize};

use super::{
    check_finite, check_last, check_len, check_world_sender, flat, Header, Limits, Message, Point,
    WireError,
};

/// Agent k's measurements at tick `header.tick`, in its own frame and scale: the relative
/// position of every agent it sees (its own entry zero) and of the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Observation {
    /// Sender is the world; `tick` is the tick being sensed.
    pub header: Header,
    /// `m_kj` for every agent j it sees, in agent k's frame: every agent in id order
    /// when `seen` is none, else agent `seen[i]` at entry `i`.
    pub agents: Vec<Point>,
    /// The ids of the agents it sees (`[sensing] range`, `k_nearest`, `fov_deg`),
    /// increasing and its own among them; none when it sees every agent.
    pub seen: Option<Vec<u32>>,
    /// `m_k,target`, in agent k's frame.
    pub target: Point,
    /// The last tick of the run: the agent answers it and may then stop.
    pub last: bool,
}

impl Observation {
    /// The id of the agent at entry `i` of `agents`.
    pub fn id_at(&self, i: usize) -> usize {
        self.seen.as_ref().map_or(i, |ids| ids[i] as usize)
    }

    /// The entry of agent `id` in `agents`, if it is seen.
    pub fn index_of(&self, id: usize) -> Option<usize> {
        match &self.seen {
            None => (id < self.agents.len()).then_some(id),
            Some(ids) => ids.iter().position(|&j| j as usize == id),
        }
    }
}

/// A partial view's ids: one per entry, strictly increasing, each an agent of the run.
fn check_seen(ids: &[u32], entries: usize, limits: &Limits) -> Result<(), WireError> {
    check_len("seen", ids.len(), entries)?;
    if ids.windows(2).any(|w| w[0] >= w[1]) {
        return Err(WireError::Seen("the ids must be strictly increasing"));
    }
    if ids.iter().any(|&j| j as usize >= limits.n_agents) {
        return Err(WireError::Seen("an id names an agent outside the run"));
    }
    Ok(())
}

impl Message for Observation {
    const KIND: &'static str = "observation";
    fn header(&self) -> &Header {
        &self.header
    }
    fn within_limits(&self, limits: &Limits) -> Result<(), WireError> {
        check_world_sender(&self.header)?;
        check_last(&self.header, self.last, limits)?;
        match &self.seen {
            None => check_len("agents", self.agents.len(), limits.n_agents)?,
            Some(ids) => check_seen(ids, self.agents.len(), limits)?,
        }
        check_finite("agents", flat(&self.agents))?;
        check_finite("target", self.target)
    }
}
