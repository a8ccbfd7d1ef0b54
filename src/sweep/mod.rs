//! `enclose sweep CONFIG --set KEY=V1,V2,.. [--set ..] [--seeds K] [--jobs J]`: a grid of
//! real runs of one config, one cell per combination of the swept values and seed, and what
//! each measured against the swept values (`sweep.csv`, `sweep.md`, `sweep.png`).
//!
//! Every cell's config is written and validated ([`grid`]) before the first run starts; each
//! cell is then one `enclose run` through the campaign's machinery ([`campaign::run_cell`]),
//! `--jobs` of them at once, and its numbers are read from its `report.json` ([`measure`]).

mod grid;
mod measure;
mod plot;
mod table;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result};
use enclose_core::config::default_run_dir;
use enclose_core::exit::{Exit, Usage};

use crate::campaign::{self, files::RunFiles, Cell};
use crate::say::say;
use grid::{show, Axis, GridCell, Seeds};

/// Arguments of `enclose sweep`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Each cell is a real `enclose run`: a world, one process per agent and a monitor (several processes, and with --jobs J, J runs at once: J above the cores makes the realtime runs miss ticks). Cells record `[monitor] record = \"none\"` unless the config or a --set says.

Seeds: with --seeds K, every combination runs with sensing.seed = 0, 1, .., K-1; without it, once with the config's own sensing.seed (or the values of a --set sensing.seed=..; not both).

Writes into --out: NNN/ (each cell's run folder, with its run.toml), sweep.csv (one row per cell), sweep.md (min / median / max over the seeds) and sweep.png (each quantity against the first swept key; one line per value of the others).

Exit codes: 0 every cell was run (whatever its verdict: sweep.csv says it); 2 a bad config, key or value (nothing is run); 3 a cell could not be carried out (a process failed, --run-timeout passed)."
)]
pub struct SweepArgs {
    /// The run config (TOML) every cell starts from.
    pub config: PathBuf,
    /// KEY=V1,V2,..: a dotted config key (swarm.gain, sensing.noise_std, clock.dt, ..) and
    /// its values, each read as TOML (0.5, true, "fixed", [1.0, 2.0]; a bare word is a
    /// string). Repeat for more keys: the grid is their product.
    #[arg(long = "set", value_name = "KEY=V1,V2,..", required = true)]
    pub set: Vec<String>,
    /// Run every combination with sensing.seed = 0..K-1 [default: the config's seed, once].
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: Option<u64>,
    /// Cells run at once (each is several processes).
    #[arg(long, value_name = "J", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub jobs: u64,
    /// Folder for the cells and the tables [default: runs/sweep-<name>-<UTC time>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Give up on one run after this many seconds.
    #[arg(long, value_name = "SECS", default_value_t = 300.0, value_parser = enclose_core::args::positive_secs)]
    pub run_timeout: f64,
}

/// One cell and what came of it.
#[derive(Debug, Clone)]
pub struct Row {
    /// The value of each swept key, in the `--set`s' order.
    pub values: Vec<toml::Value>,
    /// Its `sensing.seed`.
    pub seed: u64,
    /// `pass`, `fail`, or `none` (no report).
    pub verdict: &'static str,
    /// `enclose run`'s exit code (none: a signal).
    pub exit: Option<i32>,
    /// It ended with a verdict and wrote what such a run writes.
    pub carried_out: bool,
    /// Each of [`measure::QUANTITIES`].
    pub measured: Vec<Option<f64>>,
    /// Wall time of the run, s.
    pub wall_secs: f64,
    /// Its run folder.
    pub dir: PathBuf,
}

/// The grid read and validated: the config's name, the axes, and every cell.
struct Sweep {
    name: String,
    axes: Vec<Axis>,
    cells: Vec<GridCell>,
}

