//! `enclose compare --match`: the paper's matching of the baseline (section 7: "we selected
//! the parameters in the two methods such that in both cases the agents reached an
//! equivalent final configuration and gyrating speed, with identical initial positions and
//! very similar initial velocities").
//!
//! The derived `encircle` config already has the paper law's final ring (its `radius`) and
//! turn (`omega`); its free gains are `k_radius` and `k_phase`. The search scales both by one
//! factor `lambda` from the derived ones (`lambda = 1`) and runs the baseline for real, until
//! its mean agent speed over the first `[compare] speed_over_secs` is within `speed_within`
//! of the paper law's and its final radius and angular speed within `ring_within`: the
//! derived gains first; then half or twice them, towards the paper's speed; then the secant
//! through the last two runs, aimed at the middle of the allowed band on the side the
//! derived gains are. The mean initial speed grows with `lambda` (the gains add to a turn
//! at `omega` that does not depend on them); too small a `lambda` leaves the radius
//! unconverged by the end, which the ring's condition catches.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use enclose_core::config::{CompareSettings, Config};

use super::measure::{read_report, read_trajectory, Matchable};

/// One baseline run of the search.
#[derive(Debug, Clone)]
pub struct Tried {
    /// The factor on the derived gains.
    pub lambda: f64,
    /// `law.k_radius`, 1/s.
    pub k_radius: f64,
    /// `law.k_phase`, 1/s.
    pub k_phase: f64,
    pub dir: PathBuf,
    /// Its config, verbatim TOML.
    pub text: String,
    /// What it measured.
    pub measured: Matchable,
    /// How far from the paper law's: initial speed, radius, angular speed, as fractions.
    pub off: (f64, f64, f64),
    /// Whether it met every condition.
    pub matched: bool,
}

/// The search's runs and which one matched.
#[derive(Debug, Clone)]
pub struct Search {
    /// Every baseline run, the derived gains' first.
    pub tried: Vec<Tried>,
    /// The one that matched, if any.
    pub matched: Option<usize>,
    /// Wall time of the search, s.
    pub secs: f64,
}

/// Where and how the runs are carried out.
#[derive(Debug, Clone)]
pub struct Runner {
    /// The `enclose` executable.
    pub me: PathBuf,
    /// Give up on one run after this many seconds.
    pub timeout: f64,
}

impl Runner {
    /// One `enclose run` of `text` into `dir`: its exit code.
    pub fn run(&self, label: &str, dir: &Path, text: &str) -> Result<Option<i32>> {
        crate::campaign::say(&format!(
            "enclose compare: running `{label}` into {}",
            dir.display()
        ));
        let (code, wall) = crate::campaign::run_one(&self.me, dir, text, self.timeout)?;
        crate::campaign::say(&format!(
            "enclose compare: `{label}` exited {} after {wall:.1} s",
            code.map_or("by a signal".into(), |c| c.to_string())
        ));
        Ok(code)
    }
}

/// The derived config with both gains scaled by `lambda`; and the gains.
fn scaled(derived: &str, lambda: f64) -> Result<(String, f64, f64)> {
    let mut doc: toml::Table = toml::from_str(derived).context("the derived config")?;
    let law = doc
        .get_mut("law")
        .and_then(|l| l.as_table_mut())
        .context("the derived config has no [law]")?;
    let gain = |law: &toml::Table, key: &str| law.get(key).and_then(toml::Value::as_float);
    let (kr, kp) = (
        gain(law, "k_radius").context("law.k_radius")? * lambda,
        gain(law, "k_phase").context("law.k_phase")? * lambda,
    );
    law.insert("k_radius".into(), toml::Value::Float(kr));
    law.insert("k_phase".into(), toml::Value::Float(kp));
    let text = toml::to_string(&doc)?;
    Config::from_toml_str(&text).context("the scaled encircle config")?;
    Ok((text, kr, kp))
}

/// The largest factor the law accepts: `k_radius dt <= 1`, `k_phase dt <= 0.5`.
fn lambda_max(derived: &str) -> Result<f64> {
    let (_, kr, kp) = scaled(derived, 1.0)?;
    let dt = Config::from_toml_str(derived)?.clock.dt_secs;
    Ok((1.0 / (dt * kr)).min(0.5 / (dt * kp)))
}

