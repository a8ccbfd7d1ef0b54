//! `enclose compare CONFIG [CONFIG] --out DIR`: two laws as real runs from identical initial
//! positions and target motion, side by side (the paper's section 7 and Fig. 3).
//!
//! With one config of a paper law, its `encircle` counterpart is derived here (same final
//! configuration and gyrating speed): `radius = s_o(0) mean |c_i|` (the ring the paper law's
//! pattern settles on; `s_o` is constant under Controller 1 and the sampled-exact Controller
//! 2), `omega = K_c tan(dalpha)` (its turn rate, 0 for `fixed`), `k_radius = K_c`, `k_phase =
//! min(K_c, 0.5 / dt)`. With `--match` (or `[compare] match = true`) its free gains are then
//! tuned by a search over real runs so that its initial speed matches too, as the paper did
//! ([`matching`]). With two configs they are run as given, and must share the pattern, the
//! initial positions, the target, the sensing and the clock. Each run is an `enclose run`
//! into `DIR/<law>/` (the derived gains' into `DIR/encircle-derived/` when matching); then
//! `compare.md`, `compare.csv` and `compare.png` ([`table`]).

mod matching;
mod measure;
mod table;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use enclose_core::config::{default_run_dir, Config};
use enclose_core::exit::{Exit, Usage};
use enclose_core::pattern_fit::fit;

use matching::{Runner, Search};
use measure::{read_report, read_trajectory, Matchable};

/// `enclose compare`'s arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// One config of a paper law (its `encircle` counterpart is derived), or two configs
    /// sharing their pattern, initial positions, target, sensing and clock.
    #[arg(required = true, num_args = 1..=2)]
    pub configs: Vec<PathBuf>,
    /// Folder for the runs and the comparison [default: runs/compare-<name>-<UTC time>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Give up on one run after this many seconds.
    #[arg(long, value_name = "SECS", default_value_t = 300.0)]
    pub run_timeout: f64,
    /// Tune the derived baseline's gains to the paper law's run, as the paper did: its mean
    /// initial agent speed, final radius and angular speed (`[compare]` sets the bounds)
    /// [default: the config's `compare.match`].
    #[arg(long = "match", conflicts_with = "derived")]
    pub matched: bool,
    /// Run the derived baseline's gains as they are, even if the config says `[compare]
    /// match = true`.
    #[arg(long)]
    pub derived: bool,
}

/// One side of the comparison: a config and where it runs.
#[derive(Debug, Clone)]
pub struct Side {
    /// Its name in the table and compare.csv: the law, and for a baseline which gains.
    pub label: String,
    /// The law's parameters, in a phrase.
    pub gains: String,
    /// The config, verbatim TOML.
    pub text: String,
    pub dir: PathBuf,
}

impl Side {
    /// The run of `text` labelled `label` in `dir`.
    fn new(label: &str, text: String, dir: PathBuf) -> Result<Self> {
        let law = Config::from_toml_str(&text)?.law;
        let gains = match law.promise() {
            enclose_core::law::Promise::Encircle(p) => format!(
                "k_radius {:.4}, k_phase {:.4} 1/s; radius {:.4}, omega {:.4} rad/s",
                p.k_radius, p.k_phase, p.radius, p.omega
            ),
            _ => law.parameters(),
        };
        Ok(Self {
            label: label.to_string(),
            gains,
            text,
            dir,
        })
    }
}

fn usage(message: String) -> anyhow::Error {
    Usage(message).into()
}

