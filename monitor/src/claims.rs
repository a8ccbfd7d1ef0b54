//! What the law's theory claims of a run, measured over it and reported, never checked: the
//! verdict does not depend on them. The checks ([`crate::invariant`]) hold the run to the
//! law's prediction of each step, which is exact whether or not the theory applies; a claim
//! is the paper's own statement about the whole run, and says how far the truth was from it.
//!
//! - The paper's laws: Lemma 5.1 (`s_o` constant) and Lemma 5.2 (`alpha_o` constant under
//!   Controller 1, turning at `K_c r tan(dalpha)` under Controller 2), from the first tick
//!   seen, again from the end of each declared fault or gap. Outside the theory (unequal
//!   effective gains), with a steering agent (Remark 5), or for the printed Controller 2
//!   (its sampled form is not the Lemmas' continuous law), the claim does not apply and the
//!   sentence says why: "s_o moved 7.7 % over the run (Lemma 5.1 does not apply: unequal
//!   effective gains)".
//! - `encircle` outside its theory (non-metric sensing), where its convergence is not
//!   checked: the ring's final radius, gaps and angular speed against the law's.

use enclose_core::config::Config;
use enclose_core::contracts::report::{ClaimReport, Tolerances};
use enclose_core::control::{Controller, Variant};
use enclose_core::law::encircle::{even_gap, Encircle};
use enclose_core::law::Promise;
use enclose_core::ring::Ring;
use enclose_core::wrap_angle;

use crate::facts::Facts;
use crate::invariant::encircle::radius_error;
use crate::invariant::{inside_theory, RunView, TickView};
use crate::observer::{Decided, Observer};
use crate::step::Step;
use crate::words::{num, percent};

/// The claims of one run and what has been measured of them.
#[derive(Debug, Clone, Default)]
pub struct Claims {
    lemmas: Option<Lemmas>,
    ring: Option<RingClaims>,
}

/// One claim as the run's config makes it: its words, whether it applies, its tolerance.
#[derive(Debug, Clone)]
struct Claim {
    name: &'static str,
    claim: String,
    why_not: Option<String>,
    tolerance: f64,
}

impl Claim {
    fn report(&self, measured: f64, ticks: u64, sentence: String) -> ClaimReport {
        ClaimReport {
            name: self.name.to_string(),
            claim: self.claim.clone(),
            applies: self.why_not.is_none(),
            why_not: self.why_not.clone(),
            measured,
            tolerance: self.tolerance,
            borne_out: measured <= self.tolerance,
            ticks,
            sentence,
        }
    }
}

/// Lemma 5.1 and 5.2, measured from an anchor (the first tick, the end of a fault or gap).
#[derive(Debug, Clone)]
struct Lemmas {
    scale: Claim,
    angle: Claim,
    /// Lemma 5.2 claims a turn (Controller 2 is in use), not a constant angle.
    turning: bool,
    anchor: Option<Anchor>,
    previous_alpha: f64,
    largest_scale: f64,
    largest_angle: f64,
    /// Steps measured.
    ticks: u64,
    /// Steps seen (every tick after the first).
    steps: u64,
}

/// Where a stretch of measurement starts, and how far it has come.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    s_o: f64,
    /// `alpha_o`'s change since, unwrapped.
    turned: f64,
    /// The turn Lemma 5.2 claims since.
    claimed: f64,
}

/// The ring of `encircle` outside its theory, measured at the end.
#[derive(Debug, Clone)]
struct RingClaims {
    law: Encircle,
    n_agents: usize,
    radius: Claim,
    gaps: Claim,
    angular_speed: Claim,
    /// What the angular speed's error is relative to, rad/s: `max(|omega|, 0.1)`.
    omega_scale: f64,
}

