//! What a campaign writes to disk, said before it writes it. Each run's folder is estimated
//! from its record level, agents and ticks, with the sizes measured on this project's runs
//! (BENCHMARKS.md, "What a run and a campaign write"); a campaign whose runs come to more
//! than [`WARN_BYTES`], or to more than half the free space where it writes, is warned about
//! first.
//!
//! A campaign reads its runs' reports, not their recordings: unless the campaign file (or its
//! base config) says otherwise, its runs record [`CAMPAIGN_RECORD`]. Each run's folder keeps
//! its `run.toml`, so one run can be made again with a recording:
//! `enclose run DIR/NNN/run.toml` with `[monitor] record = "all"`.

use std::path::Path;

use enclose_core::config::{Config, Record};

/// The record level of a campaign's runs unless its file or base config says.
pub const CAMPAIGN_RECORD: Record = Record::None;

/// A campaign estimated above this is warned about before it runs.
pub const WARN_BYTES: u64 = 1 << 30;

/// Bytes per tick that do not depend on the agents (trajectory.csv's time and target
/// columns, the report's margin series, the status and state headers in a recording).
const PER_TICK: [u64; 3] = [PER_TICK_ALL, PER_TICK_TRUTH, PER_TICK_NONE];
const PER_TICK_ALL: u64 = 1_500;
const PER_TICK_TRUTH: u64 = 1_500;
const PER_TICK_NONE: u64 = 300;

/// Bytes per tick and agent (positions in trajectory.csv and the state; with `truth` the
/// Foxglove scene and telemetry; with `all` also each agent's observation, which carries
/// every agent, so this part grows with the team).
const PER_AGENT_TICK: [u64; 3] = [2_000, 1_000, 30];

/// What every run writes whatever its length: plots.png, the logs, the JSON files.
const PER_RUN: u64 = 1_500_000;

fn level(record: Record) -> usize {
    match record {
        Record::All => 0,
        Record::Truth => 1,
        Record::None => 2,
    }
}

/// The folder one run of `config` writes, estimated, bytes.
pub fn run_bytes(config: &Config) -> u64 {
    let l = level(config.monitor.record);
    let ticks = config.clock.steps + 1;
    let n = config.n_agents() as u64;
    // With `all`, the observations grow as n^2: each of the n carries n + 1 points.
    let team = if l == 0 { n * (n + 8) / 16 } else { n };
    PER_RUN + ticks * (PER_TICK[l] + PER_AGENT_TICK[l] * team.max(1))
}

/// Free bytes on the file system of `dir` (or of its nearest existing parent).
fn free_bytes(dir: &Path) -> Option<u64> {
    let existing = dir.ancestors().find(|p| p.exists())?;
    let existing = if existing.as_os_str().is_empty() {
        Path::new(".")
    } else {
        existing
    };
    let s = nix::sys::statvfs::statvfs(existing).ok()?;
    Some(s.blocks_available() * s.fragment_size())
}

/// `12.3 MB`, `1.2 GB`.
pub fn human(bytes: u64) -> String {
    let mb = bytes as f64 / 1e6;
    if mb >= 1000.0 {
        format!("{:.1} GB", mb / 1000.0)
    } else {
        format!("{mb:.1} MB")
    }
}

/// The campaign's estimated size, `about 43.0 MB (20 runs of 2.2 MB on average)`, warned
/// about when it is large for the disk it goes to.
pub fn announce(runs: impl Iterator<Item = u64>, out: &Path) -> String {
    let (count, total) = runs.fold((0u64, 0u64), |(c, t), b| (c + 1, t + b));
    let said = format!(
        "about {} ({count} runs of {} on average, estimated)",
        human(total),
        human(total / count.max(1))
    );
    let free = free_bytes(out);
    if total > WARN_BYTES || free.is_some_and(|f| total > f / 2) {
        tracing::warn!(
            "this campaign will write {said} into {}{}: fewer seeds (--seeds N), fewer laws (--laws), or a lighter [monitor] record in the campaign file (`record = \"none\"`) write less",
            out.display(),
            free.map_or(String::new(), |f| format!(", where {} are free", human(f)))
        );
    }
    said
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example1(record: &str) -> Config {
        let text = include_str!("../../configs/fig2-example1.toml").replace(
            "[clock]",
            &format!("[monitor]\nrecord = \"{record}\"\n\n[clock]"),
        );
        Config::from_toml_str(&text).unwrap()
    }

    /// A heavier record level writes more; none is the run's plain files.
    #[test]
    fn the_estimate_follows_the_record_level() {
        let (all, truth, none) = (
            run_bytes(&example1("all")),
            run_bytes(&example1("truth")),
            run_bytes(&example1("none")),
        );
        assert!(
            all > truth && truth > none && none > PER_RUN,
            "{all} {truth} {none}"
        );
    }

    #[test]
    fn sizes_read_as_people_write_them() {
        assert_eq!(human(43_000_000), "43.0 MB");
        assert_eq!(human(1_530_000_000), "1.5 GB");
        let said = announce([2_000_000, 4_000_000].into_iter(), Path::new("."));
        assert_eq!(
            said,
            "about 6.0 MB (2 runs of 3.0 MB on average, estimated)"
        );
    }
}
