//! The `mutated` variety: a genuine message captured off the wire, changed the way a
//! mutation fuzzer changes it. Byte-level: bits flipped, bytes set, cut short, extended,
//! a huge varint spliced in. Field-level: decoded, one field changed (a future tick,
//! `u64::MAX`, the `last` flag flipped, another sender, another sequence number) and encoded
//! again under the *original* tag; sealed with another run's key; or published unchanged
//! on another agent's key. Never re-sealed with this run's key.

use anyhow::{Context, Result};
use enclose_core::wire::{
    self, Command, Header, Limits, Message, NodeId, Observation, RunKey, State, TAG_BYTES,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The kind of a captured message, for the field-level mutations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// An observation.
    Obs,
    /// A command.
    Cmd,
    /// The truth.
    State,
}

/// How a message was mutated (for the counts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Mutation {
    /// 1 to 3 bits flipped.
    BitFlip,
    /// 1 to 3 bytes set to other values.
    ByteSet,
    /// Cut short.
    Truncate,
    /// Bytes appended.
    Extend,
    /// A huge varint spliced in.
    HugeVarint,
    /// A field changed, the original tag kept.
    Field,
    /// Sealed with another run's key.
    OtherRun,
    /// Unchanged, on another agent's key.
    OtherKey,
}

impl Mutation {
    /// Name for the counts.
    pub fn name(self) -> &'static str {
        match self {
            Mutation::BitFlip => "bit-flip",
            Mutation::ByteSet => "byte-set",
            Mutation::Truncate => "truncate",
            Mutation::Extend => "extend",
            Mutation::HugeVarint => "huge-varint",
            Mutation::Field => "field",
            Mutation::OtherRun => "other-run",
            Mutation::OtherKey => "other-key",
        }
    }
}

/// A mutated message: its bytes and the key expression to publish them on.
#[derive(Debug, Clone)]
pub struct Mutant {
    /// Bytes.
    pub bytes: Vec<u8>,
    /// Where to publish them (the captured key, or another agent's for `OtherKey`).
    pub on: String,
    /// What was done.
    pub how: Mutation,
}

/// One mutation of `genuine` (a message heard on `on`), published on `on` or, for
/// [`Mutation::OtherKey`], on `other_key` if one is given.
pub fn mutate(
    kind: Kind,
    genuine: &[u8],
    on: &str,
    other_key: Option<&str>,
    key: &RunKey,
    limits: &Limits,
    rng: &mut ChaCha8Rng,
) -> Result<Mutant> {
    let mut b = genuine.to_vec();
    let pick = rng.random_range(0..if other_key.is_some() { 8 } else { 7 });
    let how = match pick {
        0 => {
            for _ in 0..rng.random_range(1..=3) {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
            Mutation::BitFlip
        }
        1 => {
            for _ in 0..rng.random_range(1..=3) {
                let i = rng.random_range(0..b.len());
                b[i] = b[i].wrapping_add(rng.random_range(1..=255));
            }
            Mutation::ByteSet
        }
        2 => {
            b.truncate(rng.random_range(0..b.len()));
            Mutation::Truncate
        }
        3 => {
            b.extend((0..rng.random_range(1..=32)).map(|_| rng.random::<u8>()));
            Mutation::Extend
        }
        4 => {
            // A varint of 2^35 or more, over a random stretch of the body.
            let at = rng.random_range(1..b.len().saturating_sub(TAG_BYTES).max(2));
            let cut = rng.random_range(0..=4usize).min(b.len() - at);
            let mut varint = vec![0xff; rng.random_range(5..=9)];
            varint.push(rng.random_range(1..0x80));
            b.splice(at..at + cut, varint);
            Mutation::HugeVarint
        }
        5 => {
            b = field(kind, genuine, on, key, limits, rng)?;
            Mutation::Field
        }
        6 => {
            let other = RunKey(rng.random());
            b = reseal(kind, genuine, on, key, limits, &other)?;
            Mutation::OtherRun
        }
        _ => {
            return Ok(Mutant {
                bytes: b,
                on: other_key.expect("drawn only with another key").to_string(),
                how: Mutation::OtherKey,
            })
        }
    };
    Ok(Mutant {
        bytes: b,
        on: on.to_string(),
        how,
    })
}

/// A new header: a future tick, `u64::MAX`, another sender or another sequence number.
fn mutate_header(h: &mut Header, limits: &Limits, rng: &mut ChaCha8Rng) {
    match rng.random_range(0..5) {
        0 => h.tick = h.tick.saturating_add(rng.random_range(1..=100)),
        1 => h.tick = u64::MAX,
        2 => {
            h.sender = match h.sender {
                NodeId::World => NodeId::Agent(rng.random_range(0..limits.n_agents as u32)),
                NodeId::Agent(k) => NodeId::Agent(
                    (k + rng.random_range(1..=limits.n_agents as u32))
                        % (limits.n_agents as u32 + 1),
                ),
                NodeId::Monitor => NodeId::World,
            }
        }
        3 => h.tick = h.tick.saturating_sub(rng.random_range(1..=5)),
        _ => h.seq = h.seq.wrapping_add(rng.random_range(1..=1000)),
    }
}

/// Decode, change one field, encode again under the original tag.
fn field(
    kind: Kind,
    genuine: &[u8],
    on: &str,
    key: &RunKey,
    limits: &Limits,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<u8>> {
    let flip_last = rng.random_bool(0.25);
    let tag = &genuine[genuine.len() - TAG_BYTES..];
    let mut out = match kind {
        Kind::Obs => {
            let mut m: Observation = open(genuine, key, on, limits)?;
            if flip_last {
                m.last = !m.last;
            } else {
                mutate_header(&mut m.header, limits, rng);
            }
            wire::encode(&m, key, on)?
        }
        Kind::State => {
            let mut m: State = open(genuine, key, on, limits)?;
            if flip_last {
                m.last = !m.last;
            } else {
                mutate_header(&mut m.header, limits, rng);
            }
            wire::encode(&m, key, on)?
        }
        Kind::Cmd => {
            let mut m: Command = open(genuine, key, on, limits)?;
            mutate_header(&mut m.header, limits, rng);
            wire::encode(&m, key, on)?
        }
    };
    // The body changed; the tag stays the genuine one: what a fuzzer without the key makes.
    let body = out.len() - TAG_BYTES;
    out[body..].copy_from_slice(tag);
    Ok(out)
}

/// The same message, sealed with `other` (a process of another run).
fn reseal(
    kind: Kind,
    genuine: &[u8],
    on: &str,
    key: &RunKey,
    limits: &Limits,
    other: &RunKey,
) -> Result<Vec<u8>> {
    Ok(match kind {
        Kind::Obs => wire::encode(&open::<Observation>(genuine, key, on, limits)?, other, on)?,
        Kind::State => wire::encode(&open::<State>(genuine, key, on, limits)?, other, on)?,
        Kind::Cmd => wire::encode(&open::<Command>(genuine, key, on, limits)?, other, on)?,
    })
}

fn open<M: Message>(bytes: &[u8], key: &RunKey, on: &str, limits: &Limits) -> Result<M> {
    wire::decode(bytes, key, on, limits)
        .with_context(|| format!("a captured {} does not decode", M::KIND))
}
