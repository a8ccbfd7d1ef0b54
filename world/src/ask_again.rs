//! When the lockstep world asks again for a command that has not come: after
//! [`ASK_AGAIN_AFTER`], or [`ASK_AGAIN_FACTOR`] times the smoothed time a tick's commands
//! took ([`AnswerTime`]), whichever is longer.

use std::time::Duration;

/// The shortest wait of the lockstep world for a command before it asks again for it. The
/// first ask waits this long or [`ASK_AGAIN_FACTOR`] times the smoothed time a tick's
/// commands took to come in, whichever is longer; each later ask waits twice as long as
/// the one before, until `clock.command_timeout`.
///
/// Agents put their commands with `CongestionControl::Drop` (they answer on Zenoh's only
/// worker, which must never block), and a router that finds its queue to the world full
/// for 1 ms drops what does not fit. Asking again sends the tick's observation once more,
/// with a higher `seq`, to every agent it still waits for: an agent that had answered puts
/// the same command again, one that had not heard the observation answers it. A command
/// lost on the way then costs this long, not the tick; a slow agent costs a second
/// observation and a duplicate command, both counted (`asked_again`, `duplicates`).
pub const ASK_AGAIN_AFTER: Duration = Duration::from_millis(25);

/// The first ask waits at least this many times the smoothed time a tick's commands took
/// ([`AnswerTime`]): on a loaded machine whose ticks take longer than [`ASK_AGAIN_AFTER`],
/// a fixed wait would ask again for nearly every agent, every ask a duplicate, and the
/// asks' messages would slow the ticks further (BENCHMARKS.md, "Numbers behind the code").
pub const ASK_AGAIN_FACTOR: u32 = 4;

/// How long a lockstep tick's commands take to come in, smoothed over the ticks that got
/// them all (an exponential average, weight 1/8 for the newest).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct AnswerTime(Option<Duration>);

impl AnswerTime {
    /// A tick's commands all came in `took` after its observations went out.
    pub(crate) fn note(&mut self, took: Duration) {
        self.0 = Some(match self.0 {
            None => took,
            Some(mean) => (mean * 7 + took) / 8,
        });
    }

    /// How long to wait before asking again the first time.
    pub(crate) fn first_ask(&self) -> Duration {
        let typical = self.0.unwrap_or_default() * ASK_AGAIN_FACTOR;
        typical.max(ASK_AGAIN_AFTER)
    }
}
