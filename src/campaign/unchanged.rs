//! Scenarios whose faults must change nothing (`unchanged = true`: bad bytes, floods): the
//! campaign runs each cell twice, with its faults and without (the twin), and checks that the
//! faulted run's trajectory is the twin's byte for byte, that no command was missed, and that
//! every message the injector sent was counted as rejected by the process it was for.

use std::path::Path;

use enclose_core::contracts::inject::Sent;
use enclose_core::contracts::report::Report;
use enclose_core::contracts::world::WorldSummary;

use super::files::RunFiles;

/// What came of one unchanged scenario's check.
#[derive(Debug, Clone)]
pub struct Unchanged {
    /// The trajectories are byte-identical.
    pub identical: bool,
    /// Commands missed in the faulted run.
    pub missed: u64,
    /// Logs of the faulted run in which a process panicked.
    pub panicked: Vec<String>,
    /// Every agent's telemetry reached the monitor as often as in the twin (nothing genuine
    /// was pushed out of a queue by the faults' messages).
    pub telemetry_kept: bool,
    /// Messages the injector sent.
    pub injected: u64,
    /// Of them, replays of genuine commands, which the world counts as stale, not rejected.
    pub replays: u64,
    /// Messages it had to send at least (`min_injected` of the scenario).
    pub min_injected: u64,
    /// `Ok` when every receiver's count matches what was sent to it, else what did not.
    pub accounted: Result<(), String>,
    /// Ticks per second of the twin and of the faulted run (the world's own count).
    pub ticks_per_sec: (Option<f64>, Option<f64>),
    /// The times the world asked again for a command, in the twin and in the faulted run
    /// (a lossy or cut link makes it ask).
    pub asked_again: (Option<u64>, Option<u64>),
    /// What could not be compared: a file of either run missing or unreadable.
    pub unknown: Vec<String>,
}

impl Unchanged {
    /// Whether nothing changed.
    pub fn holds(&self) -> bool {
        self.identical
            && self.missed == 0
            && self.panicked.is_empty()
            && self.telemetry_kept
            && self.accounted.is_ok()
            && self.injected >= self.min_injected
            && self.unknown.is_empty()
    }

    /// One line for the tables.
    pub fn describe(&self) -> String {
        let mut what = Vec::new();
        if !self.identical {
            what.push("the trajectory differs from the run without the faults".to_string());
        }
        if self.missed > 0 {
            what.push(format!("{} commands missed", self.missed));
        }
        if !self.panicked.is_empty() {
            what.push(format!("a panic in {}", self.panicked.join(", ")));
        }
        if !self.telemetry_kept {
            what.push("telemetry lost that the twin's monitor received".to_string());
        }
        if let Err(e) = &self.accounted {
            what.push(e.clone());
        }
        what.extend(self.unknown.iter().map(|u| format!("not compared: {u}")));
        if self.injected < self.min_injected {
            what.push(format!(
                "only {} messages injected, fewer than the {} required (a debug build, or a loaded machine?)",
                self.injected, self.min_injected
            ));
        }
        let rates = match self.ticks_per_sec {
            (Some(twin), Some(faulted)) => format!(
                "{faulted:.0} ticks/s against {twin:.0} without ({:.2}x)",
                faulted / twin.max(1e-9)
            ),
            _ => "ticks/s unknown".to_string(),
        };
        let rates = match self.asked_again {
            (Some(twin), Some(faulted)) if twin + faulted > 0 => {
                format!("{rates}; the world asked again {faulted} times ({twin} without)")
            }
            _ => rates,
        };
        if what.is_empty() {
            let how = match self.replays {
                0 => String::new(),
                r => format!(
                    " ({} as invalid, the table's `rejected`, and {r} replays of old commands as stale by the world)",
                    self.injected.saturating_sub(r)
                ),
            };
            format!(
                "unchanged: same trajectory byte for byte, 0 missed, every telemetry message kept, all {} injected messages refused by their receivers{how}; {rates}",
                self.injected
            )
        } else {
            format!("CHANGED: {}; {rates}", what.join("; "))
        }
    }
}

