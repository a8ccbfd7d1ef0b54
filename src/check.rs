//! `enclose check CONFIG`: validate, then print Theorem 5.5 for the initial configuration.

use std::path::Path;

use enclose_core::collision::safety_condition;
use enclose_core::config::Config;
use enclose_core::exit::Usage;
use enclose_core::Vec2;

/// Read and validate a config; the error says why, naming the key.
pub fn load(path: &Path) -> Result<(Config, String), Usage> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Usage(format!("cannot read {}: {e}", path.display())))?;
    let config =
        Config::from_toml_str(&text).map_err(|e| Usage(format!("{}: {e}", path.display())))?;
    Ok((config, text))
}

/// Whether the TOML at `path` is a campaign (`base` and `[[scenario]]`), not a run config.
fn is_campaign(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        .is_some_and(|t| t.contains_key("base") && t.contains_key("scenario"))
}

/// `enclose check FILE`: a campaign file is validated as one (its base and every run's
/// config), then its base described as a run config ([`describe_run_config`]).
pub fn check_file(path: &Path) -> Result<(), Usage> {
    if is_campaign(path) {
        let base = crate::campaign::validate(path)?;
        say!("its base config:");
        return describe_run_config(&base);
    }
    describe_run_config(path)
}

/// Validate the run config at `path` and print what it runs, its laws' preconditions and
/// Theorem 5.5 for its initial configuration.
fn describe_run_config(path: &Path) -> Result<(), Usage> {
    let (config, _) = load(path)?;
    let c = &config;
    say!("{}: valid", path.display());
    say!(
        "  {} agents, law {} ({}), dt {} s, {} steps ({} s), {}",
        c.n_agents(),
        c.law.name(),
        c.law.parameters(),
        c.clock.dt_secs,
        c.clock.steps,
        c.clock.steps as f64 * c.clock.dt_secs,
        match c.clock.mode {
            enclose_core::config::ClockMode::Lockstep => "lockstep",
            enclose_core::config::ClockMode::Realtime => "realtime",
        }
    );
    for p in c.law_preconditions() {
        say!(
            "  precondition {} of law {}: {} ({})",
            p.name,
            c.law.name(),
            if p.holds {
                "HOLDS"
            } else {
                "FAILS, the run is outside the law's theory"
            },
            p.reason
        );
    }
    remark_5(c);
    if c.compare.matched {
        let m = &c.compare;
        say!(
            "  [compare] match: `enclose compare` tunes the derived encircle baseline's k_radius and k_phase over at most {} real runs, until its mean agent speed over the first {} s is within {} % of this run's and its final radius and angular speed within {} %",
            m.max_runs,
            m.speed_over_secs,
            100.0 * m.speed_within,
            100.0 * m.ring_within
        );
    }
    failover(c);
    faults(c);
    theorem_5_5(c);
    Ok(())
}

/// `[swarm.failover]`: the settings in ticks and seconds, and what the agents detect in.
fn failover(c: &Config) {
    let Some(f) = c.failover else {
        return;
    };
    let secs = |ticks: u64| ticks as f64 * c.clock.dt_secs;
    say!(
        "  failover: an agent whose relative residual (summed over {} ticks, {} s) stays above {} for {} ticks ({} s) is excluded by every agent that sees it so; survivors re-form by `{}`; never below 2 agents; no re-admission",
        f.average_ticks,
        secs(f.average_ticks),
        f.threshold,
        f.window_ticks,
        secs(f.window_ticks),
        f.rule.name()
    );
    let unit = match c.sensing.scales {
        enclose_core::sensing::ScaleSpec::Unit => "metric: a command moves an agent by dt u, known",
        _ => "not metric: the unit of motion is learnt from the team's relative motion before anyone is judged",
    };
    say!("  failover: {unit}");
    if f.clearance_m > 0.0 {
        say!(
            "  failover: survivors keep {:.3} m from an excluded robot (from {:.3} m in, the part of a command that closes on it goes; outside the theory, not checked there)",
            f.clearance_m,
            2.0 * f.clearance_m
        );
    } else {
        say!("  failover: no clearance from excluded robots (off, or the agents cannot know a metre): nothing keeps survivors off a stopped robot");
    }
}

