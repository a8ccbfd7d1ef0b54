//! `enclose campaign FILE.toml`: a matrix of fault scenarios x laws x seeds, each run a
//! real `enclose run` of its own, summed up in `campaign.csv` and `campaign.md`.
//!
//! ```toml
//! name = "faults"
//! base = "../fig2-example1.toml"   # a run config, relative to this file
//! laws = ["fixed", "rotating-sampled"]
//! dalpha = 0.3                      # for the rotating laws
//! seeds = [1, 2, 3]                 # sensing.seed of each run
//! steps = 800                       # clock.steps of every run (default: the base's)
//! clock = { command_timeout_ms = 500 }  # other [clock] keys for every run
//!
//! [[scenario]]
//! name = "crash+restart"
//! faults = [{ kind = "crash", start = 2.0, restart_after = 0.5, agents = [1] }]
//! clock = { startup_timeout_s = 10 }    # [clock] keys for this scenario only
//!
//! [[scenario]]
//! name = "fuzz"
//! steps = 4000                          # clock.steps of this scenario's runs
//! unchanged = true                      # its faults must change nothing (see below)
//! min_injected = 1000000                # and the injector must send at least this many
//! faults = [{ kind = "garbage", start = 1.0, end = 39.0, count = 60000, varieties = ["mutated"] }]
//! ```
//!
//! A law that takes a `[law]` table of its own (`encircle`) gets it per law, from the
//! campaign and, over it, from a scenario; such a law's runs have no `swarm.gain` or
//! `swarm.dalpha` (the campaign's `dalpha` is for the paper's rotating laws):
//!
//! ```toml
//! laws = ["rotating-sampled", "encircle"]
//! [law.encircle]                        # [law] of every encircle run
//! radius = 1.8
//! omega = 0.68
//! k_radius = 1.0
//! k_phase = 1.0
//!
//! [[scenario]]
//! name = "slow-ring"
//! law.encircle = { k_phase = 0.5 }      # over the campaign's, in this scenario
//! ```
//!
//! A base config's own `[law]` is kept for the runs of its own law.
//!
//! A scenario with `unchanged = true` runs each cell twice, without its faults (the twin,
//! in `NNN/twin/`) and with them, and fails the cell unless the trajectory is the twin's
//! byte for byte, no command was missed and every injected message was counted as
//! rejected by its receiver ([`unchanged`]).

mod covered;
pub(crate) mod disk;
pub(crate) mod files;
mod laws;
mod plan;
mod table;
mod unchanged;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result};
use enclose_core::config::default_run_dir;
use enclose_core::contracts::report::{InvariantStatus, Verdict, SAFETY_INVARIANTS};
use enclose_core::exit::{Exit, Usage};
use enclose_core::faults::Kind;

use files::RunFiles;
pub(crate) use plan::Cell;
pub use plan::UNCHANGED_DRAIN_TICKS;
use plan::{plan, Plan};

/// Arguments of `enclose campaign`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Exit codes: 0 every run passed its verdict; 1 a run failed its verdict; 2 bad campaign file or usage (nothing is run); 3 a run could not be carried out (a process failed, --run-timeout passed)."
)]
pub struct CampaignArgs {
    /// The campaign (TOML); see configs/campaigns/.
    pub campaign: PathBuf,
    /// Folder for the runs and the tables [default: runs/campaign-<name>-<UTC time>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Use only the first N seeds (a short version of the campaign; N at least 1).
    #[arg(long, value_name = "N", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub seeds: Option<usize>,
    /// Use only these laws (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub laws: Vec<String>,
    /// Give up on one run after this many seconds.
    #[arg(long, value_name = "SECS", default_value_t = 300.0, value_parser = enclose_core::args::positive_secs)]
    pub run_timeout: f64,
}

