//! A run under way: its supervisor, its fault schedule, the terminal view, where the
//! monitor's progress lines go, and the monitor's restart policy.

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use crate::process_faults::Schedule;
use crate::revive::MonitorRevival;
use crate::say::say;
use crate::supervisor::Supervisor;

/// A run under way.
pub(super) struct Running {
    pub(super) sup: Supervisor,
    pub(super) schedule: Schedule,
    /// The terminal view, if shown: its stop flag and its thread.
    pub(super) tui: Option<(Arc<AtomicBool>, std::thread::JoinHandle<()>)>,
    pub(super) progress: Progress,
    /// Whether a monitor that dies without a verdict is replaced (`[monitor] restart`).
    pub(super) revival: MonitorRevival,
}

/// Where the monitor's progress lines go.
#[derive(Debug, Clone)]
pub(super) struct Progress {
    /// Nowhere (`--quiet`, or the terminal view shows the run), but for the line that says
    /// where Foxglove can connect.
    pub(super) quiet: bool,
    /// The terminal view's note, when it shows the run: the Foxglove line goes there.
    pub(super) note: Option<Arc<Mutex<Option<String>>>>,
}

impl Progress {
    /// Forward one of the monitor's progress lines. The one that says where its Foxglove
    /// server is (`foxglove: serving ws://...`) is what a user needs to connect, so it is
    /// said even when the others are not: into the terminal view when it shows the run.
    pub(super) fn line(&self, line: String) {
        let foxglove = line.starts_with("foxglove:");
        match &self.note {
            Some(note) if foxglove => *note.lock().unwrap_or_else(|p| p.into_inner()) = Some(line),
            _ if foxglove || !self.quiet => say(&format!("  {line}")),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With the terminal view, the Foxglove line goes into its note and nothing else does.
    #[test]
    fn the_foxglove_line_reaches_the_terminal_view() {
        let note = Arc::new(Mutex::new(None));
        let progress = Progress {
            quiet: true,
            note: Some(note.clone()),
        };
        progress.line("tick 100/800 t=1.00 s ...".into());
        assert_eq!(*note.lock().unwrap(), None);
        progress.line("foxglove: serving ws://127.0.0.1:8765 (in Foxglove: ...)".into());
        assert!(note
            .lock()
            .unwrap()
            .as_deref()
            .is_some_and(|l| l.contains("ws://127.0.0.1:8765")));
    }
}
