//! Message types and the one codec. postcard is named here and nowhere else.
//!
//! Every message starts with a [`Header`]: schema version, sender, tick, sequence number.
//! Every message but the [`Manifest`] is *sealed*: its postcard body is followed by a
//! 16-byte tag ([`seal`]) over the key expression it is published on and the body, keyed
//! by the run's [`RunKey`]. [`decode`] is bounded and validating, in this order: at most
//! [`MAX_MESSAGE_BYTES`]; the schema version (the first field) is [`SCHEMA_VERSION`]; the
//! tag matches (so nothing a process outside the run built or altered is ever parsed);
//! the body decodes with no trailing bytes; numbers are finite, lengths right, ids and
//! ticks in range ([`Limits`]). A caller counts and drops what it rejects.
//!
//! One file per direction: [`world_to_agent`], [`agent_to_world`] (commands, which carry
//! the agents' reports for the monitor), [`world_to_monitor`] (the state, which relays
//! them as [`Telemetry`]), and the [`manifest`].

pub mod agent_to_world;
pub mod fresh;
mod grow;
pub mod manifest;
pub mod seal;
pub mod world_to_agent;
pub mod world_to_monitor;

pub use agent_to_world::{Command, Exclusion, Report, Telemetry};
pub use fresh::{Fresh, Newest};
pub use manifest::Manifest;
pub use seal::{RunKey, TAG_BYTES};
pub use world_to_agent::Observation;
pub use world_to_monitor::{State, RELAYED_PER_AGENT};

pub(crate) use grow::grown;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// Version of the wire format; bump on any change of a message's layout.
///
/// 2: every message but the manifest is sealed with a tag; the manifest carries the run key.
/// 3: the state carries the unicycles' headings and saturated robots.
/// 4: the command carries the agent's report; the state relays them as telemetry (no
/// telemetry key any more).
/// 5: the report (and so the relayed telemetry) carries the agent's exclusions (failover).
pub const SCHEMA_VERSION: u16 = 6;

/// Name of the format, for the Zenoh encoding's schema field.
pub const SCHEMA_NAME: &str = "enclose.postcard.v6";

/// Largest message [`decode`] accepts, bytes.
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;

/// The largest message (payload plus Zenoh's own headers) Zenoh's low-latency transport
/// carries (`[transport] lowlatency`): it does not fragment, so a message must fit in one
/// batch, whose size is a 16-bit length (`transport/link/tx/batch_size`, at most and by
/// default 65535 bytes). Zenoh's frame, key expression and encoding take some of it: we
/// keep 1 KiB for them. A larger message is lost without an error on the sending side.
pub const LOWLATENCY_MAX_MESSAGE_BYTES: usize = 65535 - 1024;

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
    /// The sender's sequence number on this key, from 0, +1 per message (an observation's is
    /// its tick, +1 each time the world asks again for that tick).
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
    /// Not the shortest encoding of its value (an overlong varint, a bool other than 0/1).
    #[error("not the canonical encoding of its value (an overlong varint?)")]
    NotCanonical,
    /// Bytes left over after the message.
    #[error("{0} trailing bytes after the message")]
    TrailingBytes(usize),
    /// Another schema version.
    #[error(
        "schema version {got}, expected {SCHEMA_VERSION} (a peer of another enclose version?)"
    )]
    WrongSchema {
        /// The version found.
        got: u16,
    },
    /// A NaN or an infinity.
    #[error("field `{0}` is not finite")]
    NotFinite(&'static str),
    /// A vector longer than its bound.
    #[error("field `{field}` has {got} entries, at most {max}")]
    TooMany {
        /// Field.
        field: &'static str,
        /// Entries allowed.
        max: usize,
        /// Entries found.
        got: usize,
    },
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
    /// The tag does not match: altered in transit, moved from another key, or not sealed
    /// with this run's key.
    #[error("the tag does not match: the message was altered, moved from another key, or does not come from this run")]
    BadTag,
    /// A tick after the run's last.
    #[error("tick {tick} is after the run's last tick {steps}")]
    TickOutOfRange {
        /// Tick found.
        tick: u64,
        /// The run's last tick.
        steps: u64,
    },
    /// `last` set on a tick other than the run's last, or missing on it.
    #[error("`last` is {last} on tick {tick}, but the run's last tick is {steps}")]
    LastFlag {
        /// The flag found.
        last: bool,
        /// Tick found.
        tick: u64,
        /// The run's last tick.
        steps: u64,
    },
    /// An agent's exclusions out of order, repeated, out of range or from a later tick.
    #[error("exclusions: {0}")]
    Exclusions(String),
    /// A partial view's ids (an observation's `seen`) out of order, repeated or out of range.
    #[error("seen: {0}")]
    Seen(&'static str),
    /// Could not encode (should not happen for well-formed values).
    #[error("could not encode: {0}")]
    Encode(String),
}

/// What a receiver knows about the run, to validate a message against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Number of agents in the run.
    pub n_agents: usize,
    /// The run's last tick: no message belongs to a later one.
    pub steps: u64,
}

