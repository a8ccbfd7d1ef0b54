//! What the world lets in from the command keys, decided in Zenoh's callback before
//! anything is queued: only commands sealed by this run, on the key of the agent that
//! sent them, for a tick newer than any that agent answered before. Everything else is
//! counted and dropped there, so a flood of bad or replayed messages never fills the
//! world's queue and never pushes a genuine command out of it.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use enclose_core::keys::Keys;
use enclose_core::wire::{Command, Fresh, Limits, Newest, RunKey};
use enclose_node::intake::{owns_key, Rejections, Seal};

/// Counts of what the intake dropped, so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Dropped {
    /// Not a valid command of this run on its owner's key (undecodable, bad tag, invalid,
    /// wrong sender).
    pub rejected: u64,
    /// Genuine but older than the newest command of the same agent (a replay).
    pub stale: u64,
    /// Genuine, for the same tick as the newest command of the same agent.
    pub duplicates: u64,
}

/// The command keys' gate.
#[derive(Debug)]
pub struct CommandIntake {
    seal: Seal,
    newest: Mutex<Vec<Newest>>,
    rejected: Rejections,
    stale: AtomicU64,
    duplicates: AtomicU64,
}

impl CommandIntake {
    /// A gate for a run of `limits.n_agents` agents sealed with `key`.
    pub fn new(key: RunKey, limits: Limits) -> Self {
        Self {
            seal: Seal::new(key, limits),
            newest: Mutex::new(vec![Newest::default(); limits.n_agents]),
            rejected: Rejections::default(),
            stale: AtomicU64::new(0),
            duplicates: AtomicU64::new(0),
        }
    }

    /// Let in `bytes` heard on `key_expr`, or count why not. Returns the agent id and the
    /// command.
    pub fn admit(&self, key_expr: &str, bytes: &[u8]) -> Option<(usize, Command)> {
        let command = match self.seal.open::<Command>(key_expr, bytes) {
            Ok(c) => c,
            Err(e) => return self.reject(key_expr, &e.to_string()),
        };
        let agent_id = match owns_key(command.header.sender, Keys::trailing_id(key_expr)) {
            Ok(k) => k,
            Err(reason) => return self.reject(key_expr, &reason),
        };
        let fresh = match self.newest.lock() {
            Ok(mut n) => n[agent_id].admit(command.header.tick),
            Err(p) => p.into_inner()[agent_id].admit(command.header.tick),
        };
        match fresh {
            Fresh::New => Some((agent_id, command)),
            Fresh::Same => {
                self.duplicates.fetch_add(1, Ordering::Relaxed);
                None
            }
            Fresh::Older => {
                self.stale.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    fn reject<T>(&self, key_expr: &str, reason: &str) -> Option<T> {
        if let Some(n) = self.rejected.count() {
            tracing::warn!(key = key_expr, rejected = n, "rejected a command: {reason}");
        }
        None
    }

    /// What was dropped so far.
    pub fn dropped(&self) -> Dropped {
        Dropped {
            rejected: self.rejected.get(),
            stale: self.stale.load(Ordering::Relaxed),
            duplicates: self.duplicates.load(Ordering::Relaxed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{self, Header, NodeId};

    const KEY: RunKey = RunKey([3; 16]);
    const LIMITS: Limits = Limits {
        n_agents: 3,
        steps: 50,
    };

    fn command(k: u32, tick: u64) -> Command {
        Command {
            header: Header::new(NodeId::Agent(k), tick, tick),
            velocity: [0.5, -0.25],
            report: None,
        }
    }

    #[test]
    fn only_fresh_sealed_commands_on_their_owners_key_get_in() {
        let keys = Keys::new("t").unwrap();
        let intake = CommandIntake::new(KEY, LIMITS);
        let on1 = keys.cmd(1);
        let good = wire::encode(&command(1, 4), &KEY, &on1).unwrap();
        assert_eq!(intake.admit(&on1, &good), Some((1, command(1, 4))));
        // The same bytes again, and an older genuine command: counted, not let in.
        assert_eq!(intake.admit(&on1, &good), None);
        let old = wire::encode(&command(1, 2), &KEY, &on1).unwrap();
        assert_eq!(intake.admit(&on1, &old), None);
        // Agent 1's command moved to agent 2's key: the tag is bound to the key.
        assert_eq!(intake.admit(&keys.cmd(2), &good), None);
        // Sealed for agent 2's key but claiming to be agent 1.
        let forged = wire::encode(&command(1, 9), &KEY, &keys.cmd(2)).unwrap();
        assert_eq!(intake.admit(&keys.cmd(2), &forged), None);
        // Another run's key; a future tick past the run's end; garbage.
        let other_run = wire::encode(&command(1, 9), &RunKey([4; 16]), &on1).unwrap();
        assert_eq!(intake.admit(&on1, &other_run), None);
        let late = wire::encode(&command(1, 51), &KEY, &on1).unwrap();
        assert_eq!(intake.admit(&on1, &late), None);
        assert_eq!(intake.admit(&on1, b"\x02garbage"), None);
        assert_eq!(
            intake.dropped(),
            Dropped {
                rejected: 5,
                stale: 1,
                duplicates: 1
            }
        );
        // None of that moved agent 1's reference: its next genuine command gets in.
        let next = wire::encode(&command(1, 5), &KEY, &on1).unwrap();
        assert_eq!(intake.admit(&on1, &next), Some((1, command(1, 5))));
    }
}
