//! Unicycle runs: when the robots' limits were active, from the world's `saturated` list
//! in each state.

use enclose_core::config::Config;
use enclose_core::contracts::report::SaturationReport;

use crate::facts::Facts;
use crate::observer::{Decided, Observer};

/// What the states said of the limits so far.
#[derive(Debug, Clone)]
pub struct Saturation {
    report: SaturationReport,
    dt_secs: f64,
}

impl Saturation {
    /// For a unicycle run; none for single integrators.
    pub fn of(config: &Config) -> Option<Self> {
        let robot = config.model.unicycle()?;
        Some(Self {
            report: SaturationReport {
                v_max: robot.v_max,
                omega_max: robot.omega_max,
                ticks: 0,
                secs: 0.0,
                first_tick: None,
                last_tick: None,
                per_agent: vec![0; config.n_agents()],
            },
            dt_secs: config.clock.dt_secs,
        })
    }

    /// The report so far.
    pub fn report(&self) -> &SaturationReport {
        &self.report
    }
}

impl Observer for Saturation {
    fn name(&self) -> &'static str {
        "saturation"
    }

    /// Count one tick's clamped robots.
    fn on_tick(&mut self, f: &Facts, _: &Decided<'_>) {
        if f.saturated.is_empty() {
            return;
        }
        let r = &mut self.report;
        r.ticks += 1;
        r.secs = r.ticks as f64 * self.dt_secs;
        r.first_tick.get_or_insert(f.tick());
        r.last_tick = Some(f.tick());
        for &k in &f.saturated {
            if let Some(n) = r.per_agent.get_mut(k) {
                *n += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::facts_at;
    use crate::step::Step;

    #[test]
    fn clamped_ticks_are_counted_per_robot() {
        let config = Config::from_toml_str(
            "name = \"u\"\n[swarm]\nlaw = \"fixed\"\nmodel = \"unicycle\"\ngain = 1.0\n\
             pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]\n\
             initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]\n\
             [target]\nmotion = \"static\"\nstart = [0.5, 0.3]\n",
        )
        .unwrap();
        let mut s = Saturation::of(&config).unwrap();
        let decided = crate::fixture::quiet(&Step::Anchored);
        for (tick, saturated) in [(0, vec![1]), (1, vec![]), (2, vec![0, 1])] {
            let mut f = facts_at(tick);
            f.saturated = saturated;
            s.on_tick(&f, &decided);
        }
        let r = s.report();
        assert_eq!((r.ticks, r.first_tick, r.last_tick), (2, Some(0), Some(2)));
        assert_eq!(r.per_agent, vec![1, 2, 0]);
    }
}
