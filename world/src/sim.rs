//! The simulation itself, with no I/O: positions, the target's path, the sensing model, and
//! the zero-order-hold integrator `q_i(t_k+1) = q_i(t_k) + dt u_i`. For unicycles
//! ([`Robots`]) the positions are the offset points, which the robots' inputs move exactly
//! as a single integrator would (while no limit is hit).

use enclose_core::config::Config;
use enclose_core::input::Input;
use enclose_core::sensing::SensingModel;
use enclose_core::target::TargetPath;
use enclose_core::visibility::Visibility;
use enclose_core::wire::{Header, NodeId, Observation, Point, State};
use enclose_core::Vec2;

use crate::robots::Robots;

/// What the world did with one tick's commands, as the state reports it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CommandAccount {
    /// Agents with no command applied over `[t_k, t_k+1)`.
    pub missed: Vec<u32>,
    /// Age of the observation each applied command answers, ticks (0 where none).
    pub command_age: Vec<u64>,
    /// Commands the world rejected so far.
    pub rejected: u64,
}

/// The world's state between ticks.
#[derive(Debug, Clone)]
pub struct Simulation {
    dt_secs: f64,
    agents: Vec<Vec2>,
    target: TargetPath,
    sensing: SensingModel,
    scratch: Vec<Vec2>,
    visibility: Visibility,
    seen: Vec<usize>,
    target_offset: Vec2,
    non_finite: u64,
    robots: Option<Robots>,
}

fn point(v: Vec2) -> Point {
    [v.x, v.y]
}

impl Simulation {
    /// The simulation at t = 0 for a validated config.
    pub fn new(config: &Config) -> Self {
        let s = &config.sensing;
        let (robots, agents) = match Robots::new(&config.model, &config.initial) {
            Some((robots, points)) => (Some(robots), points),
            None => (None, config.initial.clone()),
        };
        Self {
            dt_secs: config.clock.dt_secs,
            agents,
            robots,
            target: config.target.path(config.clock.dt_secs, s.seed),
            sensing: SensingModel::new(
                config.n_agents(),
                &s.frames,
                &s.scales,
                s.noise_std,
                s.seed,
            ),
            scratch: Vec::with_capacity(config.n_agents()),
            visibility: s.visibility,
            seen: Vec::with_capacity(config.n_agents()),
            target_offset: Vec2::zeros(),
            non_finite: 0,
        }
    }

    /// Number of agents.
    pub fn n_agents(&self) -> usize {
        self.agents.len()
    }

    /// World-frame agent positions now.
    pub fn agents(&self) -> &[Vec2] {
        &self.agents
    }

    /// The robots of a unicycle run.
    pub fn robots(&self) -> Option<&Robots> {
        self.robots.as_ref()
    }

    /// Agent k is where a real robot's pose puts it: at `position` (a unicycle's axle
    /// centre, whose offset point the law runs on), heading `heading` (unicycles only).
    pub fn place(&mut self, k: usize, position: Vec2, heading: f64) {
        self.agents[k] = match &mut self.robots {
            Some(robots) => {
                robots.set_heading(k, heading);
                position + robots.own_offset(k)
            }
            None => position,
        };
    }

    /// The target's position at `tick` (with any jump applied).
    pub fn target_at(&mut self, tick: u64) -> Vec2 {
        self.target.position(tick) + self.target_offset
    }

    /// An `external` target's newest position (ignored by the other motions).
    pub fn set_external_target(&mut self, position: Vec2) {
        self.target.set_external(position);
    }

    /// Displace the target by `offset` from now on (a `target-jump` fault; zero otherwise).
    pub fn set_target_offset(&mut self, offset: Vec2) {
        self.target_offset = offset;
    }

    /// Velocities refused by the integrator because they were not finite (the wire
    /// rejects such commands first, so this stays 0; it is reported to prove it).
    pub fn non_finite(&self) -> u64 {
        self.non_finite
    }

    /// What every agent senses at `tick`, agent by agent (this draws the tick's noise, so
    /// call it once per tick). `seq` is the observation's sequence number.
    pub fn observe_all(&mut self, tick: u64, seq: u64, last: bool) -> Vec<Observation> {
        let t = tick as f64 * self.dt_secs;
        let target = self.target_at(tick);
        (0..self.agents.len())
            .map(|k| {
                let mut target_rel =
                    self.sensing
                        .observe(k, t, &self.agents, target, &mut self.scratch);
                if let Some(robots) = &self.robots {
                    // Seen from its axle centre, which shows the robot its own heading.
                    let own = self.sensing.to_local(k, t, robots.own_offset(k));
                    self.scratch.iter_mut().for_each(|m| *m += own);
                    target_rel += own;
                }
                let (agents, seen) = self.visible_to(k);
                Observation {
                    header: Header::new(NodeId::World, tick, seq),
                    agents,
                    seen,
                    target: point(target_rel),
                    last,
                }
            })
            .collect()
    }

