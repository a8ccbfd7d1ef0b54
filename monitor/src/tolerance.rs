//! Default tolerances of the monitor's checks, by mode and noise, overridable under
//! `[monitor]`.
//!
//! Noise-free lockstep: the discrete-time predictions are exact up to rounding, so the
//! tolerances are tight (1e-9). With measurement noise of standard deviation `sigma` (in
//! sensed units; `sigma / r_min` in world units), each agent's position takes a random
//! kick of about `u = a r sigma_w` per tick (`a = K_c dt`, `r` the gain ratio). `s_o` is
//! `|P + i P_perp| / c_s` with `P` linear in the positions, so one tick moves it by about
//! `u sqrt(2N / c_s)`, and over `steps` ticks it wanders by `sqrt(steps)` times that. The
//! defaults allow 8 times this random walk (and 8 times the kick for the one-tick centroid
//! residual); the report prints measured against tolerance, so the margin is visible. An
//! agent's own estimate of `s_o` is off by about `sigma_w sqrt(2N / c_s)` (one tick's noise,
//! not a walk); the agreement checks allow 12 times that, plus 8 times the relative noise of
//! the agreed pair's length when agents normalise (section 6.1). With a partial view an agent
//! fits as few as two agents' places: the agreement checks then allow 12 times the noise of the
//! fit of the two places closest in the pattern, if that is larger.
//! The formation error of each agent follows `e' = (1 - a) e + a sigma_w n` under noise, of
//! stationary variance about `a sigma_w^2 / 2`, so gamma_minus settles near
//! `n^2 a sigma_w^2`; the convergence floor allows 5 times that.
//! Realtime: commands answer observations one or more ticks old, mixed across agents; the
//! monitor predicts each step from the tick each command answered (its age), which is exact,
//! so the noise-free tolerances of the one-step checks stay at 1e-9. A command that does not
//! arrive in time is a fault and shows as a violation. The formation's decay is another
//! matter: `gamma_minus` shrinks as the theory says only while every agent answers the same
//! tick. While the target accelerates, an agent whose command answers a tick older than the
//! others' is displaced from its place by about `dt |a_target| / (K_c r)` (its tracking lag
//! is that much older), so a run on a loaded machine, whose ages differ from agent to agent
//! and tick to tick, settles at a floor rather than at zero (1e-17 with every age 1, 2e-5
//! with one agent of eight always a tick behind, in an independent model of
//! `configs/fig2-example1.toml`, `bench/scripts/realtime_ages_model.py`). The realtime floor allows half the agents a tick behind
//! the others: `n^2 e^2 / 4`, with `e = dt min(a_max / (K_c r), 2 v_max)` from the target's
//! path (`2 v_max dt` bounds the displacement where the path turns sharply).

use enclose_core::config::{ClockMode, Config};
use enclose_core::contracts::report::Tolerances;
use enclose_core::sensing::ScaleSpec;

/// Smallest measurement scale the run can have, for converting sensed noise to world units.
fn min_scale(config: &Config) -> f64 {
    match &config.sensing.scales {
        ScaleSpec::Unit => 1.0,
        ScaleSpec::Given(v) => v.iter().copied().fold(f64::INFINITY, f64::min),
        ScaleSpec::Unknown { range, wobble, .. } => range[0] * (1.0 - wobble),
    }
}

/// Half the rate at which gamma_minus decays, `K_c` (it shrinks by `(1 - K_c dt)^2` per
/// tick). With a steering agent (Remark 5) its term decays at `k_s` and disturbs the
/// formation until `s_o` settles, and when the agents normalise their common gain ratio
/// shrinks as `s_o` grows to `s_star`: `min(K_c r min(1, s_o / s_star), k_s)`.
fn decay_rate(config: &Config, gain: f64, s_o: f64, gain_ratio: f64) -> f64 {
    match (config.steer, config.normalise) {
        (None, _) => gain,
        (Some(st), None) => gain.min(st.gain_per_sec()),
        (Some(st), Some(_)) => {
            (gain * gain_ratio * (s_o / st.s_star()).min(1.0)).min(st.gain_per_sec())
        }
    }
}