/// A sealed message type of the wire.
pub trait Message: Serialize + DeserializeOwned {
    /// Name for errors and logs.
    const KIND: &'static str;
    /// The header.
    fn header(&self) -> &Header;
    /// Whether the contents are within the run's limits (lengths, finiteness, ids, ticks):
    /// the error says which is not.
    fn within_limits(&self, limits: &Limits) -> Result<(), WireError>;
}

fn encode_body<T: Serialize>(msg: &T, buf: &mut Vec<u8>) -> Result<(), WireError> {
    buf.clear();
    let out = std::mem::take(buf);
    *buf = postcard::to_extend(msg, out).map_err(|e| WireError::Encode(e.to_string()))?;
    Ok(())
}

/// Encode `msg` for `key_expr` and seal it with `key`, into `buf` (cleared first), so that
/// a loop can reuse one buffer.
pub fn encode_into<M: Message>(
    msg: &M,
    key: &RunKey,
    key_expr: &str,
    buf: &mut Vec<u8>,
) -> Result<(), WireError> {
    encode_body(msg, buf)?;
    let tag = key.tag(key_expr, buf);
    buf.extend_from_slice(&tag);
    Ok(())
}

/// Encode and seal into a new buffer.
pub fn encode<M: Message>(msg: &M, key: &RunKey, key_expr: &str) -> Result<Vec<u8>, WireError> {
    let mut buf = Vec::new();
    encode_into(msg, key, key_expr, &mut buf)?;
    Ok(buf)
}

/// Size and schema version, the checks every message gets first.
fn check_frame(kind: &'static str, bytes: &[u8]) -> Result<(), WireError> {
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(WireError::TooLarge(bytes.len()));
    }
    // The schema version is the first field of the header, which is the first field of
    // every message: read it alone first, so that another version is named as such.
    let (schema, _) =
        postcard::take_from_bytes::<u16>(bytes).map_err(|e| WireError::Malformed {
            kind,
            detail: e.to_string(),
        })?;
    if schema != SCHEMA_VERSION {
        return Err(WireError::WrongSchema { got: schema });
    }
    Ok(())
}

/// Decode a body that must be the one and only encoding of its value: postcard reads
/// overlong varints (`0x80 0x00` for 0) too, and a message with two spellings is one a
/// receiver could be fooled into taking twice, so the value is encoded again and compared.
fn decode_body<T: Serialize + DeserializeOwned>(
    kind: &'static str,
    body: &[u8],
) -> Result<T, WireError> {
    let (msg, rest) = postcard::take_from_bytes::<T>(body).map_err(|e| WireError::Malformed {
        kind,
        detail: e.to_string(),
    })?;
    if !rest.is_empty() {
        return Err(WireError::TrailingBytes(rest.len()));
    }
    let mut again = Vec::with_capacity(body.len());
    encode_body(&msg, &mut again)?;
    if again != body {
        return Err(WireError::NotCanonical);
    }
    Ok(msg)
}

/// Decode and validate one message of type `M` heard on `key_expr`.
pub fn decode<M: Message>(
    bytes: &[u8],
    key: &RunKey,
    key_expr: &str,
    limits: &Limits,
) -> Result<M, WireError> {
    check_frame(M::KIND, bytes)?;
    let Some(split) = bytes.len().checked_sub(TAG_BYTES) else {
        return Err(WireError::Malformed {
            kind: M::KIND,
            detail: format!("{} bytes is too short for a sealed message", bytes.len()),
        });
    };
    let (body, tag) = bytes.split_at(split);
    if !key.verify(key_expr, body, tag) {
        return Err(WireError::BadTag);
    }
    let msg: M = decode_body(M::KIND, body)?;
    check_tick(msg.header(), limits)?;
    msg.within_limits(limits)?;
    Ok(msg)
}

