//! What `enclose compare` writes from its runs: each run's trajectory.csv and report.json
//! read back, checked to share their initial state and target path, measured by the same
//! yardstick, and written as `compare.md`, `compare.csv` and `compare.png`.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context, Result};
use enclose_core::contracts::report::Report;
use enclose_core::Vec2;
use enclose_monitor::series::{Sample, Series};

use super::Side;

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
    Ok(tr)
}

/// One line of the comparison table.
#[derive(Debug, Clone)]
pub struct Row {
    /// The law.
    pub law: String,
    /// The run's verdict.
    pub verdict: String,
    /// Time until gamma_minus first falls below 1 % of its start, s (none if never).
    pub t_enclosed: Option<f64>,
    /// gamma and gamma_minus at the start and the end.
    pub gamma: (f64, f64),
    /// gamma_minus at the start and the end.
    pub gamma_minus: (f64, f64),
    /// Mean distance to the target at the end.
    pub radius: f64,
    /// Angular speed around the target at the end, rad/s.
    pub angular_speed: f64,
    /// Smallest distance between two agents over the run.
    pub min_agents: f64,
    /// Smallest agent-target distance over the run.
    pub min_target: f64,
    /// Control effort, `sum_k |u_k|^2 dt` (u from the lockstep steps `q += dt u`).
    pub effort: f64,
    /// Messages per tick between the world and the agents (`N` observations, `N` commands);
    /// the agents exchange none.
    pub messages_per_tick: usize,
}

impl Row {
    /// The row in one line.
    pub fn line(&self) -> String {
        format!(
            "{}: {}; gamma_minus below 1 % of its start at {}; final gamma {:.3e}, gamma_minus {:.3e}; radius {:.4}, angular speed {:.4} rad/s; closest agents {:.4}, agent-target {:.4}; effort {:.4}",
            self.law,
            self.verdict,
            self.t_enclosed.map_or("never".into(), |t| format!("{t:.2} s")),
            self.gamma.1,
            self.gamma_minus.1,
            self.radius,
            self.angular_speed,
            self.min_agents,
            self.min_target,
            self.effort
        )
    }
}

fn row(law: &str, tr: &Trajectory, report: &Report) -> Row {
    let gm0 = tr.gamma_minus[0];
    let t_enclosed =
        tr.t.iter()
            .zip(&tr.gamma_minus)
            .find(|(_, g)| **g < 0.01 * gm0)
            .map(|(t, _)| *t);
    let dt = if tr.t.len() > 1 {
        tr.t[1] - tr.t[0]
    } else {
        1.0
    };
    let effort = tr
        .agents
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(&w[1])
                .map(|(a, b)| (b - a).norm_squared())
                .sum::<f64>()
                / dt
        })
        .sum();
    let s = &report.summary;
    let last = tr.t.len() - 1;
    Row {
        law: law.to_string(),
        verdict: format!("{:?}", report.verdict).to_lowercase(),
        t_enclosed,
        gamma: (tr.gamma[0], tr.gamma[last]),
        gamma_minus: (gm0, tr.gamma_minus[last]),
        radius: s.ring_final.map_or(f64::NAN, |r| r.radius_mean),
        angular_speed: s.ring_final.map_or(f64::NAN, |r| r.angular_speed),
        min_agents: s.closest_agents.map_or(f64::NAN, |c| c.distance),
        min_target: s.closest_target.map_or(f64::NAN, |c| c.distance),
        effort,
        messages_per_tick: 2 * report.n_agents,
    }
}

/// The runs must start from the same state and see the same target throughout.
pub fn check_shared(runs: &[(String, Trajectory)]) -> Result<()> {
    let (law0, a) = &runs[0];
    for (law, b) in &runs[1..] {
        if a.agents[0] != b.agents[0] || a.target != b.target || a.t != b.t {
            bail!("`{law0}` and `{law}` did not share their initial positions, target path and ticks: not comparable");
        }
    }
    Ok(())
}

/// Read every run back, check they are comparable, write compare.md, .csv and .png.
pub fn write(sides: &[Side], out: &Path) -> Result<Vec<Row>> {
    let mut runs = Vec::new();
    let mut rows = Vec::new();
    for side in sides {
        let tr = read_trajectory(&side.dir.join("trajectory.csv"))?;
        let path = side.dir.join("report.json");
        let report: Report = serde_json::from_str(
            &std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?,
        )
        .with_context(|| format!("parsing {}", path.display()))?;
        rows.push(row(&side.law, &tr, &report));
        runs.push((side.law.clone(), tr));
    }
    check_shared(&runs)?;
    std::fs::write(out.join("compare.csv"), csv(&runs))?;
    std::fs::write(out.join("compare.md"), markdown(&rows, sides))?;
    let series: Vec<(String, Series)> =
        runs.iter().map(|(l, tr)| (l.clone(), series(tr))).collect();
    let title = format!("{} vs {}", sides[0].law, sides[sides.len() - 1].law);
    if let Err(e) = enclose_monitor::plots::draw_compare(&series, &title, &out.join("compare.png"))
    {
        tracing::warn!("compare.png not drawn: {e}");
    }
    Ok(rows)
}

