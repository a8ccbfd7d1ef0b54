//! The time series the plots are drawn from, kept at most every `stride` ticks so that a long
//! run stays small in memory.

use enclose_core::Vec2;

use crate::facts::Facts;
use crate::observer::{Decided, Observer};

/// Points kept per series at most (roughly): the stride is chosen from the run's length.
const TARGET_POINTS: u64 = 4000;

/// Everything the plots show, over the run.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Ticks between kept points.
    pub stride: u64,
    /// Time of each kept point, s.
    pub t: Vec<f64>,
    /// Agent positions at each kept point.
    pub agents: Vec<Vec<Vec2>>,
    /// Target position at each kept point.
    pub target: Vec<Vec2>,
    /// Each agent's applied speed at each kept point.
    pub speeds: Vec<Vec<f64>>,
    /// gamma, eq. (14), at each kept point.
    pub gamma: Vec<f64>,
    /// gamma_minus, eq. (15), at each kept point.
    pub gamma_minus: Vec<f64>,
    /// alpha_o, unwrapped.
    pub alpha_o: Vec<f64>,
    /// s_o, eq. (11), at each kept point.
    pub s_o: Vec<f64>,
    /// Centroid-target distance.
    pub centroid_distance: Vec<f64>,
    /// Effective control gain `K_c r(t)`.
    pub gain: Vec<f64>,
    /// Each agent's own estimate of alpha_o, taken back to the world frame: `(t, value)`.
    pub agent_alpha: Vec<Vec<(f64, f64)>>,
    /// Each agent's own estimate of s_o, taken back to world scale: `(t, value)`.
    pub agent_s: Vec<Vec<(f64, f64)>>,
    /// Declared fault windows, `(start, end)` in s, shaded in the plots.
    pub fault_windows: Vec<(f64, f64)>,
    /// Unicycles: each robot's heading at each kept point, unwrapped (empty otherwise).
    pub headings: Vec<Vec<f64>>,
    /// The run's id of each agent drawn, where they differ from their place in the series
    /// (the survivors of a failover, drawn after an exclusion); empty: `k` is agent `k`.
    pub agent_ids: Vec<usize>,
    /// No more ticks are kept (the survivors' panels end where the next exclusion begins).
    pub frozen: bool,
    /// The law's gain `K_c`, 1/s, for the effective gain series when the series observes a
    /// run ([`Observer`]); none for a law without one (its gain is NaN).
    pub gain_per_sec: Option<f64>,
}

/// One tick's values, as [`Series::push`] takes them.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    pub tick: u64,
    /// Time, s.
    pub t: f64,
    /// Agent positions.
    pub agents: &'a [Vec2],
    /// The target's position.
    pub target: Vec2,
    /// Applied velocities.
    pub velocities: &'a [[f64; 2]],
    /// gamma, eq. (14).
    pub gamma: f64,
    /// gamma_minus, eq. (15).
    pub gamma_minus: f64,
    /// alpha_o (wrapped).
    pub alpha_o: f64,
    /// s_o, eq. (11).
    pub s_o: f64,
    /// Centroid-target distance.
    pub centroid_distance: f64,
    /// Effective gain.
    pub gain: f64,
    /// Unicycles: the robots' headings (wrapped; empty for single integrators).
    pub headings: &'a [f64],
}

impl Series {
    /// Empty series for a run of `steps` steps and `n` agents.
    pub fn new(steps: u64, n: usize) -> Self {
        Self {
            stride: steps / TARGET_POINTS + 1,
            agent_alpha: vec![Vec::new(); n],
            agent_s: vec![Vec::new(); n],
            ..Default::default()
        }
    }

    /// Agent `k`'s id in the run.
    pub fn agent_id(&self, k: usize) -> usize {
        self.agent_ids.get(k).copied().unwrap_or(k)
    }

    /// Whether `tick` is one that is kept.
    pub fn keeps(&self, tick: u64) -> bool {
        tick % self.stride == 0
    }