/// One run of the matrix and what came of it.
#[derive(Debug, Clone)]
pub(crate) struct Row {
    scenario: String,
    law: String,
    seed: u64,
    pub(crate) exit: Option<i32>,
    /// The run's verdict; none when it wrote no report.
    verdict: Option<Verdict>,
    violated: Vec<String>,
    liveness_held: bool,
    collisions: bool,
    min_safety_margin: f64,
    reconvergence_secs: Option<f64>,
    /// Faults the monitor saw that did not re-converge by the end (those that never
    /// recovered included).
    not_reconverged: usize,
    /// Faults the monitor saw that never recovered: still on at the end (an agent crashed for
    /// good), so there was nothing to re-converge from and the liveness checks stayed
    /// `unknown`.
    not_recovered: usize,
    /// Messages the world's `drop` faults dropped (none: no `world.json`).
    lost: Option<u64>,
    /// Messages rejected by the process they were for: commands by the world, observations
    /// by the agents, states by the monitor (none: no `world.json` or `report.json`).
    rejected: Option<u64>,
    /// Commands the world counted missed (none: no `world.json`).
    missed: Option<u64>,
    process_actions: usize,
    /// Messages the injector sent.
    injected: u64,
    /// What is wrong with the run's files (a run with such problems was not carried out).
    problems: Vec<String>,
    /// For an `unchanged` scenario, the comparison with its twin.
    unchanged: Option<unchanged::Unchanged>,
    pub(crate) wall_secs: f64,
    dir: PathBuf,
}

impl Row {
    /// `pass`, `fail`, or `none` (no report), as campaign.csv writes it.
    pub(crate) fn verdict_word(&self) -> &'static str {
        self.verdict.map_or("none", Verdict::word)
    }

    fn passed(&self) -> bool {
        self.verdict == Some(Verdict::Pass)
    }
}

/// Messages rejected by the process each was for: commands by the world, observations by
/// their agent, states (and their relayed telemetry) by the monitor, which also hears commands
/// and observations when it records them; each counted once. None without both accounts.
fn rejected(files: &RunFiles) -> Option<u64> {
    let others = files.report.as_ref().map(|r| {
        let by_monitor = &r.transport.rejected_by_monitor_per_topic;
        let agents: u64 = r.transport.rejected_observations_per_agent.iter().sum();
        agents + by_monitor.state + by_monitor.telemetry
    })?;
    files.world.as_ref().map(|w| w.rejected + others)
}

/// The row of the run of `cell` that ended with `exit` after `wall` s, from its files in
/// `dir`.
fn row_of(cell: &Cell, exit: Option<i32>, files: &RunFiles, dir: &Path, wall: f64) -> Row {
    let invariants = files.report.as_ref().map_or(&[][..], |r| &r.invariants);
    let violated: Vec<String> = invariants
        .iter()
        .filter(|i| i.status == InvariantStatus::Violated)
        .map(|i| i.name.clone())
        .collect();
    let min_safety_margin = invariants
        .iter()
        .filter(|i| SAFETY_INVARIANTS.contains(&i.name.as_str()))
        .map(|i| i.min_margin)
        .filter(|m| !m.is_nan())
        .fold(f64::INFINITY, f64::min);
    let seen: Vec<_> = files
        .report
        .as_ref()
        .map_or(&[][..], |r| &r.faults)
        .iter()
        .filter(|f| !f.before_monitor)
        .collect();
    let reconvergence_secs = seen
        .iter()
        .filter_map(|f| f.reconvergence_secs)
        .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))));
    let not_reconverged = seen
        .iter()
        .filter(|f| f.reconvergence_secs.is_none())
        .count();
    let not_recovered = seen.iter().filter(|f| f.recovered_tick.is_none()).count();
    let world = files.world.as_ref();
    let lost = world.map(|w| {
        w.faults
            .iter()
            .filter(|f| f.kind == Kind::Drop)
            .map(|f| f.acted)
            .sum()
    });
    let rejected = rejected(files);
    let missed = world.map(|w| w.missed.iter().sum());
    let collisions = violated
        .iter()
        .any(|v| SAFETY_INVARIANTS.contains(&v.as_str()));
    let verdict = files.report.as_ref().map(|r| r.verdict);
    Row {
        scenario: cell.scenario.clone(),
        law: cell.law.clone(),
        seed: cell.seed,
        exit,
        liveness_held: verdict.is_some()
            && violated
                .iter()
                .all(|v| SAFETY_INVARIANTS.contains(&v.as_str()))
            && not_reconverged == 0,
        verdict,
        violated,
        collisions,
        min_safety_margin,
        reconvergence_secs,
        not_reconverged,
        not_recovered,
        lost,
        rejected,
        missed,
        process_actions: files.faults.as_ref().map_or(0, |f| f.done.len()),
        injected: files.sent.as_ref().map_or(0, |s| s.messages),
        problems: files.problems(cell.injector),
        unchanged: None,
        wall_secs: wall,
        dir: dir.to_path_buf(),
    }
}

pub(crate) use crate::say::say;

