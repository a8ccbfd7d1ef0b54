//! Byte-level mutations, as a mutation fuzzer makes them.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// One to three mutations of `bytes`: bits flipped, bytes set, cut short, extended, a huge
/// varint spliced in, a stretch duplicated or removed.
pub fn mutate(bytes: &mut Vec<u8>, rng: &mut ChaCha8Rng) {
    for _ in 0..rng.random_range(1..=3) {
        if bytes.is_empty() {
            bytes.push(rng.random());
            continue;
        }
        let len = bytes.len();
        match rng.random_range(0..8) {
            0 => bytes[rng.random_range(0..len)] ^= 1 << rng.random_range(0..8),
            1 => bytes[rng.random_range(0..len)] = rng.random(),
            2 => bytes.truncate(rng.random_range(0..len)),
            3 => bytes.extend((0..rng.random_range(1..=64)).map(|_| rng.random::<u8>())),
            4 => {
                // A varint of 2^35 or more (a length, a tick, an id).
                let at = rng.random_range(0..len);
                let cut = rng.random_range(0..=4usize).min(len - at);
                let mut v = vec![0xff; rng.random_range(5..=10)];
                v.push(rng.random_range(0..0x80));
                bytes.splice(at..at + cut, v);
            }
            5 => {
                let at = rng.random_range(0..len);
                let n = rng.random_range(1..=16usize).min(len - at);
                let piece = bytes[at..at + n].to_vec();
                bytes.splice(at..at, piece);
            }
            6 => {
                let at = rng.random_range(0..len);
                let n = rng.random_range(1..=16usize).min(len - at);
                bytes.drain(at..at + n);
            }
            _ => {
                // A byte that often means something: 0, 1, 0x7f, 0x80, 0xff.
                bytes[rng.random_range(0..len)] =
                    [0x00, 0x01, 0x7f, 0x80, 0xff][rng.random_range(0..5)];
            }
        }
    }
}

/// Random bytes of a random length.
pub fn random_bytes(rng: &mut ChaCha8Rng, max: usize) -> Vec<u8> {
    (0..rng.random_range(0..=max))
        .map(|_| rng.random())
        .collect()
}
