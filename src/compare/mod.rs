//! `enclose compare CONFIG [CONFIG] --out DIR`: two laws as real runs from identical initial
//! positions and target motion, side by side (the paper's section 7 and Fig. 3).
//!
//! With one config of a paper law, its `encircle` counterpart is derived here, matched as the
//! paper describes (same final configuration and gyrating speed): `radius = s_o(0) mean
//! |c_i|` (the ring the paper law's pattern settles on; `s_o` is constant under Controller 1
//! and the sampled-exact Controller 2), `omega = K_c tan(dalpha)` (its turn rate, 0 for
//! `fixed`), `k_radius = K_c`, `k_phase = min(K_c, 0.5 / dt)`. With two configs they are run
//! as given, and must share the pattern, the initial positions, the target, the sensing and
//! the clock. Each run is an `enclose run` into `DIR/<law>/`; then `compare.md`,
//! `compare.csv` and `compare.png` ([`table`]).

mod table;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use enclose_core::config::{default_run_dir, Config};
use enclose_core::exit::{Exit, Usage};
use enclose_core::pattern_fit::fit;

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
}

/// One side of the comparison: a config and where it runs.
#[derive(Debug, Clone)]
pub struct Side {
    /// The law's name (and the run's folder under DIR).
    pub law: String,
    /// The config, verbatim TOML.
    pub text: String,
    /// Its folder.
    pub dir: PathBuf,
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
        if out_sides.iter().any(|s| s.law == law) {
            law = format!("{law}-2");
        }
        out_sides.push(Side {
            dir: out.join(&law),
            law,
            text,
        });
    }
    Ok(out_sides)
}

/// Run the comparison: [`Exit::Success`] when every run passed its verdict.
pub fn run(args: &CompareArgs) -> Result<Exit> {
    let (first, _) = crate::check::load(&args.configs[0])?;
    let out = args.out.clone().unwrap_or_else(|| {
        default_run_dir(
            &format!("compare-{}", first.name),
            std::time::SystemTime::now(),
        )
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let sides = plan(&args.configs, &out)?;
    let me = std::env::current_exe().context("locating the enclose executable")?;
    let mut verdicts = Vec::new();
    for side in &sides {
        crate::campaign::say(&format!(
            "enclose compare: running `{}` into {}",
            side.law,
            side.dir.display()
        ));
        let (code, wall) = crate::campaign::run_one(&me, &side.dir, &side.text, args.run_timeout)?;
        crate::campaign::say(&format!(
            "enclose compare: `{}` exited {} after {wall:.1} s",
            side.law,
            code.map_or("by a signal".into(), |c| c.to_string())
        ));
        verdicts.push(code == Some(0));
    }
    let rows = table::write(&sides, &out)?;
    for r in &rows {
        crate::campaign::say(&format!("  {}", r.line()));
    }
    crate::campaign::say(&format!(
        "enclose compare: {}/compare.md, compare.csv, compare.png",
        out.display()
    ));
    Ok(if verdicts.iter().all(|v| *v) {
        Exit::Success
    } else {
        Exit::Failure
    })
}