/// Why the theory does not apply to a run outside it: its failing preconditions, short.
fn outside(config: &Config) -> Option<String> {
    let failing: Vec<String> = config
        .law_preconditions()
        .into_iter()
        .filter(|p| !p.holds)
        .map(|p| match p.name {
            "equal-gains" => "unequal effective gains".to_string(),
            "metric-sensing" => "non-metric sensing, and `law.radius` is metric".to_string(),
            "rule-one-unit" => "the agents' rule thresholds are in unequal units".to_string(),
            "full-visibility" => "a partial view: each agent sees only some teammates".to_string(),
            other => format!("precondition `{other}` does not hold"),
        })
        .collect();
    (!failing.is_empty()).then(|| failing.join("; "))
}

/// The paper's laws a run uses: its own, its schedule's, its rule's.
fn laws_in_use(config: &Config, run: Controller) -> Vec<Controller> {
    match (&config.schedule, &config.rule) {
        (Some(s), _) => s.controllers().collect(),
        (None, Some(r)) => vec![r.base, r.below],
        (None, None) => vec![run],
    }
}

impl Claims {
    /// The claims of a run of `config`, with its tolerances.
    pub fn for_run(config: &Config, tol: &Tolerances) -> Self {
        match config.law.promise() {
            Promise::Similarity(run) => Claims {
                lemmas: Some(Lemmas::new(config, run, tol)),
                ring: None,
            },
            Promise::Encircle(law) if !inside_theory(config) => Claims {
                lemmas: None,
                ring: Some(RingClaims::new(config, law, tol)),
            },
            _ => Claims::default(),
        }
    }

    /// Measure one tick.
    pub fn tick(&mut self, v: &TickView<'_>) {
        if let Some(l) = &mut self.lemmas {
            l.tick(v);
        }
    }

    /// What has been measured of every claim so far (the ring's only once the run is over).
    pub fn reports(&self, run: &RunView) -> Vec<ClaimReport> {
        let mut out = Vec::new();
        if let Some(l) = &self.lemmas {
            out.extend(l.reports());
        }
        if let (Some(r), true) = (&self.ring, run.finished) {
            out.extend(r.reports(run.last_ring.as_ref()));
        }
        out
    }
}

impl Observer for Claims {
    fn name(&self) -> &'static str {
        "claims"
    }

    fn on_tick(&mut self, facts: &Facts, decided: &Decided<'_>) {
        self.tick(&TickView::of(facts, decided.step));
    }
}

impl Lemmas {
    fn new(config: &Config, run: Controller, tol: &Tolerances) -> Self {
        let laws = laws_in_use(config, run);
        let theory = outside(config);
        let printed = laws.iter().any(|c| c.variant() == Variant::Rotating).then(|| {
            "the printed Controller 2, sampled at dt, is not the Lemmas' continuous law (DESIGN.md)"
                .to_string()
        });
        let steered = config
            .steer
            .map(|s| format!("agent {} steers s_o (Remark 5)", s.agent_id()));
        let turning = laws.iter().any(|c| c.variant() != Variant::Fixed);
        let angle_claim = if !turning {
            "alpha_o constant (Lemma 5.2)".to_string()
        } else if laws.len() > 1 {
            "alpha_o turns at the rate of the law in force: 0 under Controller 1, K_c r tan(dalpha) under Controller 2 (Lemma 5.2; r the agents' common gain ratio)".to_string()
        } else if config.normalise.is_none()
            && config.sensing.scales == enclose_core::sensing::ScaleSpec::Unit
        {
            format!(
                "alpha_o turns at K_c tan(dalpha) = {} rad/s (Lemma 5.2)",
                num(run.gain_per_sec() * run.dalpha_rad().tan())
            )
        } else {
            "alpha_o turns at K_c r tan(dalpha), r the agents' common gain ratio (Lemma 5.2)"
                .to_string()
        };
        Lemmas {
            scale: Claim {
                name: "lemma-5.1",
                claim: "s_o constant (Lemma 5.1)".into(),
                why_not: theory.clone().or(steered).or(printed.clone()),
                tolerance: tol.scale_rel,
            },
            angle: Claim {
                name: "lemma-5.2",
                claim: angle_claim,
                why_not: theory.or(printed),
                tolerance: tol.angle_rad,
            },
            turning,
            anchor: None,
            previous_alpha: 0.0,
            largest_scale: 0.0,
            largest_angle: 0.0,
            ticks: 0,
            steps: 0,
        }
    }