/// The declared faults, each with who carries it out.
fn faults(c: &Config) {
    use enclose_core::faults::{Actor, FaultKind, Wrong};
    for f in &c.faults {
        let who = match f.kind.actor() {
            Actor::World => "the world",
            Actor::Launcher if f.kind.on_links() => "the launcher, on the agents' hosts' links",
            Actor::Launcher => "the launcher, on the processes",
            Actor::Injector => "the injector, on the wire",
            Actor::Agent => "the agent itself",
        };
        let what = match &f.kind {
            FaultKind::WrongLaw(Wrong::Law { name, dalpha }) => format!(
                ": it commands by law {name}{} instead of the run's",
                dalpha.map_or(String::new(), |d| format!(" (dalpha {d} rad)"))
            ),
            FaultKind::LinkLoss { percent } => {
                format!(": {percent} % of the packets in and out of their hosts dropped")
            }
            FaultKind::Partition => ": their hosts' links down, then up again".to_string(),
            FaultKind::WrongLaw(Wrong::Velocity(v)) => format!(
                ": it commands the velocity [{}, {}] (its own frame) instead of the run's law",
                v[0], v[1]
            ),
            _ => String::new(),
        };
        say!(
            "  fault: {} (by {who}{}){what}",
            f.label(),
            if f.kind.disturbs_motion() {
                ", disturbs the motion"
            } else {
                ""
            }
        );
    }
}

/// What Remark 5 adds to the run: a steering agent, a schedule of switches, a rule.
fn remark_5(c: &Config) {
    if let Some(s) = &c.steer {
        say!(
            "  Remark 5: agent {} steers s_o to s_star = {} with k_s = {} 1/s (it senses distances)",
            s.agent_id(),
            s.s_star(),
            s.gain_per_sec()
        );
    }
    if let Some(schedule) = &c.schedule {
        for sw in schedule.switches() {
            say!(
                "  Remark 5: at tick {} (t = {} s) every agent switches to {} (dalpha {} rad)",
                sw.tick,
                sw.tick as f64 * c.clock.dt_secs,
                sw.controller.variant(),
                sw.controller.dalpha_rad()
            );
        }
    }
    if let Some(rule) = &c.rule {
        say!(
            "  Remark 5: each agent runs {} (dalpha {} rad) while its estimate of the target's speed is below {}, {} otherwise",
            rule.below.variant(),
            rule.below.dalpha_rad(),
            rule.speed,
            rule.base.variant()
        );
    }
}

/// Theorem 5.5 (collision avoidance) for the initial configuration of a paper law's run.
fn theorem_5_5(c: &Config) {
    let Some(controller) = c.law.controller() else {
        say!(
            "Theorem 5.5 is the paper's laws' (law {} has its own guarantees)",
            c.law.name()
        );
        return;
    };
    let target0: Vec2 = c.target.path(c.clock.dt_secs, c.sensing.seed).position(0);
    let max_speed = c
        .target
        .path(c.clock.dt_secs, c.sensing.seed)
        .max_speed(c.clock.steps);
    let s = match safety_condition(
        &c.pattern,
        &c.model.points(&c.initial),
        target0,
        controller.gain_per_sec(),
        c.safety.agent_radius,
        c.safety.target_radius,
    ) {
        Ok(s) => s,
        Err(e) => {
            say!("Theorem 5.5 cannot be evaluated: the initial configuration is degenerate ({e})");
            return;
        }
    };
    say!(
        "Theorem 5.5 (agent radius {}, target radius {}):",
        c.safety.agent_radius,
        c.safety.target_radius
    );
    say!(
        "  at t = 0: s_o = {:.6}, alpha_o = {:.6} rad",
        s.s_o,
        s.alpha_o
    );
    if s.initial_holds() {
        say!(
            "  initial condition HOLDS for all {} pairs (smallest margin {:.4})",
            s.pairs.len(),
            s.min_margin()
        );
    } else {
        say!(
            "  initial condition FAILS for {} of {} pairs:",
            s.failing_pairs().count(),
            s.pairs.len()
        );
        for p in s.failing_pairs() {
            let j = if p.j == c.n_agents() {
                "target".to_string()
            } else {
                format!("agent {}", p.j)
            };
            say!("    agent {} - {}: short by {:.4}", p.i, j, -p.margin);
        }
        say!("  (the theorem then does not rule collisions out; the monitor still checks them)");
    }
    let external = matches!(
        c.target,
        enclose_core::target::TargetMotion::External { .. }
    );
    let verdict = if external {
        "unknown before the run (an external target)"
    } else if s.speed_holds(max_speed) {
        "HOLDS"
    } else {
        "FAILS"
    };
    say!(
        "  target speed bound K_c (s_o min|c_iN| - (r + r_t)) = {:.4}; the target's top speed over the run is {:.4}: {verdict}{}",
        s.target_speed_bound,
        max_speed,
        if controller.variant() == enclose_core::control::Variant::Fixed { "" } else { " (the bound is proven for Controller 1 only)" }
    );
}
