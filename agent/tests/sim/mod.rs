//! A lockstep world in miniature for the failover tests: every agent a real `Brain`, a tiny
//! integrator `q += dt R_k^T u_k` and core's `SensingModel` in place of the world.

#![allow(dead_code)]

use enclose_agent::respond::Brain;
use enclose_core::config::Config;
use enclose_core::cost::costs;
use enclose_core::failover::team::reduced_pattern;
use enclose_core::sensing::SensingModel;
use enclose_core::target::TargetPath;
use enclose_core::wire::{Header, NodeId, Observation};
use enclose_core::Vec2;

/// What happens to an agent from a tick on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fate {
    /// Killed: it answers nothing and does not move.
    Killed,
    /// Its commands are dropped (or its actuators frozen): it answers, it does not move.
    Dropped,
}

/// A lockstep world in miniature.
pub struct Sim {
    pub config: Config,
    pub sensing: SensingModel,
    pub target: TargetPath,
    pub q: Vec<Vec2>,
    pub brains: Vec<Brain>,
    pub fates: Vec<(usize, u64, Fate)>,
    /// Every exclusion any agent made: (observer, tick, excluded, residual).
    pub exclusions: Vec<(usize, u64, usize, Option<f64>)>,
    /// The largest relative residual any agent computed for a teammate or itself, and the
    /// first tick every agent's unit was known (the detector judging).
    pub peak: f64,
    /// Where the peak was: (tick, observer, agent).
    pub peak_at: (u64, usize, usize),
    pub judging: Option<u64>,
    /// Observations an agent gave no command for: (agent, tick, why).
    pub errors: Vec<(usize, u64, String)>,
    pub tick: u64,
}

impl Sim {
    pub fn new(config: Config) -> Self {
        let n = config.n_agents();
        let s = &config.sensing;
        let sensing = SensingModel::new(n, &s.frames, &s.scales, s.noise_std, s.seed);
        let target = config.target.path(config.clock.dt_secs, s.seed);
        let brains = (0..n)
            .map(|k| Brain::of(&config, k, &config.law).unwrap())
            .collect();
        Self {
            q: config.initial.clone(),
            config,
            sensing,
            target,
            brains,
            fates: Vec::new(),
            exclusions: Vec::new(),
            peak: 0.0,
            peak_at: (0, 0, 0),
            judging: None,
            errors: Vec::new(),
            tick: 0,
        }
    }

    pub fn fate(&self, k: usize) -> Option<Fate> {
        self.fates
            .iter()
            .find(|(j, from, _)| *j == k && self.tick >= *from)
            .map(|(_, _, f)| *f)
    }

    /// One tick: every agent that answers senses and commands; the commands applied move
    /// the agents by `dt R_k^T u_k`.
    pub fn step(&mut self) {
        let dt = self.config.clock.dt_secs;
        let t = self.tick as f64 * dt;
        let target = self.target.position(self.tick);
        let (mut seen, mut scratch) = (Vec::new(), Vec::new());
        let mut velocity = vec![Vec2::zeros(); self.q.len()];
        for (k, v) in velocity.iter_mut().enumerate() {
            let fate = self.fate(k);
            if fate == Some(Fate::Killed) {
                continue;
            }
            let t_rel = self.sensing.observe(k, t, &self.q, target, &mut seen);
            let obs = Observation {
                seen: None,
                header: Header::new(NodeId::World, self.tick, self.tick),
                agents: seen.iter().map(|p| [p.x, p.y]).collect(),
                target: [t_rel.x, t_rel.y],
                last: self.tick == self.config.clock.steps,
            };
            let r = match self.brains[k].respond(&obs, &mut scratch) {
                Ok(r) => r,
                Err(e) => {
                    self.errors.push((k, self.tick, e.to_string()));
                    continue;
                }
            };
            for e in &r.excluded {
                self.exclusions.push((k, self.tick, e.agent_id, e.residual));
            }
            if fate.is_none() {
                let u = r
                    .input
                    .velocity()
                    .expect("failover runs single integrators");
                *v = self.sensing.to_world(k, u);
            }
        }
        for (q, v) in self.q.iter_mut().zip(&velocity) {
            *q += v * dt;
        }
        let detectors: Vec<_> = self
            .brains
            .iter()
            .filter_map(|b| b.failover.as_ref())
            .collect();
        for (observer, d) in detectors.iter().enumerate() {
            for (agent, e) in d.residuals().iter().enumerate() {
                if let Some(e) = *e {
                    if e > self.peak {
                        self.peak = e;
                        self.peak_at = (self.tick, observer, agent);
                    }
                }
            }
        }
        if self.judging.is_none()
            && detectors
                .iter()
                .all(|d| d.residuals().iter().any(|e| e.is_some()))
        {
            self.judging = Some(self.tick);
        }
        self.tick += 1;
    }

    pub fn run_to(&mut self, tick: u64) {
        while self.tick <= tick {
            self.step();
        }
    }

    /// gamma_minus of `survivors` over their pattern by the run's rule.
    pub fn gamma_minus(&mut self, survivors: &[usize]) -> f64 {
        let rule = self.config.failover.unwrap().rule;
        let pattern = reduced_pattern(&self.config.pattern, survivors, rule).unwrap();
        let q: Vec<Vec2> = survivors.iter().map(|&j| self.q[j]).collect();
        let target = self.target.position(self.tick);
        costs(&pattern, &q, target).unwrap().gamma_minus
    }

    /// The ticks at which each observer excluded `agent`.
    pub fn excluded(&self, agent: usize) -> Vec<(usize, u64)> {
        self.exclusions
            .iter()
            .filter(|e| e.2 == agent)
            .map(|e| (e.0, e.1))
            .collect()
    }
}

pub fn repo_config(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../configs")
        .join(name);
    std::fs::read_to_string(path).unwrap()
}

/// A paper config with `[swarm.failover]` added, `[clock]` steps replaced.
pub fn with_failover(text: &str, failover: &str, steps: u64) -> Config {
    let text = text.replace(
        "[target]",
        &format!("[swarm.failover]\n{failover}\n\n[target]"),
    );
    let text = text.replace("steps = 2000", &format!("steps = {steps}"));
    Config::from_toml_str(&text).unwrap()
}

/// The config with `seed = s` in `[sensing]`.
pub fn regex_seed(text: &str, seed: u64) -> String {
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with("seed = ") {
            out.push_str(&format!("seed = {seed}\n"));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// A config's text with `[[faults]]` appended.
pub fn with_fault(text: &str, fault: &str) -> Config {
    Config::from_toml_str(&format!("{text}\n[[faults]]\n{fault}\n")).unwrap()
}
