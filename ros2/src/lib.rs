//! enclose-ros2: the world's side of ROS 2 over rmw_zenoh. rmw_zenoh_cpp (ROS 2's Zenoh
//! middleware) maps every topic to a Zenoh key expression, every node and endpoint to a
//! liveliness token, and sends CDR with an attachment; this crate speaks exactly that
//! (docs/ros2.md): `msg` the messages, `cdr` their bytes, `graph` the names, `attachment`
//! what rides along, and `fleet` the session through which an enclose world reads its
//! robots' poses and sends their Twists.

pub mod attachment;
pub mod cdr;
pub mod fleet;
pub mod graph;
pub mod msg;

pub use fleet::{Fleet, PlanarPose, Ros2Error, Stopper};
