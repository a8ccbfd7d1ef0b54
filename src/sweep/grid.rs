//! The sweep's grid: the `--set KEY=V1,V2,..` options read, and one config per combination
//! of their values and seed, every one validated by the config's own rules before anything
//! runs.

use anyhow::{bail, Result};
use enclose_core::config::{Config, ConfigError};
use enclose_core::exit::Usage;

use crate::campaign::disk;

/// One `--set KEY=V1,V2,..`: a dotted key into the config and the values it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Dotted path into the TOML, e.g. `swarm.gain`.
    pub key: String,
    /// Each value as parsed (TOML), in the order given.
    pub values: Vec<toml::Value>,
}

impl Axis {
    /// Read `KEY=V1,V2,..`. Values are split on commas outside brackets and quotes, each read
    /// as a TOML value (`0.5`, `true`, `"fixed"`, `[1.0, 2.0]`); one that is not TOML is
    /// taken as a string (`fixed`).
    pub fn parse(spec: &str) -> Result<Self, Usage> {
        let usage = |why: &str| Usage(format!("--set {spec}: {why}"));
        let (key, values) = spec
            .split_once('=')
            .ok_or_else(|| usage("give KEY=V1,V2,.. (e.g. --set swarm.gain=0.5,1,2)"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|part| part.trim().is_empty()) {
            return Err(usage(
                "the key must be a dotted path into the config, e.g. `sensing.noise_std`",
            ));
        }
        let values: Vec<toml::Value> = split_values(values)
            .iter()
            .map(|v| parse_value(v))
            .collect();
        if values.is_empty() {
            return Err(usage("give at least one value after `=`"));
        }
        Ok(Self {
            key: key.to_string(),
            values,
        })
    }
}

/// `V1,V2,..` split on the commas outside `[...]`, `{...}` and quotes; empty parts dropped.
fn split_values(text: &str) -> Vec<String> {
    let (mut parts, mut current) = (Vec::new(), String::new());
    let (mut depth, mut quote) = (0i32, None::<char>);
    for ch in text.chars() {
        match (quote, ch) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(ch),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                parts.push(std::mem::take(&mut current));
                continue;
            }
            _ => {}
        }
        current.push(ch);
    }
    parts.push(current);
    parts
        .into_iter()
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

/// A value as TOML reads it, or the text itself as a string.
fn parse_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

/// A value as a person reads it: `0.5`, `true`, `fixed`, `[1.0, 2.0]`.
pub fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Put `value` at the dotted `key` of `table`, making the tables on the way.
fn set(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<()> {
    let mut parts: Vec<&str> = key.split('.').map(str::trim).collect();
    let last = parts.pop().unwrap_or_default();
    let mut t = table;
    let mut path = String::new();
    for part in parts {
        path = if path.is_empty() {
            part.to_string()
        } else {
            format!("{path}.{part}")
        };
        let entry = t
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => bail!("`{path}` in the config is not a table, so it has no `{last}`"),
        };
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// One cell of the grid: the value of each axis, its seed and its validated config.
#[derive(Debug, Clone)]
pub struct GridCell {
    /// The value of each axis, in the axes' order.
    pub values: Vec<toml::Value>,
    /// Its `sensing.seed`.
    pub seed: u64,
    /// The run's config, TOML.
    pub config: String,
    /// The config parsed.
    pub parsed: Config,
}

/// The seeds of every combination: `0..K-1` with `--seeds K`, else the base config's.
#[derive(Debug, Clone, Copy)]
pub enum Seeds {
    /// `sensing.seed` = 0, 1, .., K-1.
    Count(u64),
    /// The base config's `sensing.seed` (or a `--set sensing.seed=..`).
    Base,
}

/// Every cell of `axes` x `seeds` over `base`, in order (the last axis varies fastest, then
/// the seed), each config valid; else a [`Usage`] error naming the key and value at fault.
pub fn cells(base: &toml::Table, axes: &[Axis], seeds: Seeds) -> Result<Vec<GridCell>, Usage> {
    let seed_swept = axes.iter().any(|a| a.key == "sensing.seed");
    if seed_swept && matches!(seeds, Seeds::Count(_)) {
        return Err(Usage(
            "--seeds and --set sensing.seed both choose the seeds: drop one".into(),
        ));
    }
    for (i, a) in axes.iter().enumerate() {
        if axes[..i].iter().any(|b| b.key == a.key) {
            return Err(Usage(format!(
                "--set {} is given twice: give all its values in one --set",
                a.key
            )));
        }
        // Each value alone over the base first, so that the error names the one at fault.
        for v in &a.values {
            let mut t = base.clone();
            one_config(&mut t, &[(a, v)], None)
                .map_err(|e| refusal(&format!("{}={}", a.key, show(v)), &e))?;
        }
    }
    let mut combos: Vec<Vec<toml::Value>> = vec![Vec::new()];
    for a in axes {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                a.values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push(v.clone());
                    c
                })
            })
            .collect();
    }
    let seed_list: Vec<Option<u64>> = match seeds {
        Seeds::Count(k) => (0..k).map(Some).collect(),
        Seeds::Base => vec![None],
    };
    let mut out = Vec::new();
    for combo in combos {
        for &seed in &seed_list {
            let mut t = base.clone();
            let pairs: Vec<(&Axis, &toml::Value)> = axes.iter().zip(&combo).collect();
            let (config, parsed) = one_config(&mut t, &pairs, seed).map_err(|e| {
                let what: Vec<String> = pairs
                    .iter()
                    .map(|(a, v)| format!("{}={}", a.key, show(v)))
                    .collect();
                refusal(&what.join(", "), &e)
            })?;
            out.push(GridCell {
                values: combo.clone(),
                seed: parsed.sensing.seed,
                config,
                parsed,
            });
        }
    }
    Ok(out)
}

