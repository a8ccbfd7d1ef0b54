//! The restart policy for a monitor that dies without a verdict (`[monitor] restart`,
//! `max_restarts`): a new monitor in its place, which joins the run where it is (report.md
//! says at which tick). The world and the agents never wait for the monitor, so the run goes
//! on; what is lost is the stretch the monitor did not see, and the report says so.

use enclose_core::config::MonitorSettings;
use enclose_core::exit::Exit;

use crate::process_faults::Process;
use crate::supervisor::{Status, Supervisor};

/// How many more times the monitor may be started again, and how many times it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MonitorRevival {
    allowed: u32,
    used: u32,
}

impl MonitorRevival {
    /// The policy of a run's `[monitor]`.
    pub fn new(settings: &MonitorSettings) -> Self {
        Self {
            allowed: settings.restarts_allowed(),
            used: 0,
        }
    }

    /// Times the monitor was started again so far.
    pub fn used(&self) -> u32 {
        self.used
    }

    /// Whether a monitor that ended with `status` gets a successor: it died without a
    /// verdict, while the world still runs (a successor of a finished run would see
    /// nothing), and restarts are left.
    pub fn wants(&self, status: Status, world_running: bool) -> bool {
        died_without_verdict(status) && world_running && self.used < self.allowed
    }

    /// Start a successor of the monitor `died` (it ended with `status`; `tick` the newest the
    /// launcher saw, if it follows them). Whether one is running now.
    pub fn revive(
        &mut self,
        sup: &mut Supervisor,
        died: &str,
        status: Status,
        tick: Option<u64>,
    ) -> bool {
        self.used += 1;
        match sup.revive(Process::Monitor, died, status, tick) {
            Ok(successor) => {
                tracing::warn!(
                    "{died} died without a verdict ({}): started {successor} in its place \
                     (restart {} of {}, [monitor] max_restarts); it checks the run from where \
                     it joins",
                    status.describe(),
                    self.used,
                    self.allowed
                );
                true
            }
            Err(e) => {
                tracing::error!(
                    "{died} died ({}) and could not be started again: {e:#}",
                    status.describe()
                );
                false
            }
        }
    }
}

/// A monitor that ended by a signal, or with a code that is neither a verdict (0, 1) nor a
/// usage error (2: the same command would fail the same way).
fn died_without_verdict(status: Status) -> bool {
    status.signal.is_some()
        || !matches!(
            status.exit(),
            Some(Exit::Success | Exit::Failure | Exit::Usage)
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exited(code: i32) -> Status {
        Status {
            code: Some(code),
            signal: None,
        }
    }

    const KILLED: Status = Status {
        code: None,
        signal: Some(9),
    };

    #[test]
    fn only_a_monitor_that_died_without_a_verdict_is_replaced() {
        assert!(died_without_verdict(KILLED));
        assert!(died_without_verdict(exited(3)));
        assert!(died_without_verdict(exited(101)));
        for verdict_or_usage in [0, 1, 2] {
            assert!(!died_without_verdict(exited(verdict_or_usage)));
        }
    }

    #[test]
    fn the_policy_counts_its_restarts_and_stops_with_the_world() {
        let settings = MonitorSettings {
            max_restarts: Some(1),
            ..Default::default()
        };
        let mut policy = MonitorRevival::new(&settings);
        assert!(policy.wants(KILLED, true));
        assert!(!policy.wants(KILLED, false), "the world has ended");
        policy.used = 1;
        assert!(!policy.wants(KILLED, true), "none left");
        let never = MonitorSettings {
            restart: enclose_core::config::RestartPolicy::Never,
            ..Default::default()
        };
        assert!(!MonitorRevival::new(&never).wants(KILLED, true));
    }
}
