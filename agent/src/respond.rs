//! From one observation to one command, with no I/O: rescale (section 6.1) if the run says
//! so, fit the pattern (eq. 9, 11), apply the run's law (`enclose_core::law`; eq. 17 for the
//! paper's laws). A unicycle (`swarm.model = "unicycle"`) senses from its axle centre, so its
//! own entry is its offset point, which gives its heading in its own frame; positions are
//! re-centred on that point, the law runs on the offset points, and its velocity becomes
//! the inputs `[v, omega]` that move the point by exactly `dt u` ([`Unicycle::inputs`]).
//!
//! With failover (`[swarm.failover]`) the command comes from [`Failover`], which runs the
//! law on the team the agent still counts on; a [`Liar`] overrides either while it lies.

use enclose_core::config::Config;
use enclose_core::control::Controller;
use enclose_core::failover::{Excluded, Failover};
use enclose_core::input::Input;
use enclose_core::law::{Law, LawConfigError, LawError, LawSpec, Sight};
use enclose_core::pattern::Pattern;
use enclose_core::pattern_fit::{fit, FitError, PatternFit};
use enclose_core::schedule::{Ruled, Scheduled};
use enclose_core::sensing::{normalise_pair, NormaliseError};
use enclose_core::steer::Steer;
use enclose_core::unicycle::Unicycle;
use enclose_core::view_fit::ViewFit;
use enclose_core::wire::{Exclusion, Observation};
use enclose_core::Vec2;

use crate::liar::Liar;

/// What an agent makes of one observation.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// The command: the velocity in the agent's frame, or for a unicycle its inputs
    /// `[v, omega]` (m/s, rad/s).
    pub input: Input,
    /// The agent's own fit, `(alpha_o, s_o)` in its frame and scale (after any rescaling),
    /// for its telemetry; none when the configuration is degenerate. With failover, of the
    /// team it still counts on (once it excluded itself, of the team it counted on then).
    pub fit: Option<(f64, f64)>,
    /// The agents failover excluded at this tick.
    pub excluded: Vec<Excluded>,
}