/// The refusal of `what` (`swarm.gain=-1`) for `why`, with the fix.
fn refusal(what: &str, why: &anyhow::Error) -> Usage {
    Usage(format!(
        "--set {what} makes the config invalid: {why:#}; fix the key or the value (docs/configuration.md lists every key and its range); nothing was run"
    ))
}

/// `t` with the `pairs` set (and `sensing.seed`, and `[monitor] record` as a campaign's
/// unless said), as TOML text and validated.
fn one_config(
    t: &mut toml::Table,
    pairs: &[(&Axis, &toml::Value)],
    seed: Option<u64>,
) -> Result<(String, Config)> {
    for (a, v) in pairs {
        set(t, &a.key, (*v).clone())?;
    }
    if let Some(seed) = seed {
        set(t, "sensing.seed", toml::Value::Integer(seed as i64))?;
    }
    let monitor_says = t
        .get("monitor")
        .and_then(|m| m.as_table())
        .is_some_and(|m| m.contains_key("record"));
    if !monitor_says {
        set(
            t,
            "monitor.record",
            toml::Value::String(disk::CAMPAIGN_RECORD.name().into()),
        )?;
    }
    let text = toml::to_string(t)?;
    let parsed = Config::from_toml_str(&text).map_err(|e| match e {
        ConfigError::Parse(m) => anyhow::anyhow!(without_snippet(&m)),
        other => other.into(),
    })?;
    Ok((text, parsed))
}

/// A TOML parser's message without its line, column and snippet: they point into the cell's
/// generated text, not the user's file, and the `--set` already says which key it is.
fn without_snippet(message: &str) -> String {
    let kept: Vec<&str> = message
        .lines()
        .filter(|l| {
            let t = l.trim_start();
            !(l.starts_with("TOML parse error") || t.starts_with('|') || t.contains(" | "))
        })
        .filter(|l| !l.trim().is_empty())
        .collect();
    if kept.is_empty() {
        message.to_string()
    } else {
        kept.join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_split_outside_brackets_and_read_as_toml() {
        let a = Axis::parse("swarm.initial=[[0,1],[2,3]], [[4,5]]").unwrap();
        assert_eq!(a.key, "swarm.initial");
        assert_eq!(a.values.len(), 2);
        assert!(a.values[0].is_array());
        let b = Axis::parse("swarm.law=fixed,\"rotating-sampled\",1e-3,true").unwrap();
        assert_eq!(
            b.values.iter().map(show).collect::<Vec<_>>(),
            ["fixed", "rotating-sampled", "0.001", "true"]
        );
        assert!(Axis::parse("swarm.gain").is_err());
        assert!(Axis::parse("swarm..gain=1").is_err());
        assert!(Axis::parse("swarm.gain=").is_err());
    }

    fn base() -> toml::Table {
        toml::from_str(include_str!("../../configs/fig2-example1.toml")).unwrap()
    }

    #[test]
    fn the_grid_is_the_product_times_the_seeds() {
        let axes = [
            Axis::parse("swarm.gain=0.5,1").unwrap(),
            Axis::parse("sensing.noise_std=0,0.01,0.02").unwrap(),
        ];
        let cells = cells(&base(), &axes, Seeds::Count(2)).unwrap();
        assert_eq!(cells.len(), 12);
        assert_eq!(
            cells[3].values,
            [toml::Value::Float(0.5), toml::Value::Float(0.01)]
        );
        assert_eq!(cells[3].seed, 1);
        assert_eq!(cells[3].parsed.sensing.noise_std, 0.01);
        let base_seed = super::cells(&base(), &axes[..1], Seeds::Base).unwrap();
        assert_eq!(base_seed.len(), 2);
        assert_eq!(base_seed[0].seed, 1, "fig2-example1's own seed");
    }

    #[test]
    fn a_bad_key_or_value_is_refused_by_name() {
        let bad_key = [Axis::parse("swarm.gainz=1").unwrap()];
        let e = cells(&base(), &bad_key, Seeds::Base).unwrap_err().0;
        assert!(e.contains("swarm.gainz=1") && e.contains("gainz"), "{e}");
        let bad_value = [Axis::parse("clock.dt=0.01,-1").unwrap()];
        let e = cells(&base(), &bad_value, Seeds::Base).unwrap_err().0;
        assert!(e.contains("clock.dt=-1") && e.contains("dt"), "{e}");
        let not_a_table = [Axis::parse("name.x=1").unwrap()];
        let e = cells(&base(), &not_a_table, Seeds::Base).unwrap_err().0;
        assert!(e.contains("`name` in the config is not a table"), "{e}");
        let both = [Axis::parse("sensing.seed=1,2").unwrap()];
        assert!(cells(&base(), &both, Seeds::Count(2)).is_err());
    }
}
