//! What an agent lets in from its observation key, decided in Zenoh's callback before
//! anything is answered: only observations sealed by this run's world for this agent's key,
//! for a tick within the run and after the last one it answered, or the world asking again
//! for that last tick. Everything else is counted as rejected and dropped there, so no
//! message from outside the run reaches the answering code and nothing but a genuine
//! observation moves the agent's reference tick.
//!
//! **Asking again.** A lockstep world that has waited a while for a command sends the
//! tick's observation again, with a higher `seq` ([`crate`]'s responder then puts the same
//! command once more: the first may have been dropped on the way, by a router's full
//! queue or with the router itself). A copy of a message it already had (the same `seq`: a
//! duplicate on the way, a replay) is not asking again: it is rejected.

use std::sync::Mutex;

use enclose_core::wire::{Header, Limits, Observation, RunKey};
use enclose_node::intake::{Rejections, Seal};

/// An observation the intake let in.
#[derive(Debug, Clone, PartialEq)]
pub enum Admitted {
    /// For a tick after the last one answered: answer it.
    New(Observation),
    /// The last tick answered once more, with a higher `seq` than any heard for it: the
    /// world asks again, put the same command again.
    Again(Observation),
}

/// The last observation answered: its tick, plus one (0: none yet), and the highest `seq`
/// heard for that tick.
#[derive(Debug, Default, Clone, Copy)]
struct Answered {
    next: u64,
    seq: u64,
}

/// The observation key's gate.
#[derive(Debug)]
pub struct ObservationIntake {
    agent_id: usize,
    seal: Seal,
    key_expr: String,
    answered: Mutex<Answered>,
    rejected: Rejections,
}

impl ObservationIntake {
    /// A gate for agent `agent_id`'s observations on `key_expr`, sealed with `key`.
    pub fn new(agent_id: usize, key: RunKey, key_expr: String, limits: Limits) -> Self {
        Self {
            agent_id,
            seal: Seal::new(key, limits),
            key_expr,
            answered: Mutex::new(Answered::default()),
            rejected: Rejections::default(),
        }
    }

    fn answered_mut(&self) -> std::sync::MutexGuard<'_, Answered> {
        self.answered.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Let in `bytes` heard on our key, or count why not.
    pub fn admit(&self, bytes: &[u8]) -> Option<Admitted> {
        let obs: Observation = match self.seal.open(&self.key_expr, bytes) {
            Ok(o) => o,
            Err(e) => return self.reject(None, &format!("dropped an observation: {e}")),
        };
        let Header { tick, seq, .. } = obs.header;
        let mut answered = self.answered_mut();
        match tick.checked_add(1) {
            Some(t) if t > answered.next => Some(Admitted::New(obs)),
            Some(t) if t == answered.next && seq > answered.seq => {
                answered.seq = seq;
                Some(Admitted::Again(obs))
            }
            _ => {
                drop(answered);
                self.reject(
                    Some(tick),
                    "dropped an observation not newer than one already answered (a replay, duplicate or reordered message)",
                )
            }
        }
    }

    /// Mark the observation with `header` answered: nothing older gets in from now on, and
    /// its tick only with a higher `seq`.
    pub fn answered(&self, header: &Header) {
        let mut answered = self.answered_mut();
        let next = header.tick.saturating_add(1);
        if next > answered.next {
            *answered = Answered {
                next,
                seq: header.seq,
            };
        }
    }

    /// Count one rejection.
    pub fn reject<T>(&self, tick: Option<u64>, what: &str) -> Option<T> {
        if let Some(n) = self.rejected.count() {
            tracing::warn!(agent_id = self.agent_id, ?tick, rejected = n, "{what}");
        }
        None
    }

    /// Observations rejected so far.
    pub fn rejected(&self) -> u64 {
        self.rejected.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{self, NodeId};

    const KEY: RunKey = RunKey([9; 16]);
    const LIMITS: Limits = Limits {
        n_agents: 2,
        steps: 10,
    };
    const ON: &str = "enclose/t/obs/1";

    fn obs_seq(tick: u64, seq: u64) -> Observation {
        Observation {
            seen: None,
            header: Header::new(NodeId::World, tick, seq),
            agents: vec![[1.0, 0.0], [0.0, 0.0]],
            target: [0.5, 0.5],
            last: tick == LIMITS.steps,
        }
    }

    fn obs(tick: u64) -> Observation {
        obs_seq(tick, tick)
    }

    fn sealed(o: &Observation) -> Vec<u8> {
        wire::encode(o, &KEY, ON).unwrap()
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
        let mut flipped = sealed(&obs(9));
        flipped[3] ^= 0x40;
        assert!(gate.admit(&flipped).is_none());
        let genuine = sealed(&obs(3));
        assert_eq!(gate.admit(&genuine), Some(Admitted::New(obs(3))));
        gate.answered(&obs(3).header);
        // A replay of what was answered is not fresh; the next tick is.
        assert!(gate.admit(&genuine).is_none());
        let next = sealed(&obs(4));
        assert_eq!(gate.admit(&next), Some(Admitted::New(obs(4))));
        assert_eq!(gate.rejected(), 4);
        // The run's last tick is answerable, nothing after it exists.
        gate.answered(&obs(10).header);
        assert!(gate.admit(&sealed(&obs(10))).is_none());
    }

    /// The world asking again (the tick answered, a higher seq) gets in once per seq; a
    /// copy of any message already heard, or an older tick asked again, does not.
    #[test]
    fn the_world_asking_again_gets_in_and_copies_do_not() {
        let gate = ObservationIntake::new(1, KEY, ON.into(), LIMITS);
        // Nothing answered yet: tick 0 is new, whatever its seq.
        assert_eq!(
            gate.admit(&sealed(&obs_seq(0, 5))),
            Some(Admitted::New(obs_seq(0, 5)))
        );
        gate.answered(&obs(3).header);
        assert!(gate.admit(&sealed(&obs(3))).is_none(), "a copy");
        let asked = sealed(&obs_seq(3, 4));
        assert_eq!(gate.admit(&asked), Some(Admitted::Again(obs_seq(3, 4))));
        assert!(gate.admit(&asked).is_none(), "a copy of the asking again");
        assert_eq!(
            gate.admit(&sealed(&obs_seq(3, 6))),
            Some(Admitted::Again(obs_seq(3, 6)))
        );
        assert!(
            gate.admit(&sealed(&obs_seq(3, 5))).is_none(),
            "an older ask"
        );
        assert!(
            gate.admit(&sealed(&obs_seq(2, 9))).is_none(),
            "an older tick"
        );
        assert_eq!(gate.rejected(), 4);
        // Answering the next tick starts its own count.
        gate.answered(&obs(4).header);
        assert!(gate.admit(&sealed(&obs_seq(3, 7))).is_none());
        assert_eq!(
            gate.admit(&sealed(&obs_seq(4, 5))),
            Some(Admitted::Again(obs_seq(4, 5)))
        );
    }
}
