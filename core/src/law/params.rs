//! Reading a law's `[law]` table: each key taken once, typed, and every key left over
//! refused, so a misspelt parameter is named rather than ignored.

use std::collections::BTreeSet;

use super::LawConfigError;

/// The `[law]` table of a run, as one law's builder reads it.
#[derive(Debug)]
pub struct Params<'a> {
    law: &'static str,
    table: &'a toml::Table,
    taken: BTreeSet<&'a str>,
}

impl<'a> Params<'a> {
    /// The table for law `law`.
    pub fn new(law: &'static str, table: &'a toml::Table) -> Self {
        Self {
            law,
            table,
            taken: BTreeSet::new(),
        }
    }

    /// `law.<key>` as a number, if given (an integer reads as a number too).
    pub fn number(&mut self, key: &'a str) -> Result<Option<f64>, LawConfigError> {
        self.taken.insert(key);
        match self.table.get(key) {
            None => Ok(None),
            Some(toml::Value::Float(v)) => Ok(Some(*v)),
            Some(toml::Value::Integer(v)) => Ok(Some(*v as f64)),
            Some(other) => Err(LawConfigError::new(
                format!("law.{key}"),
                format!("must be a number, got {}", other.type_str()),
            )),
        }
    }

    /// `law.<key>` as `true` or `false`, `default` if absent.
    pub fn flag(&mut self, key: &'a str, default: bool) -> Result<bool, LawConfigError> {
        self.taken.insert(key);
        match self.table.get(key) {
            None => Ok(default),
            Some(toml::Value::Boolean(b)) => Ok(*b),
            Some(other) => Err(LawConfigError::new(
                format!("law.{key}"),
                format!("must be true or false, got {}", other.type_str()),
            )),
        }
    }

    /// `law.<key>` as a finite number `> 0`, required.
    pub fn positive(&mut self, key: &'a str, unit: &str) -> Result<f64, LawConfigError> {
        match self.number(key)? {
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => Err(LawConfigError::new(
                format!("law.{key}"),
                format!("must be a finite number > 0 ({unit}), got {v}"),
            )),
            None => Err(LawConfigError::new(
                format!("law.{key}"),
                format!(
                    "is required by law `{}`: add `{key} = ...` ({unit}) under `[law]`",
                    self.law
                ),
            )),
        }
    }

    /// Refuse every key not taken.
    pub fn finish(self) -> Result<(), LawConfigError> {
        match self.table.keys().find(|k| !self.taken.contains(k.as_str())) {
            None => Ok(()),
            Some(k) if self.taken.is_empty() => Err(LawConfigError::new(
                format!("law.{k}"),
                format!("law `{}` takes no `[law]` parameters: remove it", self.law),
            )),
            Some(k) => Err(LawConfigError::new(
                format!("law.{k}"),
                format!(
                    "is not a parameter of law `{}` (it takes {}): remove or rename it",
                    self.law,
                    self.taken
                        .iter()
                        .map(|t| format!("`{t}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    }
}
