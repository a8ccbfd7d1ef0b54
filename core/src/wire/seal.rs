//! Message integrity and origin: every message of a run (but the manifest) ends with a
//! 16-byte tag, keyed BLAKE2b over the key expression it is published on and its body,
//! under the run's key.
//!
//! The world draws the [`RunKey`] at start and serves it in the manifest; a process learns
//! it when it joins. A receiver verifies the tag against the key expression it heard the
//! message on, before it parses the body. So a message that was altered in transit
//! (corrupted, truncated, extended, bit-flipped, spliced), moved to another key (agent 1's
//! observation published on `obs/2`), or built by a process that never joined this run (a
//! buggy client, a stray process of an earlier run with the same swarm name, a fuzzer) is
//! rejected before anything reads it. What the tag cannot stop, and what the secure profile
//! (ACLs) is for: a process that joins the run on purpose, reads the key from the manifest
//! and signs forged messages with it. See ARCHITECTURE.md, "Threat model".
//!
//! The tag is `BLAKE2b(key = run key, digest_size = 16)` of
//! `key_expr bytes || 0x00 || body`, the same as Python's
//! `hashlib.blake2b(key_expr.encode() + b"\0" + body, key=run_key, digest_size=16)`.

use blake2::digest::consts::U16;
use blake2::digest::{KeyInit, Mac};
use serde::{Deserialize, Serialize};

/// Bytes of the tag at the end of every sealed message.
pub const TAG_BYTES: usize = 16;

type Blake2bMac128 = blake2::Blake2bMac<U16>;

/// The secret of one run, drawn by the world at start, carried by the manifest.
#[derive(Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct RunKey(pub [u8; 16]);

impl std::fmt::Debug for RunKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the key itself in a log: its fingerprint is enough to tell two runs apart.
        write!(f, "RunKey({})", self.fingerprint())
    }
}

impl RunKey {
    /// A fresh key from the operating system's randomness.
    pub fn random() -> Self {
        use rand::RngCore;
        // rand's thread generator: a CSPRNG seeded from the operating system.
        let mut bytes = [0u8; 16];
        rand::rng().fill_bytes(&mut bytes);
        Self(bytes)
    }

    /// Eight hex digits that name the key without revealing it (for logs).
    pub fn fingerprint(&self) -> String {
        let t = self.tag("fingerprint", &[]);
        t[..4].iter().map(|b| format!("{b:02x}")).collect()
    }

    fn mac(&self, key_expr: &str, body: &[u8]) -> Blake2bMac128 {
        let mut mac = <Blake2bMac128 as KeyInit>::new_from_slice(&self.0)
            .expect("a 16-byte key is a valid BLAKE2b key");
        mac.update(key_expr.as_bytes());
        mac.update(&[0]);
        mac.update(body);
        mac
    }

    /// The tag of `body` published on `key_expr`.
    pub fn tag(&self, key_expr: &str, body: &[u8]) -> [u8; TAG_BYTES] {
        self.mac(key_expr, body).finalize().into_bytes().into()
    }

    /// Whether `tag` is the tag of `body` on `key_expr` (constant time).
    pub fn verify(&self, key_expr: &str, body: &[u8], tag: &[u8]) -> bool {
        self.mac(key_expr, body).verify_slice(tag).is_ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tag_binds_key_expression_body_and_key() {
        let k = RunKey([7; 16]);
        let t = k.tag("enclose/a/obs/1", b"body");
        assert!(k.verify("enclose/a/obs/1", b"body", &t));
        assert!(!k.verify("enclose/a/obs/2", b"body", &t));
        assert!(!k.verify("enclose/a/obs/1", b"bodz", &t));
        assert!(!RunKey([8; 16]).verify("enclose/a/obs/1", b"body", &t));
        assert!(!k.verify("enclose/a/obs/1", b"body", &t[..15]));
        // The separator keeps "ab" + "c" apart from "a" + "bc".
        assert_ne!(k.tag("ab", b"c"), k.tag("a", b"bc"));
    }

    #[test]
    fn the_tag_is_keyed_blake2b_128() {
        // Pinned against Python's hashlib:
        //   hashlib.blake2b(b"enclose/s/cmd/0\x00" + bytes(range(8)),
        //                   key=bytes(range(16)), digest_size=16).hexdigest()
        let k = RunKey(core::array::from_fn(|i| i as u8));
        let body: Vec<u8> = (0..8).collect();
        let hex: String = k
            .tag("enclose/s/cmd/0", &body)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(hex, PYTHON_BLAKE2B_VECTOR);
    }

    /// What Python printed (see the test above).
    const PYTHON_BLAKE2B_VECTOR: &str = "8ad4580a88cc6770ac2a1c4a879a14e9";

    #[test]
    fn debug_never_shows_the_key() {
        let k = RunKey([0xab; 16]);
        let shown = format!("{k:?}");
        assert!(
            !shown.contains("ab, ab") && !shown.contains("abab"),
            "{shown}"
        );
    }
}
