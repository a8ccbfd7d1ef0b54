//! The last `average` steps an agent saw, for the windowed residuals.

use std::collections::VecDeque;

use crate::Vec2;

/// One step between two consecutive observations, by agent id (entries of agents outside
/// the team are unused).
#[derive(Debug, Clone)]
pub(super) struct Step {
    /// `A_j = dt (u_j - u_i)`: j's predicted displacement relative to the agent, in command
    /// units.
    pub predicted: Vec<Vec2>,
    /// `B_j`: j's observed displacement relative to the agent, in detection coordinates.
    pub observed: Vec<Vec2>,
    /// `dt |u_j|`: j's predicted (absolute) motion, in command units; the agent's own too.
    pub motion: Vec<f64>,
}

/// The windowed sums of one agent's entries.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sums {
    pub predicted: Vec2,
    pub observed: Vec2,
    pub motion: f64,
}

/// The steps of the window, oldest first, and their running sums by agent id.
#[derive(Debug, Clone)]
pub(super) struct Window {
    capacity: usize,
    steps: VecDeque<Step>,
    totals: Vec<Sums>,
    /// Steps pushed since the sums were last added up afresh (every `capacity` steps, so
    /// that rounding never builds up in the running sums).
    since_exact: usize,
}

const ZERO: Sums = Sums {
    predicted: Vec2::new(0.0, 0.0),
    observed: Vec2::new(0.0, 0.0),
    motion: 0.0,
};

impl Window {
    pub(super) fn new(capacity: usize) -> Self {
        Self {
            capacity,
            steps: VecDeque::with_capacity(capacity),
            totals: Vec::new(),
            since_exact: 0,
        }
    }

    /// Add the newest step, for `n` agents, filled by `fill`; the oldest goes once the
    /// window is full.
    pub(super) fn push(&mut self, n: usize, fill: impl FnOnce(&mut Step)) {
        self.totals.resize(n, ZERO);
        let mut step = if self.steps.len() >= self.capacity {
            let old = self.steps.pop_front().expect("a full window has a step");
            for (t, j) in self.totals.iter_mut().zip(0..n) {
                t.predicted -= old.predicted[j];
                t.observed -= old.observed[j];
                t.motion -= old.motion[j];
            }
            old
        } else {
            Step {
                predicted: vec![Vec2::zeros(); n],
                observed: vec![Vec2::zeros(); n],
                motion: vec![0.0; n],
            }
        };
        step.predicted.fill(Vec2::zeros());
        step.observed.fill(Vec2::zeros());
        step.motion.fill(0.0);
        fill(&mut step);
        for (t, j) in self.totals.iter_mut().zip(0..n) {
            t.predicted += step.predicted[j];
            t.observed += step.observed[j];
            t.motion += step.motion[j];
        }
        self.steps.push_back(step);
        self.since_exact += 1;
        if self.since_exact >= self.capacity {
            self.add_up();
        }
    }

    /// The sums afresh from the steps.
    fn add_up(&mut self) {
        self.totals.fill(ZERO);
        for step in &self.steps {
            for (j, t) in self.totals.iter_mut().enumerate() {
                t.predicted += step.predicted[j];
                t.observed += step.observed[j];
                t.motion += step.motion[j];
            }
        }
        self.since_exact = 0;
    }

    /// Whether it holds `average` consecutive steps.
    pub(super) fn is_full(&self) -> bool {
        self.steps.len() >= self.capacity
    }

    /// Forget every step (after a gap: the next window starts afresh).
    pub(super) fn clear(&mut self) {
        self.steps.clear();
        self.totals.fill(ZERO);
        self.since_exact = 0;
    }

    /// The coordinates were rescaled by `rho`: so are the observed displacements.
    pub(super) fn rescale(&mut self, rho: f64) {
        for step in &mut self.steps {
            step.observed.iter_mut().for_each(|b| *b *= rho);
        }
        self.add_up();
    }

    /// Agent `j`'s sums over the window.
    pub(super) fn sums(&self, j: usize) -> Sums {
        self.totals.get(j).copied().unwrap_or(ZERO)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The running sums are the sums of the steps in the window, however long it runs.
    #[test]
    fn running_sums_are_the_windows_sums() {
        let mut w = Window::new(3);
        for k in 0..1000 {
            let x = (k as f64 * 0.37).sin();
            w.push(2, |s| {
                s.predicted[1] = Vec2::new(x, 1.0);
                s.observed[1] = Vec2::new(0.0, x * 1e-3);
                s.motion[1] = x.abs();
            });
            let exact = w.steps.iter().map(|s| s.motion[1]).sum::<f64>();
            assert!((w.sums(1).motion - exact).abs() < 1e-14);
            assert!(w.is_full() == (k >= 2));
        }
        w.rescale(2.0);
        let exact: Vec2 = w.steps.iter().map(|s| s.observed[1]).sum();
        assert!((w.sums(1).observed - exact).norm() < 1e-18);
        w.clear();
        assert_eq!(w.sums(1).motion, 0.0);
    }
}
