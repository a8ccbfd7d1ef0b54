//! Message types and the one codec. postcard is named here and nowhere else.
//!
//! Every message starts with a [`Header`]: schema version, sender, tick, sequence number.
//! [`decode`] is bounded and validating: it rejects messages over [`MAX_MESSAGE_BYTES`], a
//! schema version other than [`SCHEMA_VERSION`], trailing bytes, non-finite numbers, wrong
//! vector lengths and ids out of range. A caller counts and drops what it rejects.
//!
//! One file per direction: [`world_to_agent`], [`agent_to_world`] (commands and the
//! telemetry agents publish for the monitor), [`world_to_monitor`], and the [`manifest`].

pub mod agent_to_world;
pub mod manifest;
pub mod world_to_agent;
pub mod world_to_monitor;

pub use agent_to_world::{Command, Telemetry};
pub use manifest::Manifest;
pub use world_to_agent::Observation;
pub use world_to_monitor::State;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// Version of the wire format; bump on any change of a message's layout.
pub const SCHEMA_VERSION: u16 = 1;

/// Name of the format, for the Zenoh encoding's schema field.
pub const SCHEMA_NAME: &str = "enclose.postcard.v1";

/// Largest message [`decode`] accepts, bytes.
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;

/// Who sent a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub enum NodeId {
    /// The world.
    World,
    /// Agent k.
    Agent(u32),
    /// A monitor.
    Monitor,
}

impl std::fmt::Display for NodeId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NodeId::World => f.write_str("world"),
            NodeId::Agent(k) => write!(f, "agent {k}"),
            NodeId::Monitor => f.write_str("monitor"),
        }
    }
}

/// The first field of every message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Header {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema: u16,
    /// Sender.
    pub sender: NodeId,
    /// The tick this message belongs to (a command carries the tick of the observation it
    /// answers).
    pub tick: u64,
    /// The sender's sequence number on this key, from 0, +1 per message.
    pub seq: u64,
}

impl Header {
    /// A header of the current schema.
    pub fn new(sender: NodeId, tick: u64, seq: u64) -> Self {
        Self {
            schema: SCHEMA_VERSION,
            sender,
            tick,
            seq,
        }
    }
}

/// Why a message was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    /// Over [`MAX_MESSAGE_BYTES`].
    #[error("message of {0} bytes is over the limit of {MAX_MESSAGE_BYTES}")]
    TooLarge(usize),
    /// Not a message of this type.
    #[error("malformed {kind}: {detail}")]
    Malformed {
        /// Expected message type.
        kind: &'static str,
        /// The decoder's complaint.
        detail: String,
    },
    /// Bytes left over after the message.
    #[error("{0} trailing bytes after the message")]
    TrailingBytes(usize),
    /// Another schema version.
    #[error("schema version {got}, expected {SCHEMA_VERSION}")]
    WrongSchema {
        /// The version found.
        got: u16,
    },
    /// A NaN or an infinity.
    #[error("field `{0}` is not finite")]
    NotFinite(&'static str),
    /// A vector of the wrong length.
    #[error("field `{field}` has {got} entries, expected {expected}")]
    WrongLength {
        /// Field.
        field: &'static str,
        /// Entries expected.
        expected: usize,
        /// Entries found.
        got: usize,
    },
    /// A sender other than the key's owner, or an agent id out of range.
    #[error("sender is {got}, expected {expected}")]
    WrongSender {
        /// Expected sender.
        expected: NodeId,
        /// Sender found.
        got: NodeId,
    },
    /// Could not encode (should not happen for well-formed values).
    #[error("could not encode: {0}")]
    Encode(String),
}

/// What a receiver knows about the run, to validate a message against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Number of agents in the run.
    pub n_agents: usize,
}

/// A message type of the wire.
pub trait Message: Serialize + DeserializeOwned {
    /// Name for errors and logs.
    const KIND: &'static str;
    /// The header.
    fn header(&self) -> &Header;
    /// Check the contents against the run's limits (lengths, finiteness, ids).
    fn check(&self, limits: &Limits) -> Result<(), WireError>;
}

/// Encode into `buf` (cleared first), so that a loop can reuse one buffer.
pub fn encode_into<M: Message>(msg: &M, buf: &mut Vec<u8>) -> Result<(), WireError> {
    buf.clear();
    let out = std::mem::take(buf);
    *buf = postcard::to_extend(msg, out).map_err(|e| WireError::Encode(e.to_string()))?;
    Ok(())
}

/// Encode into a new buffer.
pub fn encode<M: Message>(msg: &M) -> Result<Vec<u8>, WireError> {
    let mut buf = Vec::new();
    encode_into(msg, &mut buf)?;
    Ok(buf)
}

/// Decode and validate one message of type `M`.
pub fn decode<M: Message>(bytes: &[u8], limits: &Limits) -> Result<M, WireError> {
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(WireError::TooLarge(bytes.len()));
    }
    let malformed = |e: postcard::Error| WireError::Malformed {
        kind: M::KIND,
        detail: e.to_string(),
    };
    // The schema version is the first field of the header, which is the first field of
    // every message: read it alone first, so that another version is named as such.
    let (schema, _) = postcard::take_from_bytes::<u16>(bytes).map_err(malformed)?;
    if schema != SCHEMA_VERSION {
        return Err(WireError::WrongSchema { got: schema });
    }
    let (msg, rest) = postcard::take_from_bytes::<M>(bytes).map_err(malformed)?;
    if !rest.is_empty() {
        return Err(WireError::TrailingBytes(rest.len()));
    }
    msg.check(limits)?;
    Ok(msg)
}

