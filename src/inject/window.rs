//! The injector's schedule: each `garbage` fault's rounds at evenly spread ticks of its
//! window, none sent once the window is over.

use std::collections::VecDeque;

use enclose_core::config::Config;
use enclose_core::faults::{FaultKind, Garbage};

/// One window's plan: rounds at evenly spread ticks, none sent once the window is over.
pub struct Window {
    ticks: VecDeque<u64>,
    end: u64,
    /// The agents whose keys it hits.
    pub agents: Vec<usize>,
    /// What it sends.
    pub varieties: Vec<Garbage>,
}

/// What a window has to do once a tick has been seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Due {
    /// Nothing (yet).
    Nothing,
    /// Send a round.
    Round,
    /// The window is over with this many rounds not sent: they never will be.
    Missed(u64),
}

impl Window {
    /// What is due once `newest` has been seen; a round that is due is taken.
    pub fn next(&mut self, newest: u64) -> Due {
        if self.ticks.front().is_none_or(|&t| t > newest) {
            return Due::Nothing;
        }
        if newest > self.end {
            // Behind: what was not sent within the window is not sent at all.
            let missed = self.ticks.len() as u64;
            self.ticks.clear();
            return Due::Missed(missed);
        }
        self.ticks.pop_front();
        Due::Round
    }

    /// Rounds not sent yet.
    pub fn left(&self) -> u64 {
        self.ticks.len() as u64
    }
}

/// The windows of the run's `garbage` faults.
pub fn windows(config: &Config) -> Vec<Window> {
    let mut windows = Vec::new();
    for f in &config.faults {
        if let FaultKind::Garbage { count, varieties } = &f.kind {
            let span = f.end_tick - f.start_tick;
            windows.push(Window {
                ticks: (0..*count as u64)
                    .map(|i| f.start_tick + i * span / *count as u64)
                    .collect(),
                end: f.end_tick,
                agents: f.agents.clone(),
                varieties: varieties.clone(),
            });
        }
    }
    windows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(ticks: &[u64], end: u64) -> Window {
        Window {
            ticks: ticks.iter().copied().collect(),
            end,
            agents: vec![0],
            varieties: vec![Garbage::RandomBytes],
        }
    }

    #[test]
    fn rounds_come_due_in_their_window_and_not_after() {
        let mut w = window(&[10, 12, 14, 16], 18);
        assert_eq!(w.next(9), Due::Nothing);
        assert_eq!(w.next(12), Due::Round);
        assert_eq!(w.next(12), Due::Round);
        assert_eq!(w.next(12), Due::Nothing);
        assert_eq!(w.left(), 2);
        // Past the window's end: the rest is missed, once.
        assert_eq!(w.next(19), Due::Missed(2));
        assert_eq!(w.next(30), Due::Nothing);
        assert_eq!(w.left(), 0);
    }
}
