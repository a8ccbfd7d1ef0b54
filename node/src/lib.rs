//! enclose-node: the network layer every enclose process shares, over Zenoh.
//!
//! - [`session`]: the Zenoh flags of every binary ([`session::ZenohArgs`]) and the session
//!   they open; the encoding of our messages.
//! - [`join`]: joining a run: the world's token awaited, the manifest fetched and its
//!   config validated ([`join::join_run`]).
//! - [`liveliness`]: the world's token watched, its states followed tick by tick, and how
//!   long to wait for a world whose token went ([`liveliness::WorldAbsence`]).
//! - [`intake`]: what every intake shares in Zenoh's callback: the run's [`intake::Seal`],
//!   who owns a key, counting rejections and logging the first few.
//! - [`shutdown`]: leaving: the session closed.
//! - [`logging`]: `tracing` to stderr.
//! - [`error`]: [`ZenohError`], a Zenoh error that `?` can carry.
//!
//! The math, the wire and the contracts are enclose-core's, with no I/O; this crate is where
//! they meet the network.

pub mod error;
pub mod intake;
pub mod join;
pub mod liveliness;
pub mod logging;
pub mod session;
pub mod shutdown;

pub use error::ZenohError;