/// Encode the manifest (not sealed: it carries the key).
pub fn encode_manifest(m: &Manifest) -> Result<Vec<u8>, WireError> {
    let mut buf = Vec::new();
    encode_body(m, &mut buf)?;
    Ok(buf)
}

/// Decode and validate a manifest.
pub fn decode_manifest(bytes: &[u8]) -> Result<Manifest, WireError> {
    check_frame(Manifest::KIND, bytes)?;
    let m: Manifest = decode_body(Manifest::KIND, bytes)?;
    m.ensure_from_world()?;
    Ok(m)
}

pub(crate) fn check_tick(header: &Header, limits: &Limits) -> Result<(), WireError> {
    if header.tick > limits.steps {
        return Err(WireError::TickOutOfRange {
            tick: header.tick,
            steps: limits.steps,
        });
    }
    Ok(())
}

/// `last` is set exactly on the run's last tick.
pub(crate) fn check_last(header: &Header, last: bool, limits: &Limits) -> Result<(), WireError> {
    if last != (header.tick == limits.steps) {
        return Err(WireError::LastFlag {
            last,
            tick: header.tick,
            steps: limits.steps,
        });
    }
    Ok(())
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

    const LIMITS: Limits = Limits {
        n_agents: 3,
        steps: 100,
    };
    const KEY: RunKey = RunKey([0x5a; 16]);
    const OBS_1: &str = "enclose/t/obs/1";
    const CMD_2: &str = "enclose/t/cmd/2";

    fn obs(tick: u64) -> Observation {
        Observation {
            seen: None,
            header: Header::new(NodeId::World, tick, tick),
            agents: vec![[0.0, 0.0], [1.0, -2.0], [0.5, 0.25]],
            target: [0.1, 0.2],
            last: tick == LIMITS.steps,
        }
    }

    fn sealed(o: &Observation) -> Vec<u8> {
        encode(o, &KEY, OBS_1).unwrap()
    }

    fn open(bytes: &[u8]) -> Result<Observation, WireError> {
        decode::<Observation>(bytes, &KEY, OBS_1, &LIMITS)
    }

    #[test]
    fn a_sealed_message_opens_only_with_its_key_on_its_key_expression() {
        let good = sealed(&obs(3));
        assert_eq!(open(&good).unwrap(), obs(3));
        assert_eq!(
            decode::<Observation>(&good, &KEY, "enclose/t/obs/2", &LIMITS),
            Err(WireError::BadTag)
        );
        assert_eq!(
            decode::<Observation>(&good, &RunKey([1; 16]), OBS_1, &LIMITS),
            Err(WireError::BadTag)
        );
        // Every single bit flip is caught (the schema byte by the version check).
        for i in 0..good.len() {
            for bit in 0..8 {
                let mut b = good.clone();
                b[i] ^= 1 << bit;
                assert!(open(&b).is_err(), "flip of bit {bit} of byte {i} accepted");
            }
        }
    }

    #[test]
    fn bad_bytes_are_errors() {
        let good = sealed(&obs(3));
        assert_eq!(open(&good[..good.len() - 3]), Err(WireError::BadTag));
        assert!(matches!(open(&good[..5]), Err(WireError::Malformed { .. })));
        let mut trailing = good.clone();
        trailing.push(0);
        assert_eq!(open(&trailing), Err(WireError::BadTag));
        let mut other_schema = good.clone();
        other_schema[0] = 9;
        assert_eq!(open(&other_schema), Err(WireError::WrongSchema { got: 9 }));
        assert!(WireError::WrongSchema { got: 9 }
            .to_string()
            .contains(&format!("expected {SCHEMA_VERSION}")));
        assert!(matches!(
            open(&vec![0u8; MAX_MESSAGE_BYTES + 1]),
            Err(WireError::TooLarge(_))
        ));
        let mut nan = obs(1);
        nan.agents[1][0] = f64::NAN;
        assert_eq!(open(&sealed(&nan)), Err(WireError::NotFinite("agents")));
        let short = Observation {
            seen: None,
            agents: vec![[0.0, 0.0]],
            ..obs(1)
        };
        assert!(matches!(
            open(&sealed(&short)),
            Err(WireError::WrongLength { .. })
        ));
        let from_agent = Observation {
            seen: None,
            header: Header::new(NodeId::Agent(1), 1, 1),
            ..obs(1)
        };
        assert!(matches!(
            open(&sealed(&from_agent)),
            Err(WireError::WrongSender { .. })
        ));
        let out_of_range = Command {
            header: Header::new(NodeId::Agent(3), 1, 1),
            velocity: [0.0, 0.0],
            report: None,
        };
        assert!(matches!(
            decode::<Command>(
                &encode(&out_of_range, &KEY, CMD_2).unwrap(),
                &KEY,
                CMD_2,
                &LIMITS
            ),
            Err(WireError::WrongSender { .. })
        ));
        // Sealed, but with a tick after the run's end or a `last` flag on the wrong tick.
        assert_eq!(
            open(&sealed(&obs(101))),
            Err(WireError::TickOutOfRange {
                tick: 101,
                steps: 100
            })
        );
        let early_last = Observation {
            seen: None,
            last: true,
            ..obs(7)
        };
        assert!(matches!(
            open(&sealed(&early_last)),
            Err(WireError::LastFlag { .. })
        ));
        assert_eq!(open(&sealed(&obs(100))).unwrap(), obs(100));
        // An overlong varint (seq 7 as 0x87 0x00), sealed: one value, one spelling.
        let mut body = encode_body_for_test(&obs(1));
        assert_eq!(body[3], 1);
        body.splice(3..4, [0x81, 0x00]);
        let tag = KEY.tag(OBS_1, &body);
        body.extend_from_slice(&tag);
        assert_eq!(open(&body), Err(WireError::NotCanonical));
        // A huge length prefix for the agents vector, sealed: an error, not an allocation.
        let mut body = encode_body_for_test(&obs(1));
        let at = 4; // schema, sender, tick, seq are one byte each here
        body.splice(at..at + 1, [0xff, 0xff, 0xff, 0xff, 0x0f]);
        let tag = KEY.tag(OBS_1, &body);
        body.extend_from_slice(&tag);
        assert!(matches!(open(&body), Err(WireError::Malformed { .. })));
    }

    fn encode_body_for_test<T: Serialize>(m: &T) -> Vec<u8> {
        let mut b = Vec::new();
        encode_body(m, &mut b).unwrap();
        b
    }

    #[test]
    fn the_manifest_round_trips_unsealed() {
        let m = Manifest {
            header: Header::new(NodeId::World, 4, 0),
            swarm: "t".into(),
            n_agents: 3,
            config_toml: "name = \"t\"".into(),
            run_key: KEY,
        };
        let bytes = encode_manifest(&m).unwrap();
        assert_eq!(decode_manifest(&bytes).unwrap(), m);
        let mut other = bytes.clone();
        other[0] = 1;
        assert_eq!(
            decode_manifest(&other),
            Err(WireError::WrongSchema { got: 1 })
        );
    }

    proptest! {
        #[test]
        fn any_bytes_decode_to_an_error_or_a_valid_message(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
            if let Ok(o) = open(&bytes) { prop_assert!(o.within_limits(&LIMITS).is_ok()) }
            if let Ok(c) = decode::<Command>(&bytes, &KEY, CMD_2, &LIMITS) { prop_assert!(c.within_limits(&LIMITS).is_ok()) }
            if let Ok(s) = decode::<State>(&bytes, &KEY, "enclose/t/state", &LIMITS) { prop_assert!(s.within_limits(&LIMITS).is_ok()) }
            let _ = decode_manifest(&bytes);
        }

        #[test]
        fn any_body_with_a_valid_tag_decodes_to_an_error_or_a_valid_message(body in prop::collection::vec(any::<u8>(), 0..200)) {
            // Sealed garbage: the tag passes, the body must still be validated.
            let mut bytes = body.clone();
            bytes.extend_from_slice(&KEY.tag(OBS_1, &body));
            if let Ok(o) = open(&bytes) { prop_assert!(o.within_limits(&LIMITS).is_ok() && o.header.tick <= LIMITS.steps) }
        }

        #[test]
        fn commands_round_trip(k in 0u32..3, tick in 0u64..=100, seq in any::<u64>(), vx in -1e9..1e9f64, vy in -1e9..1e9f64) {
            let c = Command { header: Header::new(NodeId::Agent(k), tick, seq), velocity: [vx, vy], report: None };
            prop_assert_eq!(decode::<Command>(&encode(&c, &KEY, CMD_2).unwrap(), &KEY, CMD_2, &LIMITS).unwrap(), c);
        }
    }
}
