//! The world's ring of recent states: the last `[monitor] recovery_ticks` states exactly as
//! published (sealed for the state key), served on `enclose/<swarm>/recent/state` to a monitor
//! that takes over from one that died, so that its report covers the ticks it missed with
//! the bytes a live monitor would have heard. The agents' telemetry rides in the state, so
//! the ring holds it too.
//!
//! Pure: no Zenoh. The ring reuses the buffer of the state it drops, so keeping a state
//! costs a copy of its bytes and no allocation once the ring is full.

use std::collections::VecDeque;

/// The last `capacity` published states, oldest first.
#[derive(Debug, Default)]
pub struct RecentStates {
    capacity: usize,
    states: VecDeque<Vec<u8>>,
}

impl RecentStates {
    /// A ring of `capacity` states (0: keeps none).
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity,
            states: VecDeque::with_capacity(capacity.min(4096)),
        }
    }

    /// Keep a copy of `bytes`, the state just published; the oldest goes if the ring is full.
    pub fn keep(&mut self, bytes: &[u8]) {
        if self.capacity == 0 {
            return;
        }
        let mut slot = if self.states.len() == self.capacity {
            self.states.pop_front().unwrap_or_default()
        } else {
            Vec::with_capacity(bytes.len())
        };
        slot.clear();
        slot.extend_from_slice(bytes);
        self.states.push_back(slot);
    }

    /// Copies of every state kept, oldest first.
    pub fn copies(&self) -> Vec<Vec<u8>> {
        self.states.iter().cloned().collect()
    }

    /// How many states it holds.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ring_keeps_the_newest_states_oldest_first() {
        let mut ring = RecentStates::new(3);
        for b in 0u8..5 {
            ring.keep(&vec![b; b as usize + 1]);
        }
        assert_eq!(ring.copies(), [vec![2; 3], vec![3; 4], vec![4; 5]]);
        let mut none = RecentStates::new(0);
        none.keep(b"x");
        assert!(none.is_empty());
    }
}