fn series(tr: &Trajectory) -> Series {
    let n = tr.agents[0].len();
    let mut s = Series::new(tr.t.len() as u64, n);
    let zero = vec![[0.0, 0.0]; n];
    for (i, t) in tr.t.iter().enumerate() {
        s.push(Sample {
            tick: i as u64,
            t: *t,
            agents: &tr.agents[i],
            target: tr.target[i],
            velocities: &zero,
            gamma: tr.gamma[i],
            gamma_minus: tr.gamma_minus[i],
            alpha_o: f64::NAN,
            s_o: f64::NAN,
            centroid_distance: f64::NAN,
            gain: f64::NAN,
            headings: &[],
        });
    }
    s
}

fn csv(runs: &[(String, Trajectory)]) -> String {
    let mut out = String::from("t");
    for (law, _) in runs {
        let _ = write!(out, ",{law}_gamma,{law}_gamma_minus");
    }
    out.push('\n');
    for i in 0..runs[0].1.t.len() {
        let _ = write!(out, "{}", runs[0].1.t[i]);
        for (_, tr) in runs {
            let _ = write!(out, ",{},{}", tr.gamma[i], tr.gamma_minus[i]);
        }
        out.push('\n');
    }
    out
}

fn markdown(rows: &[Row], sides: &[Side]) -> String {
    let mut md = String::from("# Comparison\n\n");
    let _ = writeln!(md, "The same initial positions, target motion, sensing and clock for every run (checked from their trajectories); gamma (eq. 14) and gamma_minus (eq. 15) measured against the same pattern for every law. Runs: {}.\n", sides.iter().map(|s| format!("`{}` ({}/)", s.law, s.law)).collect::<Vec<_>>().join(", "));
    md.push_str("| law | verdict | gamma_minus < 1 % of start at (s) | gamma start -> end | gamma_minus start -> end | final radius | final angular speed (rad/s) | closest agents | closest agent-target | effort sum(u^2) dt | messages per tick (world-agents / agent-agent) |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            md,
            "| `{}` | {} | {} | {:.3e} -> {:.3e} | {:.3e} -> {:.3e} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {} / 0 |",
            r.law,
            r.verdict,
            r.t_enclosed.map_or("never".into(), |t| format!("{t:.2}")),
            r.gamma.0,
            r.gamma.1,
            r.gamma_minus.0,
            r.gamma_minus.1,
            r.radius,
            r.angular_speed,
            r.min_agents,
            r.min_target,
            r.effort,
            r.messages_per_tick
        );
    }
    let _ = writeln!(md, "\n{}", verdict_on_claim(rows));
    md.push_str("\ncompare.png: gamma and gamma_minus over time (log scale, as Fig. 3), the paths below (left to right in the order of the table); compare.csv: both series per tick.\n");
    md
}

/// What the numbers say about the paper's claim that its method reaches the enclosing
/// configuration more quickly, plainly.
fn verdict_on_claim(rows: &[Row]) -> String {
    let mut timed: Vec<&Row> = rows.iter().collect();
    timed.sort_by(|a, b| {
        a.t_enclosed
            .unwrap_or(f64::INFINITY)
            .total_cmp(&b.t_enclosed.unwrap_or(f64::INFINITY))
    });
    match (timed[0].t_enclosed, timed.get(1).and_then(|r| r.t_enclosed)) {
        (Some(a), Some(b)) if a < b => format!(
            "`{}` reached the enclosing configuration (gamma_minus below 1 % of its start) first: {a:.2} s against {b:.2} s for `{}`.",
            timed[0].law, timed[1].law
        ),
        (Some(a), Some(_)) => format!("Both reached the enclosing configuration at {a:.2} s."),
        (Some(a), None) => format!(
            "Only `{}` reached the enclosing configuration (at {a:.2} s); `{}` never got gamma_minus below 1 % of its start.",
            timed[0].law, timed[timed.len() - 1].law
        ),
        (None, _) => "Neither run got gamma_minus below 1 % of its start.".into(),
    }
}