pub(crate) fn check_finite(
    field: &'static str,
    values: impl IntoIterator<Item = f64>,
) -> Result<(), WireError> {
    if values.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(WireError::NotFinite(field))
    }
}

pub(crate) fn check_len(field: &'static str, got: usize, expected: usize) -> Result<(), WireError> {
    if got == expected {
        Ok(())
    } else {
        Err(WireError::WrongLength {
            field,
            expected,
            got,
        })
    }
}

pub(crate) fn check_agent_sender(header: &Header, limits: &Limits) -> Result<usize, WireError> {
    match header.sender {
        NodeId::Agent(k) if (k as usize) < limits.n_agents => Ok(k as usize),
        got => Err(WireError::WrongSender {
            expected: NodeId::Agent(0),
            got,
        }),
    }
}

pub(crate) fn check_world_sender(header: &Header) -> Result<(), WireError> {
    match header.sender {
        NodeId::World => Ok(()),
        got => Err(WireError::WrongSender {
            expected: NodeId::World,
            got,
        }),
    }
}

/// Points as plain arrays on the wire, so the format does not depend on nalgebra.
pub type Point = [f64; 2];

pub(crate) fn flat(points: &[Point]) -> impl Iterator<Item = f64> + '_ {
    points.iter().flat_map(|p| p.iter().copied())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const LIMITS: Limits = Limits { n_agents: 3 };

    fn obs(tick: u64) -> Observation {
        Observation {
            header: Header::new(NodeId::World, tick, tick),
            agents: vec![[0.0, 0.0], [1.0, -2.0], [0.5, 0.25]],
            target: [0.1, 0.2],
            last: false,
        }
    }

    #[test]
    fn golden_bytes_of_a_command() {
        // Pins the layout: any change here is a wire change and needs a SCHEMA_VERSION bump.
        let c = Command {
            header: Header::new(NodeId::Agent(2), 5, 7),
            velocity: [1.0, -0.5],
        };
        let bytes = encode(&c).unwrap();
        let mut expect = vec![1u8, 1, 2, 5, 7];
        expect.extend_from_slice(&1.0f64.to_le_bytes());
        expect.extend_from_slice(&(-0.5f64).to_le_bytes());
        assert_eq!(bytes, expect);
    }

    #[test]
    fn bad_bytes_are_errors() {
        let good = encode(&obs(3)).unwrap();
        assert_eq!(decode::<Observation>(&good, &LIMITS).unwrap(), obs(3));
        assert!(matches!(
            decode::<Observation>(&good[..good.len() - 3], &LIMITS),
            Err(WireError::Malformed { .. })
        ));
        let mut trailing = good.clone();
        trailing.push(0);
        assert_eq!(
            decode::<Observation>(&trailing, &LIMITS),
            Err(WireError::TrailingBytes(1))
        );
        let mut other_schema = good.clone();
        other_schema[0] = 9;
        assert_eq!(
            decode::<Observation>(&other_schema, &LIMITS),
            Err(WireError::WrongSchema { got: 9 })
        );
        assert!(matches!(
            decode::<Observation>(&vec![0u8; MAX_MESSAGE_BYTES + 1], &LIMITS),
            Err(WireError::TooLarge(_))
        ));
        let mut nan = obs(1);
        nan.agents[1][0] = f64::NAN;
        assert_eq!(
            decode::<Observation>(&encode(&nan).unwrap(), &LIMITS),
            Err(WireError::NotFinite("agents"))
        );
        let short = Observation {
            agents: vec![[0.0, 0.0]],
            ..obs(1)
        };
        assert!(matches!(
            decode::<Observation>(&encode(&short).unwrap(), &LIMITS),
            Err(WireError::WrongLength { .. })
        ));
        let from_agent = Observation {
            header: Header::new(NodeId::Agent(1), 1, 1),
            ..obs(1)
        };
        assert!(matches!(
            decode::<Observation>(&encode(&from_agent).unwrap(), &LIMITS),
            Err(WireError::WrongSender { .. })
        ));
        let out_of_range = Command {
            header: Header::new(NodeId::Agent(3), 1, 1),
            velocity: [0.0, 0.0],
        };
        assert!(matches!(
            decode::<Command>(&encode(&out_of_range).unwrap(), &LIMITS),
            Err(WireError::WrongSender { .. })
        ));
        // A huge length prefix for the agents vector: an error, not an allocation.
        let mut huge = encode(&obs(1)).unwrap();
        let at = 4; // schema, sender, tick, seq are one byte each here
        huge.splice(at..at + 1, [0xff, 0xff, 0xff, 0xff, 0x0f]);
        assert!(decode::<Observation>(&huge, &LIMITS).is_err());
    }

    proptest! {
        #[test]
        fn any_bytes_decode_to_an_error_or_a_valid_message(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
            if let Ok(o) = decode::<Observation>(&bytes, &LIMITS) { prop_assert!(o.check(&LIMITS).is_ok()) }
            if let Ok(c) = decode::<Command>(&bytes, &LIMITS) { prop_assert!(c.check(&LIMITS).is_ok()) }
            if let Ok(s) = decode::<State>(&bytes, &LIMITS) { prop_assert!(s.check(&LIMITS).is_ok()) }
        }

        #[test]
        fn commands_round_trip(k in 0u32..3, tick in any::<u64>(), seq in any::<u64>(), vx in -1e9..1e9f64, vy in -1e9..1e9f64) {
            let c = Command { header: Header::new(NodeId::Agent(k), tick, seq), velocity: [vx, vy] };
            prop_assert_eq!(decode::<Command>(&encode(&c).unwrap(), &LIMITS).unwrap(), c);
        }
    }
}