    /// Of what agent k senses (in `scratch`, every agent), the entries it sees and their ids:
    /// all of them and no ids under full visibility.
    fn visible_to(&mut self, k: usize) -> (Vec<Point>, Option<Vec<u32>>) {
        if self.visibility.is_full() {
            return (self.scratch.iter().map(|v| point(*v)).collect(), None);
        }
        // The field of view's axis, in the world frame: a unicycle's heading, else the
        // agent's own x axis (its frame is the world's rotated by theta_k).
        let axis = match &self.robots {
            Some(robots) => robots.headings()[k],
            None => -self.sensing.frame_rad(k),
        };
        self.visibility
            .seen_by(k, &self.agents, axis, &mut self.seen);
        let agents = self.seen.iter().map(|&j| point(self.scratch[j])).collect();
        // Agent ids are u32 on the wire (the header's `Agent(k)`).
        let ids = self.seen.iter().map(|&j| j as u32).collect();
        (agents, Some(ids))
    }

    /// Turn each agent's input (`None` if missed) into the world-frame velocity it gets:
    /// for a velocity `u` in the agent's frame `R(theta_k)^T u`, or zero; for unicycles'
    /// inputs `[v, omega]` the offset point's velocity over the tick, after the limits. An
    /// input of the other model than the run's (the world types every command by the run's
    /// model, so none is) moves nothing.
    pub fn world_velocities(&mut self, commands: &[Option<Input>]) -> Vec<Vec2> {
        if let Some(robots) = &mut self.robots {
            let inputs: Vec<_> = commands
                .iter()
                .map(|c| c.and_then(Input::unicycle))
                .collect();
            return robots.velocities(&inputs, self.dt_secs);
        }
        commands
            .iter()
            .enumerate()
            .map(|(k, c)| {
                c.and_then(Input::velocity)
                    .map(|u| self.sensing.to_world(k, u))
                    .unwrap_or_else(Vec2::zeros)
            })
            .collect()
    }

    /// The truth at `tick` with the velocities about to be applied, and the world's
    /// `account` of the tick's commands.
    pub fn state(
        &mut self,
        tick: u64,
        velocities: &[Vec2],
        account: CommandAccount,
        last: bool,
    ) -> State {
        let t = tick as f64 * self.dt_secs;
        let (headings, saturated) = match &self.robots {
            Some(r) => (r.headings().to_vec(), r.saturated().to_vec()),
            None => (Vec::new(), Vec::new()),
        };
        State {
            header: Header::new(NodeId::World, tick, tick),
            t,
            target: point(self.target_at(tick)),
            agents: self.agents.iter().map(|v| point(*v)).collect(),
            velocities: velocities.iter().map(|v| point(*v)).collect(),
            scales: (0..self.agents.len())
                .map(|k| self.sensing.scale(k, t))
                .collect(),
            frames: self.sensing.frames_rad().to_vec(),
            missed: account.missed,
            command_age: account.command_age,
            rejected: account.rejected,
            headings,
            saturated,
            telemetry: Vec::new(),
            last,
        }
    }

    /// One zero-order-hold step: `q += dt u`. A velocity that is not finite is refused
    /// (the agent does not move) and counted: nothing but a number reaches the state.
    pub fn step(&mut self, velocities: &[Vec2]) {
        for (q, u) in self.agents.iter_mut().zip(velocities) {
            if u.x.is_finite() && u.y.is_finite() {
                *q += u * self.dt_secs;
            } else {
                self.non_finite += 1;
            }
        }
        if let Some(robots) = &mut self.robots {
            robots.step();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::pattern_fit::fit;

    const CONFIG: &str = r#"
name = "sim"
[swarm]
law = "fixed"
gain = 2.0
pattern = [[0.0, 0.0], [2.0, 0.0], [1.0, 1.5]]
initial = [[0.2, 0.1], [2.5, -0.3], [0.8, 2.0]]
[target]
motion = "linear"
start = [1.0, 0.5]
velocity = [0.3, 0.1]
[sensing]
frames = "random"
seed = 9
"#;

    /// Agents computing in their own random frames move the team exactly as in the global
    /// frame (eq. 38): s_o and alpha_o stay constant in discrete time under Controller 1.
    #[test]
    fn controller_1_in_random_frames_keeps_s_o_and_alpha_o() {
        let config = Config::from_toml_str(CONFIG).unwrap();
        let mut sim = Simulation::new(&config);
        let controller = config.law.controller().unwrap();
        let f0 = fit(&config.pattern, sim.agents()).unwrap();
        for tick in 0..500 {
            let obs = sim.observe_all(tick, tick, false);
            let commands: Vec<Option<Input>> = obs
                .iter()
                .enumerate()
                .map(|(k, o)| {
                    let m: Vec<Vec2> = o.agents.iter().map(|p| Vec2::new(p[0], p[1])).collect();
                    let f = fit(&config.pattern, &m).unwrap();
                    Some(Input::Velocity(controller.command(
                        &config.pattern,
                        k,
                        &f,
                        Vec2::new(o.target[0], o.target[1]),
                    )))
                })
                .collect();
            let v = sim.world_velocities(&commands);
            sim.step(&v);
        }
        let f = fit(&config.pattern, sim.agents()).unwrap();
        assert!((f.s_o - f0.s_o).abs() <= 1e-12 * f0.s_o);
        assert!(enclose_core::wrap_angle(f.alpha_o - f0.alpha_o).abs() <= 1e-12);
    }
}