/// The paper law's `encircle` counterpart: the same run with `law = "encircle"` matched to
/// the paper law's ring (module doc).
pub fn derive_encircle(text: &str, config: &Config) -> Result<String> {
    let controller = config.law.controller().ok_or_else(|| {
        usage(format!(
            "law `{}` is not one of the paper's: give a config of `fixed`, `rotating` or `rotating-sampled`, or two configs",
            config.law.name()
        ))
    })?;
    let f = fit(&config.pattern, &config.initial)
        .map_err(|e| usage(format!("swarm.initial: {e}: no ring to match")))?;
    let n = config.n_agents();
    let mean_c = (0..n).map(|i| config.pattern.offset(i).norm()).sum::<f64>() / n as f64;
    let gain = controller.gain_per_sec();
    let omega = match controller.variant() {
        enclose_core::control::Variant::Fixed => 0.0,
        _ => gain * controller.dalpha_rad().tan(),
    };
    let mut doc: toml::Table = toml::from_str(text).context("the config's TOML")?;
    let name = format!("{}-encircle", config.name);
    doc.insert("name".into(), toml::Value::String(name));
    if let Some(toml::Value::Table(swarm)) = doc.get_mut("swarm") {
        swarm.insert("law".into(), toml::Value::String("encircle".into()));
        swarm.remove("gain");
        swarm.remove("dalpha");
    }
    // How to compare is the paper law's run's business.
    doc.remove("compare");
    let mut law = toml::Table::new();
    law.insert("radius".into(), toml::Value::Float(f.s_o * mean_c));
    law.insert("omega".into(), toml::Value::Float(omega));
    law.insert("k_radius".into(), toml::Value::Float(gain));
    let k_phase = gain.min(0.5 / config.clock.dt_secs);
    law.insert("k_phase".into(), toml::Value::Float(k_phase));
    doc.insert("law".into(), toml::Value::Table(law));
    let derived = toml::to_string(&doc).context("writing the derived config")?;
    Config::from_toml_str(&derived).context("the derived encircle config")?;
    Ok(derived)
}

/// The parts of a config both sides must share.
fn shared(text: &str) -> Result<Vec<Option<toml::Value>>> {
    let doc: toml::Table = toml::from_str(text)?;
    let swarm = doc.get("swarm").and_then(|s| s.as_table());
    Ok(vec![
        swarm.and_then(|s| s.get("pattern")).cloned(),
        swarm.and_then(|s| s.get("initial")).cloned(),
        doc.get("target").cloned(),
        doc.get("sensing").cloned(),
        doc.get("clock").cloned(),
    ])
}

/// What to run: each config with its folder.
pub fn plan(paths: &[PathBuf], out: &Path) -> Result<Vec<Side>> {
    let mut sides = Vec::new();
    for p in paths {
        let (config, text) = crate::check::load(p)?;
        sides.push((config, text));
    }
    if sides.len() == 1 {
        let (config, text) = &sides[0];
        let derived = derive_encircle(text, config)?;
        let c = Config::from_toml_str(&derived)?;
        sides.push((c, derived));
    } else if shared(&sides[0].1)? != shared(&sides[1].1)? {
        return Err(usage(format!(
            "{} and {} differ in their pattern, initial positions, target, sensing or clock: a comparison needs them the same",
            paths[0].display(),
            paths[1].display()
        )));
    }
    let mut out_sides: Vec<Side> = Vec::new();
    for (config, text) in sides {
        let mut law = config.law.name().to_string();
        if out_sides.iter().any(|s| s.label == law) {
            law = format!("{law}-2");
        }
        out_sides.push(Side::new(&law, text, out.join(&law))?);
    }
    Ok(out_sides)
}