/// Compare the faulted run (its files `faulted`, in `faulted_dir`) with its twin (`twin`,
/// in `twin_dir`); with an `injector`, it must have sent at least `min_injected` messages.
pub fn compare_with_twin(
    twin: &RunFiles,
    twin_dir: &Path,
    faulted: &RunFiles,
    faulted_dir: &Path,
    injector: bool,
    min_injected: u64,
) -> Unchanged {
    let trajectory = |d: &Path| std::fs::read(d.join("trajectory.csv")).ok();
    let identical = matches!(
        (trajectory(twin_dir), trajectory(faulted_dir)),
        (Some(a), Some(b)) if a == b
    );
    let mut unknown: Vec<String> = twin
        .problems(false)
        .into_iter()
        .map(|p| format!("the run without the faults: {p}"))
        .collect();
    unknown.extend(faulted.problems(injector));
    let telemetry = |r: &RunFiles| {
        r.report
            .as_ref()
            .map(|r| r.transport.telemetry_per_agent.clone())
    };
    let accounted = match (&faulted.sent, &faulted.world, &faulted.report) {
        (Some(sent), Some(world), Some(report)) => accounted(sent, world, report),
        // Named in `unknown`.
        _ => Ok(()),
    };
    Unchanged {
        identical,
        missed: faulted.world.as_ref().map_or(0, |w| w.missed.iter().sum()),
        panicked: panicked(&faulted_dir.join("logs")),
        telemetry_kept: telemetry(faulted).is_some() && telemetry(faulted) == telemetry(twin),
        injected: faulted.sent.as_ref().map_or(0, |s| s.messages),
        replays: faulted.sent.as_ref().map_or(0, |s| s.cmd_replays),
        min_injected,
        accounted,
        ticks_per_sec: (
            twin.world.as_ref().map(|w| w.ticks_per_sec),
            faulted.world.as_ref().map(|w| w.ticks_per_sec),
        ),
        asked_again: (
            twin.world.as_ref().map(|w| w.asked_again),
            faulted.world.as_ref().map(|w| w.asked_again),
        ),
        unknown,
    }
}

/// The logs in `dir` that record a panic.
fn panicked(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return vec![format!("{} (no logs)", dir.display())];
    };
    let mut found: Vec<String> = entries
        .flatten()
        .filter(|e| std::fs::read_to_string(e.path()).is_ok_and(|t| t.contains("panicked")))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    found.sort();
    found
}

/// Every receiver rejected exactly what the injector sent it.
fn accounted(sent: &Sent, world: &WorldSummary, report: &Report) -> Result<(), String> {
    let mut wrong = Vec::new();
    let mut short = false;
    let mut expect = |what: &str, got: u64, want: u64| {
        if got != want {
            short |= got < want;
            wrong.push(format!("{what}: {got} counted, {want} sent"));
        }
    };
    expect("world rejected", world.rejected, sent.cmd_invalid);
    expect("world stale", world.stale, sent.cmd_replays);
    let by_topic = &report.transport.rejected_by_monitor_per_topic;
    expect("monitor state", by_topic.state, sent.state);
    expect("monitor telemetry", by_topic.telemetry, 0);
    let agents = &report.transport.rejected_observations_per_agent;
    for (k, &got) in agents.iter().enumerate() {
        let want = sent.obs_per_agent.get(&k).copied().unwrap_or(0);
        expect(&format!("agent {k}"), got, want);
    }
    if wrong.is_empty() {
        Ok(())
    } else if short {
        Err(format!(
            "miscounted: {} (fewer counted than sent: the flood's tail may still have been on the way at the last tick; end the garbage fault about {} ticks before the run's last)",
            wrong.join(", "),
            super::UNCHANGED_DRAIN_TICKS
        ))
    } else {
        Err(format!("miscounted: {}", wrong.join(", ")))
    }
}
