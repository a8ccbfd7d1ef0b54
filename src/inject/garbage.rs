//! The generated varieties of bad bytes: each is built from scratch for one key and must be
//! rejected by that key's receiver. Those that test the validation behind the tag (NaN,
//! infinity, ids out of range, another sender, a huge length prefix) are sealed with the
//! run's key, as a buggy process that joined the run would send them; the others are not
//! even sealed.

use anyhow::{bail, Result};
use enclose_core::faults::Garbage;
use enclose_core::wire::{
    self, Command, Header, Limits, NodeId, Observation, RunKey, SCHEMA_VERSION, TAG_BYTES,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Aim;

/// What a generator needs to know of the run.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// The run's key.
    pub key: &'a RunKey,
    /// Its limits.
    pub limits: Limits,
}

impl Run<'_> {
    fn seal<M: wire::Message>(&self, m: &M, on: &str) -> Result<Vec<u8>> {
        Ok(wire::encode(m, self.key, on)?)
    }
}

/// A message an honest node would send now on `aim`'s key of agent `k`, carrying `nan`.
fn genuine(run: &Run, aim: Aim, on: &str, tick: u64, nan: f64) -> Result<Vec<u8>> {
    let (n, k) = (run.limits.n_agents, aim.agent());
    match aim {
        Aim::Obs(_) => run.seal(
            &Observation {
                seen: None,
                header: Header::new(NodeId::World, tick, tick),
                agents: vec![[nan, 0.5]; n],
                target: [0.25, nan],
                last: tick == run.limits.steps,
            },
            on,
        ),
        _ => run.seal(
            &Command {
                header: Header::new(NodeId::Agent(k as u32), tick, tick),
                velocity: [nan, 0.1],
                report: None,
            },
            on,
        ),
    }
}

/// A genuine header, then a sequence length of 2^40 and a few bytes, sealed (a receiver
/// that believed the length would allocate for 2^40 elements).
fn huge_length(run: &Run, aim: Aim, on: &str, tick: u64, rng: &mut ChaCha8Rng) -> Result<Vec<u8>> {
    let k = aim.agent();
    let empty = run.seal(
        &Observation {
            seen: None,
            header: Header::new(
                match aim {
                    Aim::Obs(_) => NodeId::World,
                    _ => NodeId::Agent(k as u32),
                },
                tick,
                tick,
            ),
            agents: Vec::new(),
            target: [0.0, 0.0],
            last: false,
        },
        on,
    )?;
    // agents (1 byte: 0) + target (16) + last (1) + the tag follow the header.
    let mut body = empty[..empty.len() - 18 - TAG_BYTES].to_vec();
    body.extend_from_slice(&[0x80, 0x80, 0x80, 0x80, 0x80, 0x20]);
    body.extend((0..32).map(|_| rng.random::<u8>()));
    let tag = run.key.tag(on, &body);
    body.extend_from_slice(&tag);
    Ok(body)
}

/// Bytes of one generated variety (not `Replay`, not `Mutated`) for `aim`'s key `on`.
pub fn garbage(
    variety: Garbage,
    run: &Run,
    aim: Aim,
    on: &str,
    tick: u64,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<u8>> {
    let (n, k) = (run.limits.n_agents, aim.agent());
    Ok(match variety {
        Garbage::RandomBytes => {
            let len = rng.random_range(1..96);
            (0..len).map(|_| rng.random()).collect()
        }
        Garbage::Truncated => {
            let mut b = genuine(run, aim, on, tick, 1.0)?;
            b.truncate(b.len() / 2);
            b
        }
        Garbage::WrongSchema => {
            let mut b = genuine(run, aim, on, tick, 1.0)?;
            // The schema version is the first field, a one-byte varint for small values.
            debug_assert_eq!(b[0] as u16, SCHEMA_VERSION);
            b[0] = 0x63;
            b
        }
        Garbage::HugeLength => huge_length(run, aim, on, tick, rng)?,
        Garbage::Nan => genuine(run, aim, on, tick, f64::NAN)?,
        Garbage::Infinite => genuine(run, aim, on, tick, f64::INFINITY)?,
        Garbage::OutOfRangeId => match aim {
            Aim::Obs(_) => run.seal(
                &zero_observation(Header::new(NodeId::Agent(n as u32 + 7), tick, tick), n),
                on,
            )?,
            _ => run.seal(
                &Command {
                    header: Header::new(NodeId::Agent(n as u32 + 7), tick, tick),
                    velocity: [0.0, 0.0],
                    report: None,
                },
                on,
            )?,
        },
        Garbage::WrongSender => {
            let other = NodeId::Agent(((k + 1) % n.max(2)) as u32);
            match aim {
                // Only the world may send observations.
                Aim::Obs(_) => run.seal(
                    &zero_observation(Header::new(NodeId::Agent(k as u32), tick, tick), n),
                    on,
                )?,
                _ => run.seal(
                    &Command {
                        header: Header::new(other, tick, tick),
                        velocity: [0.0, 0.0],
                        report: None,
                    },
                    on,
                )?,
            }
        }
        Garbage::Replay | Garbage::Mutated => {
            bail!(
                "a {} is made from a captured message, not generated",
                variety.name()
            )
        }
    })
}

/// An observation of `n` zero entries under `header` (its sender is what is wrong with it).
fn zero_observation(header: Header, n: usize) -> Observation {
    Observation {
        header,
        agents: vec![[0.0, 0.0]; n],
        seen: None,
        target: [0.0, 0.0],
        last: false,
    }
}