fn plan(args: &SweepArgs) -> Result<Sweep, Usage> {
    let path = &args.config;
    let text = std::fs::read_to_string(path)
        .map_err(|e| Usage(format!("cannot read config {}: {e}", path.display())))?;
    let base: toml::Table =
        toml::from_str(&text).map_err(|e| Usage(format!("{} is not TOML: {e}", path.display())))?;
    let name = enclose_core::config::Config::from_toml_str(&text)
        .map_err(|e| Usage(format!("invalid config {}: {e}", path.display())))?
        .name;
    let axes = args
        .set
        .iter()
        .map(|s| Axis::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let seeds = args.seeds.map_or(Seeds::Base, Seeds::Count);
    let cells = grid::cells(&base, &axes, seeds)?;
    Ok(Sweep { name, axes, cells })
}

/// Run the sweep: [`Exit::Success`] when every cell was carried out, [`Exit::RunError`] when
/// one was not; a bad config, key or value is a [`Usage`] error, and nothing runs then.
pub fn run(args: &SweepArgs) -> Result<Exit> {
    let sweep = plan(args)?;
    let out = args.out.clone().unwrap_or_else(|| {
        default_run_dir(
            &format!("sweep-{}", sweep.name),
            std::time::SystemTime::now(),
        )
    });
    let size = campaign::disk::announce(
        sweep
            .cells
            .iter()
            .map(|c| campaign::disk::run_bytes(&c.parsed)),
        &out,
    );
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let shape: Vec<String> = sweep
        .axes
        .iter()
        .map(|a| format!("{} values of {}", a.values.len(), a.key))
        .collect();
    say(&format!(
        "enclose sweep `{}`: {} x seeds = {} cells, {} at a time; writing {}, {size}",
        sweep.name,
        shape.join(" x "),
        sweep.cells.len(),
        args.jobs,
        out.display()
    ));
    let rows = run_cells(args, &sweep, &out)?;
    std::fs::write(out.join("sweep.csv"), table::csv(&sweep.axes, &rows))?;
    let md = table::markdown(&sweep.name, &sweep.axes, &rows);
    std::fs::write(out.join("sweep.md"), &md)?;
    if let Err(e) = plot::draw(&sweep.name, &sweep.axes, &rows, &out.join("sweep.png")) {
        tracing::warn!("sweep.png not drawn: {e}");
    }
    say(&md);
    let not_run: Vec<&Row> = rows.iter().filter(|r| !r.carried_out).collect();
    say(&format!(
        "enclose sweep: {} cells, {} passed their verdict, {} could not be carried out; tables in {}/sweep.md, sweep.csv, sweep.png",
        rows.len(),
        rows.iter().filter(|r| r.verdict == "pass").count(),
        not_run.len(),
        out.display()
    ));
    for r in &not_run {
        say(&format!(
            "  not carried out: exit {}; see {}",
            r.exit.map_or("signal".into(), |c| c.to_string()),
            r.dir.display()
        ));
    }
    Ok(if not_run.is_empty() {
        Exit::Success
    } else {
        Exit::RunError
    })
}

/// `swarm.gain=0.5, sensing.noise_std=0, seed 1`.
fn label(axes: &[Axis], cell: &GridCell) -> String {
    let mut parts: Vec<String> = axes
        .iter()
        .zip(&cell.values)
        .map(|(a, v)| format!("{}={}", a.key, show(v)))
        .collect();
    parts.push(format!("seed {}", cell.seed));
    parts.join(", ")
}

/// Every cell run, `--jobs` at a time, each into `out/NNN`; the rows in the grid's order.
fn run_cells(args: &SweepArgs, sweep: &Sweep, out: &Path) -> Result<Vec<Row>> {
    let me = std::env::current_exe()?;
    let started = Instant::now();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let n = sweep.cells.len();
    let rows: Mutex<Vec<Option<Row>>> = Mutex::new(vec![None; n]);
    let jobs = usize::try_from(args.jobs).unwrap_or(1).min(n.max(1));
    std::thread::scope(|scope| -> Result<()> {
        let mut workers = Vec::new();
        for _ in 0..jobs {
            workers.push(scope.spawn(|| -> Result<()> {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(cell) = sweep.cells.get(i) else {
                        return Ok(());
                    };
                    let dir = out.join(format!("{:03}", i + 1));
                    let row = run_cell(&me, &dir, &sweep.name, cell, args.run_timeout)?;
                    let k = done.fetch_add(1, Ordering::SeqCst) + 1;
                    say(&format!(
                        "[{k}/{n}] cell {:03}: {}: {} (exit {}, {:.1} s; {:.1} s elapsed)",
                        i + 1,
                        label(&sweep.axes, cell),
                        row.verdict.to_uppercase(),
                        row.exit.map_or("signal".into(), |c| c.to_string()),
                        row.wall_secs,
                        started.elapsed().as_secs_f64()
                    ));
                    rows.lock().expect("a worker panicked")[i] = Some(row);
                }
            }));
        }
        for w in workers {
            w.join().expect("a sweep worker panicked")?;
        }
        Ok(())
    })?;
    Ok(rows
        .into_inner()
        .expect("a worker panicked")
        .into_iter()
        .flatten()
        .collect())
}

/// One cell run through the campaign's [`campaign::run_cell`], and its numbers read.
fn run_cell(me: &Path, dir: &Path, name: &str, cell: &GridCell, timeout: f64) -> Result<Row> {
    let c = Cell::plain(name, cell.seed, cell.config.clone(), &cell.parsed);
    let (ran, carried_out) = campaign::run_cell(me, dir, &c, timeout)?;
    let files = RunFiles::read(dir);
    Ok(Row {
        values: cell.values.clone(),
        seed: cell.seed,
        verdict: ran.verdict_word(),
        exit: ran.exit,
        carried_out,
        measured: measure::measure(files.report.as_ref()),
        wall_secs: ran.wall_secs,
        dir: dir.to_path_buf(),
    })
}
