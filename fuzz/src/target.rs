//! One fuzz target per decoder: how to make an input, what the decoder must say of it.

use enclose_core::contracts::status::Status;
use enclose_core::wire::{self, Limits, Message, RunKey, TAG_BYTES};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::gen::{self, Invalid};
use crate::mutate::{mutate, random_bytes};

/// What the decoder must do with an input.
#[derive(Debug, Clone, PartialEq)]
pub enum Expect {
    /// Accept it, decoding to exactly what was encoded.
    Accept,
    /// Reject it.
    Reject,
    /// Either; if accepted, it must be valid and encode back to the same bytes.
    Either,
}

/// What a decoder said.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Accepted, and whether it is what was expected (the encoded value, or bytes that
    /// encode back to themselves).
    Accepted { faithful: bool },
    /// Rejected.
    Rejected,
}

/// A decoder under test.
pub trait Target {
    /// Name in the report.
    fn name(&self) -> &'static str;
    /// One input and what must come of it.
    fn input(&mut self, rng: &mut ChaCha8Rng) -> (Vec<u8>, Expect);
    /// Decode it.
    fn decode(&self, bytes: &[u8]) -> Verdict;
}

type Make<M> = Box<dyn Fn(&mut ChaCha8Rng, &Limits) -> M>;
type MakeBad<M> = Box<dyn Fn(&mut ChaCha8Rng, &Limits, Invalid) -> M>;

/// A sealed message type: `wire::decode` with the run's key on one key expression.
pub struct Sealed<M> {
    name: &'static str,
    key: RunKey,
    on: String,
    limits: Limits,
    valid: Make<M>,
    bad: MakeBad<M>,
    /// The value behind the last `Accept` input, to compare the decoding with.
    expected: std::cell::RefCell<Option<M>>,
}

impl<M: Message + PartialEq> Sealed<M> {
    /// A target for `M` heard on `on`.
    pub fn new(
        name: &'static str,
        on: String,
        limits: Limits,
        valid: Make<M>,
        bad: MakeBad<M>,
    ) -> Self {
        Self {
            name,
            key: RunKey([0x42; 16]),
            on,
            limits,
            valid,
            bad,
            expected: std::cell::RefCell::new(None),
        }
    }

    fn seal_body(&self, mut body: Vec<u8>) -> Vec<u8> {
        let tag = self.key.tag(&self.on, &body);
        body.extend_from_slice(&tag);
        body
    }
}

impl<M: Message + PartialEq> Target for Sealed<M> {
    fn name(&self) -> &'static str {
        self.name
    }

    fn input(&mut self, rng: &mut ChaCha8Rng) -> (Vec<u8>, Expect) {
        *self.expected.borrow_mut() = None;
        let sealed = |m: &M| wire::encode(m, &self.key, &self.on).expect("a valid message encodes");
        match rng.random_range(0..20) {
            // A valid message.
            0..=3 => {
                let m = (self.valid)(rng, &self.limits);
                let b = sealed(&m);
                *self.expected.borrow_mut() = Some(m);
                (b, Expect::Accept)
            }
            // One invalid field, sealed: the tag passes, validation must not.
            4..=7 => {
                let how = gen::invalid(rng);
                (sealed(&(self.bad)(rng, &self.limits, how)), Expect::Reject)
            }
            // A valid message mutated on the way: the tag must catch it.
            8..=11 => {
                let good = sealed(&(self.valid)(rng, &self.limits));
                let mut b = good.clone();
                mutate(&mut b, rng);
                let expect = if b == good {
                    Expect::Either
                } else {
                    Expect::Reject
                };
                (b, expect)
            }
            // A mutated body sealed again (what a buggy process of the run could send):
            // the body decoder itself is under test.
            12..=16 => {
                let mut b = sealed(&(self.valid)(rng, &self.limits));
                b.truncate(b.len() - TAG_BYTES);
                mutate(&mut b, rng);
                (self.seal_body(b), Expect::Either)
            }
            // Random bytes, half of them sealed, some with a plausible first byte.
            17..=18 => {
                let mut b = random_bytes(rng, 1100);
                if rng.random() && !b.is_empty() {
                    b[0] = wire::SCHEMA_VERSION as u8;
                }
                if rng.random() {
                    b = self.seal_body(b);
                }
                (b, Expect::Either)
            }
            // Sealed with another run's key.
            _ => {
                let m = (self.valid)(rng, &self.limits);
                (
                    wire::encode(&m, &RunKey(rng.random()), &self.on).expect("encodes"),
                    Expect::Reject,
                )
            }
        }
    }

    fn decode(&self, bytes: &[u8]) -> Verdict {
        match wire::decode::<M>(bytes, &self.key, &self.on, &self.limits) {
            Ok(m) => {
                let faithful = match &*self.expected.borrow() {
                    Some(e) => *e == m,
                    None => wire::encode(&m, &self.key, &self.on).is_ok_and(|b| b == bytes),
                };
                Verdict::Accepted {
                    faithful: faithful && m.within_limits(&self.limits).is_ok(),
                }
            }
            Err(_) => Verdict::Rejected,
        }
    }
}

