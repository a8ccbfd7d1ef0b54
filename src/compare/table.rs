//! What `enclose compare` writes from its runs: each run's trajectory.csv and report.json
//! read back, checked to share their initial state and target path, measured by the same
//! yardstick, and written as `compare.md`, `compare.csv` and `compare.png`.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Result};
use enclose_core::contracts::report::Report;
use enclose_monitor::series::{Sample, Series};

use super::matching::Search;
use super::measure::{read_report, read_trajectory, Matchable, Trajectory};
use super::Side;

/// One line of the comparison table.
#[derive(Debug, Clone)]
pub struct Row {
    /// The run's label (the law, and which gains for a baseline).
    pub law: String,
    /// The law's parameters.
    pub gains: String,
    /// The run's verdict.
    pub verdict: String,
    /// Time until gamma_minus first falls below 1 % of its start, s (none if never).
    pub t_enclosed: Option<f64>,
    /// The agents' mean speed over the first `speed_over_secs`.
    pub initial_speed: f64,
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
            "{} ({}): {}; gamma_minus below 1 % of its start at {}; mean initial speed {:.4}; final gamma {:.3e}, gamma_minus {:.3e}; radius {:.4}, angular speed {:.4} rad/s; closest agents {:.4}, agent-target {:.4}; effort {:.4}",
            self.law,
            self.gains,
            self.verdict,
            self.t_enclosed.map_or("never".into(), |t| format!("{t:.2} s")),
            self.initial_speed,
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

fn row(side: &Side, tr: &Trajectory, report: &Report, speed_over_secs: f64) -> Row {
    let dt = tr.dt();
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
        law: side.label.clone(),
        gains: side.gains.clone(),
        verdict: format!("{:?}", report.verdict).to_lowercase(),
        t_enclosed: tr.t_enclosed(),
        initial_speed: tr.initial_speed(speed_over_secs),
        gamma: (tr.gamma[0], tr.gamma[last]),
        gamma_minus: (tr.gamma_minus[0], tr.gamma_minus[last]),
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

/// The search for the paper's matching, for compare.md.
#[derive(Debug, Clone, Copy)]
pub struct Matching<'a> {
    /// The search.
    pub search: &'a Search,
    /// The paper law's run, as the search compared it.
    pub paper: &'a Matchable,
    /// `[compare]`.
    pub settings: &'a enclose_core::config::CompareSettings,
}

/// Read every run back, check they are comparable, write compare.md, .csv and .png.
/// `sides[0]` is the paper law's run, the others baselines; with `matching`, how they were
/// matched.
pub fn write(
    sides: &[Side],
    out: &Path,
    speed_over_secs: f64,
    matching: Option<Matching<'_>>,
) -> Result<Vec<Row>> {
    let mut runs = Vec::new();
    let mut rows = Vec::new();
    for side in sides {
        let tr = read_trajectory(&side.dir.join("trajectory.csv"))?;
        let report = read_report(&side.dir)?;
        rows.push(row(side, &tr, &report, speed_over_secs));
        runs.push((side.label.clone(), tr));
    }
    check_shared(&runs)?;
    std::fs::write(out.join("compare.csv"), csv(&runs))?;
    std::fs::write(
        out.join("compare.md"),
        markdown(&rows, sides, speed_over_secs, matching),
    )?;
    let series: Vec<(String, Series)> =
        runs.iter().map(|(l, tr)| (l.clone(), series(tr))).collect();
    let title = sides
        .iter()
        .map(|s| s.label.as_str())
        .collect::<Vec<_>>()
        .join(" vs ");
    if let Err(e) = enclose_monitor::plots::draw_compare(&series, &title, &out.join("compare.png"))
    {
        tracing::warn!("compare.png not drawn: {e}");
    }
    Ok(rows)
}

/// The plotted series of a run, its speeds from its steps (the last tick repeats the last
/// step's).
fn series(tr: &Trajectory) -> Series {
    let n = tr.agents[0].len();
    let mut s = Series::new(tr.t.len() as u64, n);
    let velocities: Vec<Vec<[f64; 2]>> = tr
        .velocities()
        .iter()
        .map(|v| v.iter().map(|u| [u.x, u.y]).collect())
        .collect();
    for (i, t) in tr.t.iter().enumerate() {
        s.push(Sample {
            tick: i as u64,
            t: *t,
            agents: &tr.agents[i],
            target: tr.target[i],
            velocities: &velocities[i.min(velocities.len() - 1)],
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

/// Per tick: each run's gamma and gamma_minus, then each run's mean agent speed and the
/// target's speed over the step out of the tick (empty on the last tick).
fn csv(runs: &[(String, Trajectory)]) -> String {
    let mut out = String::from("t");
    for (law, _) in runs {
        let _ = write!(out, ",{law}_gamma,{law}_gamma_minus");
    }
    for (law, _) in runs {
        let _ = write!(out, ",{law}_speed");
    }
    out.push_str(",target_speed\n");
    let speeds: Vec<Vec<f64>> = runs.iter().map(|(_, tr)| tr.mean_speeds()).collect();
    let tr0 = &runs[0].1;
    let dt = tr0.dt();
    let target: Vec<f64> = tr0
        .target
        .windows(2)
        .map(|w| (w[1] - w[0]).norm() / dt)
        .collect();
    let cell = |v: Option<&f64>| v.map_or(String::new(), |x| x.to_string());
    for i in 0..tr0.t.len() {
        let _ = write!(out, "{}", tr0.t[i]);
        for (_, tr) in runs {
            let _ = write!(out, ",{},{}", tr.gamma[i], tr.gamma_minus[i]);
        }
        for s in &speeds {
            let _ = write!(out, ",{}", cell(s.get(i)));
        }
        let _ = writeln!(out, ",{}", cell(target.get(i)));
    }
    out
}

fn markdown(
    rows: &[Row],
    sides: &[Side],
    speed_over_secs: f64,
    matching: Option<Matching<'_>>,
) -> String {
    let mut md = String::from("# Comparison\n\n");
    let _ = writeln!(md, "The same initial positions, target motion, sensing and clock for every run (checked from their trajectories); gamma (eq. 14) and gamma_minus (eq. 15) measured against the same pattern for every law; speeds from each run's steps. Runs: {}.\n", sides.iter().map(|s| format!("`{}` ({}/)", s.label, s.dir.file_name().map_or(String::new(), |d| d.to_string_lossy().into_owned()))).collect::<Vec<_>>().join(", "));
    let _ = writeln!(md, "| law | gains | verdict | gamma_minus < 1 % of start at (s) | mean agent speed over the first {speed_over_secs} s | gamma start -> end | gamma_minus start -> end | final radius | final angular speed (rad/s) | closest agents | closest agent-target | effort sum(u^2) dt | messages per tick (world-agents / agent-agent) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            md,
            "| `{}` | {} | {} | {} | {:.4} | {:.3e} -> {:.3e} | {:.3e} -> {:.3e} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {} / 0 |",
            r.law,
            r.gains,
            r.verdict,
            r.t_enclosed.map_or("never".into(), |t| format!("{t:.2}")),
            r.initial_speed,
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
    if let Some(m) = matching {
        md.push('\n');
        md.push_str(&matching_section(m));
    }
    md.push('\n');
    for baseline in &rows[1..] {
        let _ = writeln!(md, "{}\n", on_claim(&rows[0], baseline));
    }
    if matching.is_some() {
        md.push_str("Any gains whose speed is within the band match as the paper describes it; the search keeps the first it finds, and where in the band the baseline's initial speed lands can decide which law is quicker (docs/laws.md, \"The encircle law and comparing laws\", measures it for configs/fig3-compare.toml).\n\n");
    }
    md.push_str("compare.png: gamma and gamma_minus over time (log scale) and each run's mean agent speed with the target's (dashed), as Fig. 3; the paths below, left to right in the order of the table. compare.csv: the same per tick.\n");
    md
}

/// How the baseline was matched, and every run the search took.
fn matching_section(m: Matching<'_>) -> String {
    let s = m.settings;
    let mut md = format!(
        "Matched as the paper's section 7 describes: the baseline's radius and omega are the paper law's ring and turn, and its free gains k_radius and k_phase, scaled together from the derived ones, were searched over real runs until its mean agent speed over the first {} s was within {:.0} % of the paper law's ({:.4}) and its final radius ({:.4}) and angular speed ({:.4} rad/s) within {:.0} %. ",
        s.speed_over_secs,
        100.0 * s.speed_within,
        m.paper.initial_speed,
        m.paper.radius,
        m.paper.angular_speed,
        100.0 * s.ring_within,
    );
    let _ = match m.search.matched {
        Some(i) => write!(
            md,
            "It took {} baseline runs ({:.1} s), besides the paper law's one: matched with k_radius = {:.4}, k_phase = {:.4} 1/s (the derived ones times {:.4}).\n\n",
            m.search.tried.len(),
            m.search.secs,
            m.search.tried[i].k_radius,
            m.search.tried[i].k_phase,
            m.search.tried[i].lambda
        ),
        None => write!(
            md,
            "No gains of the family matched within {} baseline runs ({:.1} s): the table shows the derived gains and the closest tried.\n\n",
            m.search.tried.len(),
            m.search.secs
        ),
    };
    md.push_str("| run | k_radius | k_phase | mean initial speed | off the paper law's | final radius off | final angular speed off | matched |\n|---|---|---|---|---|---|---|---|\n");
    for (i, t) in m.search.tried.iter().enumerate() {
        let _ = writeln!(
            md,
            "| {} | {:.4} | {:.4} | {:.4} | {:.2} % | {:.2} % | {:.2} % | {} |",
            i + 1,
            t.k_radius,
            t.k_phase,
            t.measured.initial_speed,
            100.0 * t.off.0,
            100.0 * t.off.1,
            100.0 * t.off.2,
            if t.matched { "yes" } else { "no" }
        );
    }
    md
}

/// What the numbers say about the paper's claim that its method "achieves the desired
/// enclosing configuration of the system more quickly", plainly, for the paper law's run
/// against one baseline.
fn on_claim(paper: &Row, baseline: &Row) -> String {
    let claim = "the paper's claim that its method reaches the enclosing configuration (gamma_minus below 1 % of its start) more quickly";
    match (paper.t_enclosed, baseline.t_enclosed) {
        (Some(a), Some(b)) if a < b => format!(
            "Against `{}` ({}): {claim} is reproduced, {a:.2} s for `{}` against {b:.2} s.",
            baseline.law, baseline.gains, paper.law
        ),
        (Some(a), Some(b)) if a > b => format!(
            "Against `{}` ({}): {claim} is not reproduced, {a:.2} s for `{}` against {b:.2} s.",
            baseline.law, baseline.gains, paper.law
        ),
        (Some(a), Some(_)) => format!(
            "Against `{}` ({}): both reached the enclosing configuration at {a:.2} s.",
            baseline.law, baseline.gains
        ),
        (Some(a), None) => format!(
            "Against `{}` ({}): only `{}` reached the enclosing configuration (at {a:.2} s).",
            baseline.law, baseline.gains, paper.law
        ),
        (None, Some(b)) => format!(
            "Against `{}` ({}): only `{}` reached the enclosing configuration (at {b:.2} s); {claim} is not reproduced.",
            baseline.law, baseline.gains, baseline.law
        ),
        (None, None) => format!(
            "Against `{}` ({}): neither run got gamma_minus below 1 % of its start.",
            baseline.law, baseline.gains
        ),
    }
}
