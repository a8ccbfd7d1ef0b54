//! Unicycle runs: when the robots' limits were active, from the world's `saturated` list
//! in each state.

use enclose_core::config::Config;
use enclose_core::contracts::report::SaturationReport;
use enclose_core::wire::State;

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

    /// Count one state's clamped robots.
    pub fn push(&mut self, state: &State) {
        if state.saturated.is_empty() {
            return;
        }
        let r = &mut self.report;
        r.ticks += 1;
        r.secs = r.ticks as f64 * self.dt_secs;
        r.first_tick.get_or_insert(state.header.tick);
        r.last_tick = Some(state.header.tick);
        for &k in &state.saturated {
            if let Some(n) = r.per_agent.get_mut(k as usize) {
                *n += 1;
            }
        }
    }

    /// The report so far.
    pub fn report(&self) -> &SaturationReport {
        &self.report
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{Header, NodeId};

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
        for (tick, saturated) in [(0, vec![1]), (1, vec![]), (2, vec![0, 1])] {
            s.push(&State {
                header: Header::new(NodeId::World, tick, tick),
                t: 0.0,
                target: [0.0, 0.0],
                agents: vec![[0.0, 0.0]; 3],
                velocities: vec![[0.0, 0.0]; 3],
                scales: vec![1.0; 3],
                frames: vec![0.0; 3],
                missed: vec![],
                command_age: vec![0; 3],
                rejected: 0,
                headings: vec![0.0; 3],
                saturated,
                telemetry: Vec::new(),
                last: false,
            });
        }
        let r = s.report();
        assert_eq!((r.ticks, r.first_tick, r.last_tick), (2, Some(0), Some(2)));
        assert_eq!(r.per_agent, vec![1, 2, 0]);
    }
}
