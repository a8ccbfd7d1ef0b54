//! What one run of a campaign wrote, read once as the contracts' types
//! (`enclose_core::contracts`): `report.json`, `world.json`, `faults.json` and
//! `inject.json`. A file that is not there is `None` (for `faults.json` and `inject.json`
//! that is what a run without process faults or without an injector writes); a file that
//! is there but cannot be read is named, with the reason, in [`RunFiles::unreadable`].

use std::path::Path;

use anyhow::{Context, Result};
use enclose_core::contracts::faults::FaultsLog;
use enclose_core::contracts::inject::Sent;
use enclose_core::contracts::report::Report;
use enclose_core::contracts::world::WorldSummary;
use serde::de::DeserializeOwned;

/// The files of one run.
#[derive(Debug, Clone, Default)]
pub struct RunFiles {
    /// `report.json`, the monitor's.
    pub report: Option<Report>,
    /// `world.json`, the world's.
    pub world: Option<WorldSummary>,
    /// `faults.json`, the launcher's (absent when it did nothing to a process).
    pub faults: Option<FaultsLog>,
    /// `inject.json`, the injector's (absent without one).
    pub sent: Option<Sent>,
    /// Files present but not readable, each with why.
    pub unreadable: Vec<String>,
}

impl RunFiles {
    /// Read the files of the run in `dir`.
    pub fn read(dir: &Path) -> Self {
        let mut unreadable = Vec::new();
        let report = noted(read(&dir.join("report.json")), &mut unreadable);
        let world = noted(read(&dir.join("world.json")), &mut unreadable);
        let faults = noted(read(&dir.join("faults.json")), &mut unreadable);
        let sent = noted(read(&dir.join("inject.json")), &mut unreadable);
        Self {
            report,
            world,
            faults,
            sent,
            unreadable,
        }
    }

    /// What is wrong with the files of a run that ended with a verdict: a missing
    /// `report.json` or `world.json` (every such run writes both), a missing `inject.json`
    /// when the run had an injector (`injector`), and every unreadable file.
    pub fn problems(&self, injector: bool) -> Vec<String> {
        let mut problems = self.unreadable.clone();
        if self.report.is_none() && !self.unreadable.iter().any(|u| u.contains("report.json")) {
            problems.push("no report.json".into());
        }
        if self.world.is_none() && !self.unreadable.iter().any(|u| u.contains("world.json")) {
            problems.push("no world.json".into());
        }
        if injector
            && self.sent.is_none()
            && !self.unreadable.iter().any(|u| u.contains("inject.json"))
        {
            problems.push("no inject.json, though the run declares garbage faults".into());
        }
        problems
    }
}

/// What was read; an error goes into `unreadable`, in words.
fn noted<T>(read: Result<Option<T>>, unreadable: &mut Vec<String>) -> Option<T> {
    read.unwrap_or_else(|e| {
        unreadable.push(format!("{e:#}"));
        None
    })
}

/// `path` as a `T`; `None` if there is no such file.
fn read<T: DeserializeOwned>(path: &Path) -> Result<Option<T>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    serde_json::from_str(&text)
        .map(Some)
        .with_context(|| format!("{} is not what its writer writes", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::config::ClockMode;

    #[test]
    fn absent_files_are_none_and_a_malformed_one_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let world = WorldSummary::new("s", ClockMode::Lockstep, 2);
        std::fs::write(
            dir.path().join("world.json"),
            serde_json::to_string(&world).unwrap(),
        )
        .unwrap();
        std::fs::write(dir.path().join("report.json"), "{\"verdict\": \"pass\"}").unwrap();
        let files = RunFiles::read(dir.path());
        assert_eq!(files.world, Some(world));
        assert!(files.report.is_none() && files.faults.is_none() && files.sent.is_none());
        assert_eq!(files.unreadable.len(), 1, "{:?}", files.unreadable);
        assert!(files.unreadable[0].contains("report.json"));
        assert!(files.unreadable[0].contains("missing field"));
        // Without an injector, a missing inject.json is no problem; with one it is.
        assert_eq!(files.problems(false).len(), 1);
        let with = files.problems(true);
        assert!(with[1].contains("no inject.json"), "{with:?}");
    }
}
