//! enclose-world: integrates the agents and the target, tells each agent what it senses,
//! and publishes the truth.
//!
//! Each tick k (t = k dt) the world publishes to every agent k the relative positions of all
//! agents and of the target as k senses them (`r_k R(theta_k) (q_j - q_k) + noise`, see
//! [`enclose_core::sensing`]), takes their commands, publishes the ground truth, and steps
//! `q(t_k+1) = q(t_k) + dt R(theta_k)^T u_k`. In `lockstep` it waits for every live agent's
//! command of tick k (bounded by `clock.command_timeout_ms`, asking again meanwhile: see
//! [`ASK_AGAIN_AFTER`]); in `realtime` it steps on the
//! wall clock with the newest command of each agent.
//!
//! The world is one value, [`World`], generic over the [`Link`] its loops talk through:
//! [`WorldLink`] over Zenoh in the process, a fake in the tests (`world/tests/`). A tick
//! passes through `World::publish_observations` (`Simulation::observe_all`, then
//! `FaultPlan::outgoing`, then `Link::publish_observation`), the clock's wait for commands
//! (`Link::next_event`), `FaultPlan::deliver` and `FaultPlan::apply`, then
//! `World::publish_truth` (`Simulation::state`, `Link::publish_state`) and `World::step`.
//! The state relays the telemetry of every command admitted since the previous one
//! (`relay`).

pub mod error;
pub mod faults;
mod fleet;
pub mod intake;
pub mod link;
pub mod mailbox;
pub mod presence;
pub mod recent;
pub mod robots;
pub mod sim;
pub mod zenoh_link;

mod answers;
mod ask_again;
mod lockstep;
mod outage;
mod realtime;
mod relay;
mod router;
mod run;
mod world;

pub use ask_again::{ASK_AGAIN_AFTER, ASK_AGAIN_FACTOR};
pub use enclose_core::contracts::world::{LivelinessChange, WorldSummary};
pub use error::{ConfigFileError, RouterGone, StartupError, WorldError};
pub use link::{Event, Link, LinkError, Probe, RouterId};
pub use run::{load_config, run_world, with_transport, WorldArgs};
pub use world::World;
pub use zenoh_link::WorldLink;
