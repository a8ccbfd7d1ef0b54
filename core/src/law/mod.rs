//! The `Law` seam: what every control law implements, and the registry that names them.
//!
//! A law turns what one tick shows an agent, in its own frame and scale ([`Sight`]), into a
//! velocity command, and may keep state between ticks (`&mut self`: a law that estimates the
//! target's velocity from successive observations keeps the last one). It also says what the
//! monitor may hold it to ([`Promise`]) and under which conditions of a run its theory
//! applies ([`Law::preconditions`]).
//!
//! The harness around a law (the agent's `respond`) does the rest for every law alike:
//! rescaling to the agreed pair (section 6.1), the pattern fit (eq. 9, 11) whose `alpha_o`
//! and `s_o` every agent reports as telemetry (the monitor's yardstick, whatever the law),
//! and refusing a non-finite command.
//!
//! A new law is one file in this folder and one line in [`REGISTRY`]; its parameters come
//! from the config's optional `[law]` table, which its builder validates (ARCHITECTURE.md,
//! "Adding a law").

pub mod aranda;
pub mod encircle;
mod params;

pub use params::Params;

use crate::clock::ClockMode;
use crate::control::Controller;
use crate::pattern::Pattern;
use crate::pattern_fit::{FitError, PatternFit};
use crate::sensing::{FrameSpec, ScaleSpec};
use crate::Vec2;

/// What one tick shows agent `agent_id`, in its own frame and (after any normalising) its
/// own scale.
#[derive(Debug, Clone, Copy)]
pub struct Sight<'a> {
    /// This agent's id (its place in the pattern).
    pub agent_id: usize,
    /// The tick of the observation.
    pub tick: u64,
    /// The tick period, s.
    pub dt_secs: f64,
    /// The position relative to this one of every agent it sees (its own entry is zero).
    pub agents: &'a [Vec2],
    /// The ids of `agents` entry by entry, increasing, with a partial view (`[sensing]
    /// range`, `k_nearest`, `fov_deg`); none when it sees every agent, in id order.
    pub seen: Option<&'a [usize]>,
    /// The target's position relative to this agent.
    pub target: Vec2,
    /// The pattern fitted to `agents` (eq. 9, 11), or why it is degenerate.
    pub fit: &'a Result<PatternFit, FitError>,
}

impl Sight<'_> {
    /// This agent's entry in `agents`.
    pub fn own_index(&self) -> usize {
        self.seen.map_or(self.agent_id, |ids| {
            ids.iter()
                .position(|&j| j == self.agent_id)
                .expect("a view holds its own agent")
        })
    }
}

/// The target's velocity in an agent's own frame, from two successive observations and the
/// agent's own command between them: `v_t^ = (d_k - d_k-1) / (m dt) + u_k-1`, `d` the target
/// relative to the agent, `m` the ticks between (exact when the command was applied).
#[derive(Debug, Clone, Copy, Default)]
pub struct TargetEstimate {
    /// `(tick, target relative to the agent, the command sent)` of the last answered tick.
    last: Option<(u64, Vec2, Vec2)>,
}

impl TargetEstimate {
    /// The estimate at `sight`, if an earlier tick was answered.
    pub fn velocity(&self, sight: &Sight<'_>) -> Option<Vec2> {
        match self.last {
            Some((tick, target, u)) if sight.tick > tick => {
                let ticks = (sight.tick - tick) as f64;
                Some((sight.target - target) / (ticks * sight.dt_secs) + u)
            }
            _ => None,
        }
    }

    /// Remember this tick's observation and the command sent for it.
    pub fn answered(&mut self, sight: &Sight<'_>, command: Vec2) {
        self.last = Some((sight.tick, sight.target, command));
    }
}

/// Why a law gives no command this tick.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LawError {
    /// The law needs the pattern fit and the configuration is degenerate.
    #[error(transparent)]
    Fit(#[from] FitError),
    /// The law's own quantities are undefined (e.g. an agent on top of the target).
    #[error("{0}")]
    Degenerate(String),
}

