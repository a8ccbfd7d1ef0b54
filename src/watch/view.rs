//! What the terminal view shows: the newest status understood, the recent course of the
//! run for the sparklines, and a note from the launcher.

use enclose_core::contracts::status::Status;

/// Points each sparkline keeps (one per status heard, about 10 a second).
const HISTORY: usize = 240;

/// What the view shows: the newest status understood, the recent course of `s_o`,
/// `alpha_o`, `gamma_minus` and the smallest margin, and why the newest message was not
/// understood, if it was not.
#[derive(Debug, Clone, Default)]
pub struct View {
    pub(super) status: Option<Status>,
    /// `[s_o, alpha_o, log10 gamma_minus, smallest margin]`, oldest first.
    pub(super) history: [std::collections::VecDeque<f64>; 4],
    pub(super) unreadable: Option<String>,
    /// A line from the launcher to keep in sight (the monitor's `foxglove: serving ...`).
    pub(super) note: Option<String>,
}

impl View {
    /// Take what was heard on the status key: a status, or why it was not one.
    pub fn push(&mut self, heard: Result<Status, String>) {
        match heard {
            Ok(status) => {
                // Of the checks with a margin: a count's (commands, ticks) is 0 on a
                // passing run and would hide every other.
                let smallest_margin = status
                    .invariants
                    .iter()
                    .filter(|i| i.has_margin())
                    .map(|i| i.min_margin)
                    .filter(|m| m.is_finite())
                    .fold(f64::NAN, f64::min);
                let now = [
                    status.s_o,
                    status.alpha_o,
                    status.gamma_minus.map(|g| g.max(1e-300).log10()),
                    Some(smallest_margin),
                ];
                for (series, x) in self.history.iter_mut().zip(now) {
                    if series.len() == HISTORY {
                        series.pop_front();
                    }
                    series.push_back(x.unwrap_or(f64::NAN));
                }
                self.status = Some(status);
                self.unreadable = None;
            }
            Err(why) => self.unreadable = Some(why),
        }
    }

    /// Keep `note` in sight at the top of the view (none: nothing there).
    pub fn set_note(&mut self, note: Option<String>) {
        self.note = note;
    }

    /// Whether the newest status says the run is complete.
    pub fn complete(&self) -> bool {
        self.status.as_ref().is_some_and(|s| s.complete)
    }
}
