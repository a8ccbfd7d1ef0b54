//! `faults.json`: what the launcher did to the processes of a run (kill, restart, stop,
//! continue) and to the links of its network-namespace hosts (loss on and off, link down
//! and up), at which tick and Unix time, what of its plan it did not get to, and the
//! processes it replaced after they died unplanned (`[monitor] restart`). Written by
//! `enclose run` when it acted at least once (no file: nothing was done); read by the
//! campaign and the tests.

use serde::{Deserialize, Serialize};

/// `faults.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultsLog {
    /// Every action carried out, in the order done.
    pub done: Vec<Done>,
    /// The planned actions not carried out (the run ended first).
    pub not_done: Vec<NotDone>,
    /// Processes that died without the plan killing them and were started again by the
    /// launcher's restart policy, in order (absent when none was).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub revived: Vec<Revived>,
}

/// A process of a run; the faults act on agents, the monitor and the router.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Process {
    /// Agent k.
    Agent(usize),
    /// The monitor.
    Monitor,
    /// The launcher's Zenoh router.
    Router,
    /// The world.
    World,
    /// The wire-level injector (`enclose inject`).
    Injector,
}

impl Process {
    /// Its name before any restart: `world`, `agent-3`, `monitor`, `router`, `injector`.
    pub fn base_name(self) -> String {
        match self {
            Process::Agent(k) => format!("agent-{k}"),
            Process::Monitor => "monitor".into(),
            Process::Router => "router".into(),
            Process::World => "world".into(),
            Process::Injector => "injector".into(),
        }
    }
}

/// What the launcher does to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Act {
    /// SIGKILL.
    Kill,
    /// Start a fresh process in its place.
    Restart,
    /// SIGSTOP.
    Stop,
    /// SIGCONT.
    Continue,
    /// `percent` % of the packets in and out of the process's host dropped from now on.
    LossOn {
        /// Percent lost.
        percent: u8,
    },
    /// The loss on the process's host removed.
    LossOff,
    /// The process's host's link down (a partition).
    LinkDown,
    /// The process's host's link up again (the partition heals).
    LinkUp,
}

/// One action done, for `faults.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Done {
    /// Index in `[[faults]]`.
    pub fault: usize,
    /// On what.
    pub process: Process,
    /// What.
    pub act: Act,
    /// Planned tick.
    pub planned_tick: u64,
    /// The newest tick the launcher had seen when it acted.
    pub at_tick: u64,
    /// The child's name (`agent-3`, `agent-3.r1`, `monitor.r1`).
    pub child: String,
    /// Whether the action could be carried out (the process was there).
    pub ok: bool,
    /// When, s since the Unix epoch (to compare with the world's liveliness changes).
    pub unix_secs: f64,
    /// For `loss-off`: the packets the loss dropped on the host while it was on, both ways.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dropped: Option<u64>,
}

/// A process that died unplanned and was started again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Revived {
    /// Which.
    pub process: Process,
    /// The name of the one that died (`monitor`, `monitor.r1`).
    pub died: String,
    /// How it ended: `signal 9`, `exit code 101`.
    pub status: String,
    /// The name of the one started in its place (`monitor.r1`).
    pub successor: String,
    /// The newest tick the launcher had seen, when it follows the ticks (a run with process
    /// faults); else none (report.md says where the successor joined).
    pub at_tick: Option<u64>,
    /// When it was started again, s since the Unix epoch.
    pub unix_secs: f64,
}

/// One planned action not carried out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NotDone {
    /// Index in `[[faults]]`.
    pub fault: usize,
    /// On what.
    pub process: Process,
    /// What.
    pub act: Act,
    /// Planned tick.
    pub planned_tick: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The keys and values as the launcher has always written them.
    const WRITTEN: &str = r#"{
  "done": [
    {
      "fault": 0,
      "process": {
        "agent": 1
      },
      "act": "kill",
      "planned_tick": 200,
      "at_tick": 203,
      "child": "agent-1",
      "ok": true,
      "unix_secs": 1765602900.5
    },
    {
      "fault": 1,
      "process": "router",
      "act": "restart",
      "planned_tick": 300,
      "at_tick": 300,
      "child": "router.r1",
      "ok": true,
      "unix_secs": 1765602901.25
    },
    {
      "fault": 3,
      "process": {
        "agent": 2
      },
      "act": {
        "loss-on": {
          "percent": 10
        }
      },
      "planned_tick": 400,
      "at_tick": 401,
      "child": "agent-2",
      "ok": true,
      "unix_secs": 1765602902.0
    },
    {
      "fault": 3,
      "process": {
        "agent": 2
      },
      "act": "loss-off",
      "planned_tick": 600,
      "at_tick": 600,
      "child": "agent-2",
      "ok": true,
      "unix_secs": 1765602904.0,
      "dropped": 37
    }
  ],
  "not_done": [
    {
      "fault": 2,
      "process": "monitor",
      "act": "kill",
      "planned_tick": 900
    }
  ]
}"#;

    #[test]
    fn faults_json_reads_back_and_writes_the_same_text() {
        let log: FaultsLog = serde_json::from_str(WRITTEN).unwrap();
        assert_eq!(log.done[0].process, Process::Agent(1));
        assert_eq!(log.done[1].act, Act::Restart);
        assert_eq!(log.done[2].act, Act::LossOn { percent: 10 });
        assert_eq!(
            (log.done[3].act, log.done[3].dropped),
            (Act::LossOff, Some(37))
        );
        assert_eq!(log.not_done[0].process, Process::Monitor);
        assert_eq!(serde_json::to_string_pretty(&log).unwrap(), WRITTEN);
    }
}