    /// Keep one tick (if it is one that is kept).
    pub fn push(&mut self, s: Sample<'_>) {
        if self.frozen || !self.keeps(s.tick) {
            return;
        }
        self.t.push(s.t);
        self.agents.push(s.agents.to_vec());
        self.target.push(s.target);
        self.speeds
            .push(s.velocities.iter().map(|v| v[0].hypot(v[1])).collect());
        self.gamma.push(s.gamma);
        self.gamma_minus.push(s.gamma_minus);
        let alpha = match self.alpha_o.last() {
            Some(prev) => prev + enclose_core::wrap_angle(s.alpha_o - prev),
            None => s.alpha_o,
        };
        self.alpha_o.push(alpha);
        self.s_o.push(s.s_o);
        self.centroid_distance.push(s.centroid_distance);
        self.gain.push(s.gain);
        if !s.headings.is_empty() {
            let unwrapped = match self.headings.last() {
                Some(prev) => prev
                    .iter()
                    .zip(s.headings)
                    .map(|(p, h)| p + enclose_core::wrap_angle(h - p))
                    .collect(),
                None => s.headings.to_vec(),
            };
            self.headings.push(unwrapped);
        }
    }

    /// Keep one agent's estimate, in world terms, near the truth's unwrapped angle.
    pub fn push_estimate(
        &mut self,
        agent_id: usize,
        tick: u64,
        t: f64,
        alpha_world: f64,
        s_world: f64,
    ) {
        if !self.keeps(tick) || agent_id >= self.agent_alpha.len() {
            return;
        }
        let near = self.alpha_o.last().copied().unwrap_or(alpha_world);
        self.agent_alpha[agent_id].push((t, near + enclose_core::wrap_angle(alpha_world - near)));
        self.agent_s[agent_id].push((t, s_world));
    }

    /// The target's speed between kept points (finite differences).
    pub fn target_speed(&self) -> Vec<(f64, f64)> {
        self.t
            .windows(2)
            .zip(self.target.windows(2))
            .map(|(t, q)| {
                (
                    t[1],
                    (q[1] - q[0]).norm() / (t[1] - t[0]).max(f64::MIN_POSITIVE),
                )
            })
            .collect()
    }
}

impl Observer for Series {
    fn name(&self) -> &'static str {
        "series"
    }

    /// Keep one tick's sample of the plotted series (if it is one that is kept).
    fn on_tick(&mut self, f: &Facts, _: &Decided<'_>) {
        let r = &f.record;
        self.push(Sample {
            tick: r.tick,
            t: r.t,
            agents: &r.agents,
            target: r.target,
            velocities: &f.velocities,
            gamma: r.gamma,
            gamma_minus: r.gamma_minus,
            alpha_o: r.alpha_o,
            s_o: r.s_o,
            centroid_distance: r.centroid_distance,
            gain: self.gain_per_sec.map_or(f64::NAN, |k| k * f.gain_ratio),
            headings: &r.headings,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::facts_at;
    use crate::step::Step;

    fn observe(series: &mut Series, ticks: std::ops::Range<u64>) {
        let decided = crate::fixture::quiet(&Step::Anchored);
        for tick in ticks {
            series.on_tick(&facts_at(tick), &decided);
        }
    }

    #[test]
    fn a_long_run_keeps_every_stride_th_tick_with_the_effective_gain() {
        let mut s = Series::new(2 * TARGET_POINTS, 3);
        s.gain_per_sec = Some(2.0);
        observe(&mut s, 0..9);
        assert_eq!(s.stride, 3);
        assert_eq!(s.t, vec![0.0, 0.03, 0.06]);
        assert_eq!(s.gain, vec![2.0; 3], "unit scales: K_c r = K_c");
        assert_eq!(s.speeds[0], vec![0.0; 3]);
    }

    #[test]
    fn a_law_without_a_gain_plots_nan_and_a_frozen_series_keeps_nothing() {
        let mut s = Series::new(10, 3);
        observe(&mut s, 0..2);
        assert!(s.gain.iter().all(|g| g.is_nan()));
        s.frozen = true;
        observe(&mut s, 2..4);
        assert_eq!(s.t.len(), 2);
    }
}
