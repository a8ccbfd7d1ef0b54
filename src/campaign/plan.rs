//! A campaign file read, and its matrix of runs planned: every cell's config written from the
//! base and validated before anything runs.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use enclose_core::config::{Config, Hosts, Record};
use enclose_core::faults::FaultKind;
use serde::Deserialize;

use super::{disk, laws, table, CampaignArgs};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CampaignFile {
    pub(super) name: String,
    pub(super) base: PathBuf,
    pub(super) laws: Vec<String>,
    #[serde(default)]
    pub(super) dalpha: Option<f64>,
    pub(super) seeds: Vec<u64>,
    #[serde(default)]
    pub(super) steps: Option<u64>,
    #[serde(default)]
    pub(super) clock: toml::Table,
    /// `[law.<name>]`: the `[law]` table of the runs of law `<name>`.
    #[serde(default)]
    pub(super) law: toml::Table,
    /// `[monitor] record` of every run; default: the base config's if it says, else `none`
    /// (a campaign reads the reports, not the recordings; [`disk`]).
    #[serde(default)]
    pub(super) record: Option<Record>,
    pub(super) scenario: Vec<Scenario>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Scenario {
    pub(super) name: String,
    #[serde(default)]
    pub(super) faults: Vec<toml::Table>,
    /// `[clock]` keys for this scenario's runs, over the campaign's.
    #[serde(default)]
    pub(super) clock: toml::Table,
    /// `clock.steps` of this scenario's runs, over the campaign's.
    #[serde(default)]
    pub(super) steps: Option<u64>,
    /// Its faults must change nothing: compare each run with a twin run without them.
    #[serde(default)]
    pub(super) unchanged: bool,
    /// With `unchanged`: the injector must send at least this many messages.
    #[serde(default)]
    pub(super) min_injected: u64,
    /// `law.<name>`: `[law]` keys of this scenario's runs of law `<name>`, over the
    /// campaign's.
    #[serde(default)]
    pub(super) law: toml::Table,
    /// `[swarm.failover]` of this scenario's runs (failover off when absent, unless the base
    /// config turns it on).
    #[serde(default)]
    pub(super) failover: Option<toml::Table>,
    /// `[network]` of this scenario's runs and their twins (`{ hosts = "netns" }` for the
    /// faults on links), over the base config's.
    #[serde(default)]
    pub(super) network: Option<toml::Table>,
}

/// The config text of one run: the base with the law, seed, steps, clock keys and faults
/// of the matrix cell.
pub(super) fn cell_config(
    base: &toml::Table,
    c: &CampaignFile,
    s: &Scenario,
    law: &str,
    seed: u64,
) -> Result<String> {
    let mut t = base.clone();
    let slug: String = format!("{}-{}-{law}-{seed}", c.name, s.name)
        .chars()
        .map(|ch| {
            if ch.is_ascii_alphanumeric() || ch == '-' || ch == '_' {
                ch
            } else {
                '-'
            }
        })
        .take(64)
        .collect();
    t.insert("name".into(), toml::Value::String(slug));
    let table = |t: &mut toml::Table, key: &str| -> Result<toml::Table> {
        match t.remove(key) {
            Some(toml::Value::Table(x)) => Ok(x),
            None => Ok(toml::Table::new()),
            Some(_) => bail!("`{key}` in the base config is not a table"),
        }
    };
    let mut swarm = table(&mut t, "swarm")?;
    let base_params = table(&mut t, "law")?;
    let given = laws::given(&c.law, &s.law, &c.laws, law)?;
    if let Some(params) = laws::apply(&mut swarm, base_params, given, law, c.dalpha) {
        t.insert("law".into(), toml::Value::Table(params));
    }
    if let Some(f) = &s.failover {
        swarm.insert("failover".into(), toml::Value::Table(f.clone()));
    }
    t.insert("swarm".into(), toml::Value::Table(swarm));
    let mut sensing = table(&mut t, "sensing")?;
    sensing.insert("seed".into(), toml::Value::Integer(seed as i64));
    t.insert("sensing".into(), toml::Value::Table(sensing));
    let mut clock = table(&mut t, "clock")?;
    if let Some(steps) = s.steps.or(c.steps) {
        clock.insert("steps".into(), toml::Value::Integer(steps as i64));
    }
    for (k, v) in c.clock.iter().chain(&s.clock) {
        clock.insert(k.clone(), v.clone());
    }
    t.insert("clock".into(), toml::Value::Table(clock));
    let mut monitor = table(&mut t, "monitor")?;
    match c.record {
        Some(level) => {
            monitor.insert("record".into(), toml::Value::String(level.name().into()));
        }
        None => {
            monitor
                .entry("record")
                .or_insert_with(|| toml::Value::String(disk::CAMPAIGN_RECORD.name().into()));
        }
    }
    t.insert("monitor".into(), toml::Value::Table(monitor));
    if let Some(n) = &s.network {
        t.insert("network".into(), toml::Value::Table(n.clone()));
    }
    t.insert(
        "faults".into(),
        toml::Value::Array(s.faults.iter().cloned().map(toml::Value::Table).collect()),
    );
    Ok(toml::to_string(&t)?)
}

/// One cell of the matrix: a run's config, and its twin's for an `unchanged` scenario.
pub(crate) struct Cell {
    pub(super) scenario: String,
    pub(super) law: String,
    pub(super) seed: u64,
    pub(super) config: String,
    pub(super) twin: Option<String>,
    pub(super) min_injected: u64,
    /// It declares `garbage` faults, so an injector runs and writes `inject.json`.
    pub(super) injector: bool,
    /// What its run (and its twin's) will write, estimated.
    pub(super) bytes: u64,
    /// It runs on network-namespace hosts (`[network] hosts = "netns"`).
    pub(super) netns: bool,
}

impl Cell {
    /// A cell of one run of `config` (already parsed and valid), without a twin: the
    /// scenario is `scenario`, the law the config's own.
    pub(crate) fn plain(scenario: &str, seed: u64, config: String, parsed: &Config) -> Self {
        Self {
            scenario: scenario.to_string(),
            law: parsed.law.name().to_string(),
            seed,
            config,
            twin: None,
            min_injected: 0,
            injector: parsed
                .faults
                .iter()
                .any(|f| matches!(f.kind, FaultKind::Garbage { .. })),
            bytes: disk::run_bytes(parsed),
            netns: parsed.network.hosts == Hosts::Netns,
        }
    }
}

/// The campaign read and every cell's config validated, before anything runs.
pub(super) struct Plan {
    pub(super) name: String,
    /// The base run config.
    pub(super) base: PathBuf,
    pub(super) scenarios: usize,
    pub(super) laws: usize,
    pub(super) seeds: usize,
    pub(super) cells: Vec<Cell>,
}

impl Plan {
    /// `2 scenarios x 1 law x 3 seeds = 6 runs`.
    pub(super) fn matrix(&self) -> String {
        format!(
            "{} x {} x {} = {}",
            table::count_of(self.scenarios, "scenario"),
            table::count_of(self.laws, "law"),
            table::count_of(self.seeds, "seed"),
            table::count_of(self.cells.len(), "run")
        )
    }
}

pub(super) fn plan(args: &CampaignArgs) -> Result<Plan> {
    let text = std::fs::read_to_string(&args.campaign)
        .with_context(|| format!("cannot read campaign {}", args.campaign.display()))?;
    let c: CampaignFile = toml::from_str(&text)
        .with_context(|| format!("invalid campaign {}", args.campaign.display()))?;
    let base_path = args
        .campaign
        .parent()
        .unwrap_or(Path::new("."))
        .join(&c.base);
    let base_text = std::fs::read_to_string(&base_path)
        .with_context(|| format!("`base`: cannot read {}", base_path.display()))?;
    let base: toml::Table = toml::from_str(&base_text)
        .with_context(|| format!("`base`: {} is not TOML", base_path.display()))?;
    let laws: Vec<String> = if args.laws.is_empty() {
        c.laws.clone()
    } else {
        args.laws.clone()
    };
    let seeds: Vec<u64> = c
        .seeds
        .iter()
        .copied()
        .take(args.seeds.unwrap_or(usize::MAX))
        .collect();
    if laws.is_empty() || seeds.is_empty() || c.scenario.is_empty() {
        bail!("the campaign needs at least one law, one seed and one [[scenario]]");
    }
    let mut cells = Vec::new();
    for s in &c.scenario {
        for law in &laws {
            for &seed in &seeds {
                // A short drain is said once a scenario, not once a cell.
                let first = law == &laws[0] && seed == seeds[0];
                cells.push(cell(&base, &c, s, law, seed, first)?);
            }
        }
    }
    Ok(Plan {
        name: c.name.clone(),
        base: base_path,
        scenarios: c.scenario.len(),
        laws: laws.len(),
        seeds: seeds.len(),
        cells,
    })
}

/// The cell of scenario `s` with `law` and `seed`, its config validated; the `first` of its
/// scenario also warns about a short drain ([`warn_short_drain`]).
pub(super) fn cell(
    base: &toml::Table,
    c: &CampaignFile,
    s: &Scenario,
    law: &str,
    seed: u64,
    first: bool,
) -> Result<Cell> {
    let config =
        cell_config(base, c, s, law, seed).with_context(|| format!("scenario `{}`", s.name))?;
    let parsed = Config::from_toml_str(&config)
        .with_context(|| format!("scenario `{}` with law {law}, seed {seed}", s.name))?;
    if s.unchanged && first {
        warn_short_drain(&parsed, &s.name);
    }
    let twin = if s.unchanged {
        let clean = Scenario {
            name: s.name.clone(),
            faults: Vec::new(),
            clock: s.clock.clone(),
            steps: s.steps,
            unchanged: false,
            min_injected: 0,
            law: s.law.clone(),
            failover: s.failover.clone(),
            network: s.network.clone(),
        };
        Some(cell_config(base, c, &clean, law, seed)?)
    } else {
        None
    };
    Ok(Cell {
        scenario: s.name.clone(),
        law: law.to_string(),
        seed,
        config,
        twin,
        min_injected: s.min_injected,
        injector: parsed
            .faults
            .iter()
            .any(|f| matches!(f.kind, FaultKind::Garbage { .. })),
        bytes: disk::run_bytes(&parsed) * if s.unchanged { 2 } else { 1 },
        netns: parsed.network.hosts == Hosts::Netns,
    })
}

/// Ticks an `unchanged` scenario should leave after its last `garbage` fault ends.
///
/// Its receivers' counts are compared as of the run's last tick (an agent's count reaches
/// the monitor in its last command), and a flood, at the default priority, queues behind
/// the genuine messages above it: with 100 ticks of drain (0.22 s) CI's campaign had counted
/// 91 of a flood's 705 024 commands only after the last tick. 500 ticks are 5 times that.
/// A small burst drains at once, so a shorter drain is a warning, not an error.
pub const UNCHANGED_DRAIN_TICKS: u64 = 500;

/// Warn when an `unchanged` scenario's `garbage` faults end less than
/// [`UNCHANGED_DRAIN_TICKS`] before the last tick.
pub(super) fn warn_short_drain(config: &Config, scenario: &str) {
    let last = config.clock.steps;
    let latest = config
        .faults
        .iter()
        .filter(|f| matches!(f.kind, FaultKind::Garbage { .. }))
        .max_by_key(|f| f.end_tick);
    if let Some(f) = latest.filter(|f| f.end_tick.saturating_add(UNCHANGED_DRAIN_TICKS) > last) {
        tracing::warn!(
            "scenario `{scenario}`: faults[{}] ({}) injects until tick {} of {last}; an `unchanged` scenario's counts are compared as of its last tick, and a large flood needs about {UNCHANGED_DRAIN_TICKS} ticks to drain (else it reads as miscounted): end it by {:.3} s (`end`) or give the scenario at least {} `steps`",
            f.index,
            f.label(),
            f.end_tick,
            last.saturating_sub(UNCHANGED_DRAIN_TICKS) as f64 * config.clock.dt_secs,
            f.end_tick + UNCHANGED_DRAIN_TICKS,
        );
    }
}