/// What a law promises, for the monitor to choose its invariants from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Promise {
    /// Aranda et al.'s laws: `s_o` and `alpha_o` move as the controller predicts (Lemma 5.1,
    /// 5.2), the centroid tracks the target (Theorem 5.4), gamma_minus decays.
    Similarity(Controller),
    /// Franchi et al.'s encirclement: radius, gaps and angular speed converge.
    Encircle(encircle::Encircle),
    /// Nothing beyond what every run is checked for (collisions, liveness); gamma and
    /// gamma_minus are still measured.
    Nothing,
}

/// The conditions of a run a law's theory may depend on.
#[derive(Debug, Clone, Copy)]
pub struct Conditions<'a> {
    /// The agents' frames.
    pub frames: &'a FrameSpec,
    /// The agents' measurement scales.
    pub scales: &'a ScaleSpec,
    /// The agreed pair every agent rescales to, if any (section 6.1).
    pub normalise: Option<[usize; 2]>,
    /// Measurement noise, standard deviation.
    pub noise_std: f64,
    /// The clock.
    pub mode: ClockMode,
}

/// One condition of a law's theory, for this run.
#[derive(Debug, Clone, PartialEq)]
pub struct Precondition {
    /// Short name, e.g. `equal-gains`.
    pub name: &'static str,
    /// Whether this run meets it.
    pub holds: bool,
    /// Why, one sentence (what the theory assumes, and what this run does).
    pub reason: String,
}

/// One control law, as one agent runs it.
pub trait Law: Send + std::fmt::Debug {
    /// The command for this tick, in the same frame and scale as `sight`.
    fn command(&mut self, sight: &Sight<'_>) -> Result<Vec2, LawError>;
    /// What the monitor may hold this law to.
    fn promise(&self) -> Promise;
    /// The conditions of its theory, judged for a run (none by default).
    fn preconditions(&self, _run: &Conditions<'_>) -> Vec<Precondition> {
        Vec::new()
    }
}

/// What a law's builder is given: the run's shape and the law's parameters.
#[derive(Debug, Clone, Copy)]
pub struct LawSetup<'a> {
    /// The law's registered name.
    pub name: &'static str,
    /// The prescribed pattern (centred on the target's place).
    pub pattern: &'a Pattern,
    /// The tick period, s.
    pub dt_secs: f64,
    /// `swarm.gain`, if given.
    pub gain: Option<f64>,
    /// `swarm.dalpha`, if given.
    pub dalpha: Option<f64>,
    /// The `[law]` table (empty if absent).
    pub params: &'a toml::Table,
}

/// Why a law cannot be built from the config, with the key to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{key}`: {message}")]
pub struct LawConfigError {
    /// Dotted key, e.g. `law.radius`.
    pub key: String,
    /// What is wrong and how to fix it.
    pub message: String,
}