/// Realtime: the formation error that commands answering ticks one tick apart leave while
/// the target accelerates (module doc); 0 in lockstep, and for laws that are not the paper's.
fn realtime_jitter_floor(config: &Config, gain: f64, gain_ratio: f64) -> f64 {
    if config.clock.mode != ClockMode::Realtime || gain * gain_ratio <= 0.0 {
        return 0.0;
    }
    let (dt, steps) = (config.clock.dt_secs, config.clock.steps);
    let path = config.target.path(dt, config.sensing.seed);
    let lag = (path.max_acceleration(steps) / (gain * gain_ratio)).min(2.0 * path.max_speed(steps));
    let e = dt * lag;
    let n = config.n_agents() as f64;
    n * n * e * e / 4.0
}

/// The smallest distance between two places of the pattern.
fn closest_places(pattern: &enclose_core::pattern::Pattern) -> f64 {
    let places = pattern.offsets();
    let mut closest = f64::INFINITY;
    for (i, a) in places.iter().enumerate() {
        for b in &places[i + 1..] {
            closest = closest.min((a - b).norm());
        }
    }
    closest
}

/// Defaults for a run, given its initial `s_o` and gain ratio, then the overrides.
pub fn for_run(config: &Config, s_o: f64, gain_ratio: f64) -> Tolerances {
    // The paper's gain; a law that is not one of the paper's predicts no step, and its
    // checks do not use these tolerances' noise terms (0).
    let controller = config.law.controller();
    let gain = controller.map_or(0.0, |c| c.gain_per_sec());
    let a = gain * config.clock.dt_secs;
    let n = config.n_agents() as f64;
    let c_s = config.pattern.c_s();
    let sigma_w = config.sensing.noise_std / min_scale(config);
    let kick = a * gain_ratio * sigma_w;
    let steps = config.clock.steps as f64;
    let size = s_o * (c_s / (2.0 * (n + 1.0))).sqrt();
    let realtime = config.clock.mode == ClockMode::Realtime;
    let base = 1e-9;
    // One agent's estimate of s_o from noisy measurements: P has noise sigma sqrt(2N c_s).
    let estimate = 12.0 * sigma_w * (2.0 * (n + 1.0) / c_s).sqrt() / s_o.max(f64::MIN_POSITIVE);
    // With normalising, the agreed pair's own noise rescales the whole estimate.
    let pair = config.normalise.map_or(0.0, |[i, j]| {
        let c_ij = (config.pattern.offset(i) - config.pattern.offset(j)).norm();
        8.0 * std::f64::consts::SQRT_2 * sigma_w / (s_o * c_ij).max(f64::MIN_POSITIVE)
    });
    // With a partial view an agent may fit as few as two teammates' places: the pair
    // closest in the pattern makes the noisiest fit, `sqrt(2) sigma_w / (s_o |c_i - c_j|)`.
    let view = if config.sensing.visibility.is_full() {
        0.0
    } else {
        12.0 * std::f64::consts::SQRT_2 * sigma_w
            / (s_o * closest_places(&config.pattern)).max(f64::MIN_POSITIVE)
    };
    let estimate = estimate.max(view) + pair;
    let walk =
        8.0 * steps.sqrt() * kick * (2.0 * (n + 1.0) / c_s).sqrt() / s_o.max(f64::MIN_POSITIVE);
    let mut t = Tolerances {
        scale_rel: base + walk,
        angle_rad: base + walk,
        centroid: base * (1.0 + size) + 8.0 * kick,
        formation_rel: 1e-6,
        formation_ratio: (-decay_rate(config, gain, s_o, gain_ratio)
            * steps
            * config.clock.dt_secs)
            .exp()
            .max(1e-12),
        formation_floor: 1e-18 * s_o * s_o * c_s
            + 5.0 * n * n * a * gain_ratio * sigma_w * sigma_w
            + realtime_jitter_floor(config, gain, gain_ratio),
        // A steering agent's term is no similarity motion: gamma_minus decays, not exactly.
        formation_exact: !realtime
            && sigma_w == 0.0
            && config.steer.is_none()
            && config.schedule.is_none()
            && config.rule.is_none()
            && controller.is_some_and(|c| c.variant() == enclose_core::control::Variant::Fixed),
        agreement_rel: base + estimate,
        agreement_rad: base + estimate,
        converged_error: 0.01,
        // The one-tick-late velocity estimate of `encircle` leaves about |a_t| dt / k_radius
        // on the radius (ARCHITECTURE.md, "The encircle baseline").
        radius_rel: 0.01,
        gap_rad: 0.01,
        angular_speed_rel: 0.01,
    };
    // With noise the formation settles at its floor, not at zero: 3 times above it.
    let gm_scale = 2.0 * n * c_s / (2.0 * (n + 1.0)) * s_o * s_o;
    if gm_scale > 0.0 {
        t.converged_error = t
            .converged_error
            .max(3.0 * (t.formation_floor / gm_scale).sqrt());
    }
    overridden(t, config)
}