/// The manifest (not sealed).
pub struct ManifestTarget {
    limits: Limits,
    expected: Option<wire::Manifest>,
}

impl ManifestTarget {
    /// For a run of `limits`.
    pub fn new(limits: Limits) -> Self {
        Self {
            limits,
            expected: None,
        }
    }
}

impl Target for ManifestTarget {
    fn name(&self) -> &'static str {
        "manifest"
    }

    fn input(&mut self, rng: &mut ChaCha8Rng) -> (Vec<u8>, Expect) {
        self.expected = None;
        let m = gen::manifest(rng, &self.limits);
        let good = wire::encode_manifest(&m).expect("encodes");
        match rng.random_range(0..4) {
            0 => {
                self.expected = Some(m);
                (good, Expect::Accept)
            }
            1 => (random_bytes(rng, 600), Expect::Either),
            _ => {
                let mut b = good;
                mutate(&mut b, rng);
                (b, Expect::Either)
            }
        }
    }

    fn decode(&self, bytes: &[u8]) -> Verdict {
        match wire::decode_manifest(bytes) {
            Ok(m) => Verdict::Accepted {
                faithful: match &self.expected {
                    Some(e) => *e == m,
                    None => {
                        wire::encode_manifest(&m).is_ok_and(|b| b == bytes)
                            && m.ensure_from_world().is_ok()
                    }
                },
            },
            Err(_) => Verdict::Rejected,
        }
    }
}

/// An external target's JSON position.
#[derive(Default)]
pub struct ExternalTarget;

impl Target for ExternalTarget {
    fn name(&self) -> &'static str {
        "external-target"
    }

    fn input(&mut self, rng: &mut ChaCha8Rng) -> (Vec<u8>, Expect) {
        let (text, valid) = gen::target_json(rng);
        let mut b = text.into_bytes();
        match rng.random_range(0..3) {
            0 => (
                b,
                if valid {
                    Expect::Accept
                } else {
                    Expect::Reject
                },
            ),
            1 => {
                mutate(&mut b, rng);
                (b, Expect::Either)
            }
            _ => (random_bytes(rng, 64), Expect::Either),
        }
    }

    fn decode(&self, bytes: &[u8]) -> Verdict {
        match enclose_core::target::parse_external(bytes) {
            Some(p) => Verdict::Accepted {
                faithful: p.x.is_finite() && p.y.is_finite(),
            },
            None => Verdict::Rejected,
        }
    }
}

/// The monitor's JSON status, as `enclose watch` and the launcher read it off the wire.
pub struct StatusTarget {
    /// A status the monitor published, to vary.
    base: Status,
    /// The JSON of the last `Accept` input's status, to compare the decoding with.
    expected: std::cell::RefCell<Option<Vec<u8>>>,
}

impl StatusTarget {
    /// Varying the published fixture.
    pub fn new() -> Self {
        let base = Status::decode(STATUS_FIXTURE.as_bytes()).expect("the fixture is a status");
        Self {
            base,
            expected: std::cell::RefCell::new(None),
        }
    }
}

/// A status the monitor published (core's contract fixture).
const STATUS_FIXTURE: &str = include_str!("../../core/src/contracts/testdata/status.json");

impl Target for StatusTarget {
    fn name(&self) -> &'static str {
        "status"
    }

    fn input(&mut self, rng: &mut ChaCha8Rng) -> (Vec<u8>, Expect) {
        let status = gen::status(rng, &self.base);
        let b = serde_json::to_vec(&status).expect("a status serialises");
        *self.expected.borrow_mut() = None;
        match rng.random_range(0..4) {
            0 => {
                *self.expected.borrow_mut() = Some(b.clone());
                (b, Expect::Accept)
            }
            1 => (gen::bad_status_json(rng, &b), Expect::Reject),
            2 => {
                let mut b = b;
                mutate(&mut b, rng);
                (b, Expect::Either)
            }
            _ => (random_bytes(rng, 256), Expect::Either),
        }
    }

    fn decode(&self, bytes: &[u8]) -> Verdict {
        match Status::decode(bytes) {
            Ok(s) => {
                let again = serde_json::to_vec(&s).expect("a status serialises");
                Verdict::Accepted {
                    faithful: match &*self.expected.borrow() {
                        Some(e) => *e == again,
                        // Anything accepted reads back as itself once written.
                        None => Status::decode(&again)
                            .is_ok_and(|t| serde_json::to_vec(&t).is_ok_and(|b| b == again)),
                    },
                }
            }
            Err(_) => Verdict::Rejected,
        }
    }
}
