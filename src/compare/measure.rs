//! What `enclose compare` measures of one run, from its own files: the trajectory as
//! trajectory.csv has it, the agents' speeds (the velocities the lockstep world applied,
//! `(q_k+1 - q_k) / dt`), and what the matching and the table compare.

use std::path::Path;

use anyhow::{bail, Context, Result};
use enclose_core::contracts::report::Report;
use enclose_core::Vec2;

/// One run's trajectory, as trajectory.csv has it.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Time, s.
    pub t: Vec<f64>,
    /// Target position.
    pub target: Vec<Vec2>,
    /// Agent positions.
    pub agents: Vec<Vec<Vec2>>,
    /// gamma (eq. 14).
    pub gamma: Vec<f64>,
    /// gamma_minus (eq. 15).
    pub gamma_minus: Vec<f64>,
}

/// Read a run's trajectory.csv.
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .context("an empty trajectory.csv")?
        .split(',')
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("{}: no column `{name}`", path.display()))
    };
    let n = header
        .iter()
        .filter(|h| h.ends_with("_x") && h.starts_with("agent"))
        .count();
    let (t, tx, g, gm) = (
        col("t")?,
        col("target_x")?,
        col("gamma")?,
        col("gamma_minus")?,
    );
    let first_agent = col("agent0_x")?;
    let mut tr = Trajectory {
        t: Vec::new(),
        target: Vec::new(),
        agents: Vec::new(),
        gamma: Vec::new(),
        gamma_minus: Vec::new(),
    };
    for line in lines {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        if v.len() != header.len() {
            bail!(
                "{}: a row of {} fields under {} columns",
                path.display(),
                v.len(),
                header.len()
            );
        }
        tr.t.push(v[t]);
        tr.target.push(Vec2::new(v[tx], v[tx + 1]));
        tr.agents.push(
            (0..n)
                .map(|k| Vec2::new(v[first_agent + 2 * k], v[first_agent + 2 * k + 1]))
                .collect(),
        );
        tr.gamma.push(v[g]);
        tr.gamma_minus.push(v[gm]);
    }
    if tr.t.len() < 2 {
        bail!("{}: fewer than two ticks", path.display());
    }
    Ok(tr)
}

impl Trajectory {
    /// The tick, s.
    pub fn dt(&self) -> f64 {
        self.t[1] - self.t[0]
    }

    /// Each agent's velocity over each step, `(q_k+1 - q_k) / dt` (lockstep applies `q +=
    /// dt u`, so this is the command applied at tick k); one fewer than the ticks.
    pub fn velocities(&self) -> Vec<Vec<Vec2>> {
        let dt = self.dt();
        self.agents
            .windows(2)
            .map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (b - a) / dt).collect())
            .collect()
    }

    /// The agents' mean speed over each step (Fig. 3, right: "average velocities of the
    /// agents").
    pub fn mean_speeds(&self) -> Vec<f64> {
        self.velocities()
            .iter()
            .map(|v| v.iter().map(|u| u.norm()).sum::<f64>() / v.len().max(1) as f64)
            .collect()
    }

    /// The agents' mean speed over the first `secs` (at least one step).
    pub fn initial_speed(&self, secs: f64) -> f64 {
        let steps = ((secs / self.dt()).round() as usize).max(1);
        let speeds = self.mean_speeds();
        let first = &speeds[..steps.min(speeds.len())];
        first.iter().sum::<f64>() / first.len() as f64
    }

    /// The first time gamma_minus is below 1 % of its start, s (none if never).
    pub fn t_enclosed(&self) -> Option<f64> {
        let gm0 = self.gamma_minus[0];
        self.t
            .iter()
            .zip(&self.gamma_minus)
            .find(|(_, g)| **g < 0.01 * gm0)
            .map(|(t, _)| *t)
    }
}

/// What the matching compares of a run: its mean initial agent speed, its final radius and
/// angular speed around the target (`report.json` `summary.ring_final`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matchable {
    /// Mean agent speed over the first `[compare] speed_over_secs`.
    pub initial_speed: f64,
    /// Mean distance to the target at the end.
    pub radius: f64,
    /// Angular speed around the target at the end, rad/s.
    pub angular_speed: f64,
}

impl Matchable {
    /// Of a run with this trajectory and report.
    pub fn of(tr: &Trajectory, report: &Report, speed_over_secs: f64) -> Self {
        let ring = report.summary.ring_final;
        Self {
            initial_speed: tr.initial_speed(speed_over_secs),
            radius: ring.map_or(f64::NAN, |r| r.radius_mean),
            angular_speed: ring.map_or(f64::NAN, |r| r.angular_speed),
        }
    }

    /// How far `self` is from `paper`, as fractions: the initial speed and the radius of
    /// the paper's, the angular speed of `max(|its|, 0.1 rad/s)`.
    pub fn off(&self, paper: &Matchable) -> (f64, f64, f64) {
        (
            (self.initial_speed - paper.initial_speed).abs() / paper.initial_speed,
            (self.radius - paper.radius).abs() / paper.radius,
            (self.angular_speed - paper.angular_speed).abs() / paper.angular_speed.abs().max(0.1),
        )
    }
}

/// A run's report.json.
pub fn read_report(dir: &Path) -> Result<Report> {
    let path = dir.join("report.json");
    serde_json::from_str(
        &std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?,
    )
    .with_context(|| format!("parsing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two agents moving at 1 and 3 for a step, then both at 2: mean speeds 2, 2; the
    /// initial speed over one step is 2.
    #[test]
    fn speeds_are_the_steps_of_the_trajectory() {
        let p = |x: f64, y: f64| Vec2::new(x, y);
        let tr = Trajectory {
            t: vec![0.0, 0.5, 1.0],
            target: vec![p(0.0, 0.0); 3],
            agents: vec![
                vec![p(0.0, 0.0), p(0.0, 0.0)],
                vec![p(0.5, 0.0), p(0.0, 1.5)],
                vec![p(1.5, 0.0), p(0.0, 2.5)],
            ],
            gamma: vec![1.0; 3],
            gamma_minus: vec![1.0, 0.5, 0.001],
        };
        assert_eq!(tr.mean_speeds(), vec![2.0, 2.0]);
        assert_eq!(tr.initial_speed(0.1), 2.0);
        assert_eq!(tr.t_enclosed(), Some(1.0));
    }
}