    /// A predicted step is measured against the anchor; any other starts a stretch here.
    fn tick(&mut self, v: &TickView<'_>) {
        let (s_o, alpha) = (v.record.s_o, v.record.alpha_o);
        if self.anchor.is_some() {
            self.steps += 1;
        }
        match (v.step, &mut self.anchor) {
            (Step::Predicted(p), Some(a)) => {
                a.turned += wrap_angle(alpha - self.previous_alpha);
                a.claimed += p.lemma_turn_rad;
                self.largest_scale = self.largest_scale.max((s_o / a.s_o - 1.0).abs());
                self.largest_angle = self.largest_angle.max((a.turned - a.claimed).abs());
                self.ticks += 1;
            }
            _ => {
                self.anchor = Some(Anchor {
                    s_o,
                    turned: 0.0,
                    claimed: 0.0,
                });
            }
        }
        self.previous_alpha = alpha;
    }

    fn reports(&self) -> [ClaimReport; 2] {
        // Across a declared fault or a gap the Lemmas say nothing: each stretch between
        // them is measured from its start.
        let over = if self.ticks == self.steps {
            "over the run".to_string()
        } else {
            format!(
                "over the {} of the run's {} steps outside declared faults and gaps",
                self.ticks, self.steps
            )
        };
        let (s, a) = (self.largest_scale, self.largest_angle);
        let measured = |x: f64| if self.ticks == 0 { f64::NAN } else { x };
        let scale = self.scale.report(
            measured(s),
            self.ticks,
            match (self.ticks, &self.scale.why_not) {
                (0, _) => "s_o: not measured yet (Lemma 5.1 claims it constant)".to_string(),
                (_, Some(why)) => {
                    format!("s_o moved {} {over} (Lemma 5.1 does not apply: {why})", percent(s))
                }
                _ if s <= self.scale.tolerance => {
                    format!("s_o constant to {} of itself {over} (Lemma 5.1)", num(s))
                }
                _ => format!(
                    "s_o moved {} {over}, more than the {} of the checks (Lemma 5.1 claims it constant)",
                    percent(s),
                    num(self.scale.tolerance)
                ),
            },
        );
        let angle = self
            .angle
            .report(measured(a), self.ticks, self.angle_sentence(&over));
        [scale, angle]
    }

    fn angle_sentence(&self, over: &str) -> String {
        let a = self.largest_angle;
        let tol = self.angle.tolerance;
        match (self.ticks, &self.angle.why_not, self.turning) {
            (0, _, _) => format!("alpha_o: not measured yet ({})", self.angle.claim),
            (_, Some(why), false) => format!(
                "alpha_o moved {} rad {over} (Lemma 5.2 does not apply: {why})",
                num(a)
            ),
            (_, Some(why), true) => format!(
                "alpha_o departed up to {} rad from the turn Lemma 5.2 claims {over} (it does not apply: {why})",
                num(a)
            ),
            (_, None, false) if a <= tol => {
                format!("alpha_o constant to {} rad {over} (Lemma 5.2)", num(a))
            }
            (_, None, false) => format!(
                "alpha_o moved {} rad {over}, more than the {} rad of the checks (Lemma 5.2 claims it constant)",
                num(a),
                num(tol)
            ),
            (_, None, true) if a <= tol => format!(
                "alpha_o turned as Lemma 5.2 claims, to {} rad {over}",
                num(a)
            ),
            (_, None, true) => format!(
                "alpha_o departed up to {} rad from the turn Lemma 5.2 claims {over}, more than the {} rad of the checks",
                num(a),
                num(tol)
            ),
        }
    }
}