/// Why no command could be computed from an observation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RespondError {
    /// The law gave no command (for the paper's laws: a degenerate configuration).
    #[error(transparent)]
    Law(#[from] LawError),
    /// The normalising pair was degenerate.
    #[error(transparent)]
    Normalise(#[from] NormaliseError),
    /// The observation's partial view leaves this agent out (the world always puts it in).
    #[error("the observation's view does not hold agent {0} itself")]
    NotInView(usize),
    /// The command came out non-finite (it is never published).
    #[error("the command is not finite")]
    NotFinite,
}

/// One agent's knowledge: its id, the pattern, its law (with whatever state the law keeps),
/// the agreed pair and the tick period.
#[derive(Debug)]
pub struct Brain {
    /// This agent's id.
    pub agent_id: usize,
    /// The prescribed pattern.
    pub pattern: Pattern,
    /// The law with its parameters.
    pub law: Box<dyn Law>,
    /// The agreed pair to rescale to unit length (section 6.1), if any.
    pub normalise: Option<[usize; 2]>,
    /// The tick period, s.
    pub dt_secs: f64,
    /// The robot, if the agents are unicycles.
    pub robot: Option<Unicycle>,
    /// If this agent steers the team's scale (Remark 5): the term, and the law's controller
    /// whose turn per tick the term follows.
    pub steer: Option<(Steer, Controller)>,
    /// Failover, if the run has it: the command then comes from the team it still counts on.
    pub failover: Option<Failover>,
    /// If this agent moves wrong on purpose, and when.
    pub liar: Option<Liar>,
    /// The ids of this tick's partial view, and the fits of such views.
    pub view: View,
}

/// What an agent keeps for its partial views (`[sensing] range`, `k_nearest`, `fov_deg`).
#[derive(Debug, Clone, Default)]
pub struct View {
    /// The ids the current observation shows, increasing.
    ids: Vec<usize>,
    /// The fits of its views, with the last one it could make.
    fit: ViewFit,
}

impl Brain {
    /// Agent `agent_id` of the run `config`, commanding by `law` (the run's, or one given on
    /// the command line). Remark 5: with a schedule every agent switches laws at its own
    /// observations' ticks, with a rule on its own estimate of the target's speed (a law of
    /// the command line replaces either). With failover the agent predicts its teammates by
    /// the run's law, and a law of the command line makes it a liar from the first tick.
    pub fn of(config: &Config, agent_id: usize, law: &LawSpec) -> Result<Self, LawConfigError> {
        let overridden = *law != config.law;
        let pattern = || config.pattern.clone();
        let own_law: Box<dyn Law> = match (&config.schedule, config.rule) {
            (Some(schedule), _) if !overridden => Box::new(Scheduled {
                schedule: schedule.clone(),
                pattern: pattern(),
            }),
            (_, Some(rule)) if !overridden => Box::new(Ruled {
                rule,
                pattern: pattern(),
                estimate: Default::default(),
            }),
            _ => law.build()?,
        };
        let failover = Failover::of(config, agent_id).transpose()?;
        let command_line = (overridden && failover.is_some()).then_some(law);
        Ok(Self {
            agent_id,
            pattern: pattern(),
            law: own_law,
            normalise: config.normalise,
            dt_secs: config.clock.dt_secs,
            robot: config.model.unicycle().copied(),
            // Remark 5: only the steering agent adds the term, following the law it runs.
            steer: config
                .steer
                .filter(|s| s.agent_id() == agent_id)
                .zip(law.controller()),
            liar: Liar::of(config, agent_id, command_line)?,
            failover,
            view: View::default(),
        })
    }

    /// Compute the command for an already validated observation.
    pub fn respond(
        &mut self,
        obs: &Observation,
        scratch: &mut Vec<Vec2>,
    ) -> Result<Response, RespondError> {
        let (own, mut target, partial) = self.relative_view(obs, scratch)?;
        // The steering term from the metric measurements (the config checks this agent's
        // scale is 1), before any normalising.
        let metric_fit = self.steer.map(|_| fit(&self.pattern, scratch));
        let gain_ratio = match self.normalise {
            Some(pair) => normalise_pair(scratch, &mut target, pair)?,
            None => 1.0,
        };
        let extra = match (self.steer, metric_fit) {
            (Some((steer, controller)), Some(metric)) => {
                let metric = metric.map_err(LawError::Fit)?;
                steer.command(&controller, &self.pattern, &metric, gain_ratio)
            }
            _ => Vec2::zeros(),
        };
        let tick = obs.header.tick;
        let mut excluded = Vec::new();
        let mut f: Option<Result<PatternFit, FitError>> = None;
        let (velocity, own_fit) = match &mut self.failover {
            Some(failover) => {
                let answer = failover.respond(tick, scratch, target, gain_ratio)?;
                excluded = answer.excluded;
                (answer.command, answer.fit)
            }
            None => {
                let full = f.insert(if partial {
                    self.view.fit.fit(&self.pattern, &self.view.ids, scratch)
                } else {
                    fit(&self.pattern, scratch)
                });
                let seen = partial.then_some(self.view.ids.as_slice());
                let sight = self.at(tick, scratch, seen, target, full);
                let u = self.law.command(&sight)?;
                (extra + u, full.as_ref().ok().copied())
            }
        };
        let velocity = match &mut self.liar {
            Some(liar) if liar.lies_at(tick) => {
                let full = f.get_or_insert_with(|| fit(&self.pattern, scratch));
                // Fields, not `self.at`: `self.liar` is borrowed mutably here.
                let sight = Sight {
                    agent_id: self.agent_id,
                    tick,
                    dt_secs: self.dt_secs,
                    agents: scratch,
                    seen: partial.then_some(self.view.ids.as_slice()),
                    target,
                    fit: full,
                };
                liar.command(&sight).unwrap_or(Ok(velocity))?
            }
            _ => velocity,
        };
        let input = match &self.robot {
            None => Input::Velocity(velocity),
            Some(robot) => {
                Input::Unicycle(robot.inputs(own.y.atan2(own.x), velocity, self.dt_secs))
            }
        };
        if !input.is_finite() {
            return Err(RespondError::NotFinite);
        }
        Ok(Response {
            input,
            fit: own_fit.map(|f| (f.alpha_o, f.s_o)),
            excluded,
        })
    }

    /// The observation's entries into `scratch`, relative to this agent's own point (a
    /// unicycle's own entry is its offset point; a single integrator's is zero, and this
    /// changes nothing), and the ids of a partial view into `self.view`: returns the own
    /// point, the target relative to it, and whether the view is partial.
    fn relative_view(
        &mut self,
        obs: &Observation,
        scratch: &mut Vec<Vec2>,
    ) -> Result<(Vec2, Vec2, bool), RespondError> {
        scratch.clear();
        scratch.extend(obs.agents.iter().map(|p| Vec2::new(p[0], p[1])));
        let own_index = obs
            .index_of(self.agent_id)
            .ok_or(RespondError::NotInView(self.agent_id))?;
        self.view.ids.clear();
        if let Some(ids) = &obs.seen {
            self.view.ids.extend(ids.iter().map(|&j| j as usize));
        }
        let own = scratch[own_index];
        scratch.iter_mut().for_each(|m| *m -= own);
        let target = Vec2::new(obs.target[0], obs.target[1]) - own;
        Ok((own, target, obs.seen.is_some()))
    }

    /// What this tick shows the agent, for its law.
    fn at<'a>(
        &self,
        tick: u64,
        agents: &'a [Vec2],
        seen: Option<&'a [usize]>,
        target: Vec2,
        fit: &'a Result<PatternFit, FitError>,
    ) -> Sight<'a> {
        Sight {
            agent_id: self.agent_id,
            tick,
            dt_secs: self.dt_secs,
            agents,
            seen,
            target,
            fit,
        }
    }

    /// The agents failover excluded so far (itself included) and on which tick, sorted by
    /// agent; none without failover.
    pub fn exclusions(&self) -> &[Exclusion] {
        self.failover.as_ref().map_or(&[], |f| f.exclusions())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::control::Variant;
    use enclose_core::law::LawSpec;
    use enclose_core::pattern_fit::FitError;
    use enclose_core::wire::{Header, NodeId};

    fn brain(normalise: Option<[usize; 2]>) -> Brain {
        let pattern = Pattern::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
        ])
        .unwrap();
        let law = LawSpec::new("fixed", &pattern, 0.01, Some(1.0), None, Default::default())
            .unwrap()
            .build()
            .unwrap();
        Brain {
            agent_id: 1,
            pattern,
            law,
            normalise,
            dt_secs: 0.01,
            robot: None,
            steer: None,
            failover: None,
            liar: None,
            view: View::default(),
        }
    }

    /// A single integrator's command.
    fn u(r: &Response) -> Vec2 {
        r.input.velocity().expect("a velocity")
    }

    fn obs(scale: f64) -> Observation {
        Observation {
            seen: None,
            header: Header::new(NodeId::World, 0, 0),
            agents: vec![
                [-scale, 0.2 * scale],
                [0.0, 0.0],
                [-0.9 * scale, 1.1 * scale],
            ],
            target: [-0.5 * scale, 0.4 * scale],
            last: false,
        }
    }

    #[test]
    fn normalising_removes_the_unknown_scale() {
        let mut b = brain(Some([0, 1]));
        let mut s = Vec::new();
        let a = b.respond(&obs(1.0), &mut s).unwrap();
        let c = b.respond(&obs(7.5), &mut s).unwrap();
        assert!((u(&a) - u(&c)).norm() < 1e-12);
        let (sa, sc) = (a.fit.unwrap().1, c.fit.unwrap().1);
        assert!((sa - sc).abs() < 1e-12);
        // Without it the command scales with r_k (eq. 41).
        let mut b = brain(None);
        let a = b.respond(&obs(1.0), &mut s).unwrap();
        let c = b.respond(&obs(7.5), &mut s).unwrap();
        assert!((u(&a) * 7.5 - u(&c)).norm() < 1e-12);
    }

    /// Remark 5: the steering agent adds its term, from its metric measurements, to the
    /// law's command on the normalised ones; the others do not.
    #[test]
    fn the_steering_agent_adds_its_term_from_metric_distances() {
        let mut plain = brain(Some([0, 2]));
        let mut s = Vec::new();
        let law = plain.respond(&obs(1.0), &mut s).unwrap();
        let controller = Controller::new(Variant::Fixed, 1.0, 0.0, 0.01).unwrap();
        let steer = Steer::new(1, 2.5, 0.8, 0.01).unwrap();
        let mut steering = brain(Some([0, 2]));
        steering.steer = Some((steer, controller));
        let steered = steering.respond(&obs(1.0), &mut s).unwrap();
        let o = obs(1.0);
        let metric: Vec<Vec2> = o.agents.iter().map(|p| Vec2::new(p[0], p[1])).collect();
        let f = fit(&steering.pattern, &metric).unwrap();
        let term = steer.command(&controller, &steering.pattern, &f, 1.0);
        assert!(term.norm() > 0.1, "{term}");
        assert!((u(&steered) - u(&law) - term).norm() < 1e-12);
        assert_eq!(steered.fit, law.fit, "the telemetry's fit is the law's");
    }

    #[test]
    fn degenerate_observations_give_errors() {
        let mut b = brain(Some([0, 1]));
        let mut s = Vec::new();
        let mut o = obs(1.0);
        o.agents = vec![[0.0, 0.0]; 3];
        assert!(matches!(
            b.respond(&o, &mut s),
            Err(RespondError::Normalise(_))
        ));
        let mut b = brain(None);
        assert!(matches!(
            b.respond(&o, &mut s),
            Err(RespondError::Law(LawError::Fit(
                FitError::Degenerate { .. }
            )))
        ));
    }
}