/// The next factor to try after `tried`, aiming the initial speed at `aim`; none when the
/// search has nowhere new to go.
fn next_lambda(tried: &[Tried], aim: f64, max: f64) -> Option<f64> {
    let last = tried.last()?;
    let next = match tried {
        [_] if last.measured.initial_speed > aim => last.lambda / 2.0,
        [_] => last.lambda * 2.0,
        [.., a, b] => {
            let slope =
                (b.measured.initial_speed - a.measured.initial_speed) / (b.lambda - a.lambda);
            if !(slope.is_finite() && slope > 0.0) {
                return None;
            }
            b.lambda + (aim - b.measured.initial_speed) / slope
        }
        [] => return None,
    };
    let next = next.clamp(max * 1e-3, max);
    tried
        .iter()
        .all(|t| (t.lambda - next).abs() > 1e-6 * max)
        .then_some(next)
}

/// Search the baseline's gains against the paper law's run (measured as `paper`), from
/// the `derived` config, with the runs in `out`: the derived gains into
/// `out/encircle-derived`, the others into `out/match/NN`.
pub fn search(
    runner: &Runner,
    derived: &str,
    paper: &Matchable,
    settings: &CompareSettings,
    out: &Path,
) -> Result<Search> {
    let started = Instant::now();
    let max = lambda_max(derived)?;
    let mut tried: Vec<Tried> = Vec::new();
    let mut lambda = Some(1.0);
    let mut aim = paper.initial_speed;
    while let Some(l) = lambda.filter(|_| tried.len() < settings.max_runs as usize) {
        let (text, k_radius, k_phase) = scaled(derived, l)?;
        let dir = match tried.len() {
            0 => out.join("encircle-derived"),
            n => out.join("match").join(format!("{:02}", n + 1)),
        };
        runner.run(
            &format!("encircle, k_radius = k_phase = {k_radius:.4}"),
            &dir,
            &text,
        )?;
        let measured = Matchable::of(
            &read_trajectory(&dir.join("trajectory.csv"))?,
            &read_report(&dir)?,
            settings.speed_over_secs,
        );
        let off = measured.off(paper);
        let matched = off.0 <= settings.speed_within
            && off.1 <= settings.ring_within
            && off.2 <= settings.ring_within;
        crate::campaign::say(&format!(
            "enclose compare: mean initial speed {:.4} against {:.4} ({:.1} % off), final radius {:.1e} off, angular speed {:.1e} off: {}",
            measured.initial_speed,
            paper.initial_speed,
            100.0 * off.0,
            off.1,
            off.2,
            if matched { "matched" } else { "not matched" }
        ));
        tried.push(Tried {
            lambda: l,
            k_radius,
            k_phase,
            dir,
            text,
            measured,
            off,
            matched,
        });
        if matched {
            break;
        }
        if tried.len() == 1 {
            // The middle of the allowed band, on the derived gains' side of the paper's speed.
            let side = if measured.initial_speed > paper.initial_speed {
                1.0
            } else {
                -1.0
            };
            aim = paper.initial_speed * (1.0 + side * settings.speed_within / 2.0);
        }
        lambda = next_lambda(&tried, aim, max);
    }
    Ok(Search {
        matched: tried.iter().position(|t| t.matched),
        tried,
        secs: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tried(lambda: f64, speed: f64) -> Tried {
        Tried {
            lambda,
            k_radius: lambda,
            k_phase: lambda,
            dir: PathBuf::new(),
            text: String::new(),
            measured: Matchable {
                initial_speed: speed,
                radius: 1.0,
                angular_speed: 0.5,
            },
            off: (0.0, 0.0, 0.0),
            matched: false,
        }
    }

    /// Half or twice the derived gains first, then the secant to the aim; never a factor
    /// tried before or one the law refuses.
    #[test]
    fn the_search_halves_then_follows_the_secant() {
        assert_eq!(next_lambda(&[tried(1.0, 1.4)], 1.35, 50.0), Some(0.5));
        assert_eq!(next_lambda(&[tried(1.0, 1.2)], 1.35, 50.0), Some(2.0));
        assert_eq!(next_lambda(&[tried(1.0, 1.2)], 1.35, 1.5), Some(1.5));
        let secant = next_lambda(&[tried(1.0, 1.4), tried(0.5, 1.3)], 1.35, 50.0).unwrap();
        assert!((secant - 0.75).abs() < 1e-12, "{secant}");
        assert_eq!(
            next_lambda(&[tried(1.0, 1.4), tried(0.5, 1.5)], 1.35, 50.0),
            None
        );
        assert_eq!(
            next_lambda(
                &[tried(1.0, 1.4), tried(0.5, 1.2), tried(0.75, 1.35)],
                1.35,
                50.0
            ),
            None
        );
    }
}