impl RingClaims {
    fn new(config: &Config, law: Encircle, tol: &Tolerances) -> Self {
        let why_not = outside(config);
        let n_agents = config.n_agents();
        RingClaims {
            law,
            n_agents,
            radius: Claim {
                name: "radius",
                claim: format!(
                    "every agent's distance to the target converges to radius = {}",
                    law.radius
                ),
                why_not: why_not.clone(),
                tolerance: tol.radius_rel,
            },
            gaps: Claim {
                name: "gaps",
                claim: format!(
                    "the angular gaps between neighbours converge to 2 pi / N = {:.6} rad",
                    even_gap(n_agents)
                ),
                why_not: why_not.clone(),
                tolerance: tol.gap_rad,
            },
            angular_speed: Claim {
                name: "angular-speed",
                claim: format!(
                    "the ring turns around the target at omega = {} rad/s",
                    law.omega
                ),
                why_not,
                tolerance: tol.angular_speed_rel,
            },
            omega_scale: law.omega.abs().max(0.1),
        }
    }

    /// The ring at the end against the law's.
    fn reports(&self, ring: Option<&Ring>) -> [ClaimReport; 3] {
        let why = |c: &Claim| {
            c.why_not.as_deref().map_or(String::new(), |w| {
                format!(" (its convergence does not apply: {w})")
            })
        };
        let Some(r) = ring else {
            let none = |c: &Claim| c.report(f64::NAN, 0, format!("{}: no tick seen", c.name));
            return [
                none(&self.radius),
                none(&self.gaps),
                none(&self.angular_speed),
            ];
        };
        let radius = radius_error(r, self.law.radius) / self.law.radius;
        let speed = (r.angular_speed - self.law.omega).abs() / self.omega_scale;
        [
            self.radius.report(
                radius,
                1,
                format!(
                    "every agent ended {} to {} from the target, up to {} off radius = {}{}",
                    num(r.radius_min),
                    num(r.radius_max),
                    percent(radius),
                    self.law.radius,
                    why(&self.radius)
                ),
            ),
            self.gaps.report(
                r.gap_error_max,
                1,
                format!(
                    "the gaps between neighbours ended up to {} rad off 2 pi / N = {}{}",
                    num(r.gap_error_max),
                    num(even_gap(self.n_agents)),
                    why(&self.gaps)
                ),
            ),
            self.angular_speed.report(
                speed,
                1,
                format!(
                    "the ring ended turning at {} rad/s, against omega = {} rad/s{}",
                    num(r.angular_speed),
                    self.law.omega,
                    why(&self.angular_speed)
                ),
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{config, facts_at};

    fn observe(c: &mut Claims, f: &Facts, step: &Step) {
        let decided = crate::fixture::quiet(step);
        c.on_tick(f, &decided);
    }

    fn predicted(previous: &Facts) -> Step {
        let law = config().law.controller().unwrap();
        Step::Predicted(crate::step::Prediction {
            z_drift: nalgebra::Complex::new(0.0, 0.0),
            previous_centroid: previous.centroid,
            previous_target: previous.record.target,
            dcentroid: enclose_core::Vec2::zeros(),
            gamma_minus: 0.0,
            steered_s_o: None,
            own_step: law.step_prediction(1.0),
            lemma_turn_rad: law.lemma_turn_rad(1.0),
            previous_similarity: (previous.record.s_o, previous.record.alpha_o),
            ruled: None,
        })
    }

    #[test]
    fn lemma_5_1_measures_how_far_s_o_moved_from_the_anchor() {
        let config = config();
        let tol = crate::tolerance::for_run(&config, 1.0, 1.0);
        let mut c = Claims::for_run(&config, &tol);
        let still = facts_at(0);
        observe(&mut c, &still, &Step::Anchored);
        observe(&mut c, &facts_at(1), &predicted(&still));
        let mut grown = facts_at(2);
        grown.record.s_o *= 1.1;
        observe(&mut c, &grown, &predicted(&still));
        let run = crate::fixture::run_view(2, true);
        let reports = c.reports(&run);
        let scale = reports.iter().find(|r| r.name == "lemma-5.1").unwrap();
        assert!((scale.measured - 0.1).abs() < 1e-9, "{scale:?}");
        assert!(!scale.borne_out);
    }
}
