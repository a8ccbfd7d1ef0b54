//! Where the injector aims: which key a message is for, which process must reject it, and
//! whether our own decoder rejects it as that process will.

use enclose_core::faults::Garbage;
use enclose_core::keys::{Keys, Topic};
use enclose_core::wire::{self, Command, Limits, NodeId, Observation, RunKey, State};

use super::mutate::Kind;

/// Which key a message is for, and so which process must reject it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Aim {
    /// `obs/<k>`, read by agent k.
    Obs(usize),
    /// `cmd/<k>`, read by the world.
    Cmd(usize),
    /// `state`, read by the monitor.
    State,
}

impl Aim {
    /// The agent whose key it is (0 for the state).
    pub fn agent(self) -> usize {
        match self {
            Aim::Obs(k) | Aim::Cmd(k) => k,
            Aim::State => 0,
        }
    }

    /// The kind of message its key carries.
    pub fn kind(self) -> Kind {
        match self {
            Aim::Obs(_) => Kind::Obs,
            Aim::Cmd(_) => Kind::Cmd,
            Aim::State => Kind::State,
        }
    }

    /// Its key expression.
    pub fn key(self, keys: &Keys) -> String {
        match self {
            Aim::Obs(k) => keys.obs(k),
            Aim::Cmd(k) => keys.cmd(k),
            Aim::State => keys.state(),
        }
    }

    /// The aim of a key of ours, if the injector aims at it.
    pub fn of(topic: Topic) -> Option<Self> {
        match topic {
            Topic::Obs(k) => Some(Aim::Obs(k)),
            Topic::Cmd(k) => Some(Aim::Cmd(k)),
            Topic::State => Some(Aim::State),
            _ => None,
        }
    }

    /// `obs`, `cmd`, `state`, as in `inject.json`.
    pub fn label(self) -> &'static str {
        match self {
            Aim::Obs(_) => "obs",
            Aim::Cmd(_) => "cmd",
            Aim::State => "state",
        }
    }
}

/// The keys a round of `variety` hits for agent `k` (the `mutated` variety hits the state
/// too, once a round; the agents' telemetry travels in their commands).
pub fn aims(_variety: Garbage, k: usize) -> Vec<Aim> {
    vec![Aim::Obs(k), Aim::Cmd(k)]
}

/// Whether `bytes`, heard on `on` (a key of kind `aim`), is rejected by our own decoder as
/// its receiver will reject it (including the check that the sender owns the key).
pub fn rejected(bytes: &[u8], aim: Aim, on: &str, key: &RunKey, limits: &Limits) -> bool {
    let owner = |sender: NodeId| sender == NodeId::Agent(aim.agent() as u32);
    match aim {
        Aim::Obs(_) => wire::decode::<Observation>(bytes, key, on, limits).is_err(),
        Aim::State => wire::decode::<State>(bytes, key, on, limits).is_err(),
        Aim::Cmd(_) => wire::decode::<Command>(bytes, key, on, limits)
            .map_or(true, |c| !owner(c.header.sender)),
    }
}