/// Run the comparison: [`Exit::Success`] when every run passed its verdict (and, matching,
/// the search matched).
pub fn run(args: &CompareArgs) -> Result<Exit> {
    let (first, first_text) = crate::check::load(&args.configs[0])?;
    let matching = !args.derived && (args.matched || first.compare.matched);
    if matching && args.configs.len() > 1 {
        return Err(usage(
            "--match tunes the `encircle` baseline derived from one config of a paper law: give one config (or --derived)".into(),
        ));
    }
    let out = args.out.clone().unwrap_or_else(|| {
        default_run_dir(
            &format!("compare-{}", first.name),
            std::time::SystemTime::now(),
        )
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let runner = Runner {
        me: std::env::current_exe().context("locating the enclose executable")?,
        timeout: args.run_timeout,
    };
    let speed_over_secs = first.compare.speed_over_secs;
    let (rows, passed) = if matching {
        run_matched(&runner, &first, first_text, &out)?
    } else {
        let sides = plan(&args.configs, &out)?;
        let mut passed = true;
        for side in &sides {
            passed &= runner.run(&side.label, &side.dir, &side.text)? == Some(0);
        }
        (table::write(&sides, &out, speed_over_secs, None)?, passed)
    };
    for r in &rows {
        crate::campaign::say(&format!("  {}", r.line()));
    }
    crate::campaign::say(&format!(
        "enclose compare: {}/compare.md, compare.csv, compare.png",
        out.display()
    ));
    Ok(if passed { Exit::Success } else { Exit::Failure })
}

/// The paper law's run, then the search for the baseline's gains; the table's rows and
/// whether every run passed and the search matched. The matched run's folder becomes
/// `out/encircle`.
fn run_matched(
    runner: &Runner,
    config: &Config,
    text: String,
    out: &Path,
) -> Result<(Vec<table::Row>, bool)> {
    let matched_dir = out.join("encircle");
    if matched_dir.exists() {
        return Err(usage(format!(
            "{} exists: give --out a new folder (the matched run is moved there)",
            matched_dir.display()
        )));
    }
    let derived = derive_encircle(&text, config)?;
    let paper = Side::new(config.law.name(), text, out.join(config.law.name()))?;
    let mut passed = runner.run(&paper.label, &paper.dir, &paper.text)? == Some(0);
    let settings = &config.compare;
    let measured = Matchable::of(
        &read_trajectory(&paper.dir.join("trajectory.csv"))?,
        &read_report(&paper.dir)?,
        settings.speed_over_secs,
    );
    let search = matching::search(runner, &derived, &measured, settings, out)?;
    let sides = baseline_sides(&search, paper, &matched_dir)?;
    passed &= search.matched.is_some() && sides.iter().all(|s| run_passed(&s.dir));
    let rows = table::write(
        &sides,
        out,
        settings.speed_over_secs,
        Some(table::Matching {
            search: &search,
            paper: &measured,
            settings,
        }),
    )?;
    Ok((rows, passed))
}

/// The sides of a matched comparison: the paper law's run, the matched baseline (moved to
/// `matched_dir`) and the derived one; the closest tried if none matched.
fn baseline_sides(search: &Search, paper: Side, matched_dir: &Path) -> Result<Vec<Side>> {
    let mut sides = vec![paper];
    let derived = &search.tried[0];
    let chosen = search.matched.unwrap_or_else(|| {
        (0..search.tried.len())
            .min_by(|&a, &b| search.tried[a].off.0.total_cmp(&search.tried[b].off.0))
            .unwrap_or(0)
    });
    let t = &search.tried[chosen];
    match (search.matched, chosen) {
        (Some(_), _) => {
            std::fs::rename(&t.dir, matched_dir).with_context(|| {
                format!("moving {} to {}", t.dir.display(), matched_dir.display())
            })?;
            sides.push(Side::new(
                "encircle",
                t.text.clone(),
                matched_dir.to_path_buf(),
            )?);
        }
        (None, c) if c > 0 => {
            sides.push(Side::new(
                "encircle-closest",
                t.text.clone(),
                t.dir.clone(),
            )?);
        }
        (None, _) => {}
    }
    if chosen != 0 || search.matched.is_none() {
        sides.push(Side::new(
            "encircle-derived",
            derived.text.clone(),
            derived.dir.clone(),
        )?);
    }
    Ok(sides)
}

/// Whether the run in `dir` passed its verdict (its report says so).
fn run_passed(dir: &Path) -> bool {
    read_report(dir).is_ok_and(|r| r.verdict == enclose_core::contracts::report::Verdict::Pass)
}
