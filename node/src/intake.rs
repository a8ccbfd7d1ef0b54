//! What every intake shares: the first check of a message heard in Zenoh's callback (sealed
//! by this run on the key it came by, within the run's limits), the rule that a sender owns
//! its key, and counting what is rejected without flooding the log. Each process's own
//! admission rules (freshness, asking again, relayed telemetry) stay in its crate.

use std::sync::atomic::{AtomicU64, Ordering};

use enclose_core::wire::{self, Limits, Message, NodeId, RunKey, WireError};

/// How often a stream of rejections is logged: the first few, then every hundredth.
#[inline]
pub fn worth_logging(count: u64) -> bool {
    count <= 5 || count % 100 == 0
}

/// What a message of this run must carry to be let in: the run key's seal over the key
/// expression it came by, and a tick and agent ids within the run's limits.
#[derive(Debug, Clone, Copy)]
pub struct Seal {
    key: RunKey,
    limits: Limits,
}

impl Seal {
    /// The seal of a run sealed with `key`, bounded by `limits`.
    pub fn new(key: RunKey, limits: Limits) -> Self {
        Self { key, limits }
    }

    /// The run's limits.
    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// Decode `bytes` heard on `key_expr` as a `T` of this run ([`wire::decode`]: size,
    /// schema, tag, canonical body, limits).
    #[inline]
    pub fn open<T: Message>(&self, key_expr: &str, bytes: &[u8]) -> Result<T, WireError> {
        wire::decode(bytes, &self.key, key_expr, &self.limits)
    }
}

/// The agent whose key a message came by (`key_agent`, none when the key names no agent),
/// when `sender` is that agent: an agent puts on its own key only. The reason, for the
/// log, when it is not.
#[inline]
pub fn owns_key(sender: NodeId, key_agent: Option<usize>) -> Result<usize, String> {
    match key_agent {
        Some(k) if sender == NodeId::Agent(k as u32) => Ok(k),
        _ => Err(format!("sender {sender} does not own this key")),
    }
}

/// A count of rejections, shared by Zenoh's callbacks and whoever reads it.
#[derive(Debug, Default)]
pub struct Rejections(AtomicU64);

impl Rejections {
    /// Count one; the count so far when this one is worth logging ([`worth_logging`]).
    #[inline]
    pub fn count(&self) -> Option<u64> {
        let n = self.0.fetch_add(1, Ordering::Relaxed) + 1;
        worth_logging(n).then_some(n)
    }

    /// How many so far.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{Command, Header};

    #[test]
    fn the_first_five_then_every_hundredth_rejection_is_logged() {
        let r = Rejections::default();
        let logged: Vec<u64> = (0..300).filter_map(|_| r.count()).collect();
        assert_eq!(logged, [1, 2, 3, 4, 5, 100, 200, 300]);
        assert_eq!(r.get(), 300);
    }

    #[test]
    fn a_seal_opens_what_this_run_sealed_on_that_key_only() {
        let seal = Seal::new(
            RunKey([7; 16]),
            Limits {
                n_agents: 2,
                steps: 9,
            },
        );
        let command = Command {
            header: Header::new(NodeId::Agent(1), 3, 3),
            velocity: [0.25, -0.5],
            report: None,
        };
        let bytes = wire::encode(&command, &RunKey([7; 16]), "k/1").unwrap();
        assert_eq!(seal.open::<Command>("k/1", &bytes).unwrap(), command);
        assert!(seal.open::<Command>("k/0", &bytes).is_err());
        let other = wire::encode(&command, &RunKey([8; 16]), "k/1").unwrap();
        assert!(seal.open::<Command>("k/1", &other).is_err());
        assert_eq!(owns_key(command.header.sender, Some(1)), Ok(1));
        for other in [Some(0), None] {
            let e = owns_key(command.header.sender, other).unwrap_err();
            assert!(e.contains("does not own this key"), "{e}");
        }
    }
}