/// Run the campaign: [`Exit::Success`] when every run passed its verdict,
/// [`Exit::Failure`] when one failed it, [`Exit::RunError`] when one could not be carried
/// out (this wins over a failure); a bad campaign file is a [`Usage`] error, and nothing
/// runs then.
pub fn run(args: &CampaignArgs) -> Result<Exit> {
    let plan = plan(args).map_err(|e| Usage(format!("{e:#}")))?;
    carry_out(args, &plan)
}

/// `enclose check` on a campaign file: its base config and every run's config validated,
/// nothing run; says what the campaign would run and returns its base config's path (which
/// `enclose check` then describes as a run config).
pub fn validate(path: &Path) -> Result<PathBuf, Usage> {
    let args = CampaignArgs {
        campaign: path.to_path_buf(),
        out: None,
        seeds: None,
        laws: Vec::new(),
        run_timeout: 300.0,
    };
    let plan = plan(&args).map_err(|e| Usage(format!("{e:#}")))?;
    let twins = plan.cells.iter().filter(|c| c.twin.is_some()).count();
    say!(
        "{}: a campaign (run it with `enclose campaign {}`), valid: {}{}, every run's config valid",
        path.display(),
        path.display(),
        plan.matrix(),
        if twins > 0 {
            format!(" (and {twins} twin runs without the faults, for the `unchanged` scenarios)")
        } else {
            String::new()
        }
    );
    Ok(plan.base)
}

/// Run every cell, write the tables, and say what came of it.
fn carry_out(args: &CampaignArgs, plan: &Plan) -> Result<Exit> {
    let out = args.out.clone().unwrap_or_else(|| {
        default_run_dir(
            &format!("campaign-{}", plan.name),
            std::time::SystemTime::now(),
        )
    });
    let size = disk::announce(plan.cells.iter().map(|c| c.bytes), &out);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let me = std::env::current_exe()?;
    say(&format!(
        "enclose campaign `{}`: {}; writing {}, {size}",
        plan.name,
        plan.matrix(),
        out.display()
    ));
    let mut rows: Vec<Row> = Vec::new();
    let mut failed_to_run = 0;
    let hosts = plan
        .cells
        .iter()
        .any(|c| c.netns)
        .then(crate::netns::available);
    let mut not_run = Vec::new();
    for (i, cell) in plan.cells.iter().enumerate() {
        let dir = out.join(format!("{:03}", i + 1));
        if let (true, Some(Err(why))) = (cell.netns, &hosts) {
            let what = format!("{}, {}, seed {}", cell.scenario, cell.law, cell.seed);
            say(&format!(
                "[{}/{}] {what}: NOT RUN: it needs network-namespace hosts, and {why}",
                i + 1,
                plan.cells.len()
            ));
            not_run.push(what);
            continue;
        }
        let (row, carried_out) = run_cell(&me, &dir, cell, args.run_timeout)?;
        if !carried_out {
            failed_to_run += 1;
        }
        say(&format!(
            "[{}/{}] {}, {}, seed {}: {}{} ({:.1} s)",
            i + 1,
            plan.cells.len(),
            cell.scenario,
            cell.law,
            cell.seed,
            row.verdict_word().to_uppercase(),
            if row.violated.is_empty() {
                String::new()
            } else {
                format!(" (violated: {})", row.violated.join(", "))
            },
            row.wall_secs
        ));
        if let Some(u) = &row.unchanged {
            say(&format!("  {}", u.describe()));
        }
        for p in &row.problems {
            say(&format!("  not carried out: {p}"));
        }
        rows.push(row);
    }
    std::fs::write(out.join("campaign.csv"), table::csv(&rows))?;
    let mut md = table::markdown(&plan.name, &rows);
    md.push_str(&table::not_run(&not_run));
    std::fs::write(out.join("campaign.md"), &md)?;
    say(&md);
    let exit = exit_code(&rows, failed_to_run, &out);
    let require = std::env::var("ENCLOSE_REQUIRE_NETNS").as_deref() == Ok("1");
    Ok(hosts_missing(&not_run, exit, require))
}

/// Say loudly which runs needed network-namespace hosts that could not be made; when they
/// are `required` (`ENCLOSE_REQUIRE_NETNS=1`: CI, where they can) that is a run not carried
/// out.
fn hosts_missing(not_run: &[String], exit: Exit, required: bool) -> Exit {
    if not_run.is_empty() {
        return exit;
    }
    say(&format!(
        "!!! enclose campaign: {} runs NOT RUN (no network-namespace hosts here): {}",
        not_run.len(),
        not_run.join("; ")
    ));
    if required {
        say("!!! ENCLOSE_REQUIRE_NETNS=1: a run that could not be carried out");
        return Exit::RunError;
    }
    exit
}

