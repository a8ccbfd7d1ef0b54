//! What the monitor says as it goes, on stdout for people and for the launcher: a progress
//! line every `--progress-secs`, the verdict line at the end, and when the next progress
//! line and the next live status are due ([`Timers`]).

use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

use enclose_core::contracts::report::{InvariantStatus, Report};

use crate::analysis::Analyzer;
use crate::report::ticks_per_sec;
use crate::MonitorArgs;

/// A progress line for people and for the launcher (stdout, not a log). Whoever reads it
/// may go away (a closed pipe): the monitor goes on, it never dies of its own progress.
pub(crate) fn progress(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// The progress line of what `analyzer` has seen, `since_first_tick_secs` after its first
/// tick.
pub(crate) fn progress_line(analyzer: &Analyzer, since_first_tick_secs: f64) -> Option<String> {
    let r = analyzer.last()?;
    let steps = analyzer.config().clock.steps;
    let violated: Vec<String> = analyzer
        .invariants(false)
        .into_iter()
        .filter(|i| i.status == InvariantStatus::Violated)
        .map(|i| i.name)
        .collect();
    Some(format!(
        "tick {}/{} ({:.0}%)  {:.0} ticks/s  s_o {:.6}  alpha_o {:+.6}  gamma_minus {:.3e}  centroid-target {:.3e}  missed {}  {}",
        r.tick,
        steps,
        100.0 * r.tick as f64 / steps as f64,
        ticks_per_sec(analyzer.ticks, since_first_tick_secs),
        r.s_o,
        r.alpha_o,
        r.gamma_minus,
        r.centroid_distance,
        analyzer.health.missed_total(),
        if violated.is_empty() { "all invariants hold".to_string() } else { format!("VIOLATED: {}", violated.join(", ")) }
    ))
}

/// When the status and the progress line are due.
pub(crate) struct Timers {
    progress_every: Duration,
    status_every: Option<Duration>,
    next_progress: Instant,
    next_status: Option<Instant>,
}

impl Timers {
    pub(crate) fn new(args: &MonitorArgs, started: Instant) -> Self {
        let progress_every = Duration::from_secs_f64(args.progress_secs.max(0.05));
        let status_every =
            (args.status_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / args.status_hz));
        Self {
            progress_every,
            status_every,
            next_progress: started + progress_every,
            next_status: status_every.map(|d| started + d),
        }
    }

    /// The next deadline.
    pub(crate) fn wake(&self) -> Instant {
        self.next_status
            .map_or(self.next_progress, |s| s.min(self.next_progress))
    }

    /// Whether the status is due at `now` (then the next one is set).
    pub(crate) fn status_due(&mut self, now: Instant) -> bool {
        match (self.next_status, self.status_every) {
            (Some(next), Some(every)) if now >= next => {
                self.next_status = Some(now + every);
                true
            }
            _ => false,
        }
    }

    /// Whether the progress line is due at `now` (then the next one is set).
    pub(crate) fn progress_due(&mut self, now: Instant) -> bool {
        let due = now >= self.next_progress;
        if due {
            self.next_progress = now + self.progress_every;
        }
        due
    }
}

/// The last progress line: the verdict as report.md's first line says it, what was
/// violated, and what was never checked.
pub(crate) fn verdict_line(report: &Report, path: &Path) -> String {
    let violated: Vec<String> = report
        .invariants
        .iter()
        .filter(|i| i.status == InvariantStatus::Violated)
        .map(|i| {
            format!(
                "{} (measured {:.3e}, tolerance {:.3e})",
                i.name, i.measured, i.tolerance
            )
        })
        .collect();
    // A pass's unchecked invariants are in its headline.
    let unchecked: Vec<&str> = report
        .invariants
        .iter()
        .filter(|i| i.status == InvariantStatus::Unknown && report.not_checked.is_none())
        .map(|i| i.name.as_str())
        .collect();
    let mut line = format!("verdict: {}  ticks {}", report.headline(), report.ticks);
    if !violated.is_empty() {
        line += &format!("  failed: {}", violated.join("; "));
    }
    if !unchecked.is_empty() {
        line += &format!("  not checked: {}", unchecked.join(", "));
    }
    line + &format!("  report {}", path.display())
}