impl LawConfigError {
    /// An error on `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// A law's builder.
pub type Build = fn(&LawSetup<'_>) -> Result<Box<dyn Law>, LawConfigError>;

/// One registered law.
pub struct Registration {
    /// Its name in configs (`swarm.law`) and on the command line.
    pub name: &'static str,
    /// One line on what it is.
    pub about: &'static str,
    /// Validate its parameters and build it for one agent.
    pub build: Build,
}

impl std::fmt::Debug for Registration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Registration")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// Every law enclose knows, by name. A new law adds one line here.
pub const REGISTRY: &[Registration] = &[
    aranda::FIXED,
    aranda::ROTATING,
    aranda::ROTATING_SAMPLED,
    encircle::REGISTRATION,
];

/// The registered law called `name`.
pub fn find(name: &str) -> Option<&'static Registration> {
    REGISTRY.iter().find(|r| r.name == name)
}

/// The registered names, for error messages: `` `fixed`, `rotating`, ... ``.
pub fn names() -> String {
    REGISTRY
        .iter()
        .map(|r| format!("`{}`", r.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The run's law, validated: its registration and parameters, built once to check them.
#[derive(Debug, Clone)]
pub struct LawSpec {
    registration: &'static Registration,
    pattern: Pattern,
    dt_secs: f64,
    gain: Option<f64>,
    dalpha: Option<f64>,
    params: toml::Table,
    promise: Promise,
}

impl LawSpec {
    /// Look the law up and build it once, so bad parameters fail here (at load and at
    /// `enclose check`), naming the key.
    pub fn new(
        name: &str,
        pattern: &Pattern,
        dt_secs: f64,
        gain: Option<f64>,
        dalpha: Option<f64>,
        params: toml::Table,
    ) -> Result<Self, LawConfigError> {
        let registration = find(name).ok_or_else(|| {
            LawConfigError::new(
                "swarm.law",
                format!("unknown law `{name}`: use one of {}", names()),
            )
        })?;
        let mut spec = Self {
            registration,
            pattern: pattern.clone(),
            dt_secs,
            gain,
            dalpha,
            params,
            promise: Promise::Nothing,
        };
        spec.promise = spec.build()?.promise();
        Ok(spec)
    }

    /// The law's registered name.
    pub fn name(&self) -> &'static str {
        self.registration.name
    }

    /// What the law promises.
    pub fn promise(&self) -> Promise {
        self.promise
    }

    /// The paper's controller, for the laws that are one.
    pub fn controller(&self) -> Option<Controller> {
        match self.promise {
            Promise::Similarity(c) => Some(c),
            Promise::Encircle(_) | Promise::Nothing => None,
        }
    }

    /// `swarm.gain`, if given.
    pub fn gain(&self) -> Option<f64> {
        self.gain
    }

    /// `swarm.dalpha`, if given.
    pub fn dalpha(&self) -> Option<f64> {
        self.dalpha
    }

    /// The `[law]` table.
    pub fn params(&self) -> &toml::Table {
        &self.params
    }

    /// Its parameters in one phrase: `gain 1 1/s, dalpha 0.6 rad` for the paper's laws,
    /// the `[law]` table's `key = value` pairs for the others.
    pub fn parameters(&self) -> String {
        match self.promise {
            Promise::Similarity(c) => format!(
                "gain {} 1/s, dalpha {} rad",
                c.gain_per_sec(),
                c.dalpha_rad()
            ),
            _ => self
                .params
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", "),
        }
    }

    /// A fresh instance for one agent.
    pub fn build(&self) -> Result<Box<dyn Law>, LawConfigError> {
        (self.registration.build)(&LawSetup {
            name: self.registration.name,
            pattern: &self.pattern,
            dt_secs: self.dt_secs,
            gain: self.gain,
            dalpha: self.dalpha,
            params: &self.params,
        })
    }

    /// This law with another name, gain or dalpha (an agent's command-line overrides).
    pub fn with_overrides(
        &self,
        name: Option<&str>,
        gain: Option<f64>,
        dalpha: Option<f64>,
    ) -> Result<Self, LawConfigError> {
        Self::new(
            name.unwrap_or(self.name()),
            &self.pattern,
            self.dt_secs,
            gain.or(self.gain),
            dalpha.or(self.dalpha),
            self.params.clone(),
        )
    }

    /// This law for another pattern (a reduced team's, after failover excludes agents).
    pub fn with_pattern(&self, pattern: &Pattern) -> Result<Self, LawConfigError> {
        Self::new(
            self.name(),
            pattern,
            self.dt_secs,
            self.gain,
            self.dalpha,
            self.params.clone(),
        )
    }

    /// The law's preconditions, judged for a run.
    pub fn preconditions(&self, run: &Conditions<'_>) -> Vec<Precondition> {
        self.build()
            .map(|law| law.preconditions(run))
            .unwrap_or_default()
    }
}

impl PartialEq for LawSpec {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
            && self.gain == other.gain
            && self.dalpha == other.dalpha
            && self.params == other.params
            && self.promise == other.promise
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Variant;
    use crate::pattern_fit::fit;

    fn pattern() -> Pattern {
        Pattern::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(1.0, 1.5),
        ])
        .unwrap()
    }

