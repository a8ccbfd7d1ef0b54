//! Scenarios whose faults must change nothing (`unchanged = true`: bad bytes, floods): the
//! campaign runs each cell twice, with its faults and without (the twin), and checks that the
//! faulted run's trajectory is the twin's byte for byte, that no command was missed, and that
//! every message the injector sent was counted as rejected by the process it was for.

use std::path::Path;

use serde_json::Value;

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
    /// Messages it had to send at least (`min_injected` of the scenario).
    pub min_injected: u64,
    /// `Ok` when every receiver's count matches what was sent to it, else what did not.
    pub accounted: Result<(), String>,
    /// Ticks per second of the twin and of the faulted run (the world's own count).
    pub ticks_per_sec: (f64, f64),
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
        if self.injected < self.min_injected {
            what.push(format!(
                "only {} messages injected, fewer than the {} required (a debug build, or a loaded machine?)",
                self.injected, self.min_injected
            ));
        }
        let rates = format!(
            "{:.0} ticks/s against {:.0} without ({:.2}x)",
            self.ticks_per_sec.1,
            self.ticks_per_sec.0,
            self.ticks_per_sec.1 / self.ticks_per_sec.0.max(1e-9)
        );
        if what.is_empty() {
            format!(
                "unchanged: same trajectory byte for byte, 0 missed, every telemetry message kept, all {} injected messages rejected by their receivers; {rates}",
                self.injected
            )
        } else {
            format!("CHANGED: {}; {rates}", what.join("; "))
        }
    }
}

fn read(path: &Path) -> Value {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null)
}

fn sum(v: &Value) -> u64 {
    v.as_array()
        .map(|a| a.iter().filter_map(Value::as_u64).sum())
        .unwrap_or(0)
}

/// Compare the faulted run in `faulted` with its twin in `clean`; the injector must have
/// sent at least `min_injected` messages.
pub fn check(clean: &Path, faulted: &Path, min_injected: u64) -> Unchanged {
    let trajectory = |d: &Path| std::fs::read(d.join("trajectory.csv")).ok();
    let identical =
        matches!((trajectory(clean), trajectory(faulted)), (Some(a), Some(b)) if a == b);
    let world = read(&faulted.join("world.json"));
    let twin = read(&clean.join("world.json"));
    let report = read(&faulted.join("report.json"));
    let twin_report = read(&clean.join("report.json"));
    let sent = read(&faulted.join("inject.json"));
    let telemetry = |r: &Value| r["transport"]["telemetry_per_agent"].clone();
    Unchanged {
        identical,
        missed: sum(&world["missed"]),
        panicked: panicked(&faulted.join("logs")),
        telemetry_kept: !telemetry(&report).is_null()
            && telemetry(&report) == telemetry(&twin_report),
        injected: sent["messages"].as_u64().unwrap_or(0),
        min_injected,
        accounted: accounted(&sent, &world, &report),
        ticks_per_sec: (
            twin["ticks_per_sec"].as_f64().unwrap_or(0.0),
            world["ticks_per_sec"].as_f64().unwrap_or(0.0),
        ),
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
fn accounted(sent: &Value, world: &Value, report: &Value) -> Result<(), String> {
    if sent.is_null() {
        return Ok(());
    }
    let n = |v: &Value| v.as_u64().unwrap_or(0);
    let mut wrong = Vec::new();
    let mut expect = |what: &str, got: u64, want: u64| {
        if got != want {
            wrong.push(format!("{what}: {got} counted, {want} sent"));
        }
    };
    expect(
        "world rejected",
        n(&world["rejected"]),
        n(&sent["cmd_invalid"]),
    );
    expect("world stale", n(&world["stale"]), n(&sent["cmd_replays"]));
    let by_topic = &report["transport"]["rejected_by_monitor_per_topic"];
    expect("monitor state", n(&by_topic["state"]), n(&sent["state"]));
    expect(
        "monitor telemetry",
        n(&by_topic["telemetry"]),
        n(&sent["telemetry"]),
    );
    let agents = report["transport"]["rejected_observations_per_agent"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    for (k, got) in agents.iter().enumerate() {
        expect(
            &format!("agent {k}"),
            n(got),
            n(&sent["obs_per_agent"][k.to_string()]),
        );
    }
    if wrong.is_empty() {
        Ok(())
    } else {
        Err(format!("miscounted: {}", wrong.join(", ")))
    }
}