/// One cell run into `dir` (after its twin, if it has one): its row, and whether it (and
/// its twin) was carried out, with a verdict.
pub(crate) fn run_cell(me: &Path, dir: &Path, cell: &Cell, timeout: f64) -> Result<(Row, bool)> {
    let twin_code = match &cell.twin {
        Some(t) => Some(run_one(me, &dir.join("twin"), t, timeout)?.0),
        None => None,
    };
    let (code, wall) = run_one(me, dir, &cell.config, timeout)?;
    let files = RunFiles::read(dir);
    let mut row = row_of(cell, code, &files, dir, wall);
    // A run carried out ended with a verdict and wrote what such a run writes.
    let carried_out = matches!(Exit::of_code(code), Some(Exit::Success | Exit::Failure))
        && row.problems.is_empty()
        && twin_code.is_none_or(|c| Exit::of_code(c) == Some(Exit::Success));
    if cell.twin.is_some() {
        let twin_dir = dir.join("twin");
        let u = unchanged::compare_with_twin(
            &RunFiles::read(&twin_dir),
            &twin_dir,
            &files,
            dir,
            cell.injector,
            cell.min_injected,
        );
        if !u.holds() && row.passed() {
            row.verdict = Some(Verdict::Fail);
            row.violated.push("unchanged".into());
        }
        row.unchanged = Some(u);
    }
    if let Some(why) = covered::uncovered(&files) {
        say(&format!("  the report does not cover the whole run: {why}"));
        if row.passed() {
            row.verdict = Some(Verdict::Fail);
        }
        row.violated.push("coverage".into());
    }
    Ok((row, carried_out))
}

/// One `enclose run` of `cfg` into `dir`: its exit code and wall time.
pub(crate) fn run_one(
    me: &Path,
    dir: &Path,
    cfg: &str,
    timeout: f64,
) -> Result<(Option<i32>, f64)> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join("run.toml");
    std::fs::write(&path, cfg)?;
    let started = Instant::now();
    let status = Command::new(me)
        .arg("run")
        .arg(&path)
        .arg("--out")
        .arg(dir)
        .args(["--quiet", "--timeout", &timeout.to_string()])
        .stdout(std::fs::File::create(dir.join("launcher.log"))?)
        .stderr(std::fs::File::create(dir.join("launcher.err.log"))?)
        .status()
        .context("starting `enclose run`")?;
    Ok((status.code(), started.elapsed().as_secs_f64()))
}

/// Say which runs did not pass, and give the campaign's exit: a run not carried out wins
/// over a run that failed its verdict.
fn exit_code(rows: &[Row], failed_to_run: usize, out: &Path) -> Exit {
    let not_passed: Vec<&Row> = rows.iter().filter(|r| !r.passed()).collect();
    say(&format!(
        "enclose campaign: {} runs, {} failed their verdict, {failed_to_run} could not be carried out; tables in {}/campaign.md and campaign.csv",
        rows.len(),
        rows.iter().filter(|r| r.verdict == Some(Verdict::Fail)).count(),
        out.display()
    ));
    for r in &not_passed {
        say(&format!(
            "  not passed: {}, {}, seed {}: verdict {} (exit {}); see {}",
            r.scenario,
            r.law,
            r.seed,
            r.verdict_word(),
            r.exit.map_or("signal".into(), |c| c.to_string()),
            r.dir.display()
        ));
    }
    if failed_to_run > 0 {
        Exit::RunError
    } else if !not_passed.is_empty() {
        Exit::Failure
    } else {
        Exit::Success
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs not run for want of hosts never pass silently: they are named in campaign.md,
    /// and fail the campaign when the hosts are required.
    #[test]
    fn runs_without_their_hosts_are_named_and_fail_when_required() {
        let none: [String; 0] = [];
        assert_eq!(hosts_missing(&none, Exit::Success, true), Exit::Success);
        assert_eq!(table::not_run(&none), "");
        let missed = ["link-loss, fixed, seed 1".to_string()];
        assert_eq!(hosts_missing(&missed, Exit::Success, false), Exit::Success);
        assert_eq!(hosts_missing(&missed, Exit::Success, true), Exit::RunError);
        let md = table::not_run(&missed);
        assert!(
            md.contains("1 runs NOT RUN") && md.contains("- link-loss, fixed, seed 1"),
            "{md}"
        );
    }
}
