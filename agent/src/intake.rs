//! What an agent lets in from its observation key, decided in Zenoh's callback before
//! anything is queued: only observations sealed by this run's world for this agent's key,
//! for a tick within the run and after the last one it answered. Everything else is
//! counted as rejected and dropped there, so no message from outside the run reaches the
//! answering thread, a flood never fills its queue, and nothing but a genuine observation
//! moves the agent's reference tick.

use std::sync::atomic::{AtomicU64, Ordering};

use enclose_core::wire::{self, Limits, Observation, RunKey};

/// How often a stream of rejections is logged: the first few, then every hundredth.
pub fn worth_logging(count: u64) -> bool {
    count <= 5 || count % 100 == 0
}

/// The observation key's gate.
#[derive(Debug)]
pub struct ObservationIntake {
    agent_id: usize,
    key: RunKey,
    key_expr: String,
    limits: Limits,
    /// The last tick answered, plus one (0: none yet).
    answered: AtomicU64,
    rejected: AtomicU64,
}

impl ObservationIntake {
    /// A gate for agent `agent_id`'s observations on `key_expr`, sealed with `key`.
    pub fn new(agent_id: usize, key: RunKey, key_expr: String, limits: Limits) -> Self {
        Self {
            agent_id,
            key,
            key_expr,
            limits,
            answered: AtomicU64::new(0),
            rejected: AtomicU64::new(0),
        }
    }

    /// Let in `bytes` heard on our key, or count why not.
    pub fn admit(&self, bytes: &[u8]) -> Option<Observation> {
        let obs: Observation = match wire::decode(bytes, &self.key, &self.key_expr, &self.limits) {
            Ok(o) => o,
            Err(e) => return self.reject(None, &format!("dropped an observation: {e}")),
        };
        if !self.is_fresh(obs.header.tick) {
            return self.reject(
                Some(obs.header.tick),
                "dropped an observation not newer than one already answered (a replay, duplicate or reordered message)",
            );
        }
        Some(obs)
    }

    /// Whether `tick` is after the last tick answered.
    pub fn is_fresh(&self, tick: u64) -> bool {
        tick.checked_add(1)
            .is_some_and(|t| t > self.answered.load(Ordering::Acquire))
    }

    /// Mark `tick` answered: nothing older or equal gets in from now on.
    pub fn answered(&self, tick: u64) {
        self.answered
            .fetch_max(tick.saturating_add(1), Ordering::AcqRel);
    }

    /// Let the last tick answered in once more (the world's token went: our command for it
    /// may have been lost with the router, and a lockstep world sends that tick's
    /// observation again when it is back). Answering it closes it again.
    pub fn reopen_last(&self) {
        let _ = self
            .answered
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |a| {
                Some(a.saturating_sub(1))
            });
    }

    /// Count one rejection the answering thread made (a stale one from the same batch).
    pub fn reject<T>(&self, tick: Option<u64>, what: &str) -> Option<T> {
        let n = self.rejected.fetch_add(1, Ordering::Relaxed) + 1;
        if worth_logging(n) {
            tracing::warn!(agent_id = self.agent_id, ?tick, rejected = n, "{what}");
        }
        None
    }

    /// Observations rejected so far.
    pub fn rejected(&self) -> u64 {
        self.rejected.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{Header, NodeId};

    const KEY: RunKey = RunKey([9; 16]);
    const LIMITS: Limits = Limits {
        n_agents: 2,
        steps: 10,
    };
    const ON: &str = "enclose/t/obs/1";

    fn obs(tick: u64) -> Observation {
        Observation {
            header: Header::new(NodeId::World, tick, tick),
            agents: vec![[1.0, 0.0], [0.0, 0.0]],
            target: [0.5, 0.5],
            last: tick == LIMITS.steps,
        }
    }

    #[test]
    fn no_message_from_outside_the_run_moves_the_reference() {
        let gate = ObservationIntake::new(1, KEY, ON.into(), LIMITS);
        // A well-formed observation of tick 9 sealed with another key (or none), or moved
        // from agent 0's key: rejected, and tick 3 still gets in afterwards.
        let other_run = wire::encode(&obs(9), &RunKey([1; 16]), ON).unwrap();
        assert!(gate.admit(&other_run).is_none());
        let moved = wire::encode(&obs(9), &KEY, "enclose/t/obs/0").unwrap();
        assert!(gate.admit(&moved).is_none());
        let mut flipped = wire::encode(&obs(9), &KEY, ON).unwrap();
        flipped[3] ^= 0x40;
        assert!(gate.admit(&flipped).is_none());
        let genuine = wire::encode(&obs(3), &KEY, ON).unwrap();
        assert_eq!(gate.admit(&genuine), Some(obs(3)));
        gate.answered(3);
        // A replay of what was answered is not fresh; the next tick is.
        assert!(gate.admit(&genuine).is_none());
        let next = wire::encode(&obs(4), &KEY, ON).unwrap();
        assert_eq!(gate.admit(&next), Some(obs(4)));
        assert_eq!(gate.rejected(), 4);
        // The run's last tick is answerable, nothing after it exists.
        gate.answered(10);
        assert!(!gate.is_fresh(10) && !gate.is_fresh(u64::MAX));
    }

    /// After the world's token went, the last tick answered gets in once more, and only
    /// once; nothing older does.
    #[test]
    fn reopening_lets_the_last_tick_in_once_more() {
        let gate = ObservationIntake::new(1, KEY, ON.into(), LIMITS);
        let three = wire::encode(&obs(3), &KEY, ON).unwrap();
        let four = wire::encode(&obs(4), &KEY, ON).unwrap();
        gate.answered(3);
        gate.answered(4);
        assert!(gate.admit(&four).is_none());
        gate.reopen_last();
        assert!(gate.admit(&three).is_none());
        assert_eq!(gate.admit(&four), Some(obs(4)));
        gate.answered(4);
        assert!(gate.admit(&four).is_none());
        assert_eq!(gate.rejected(), 3);
        // Before anything was answered there is nothing to reopen.
        let fresh = ObservationIntake::new(1, KEY, ON.into(), LIMITS);
        fresh.reopen_last();
        assert_eq!(fresh.admit(&three), Some(obs(3)));
    }
}