/// `t` with the config's `[monitor]` overrides applied.
fn overridden(mut t: Tolerances, config: &Config) -> Tolerances {
    let m = &config.monitor;
    if let Some(v) = m.scale_tolerance {
        t.scale_rel = v;
    }
    if let Some(v) = m.angle_tolerance {
        t.angle_rad = v;
    }
    if let Some(v) = m.centroid_tolerance {
        t.centroid = v;
    }
    if let Some(v) = m.formation_ratio {
        t.formation_ratio = v;
    }
    if let Some(v) = m.converged_error {
        t.converged_error = v;
    }
    if let Some(v) = m.radius_tolerance {
        t.radius_rel = v;
    }
    if let Some(v) = m.gap_tolerance {
        t.gap_rad = v;
    }
    if let Some(v) = m.angular_speed_tolerance {
        t.angular_speed_rel = v;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example1(mode: &str) -> Config {
        let text = include_str!("../../configs/fig2-example1.toml")
            .replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""));
        Config::from_toml_str(&text).unwrap()
    }

    /// Lockstep keeps its floor; realtime's covers what commands a tick apart leave: the
    /// independent model's 2e-5 (one agent of eight always a tick behind) and the 3.9e-7 of
    /// issue 22's failed live run, far under the formation's start (4.5).
    #[test]
    fn the_realtime_formation_floor_covers_commands_a_tick_apart() {
        let (s_o, c_s) = (0.970106398087914, example1("lockstep").pattern.c_s());
        let lockstep = for_run(&example1("lockstep"), s_o, 1.0);
        assert_eq!(lockstep.formation_floor, 1e-18 * s_o * s_o * c_s);
        let realtime = for_run(&example1("realtime"), s_o, 1.0);
        let jitter = realtime.formation_floor - lockstep.formation_floor;
        assert!((2e-5..1e-3).contains(&jitter), "{jitter}");
        assert_eq!(realtime.formation_ratio, lockstep.formation_ratio);
        assert_eq!(realtime.converged_error, lockstep.converged_error);
    }

    /// A partial view widens the agreement checks to the noise of the smallest fit (two
    /// places 1 m apart on example 1's square), and only with noise.
    #[test]
    fn a_partial_view_allows_the_noise_of_a_two_agent_fit() {
        let with = |extra: &str| {
            let text = include_str!("../../configs/fig2-example1.toml")
                .replace("noise_std = 0.0\n", "")
                .replace("seed = 1", &format!("seed = 1\n{extra}"));
            for_run(&Config::from_toml_str(&text).unwrap(), 0.97, 1.0)
        };
        assert_eq!(with("range = 2.0").agreement_rel, with("").agreement_rel);
        assert_eq!(with("").agreement_rel, 1e-9);
        let full = with("noise_std = 0.01").agreement_rel;
        let partial = with("noise_std = 0.01\nrange = 2.0").agreement_rel;
        let two = 1e-9 + 12.0 * std::f64::consts::SQRT_2 * 0.01 / 0.97;
        assert!(partial > full, "{partial} <= {full}");
        assert!((partial - two).abs() < 1e-12, "{partial} vs {two}");
    }
}
