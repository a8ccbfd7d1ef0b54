//! What every run promises, whatever its law: nobody collides. Checked every tick, faults
//! or not (a declared fault never excuses a collision). Section 5.3 gives the condition
//! under which the paper's laws keep this (Theorem 5.5; `summary.preconditions`).

use enclose_core::config::Config;
use enclose_core::contracts::report::{AGENT_COLLISIONS, TARGET_COLLISIONS};

use super::{Bound, Invariant, Invariants, Measured, TickView};

/// The safety invariants of every run.
pub fn every_run(config: &Config) -> Invariants {
    let (r, r_t) = (config.safety.agent_radius, config.safety.target_radius);
    Invariants::default()
        .every_tick(AgentsApart { radius: r })
        .every_tick(TargetApart {
            agent_radius: r,
            target_radius: r_t,
        })
}

/// No two agents closer than `2r`. Measured: the smallest distance between two agents.
#[derive(Debug)]
pub struct AgentsApart {
    /// `r`, the agent's radius.
    radius: f64,
}

impl Invariant<TickView<'_>> for AgentsApart {
    fn name(&self) -> &'static str {
        AGENT_COLLISIONS
    }
    fn prediction(&self) -> String {
        format!("agents stay at least 2r = {} apart", 2.0 * self.radius)
    }
    fn bound(&self) -> Bound {
        Bound::AtLeast(2.0 * self.radius)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        v.closest_agents
            .map_or(Measured::Nothing, |c| Measured::Value(c.distance))
    }
}

/// No agent closer than `r + r_t` to the target. Measured: the smallest distance to it.
#[derive(Debug)]
pub struct TargetApart {
    agent_radius: f64,
    target_radius: f64,
}

impl Invariant<TickView<'_>> for TargetApart {
    fn name(&self) -> &'static str {
        TARGET_COLLISIONS
    }
    fn prediction(&self) -> String {
        format!(
            "agents stay at least r + r_t = {} from the target",
            self.agent_radius + self.target_radius
        )
    }
    fn bound(&self) -> Bound {
        Bound::AtLeast(self.agent_radius + self.target_radius)
    }
    fn measure(&self, v: &TickView<'_>) -> Measured {
        v.closest_target
            .map_or(Measured::Nothing, |c| Measured::Value(c.distance))
    }
}