    fn spec(name: &str, params: &str) -> Result<LawSpec, LawConfigError> {
        let table: toml::Table = toml::from_str(params).unwrap();
        LawSpec::new(name, &pattern(), 0.01, Some(2.0), Some(0.4), table)
    }

    #[test]
    fn every_registered_name_builds_and_is_found() {
        for r in REGISTRY {
            assert_eq!(find(r.name).unwrap().name, r.name);
            assert!(!r.about.is_empty());
        }
        let e = spec("spinning", "").unwrap_err();
        assert_eq!(e.key, "swarm.law");
        assert!(e.message.contains("`rotating-sampled`"), "{e}");
    }

    /// Behind the seam, the paper's laws compute exactly what `Controller::command` does
    /// (bit for bit), and promise their controller.
    #[test]
    fn the_paper_laws_are_the_controller_bit_for_bit() {
        let q = [
            Vec2::new(0.3, -0.2),
            Vec2::new(2.5, 0.7),
            Vec2::new(0.4, 2.9),
        ];
        for (name, variant) in [
            ("fixed", Variant::Fixed),
            ("rotating", Variant::Rotating),
            ("rotating-sampled", Variant::RotatingSampled),
        ] {
            let s = spec(name, "").unwrap();
            let c = Controller::new(variant, 2.0, 0.4, 0.01).unwrap();
            assert_eq!(s.promise(), Promise::Similarity(c));
            let mut law = s.build().unwrap();
            for k in 0..3 {
                let rel: Vec<Vec2> = q.iter().map(|p| p - q[k]).collect();
                let f = fit(&pattern(), &rel);
                let target = Vec2::new(1.0, 0.5) - q[k];
                let u = law
                    .command(&Sight {
                        seen: None,
                        agent_id: k,
                        tick: 0,
                        dt_secs: 0.01,
                        agents: &rel,
                        target,
                        fit: &f,
                    })
                    .unwrap();
                let expect = c.command(&pattern(), k, f.as_ref().unwrap(), target);
                assert_eq!(u, expect, "{name}");
            }
        }
    }

    #[test]
    fn law_parameters_are_checked_by_the_law_naming_the_key() {
        let e = spec("fixed", "radius = 1.0").unwrap_err();
        assert_eq!(e.key, "law.radius");
        assert!(e.message.contains("takes no"), "{e}");
        let table = toml::Table::new();
        let e = LawSpec::new("fixed", &pattern(), 0.01, None, None, table).unwrap_err();
        assert_eq!(e.key, "swarm.gain");
        assert!(e.message.contains("add `gain"), "{e}");
        let e = spec("rotating", "")
            .unwrap()
            .with_overrides(None, None, Some(2.0));
        assert_eq!(e.unwrap_err().key, "swarm.dalpha");
    }

    #[test]
    fn unequal_scales_without_normalising_put_the_paper_laws_outside_their_theory() {
        let s = spec("fixed", "").unwrap();
        let frames = FrameSpec::Aligned;
        let run = |scales: &ScaleSpec, normalise| {
            s.preconditions(&Conditions {
                frames: &frames,
                scales,
                normalise,
                noise_std: 0.0,
                mode: ClockMode::Lockstep,
            })
        };
        let unequal = ScaleSpec::Given(vec![1.0, 2.0, 1.0]);
        let p = run(&unequal, None);
        assert_eq!(p.len(), 1);
        assert!(!p[0].holds && p[0].reason.contains("normalise"), "{p:?}");
        assert!(run(&unequal, Some([0, 1]))[0].holds);
        assert!(run(&ScaleSpec::Unit, None)[0].holds);
    }
}
