//! `world.json`: the world's own account of a run. Written by `enclose-world` at the end of
//! its last tick (see [the contracts](super)); read by the launcher's campaign and the
//! benchmark. Every key is as the world has always written it, and every value but
//! `missed`, which names each agent since (files with a bare list still read): a reader that
//! knows only some keys may deserialise into a struct of its own, unknown keys are not
//! rejected.

use serde::{Deserialize, Serialize};

use crate::config::ClockMode;
use crate::faults::Kind;

/// What the world saw over a run; `world.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldSummary {
    /// Swarm name.
    pub swarm: String,
    /// Clock mode (`"lockstep"`, `"realtime"`).
    pub mode: ClockMode,
    /// Ticks run (steps + 1 when complete).
    pub ticks: u64,
    /// Wall time from tick 0 to the last tick, s.
    pub wall_secs: f64,
    /// Ticks per wall-clock second.
    pub ticks_per_sec: f64,
    /// Missed commands per agent, by agent id; written as `[{"agent": 0, "commands": 3}, ..]`
    /// (files of earlier builds, a bare list `[3, ..]`, still read).
    #[serde(with = "missed_per_agent")]
    pub missed: Vec<u64>,
    /// Commands rejected (undecodable, invalid, wrong sender).
    pub rejected: u64,
    /// Commands that arrived for a tick other than the current one (lockstep) or older than
    /// the newest one held (realtime).
    pub stale: u64,
    /// Second commands for a tick already answered.
    pub duplicates: u64,
    /// Realtime: ticks the world itself started late by more than one period.
    pub overruns: u64,
    /// Liveliness changes of agents during the run.
    pub liveliness: Vec<LivelinessChange>,
    /// Velocities refused by the integrator because they were not finite (always 0: the
    /// wire rejects such commands first).
    pub non_finite: u64,
    /// The world-side faults and how often each acted.
    pub faults: Vec<FaultTally>,
    /// External target positions rejected (not JSON `[x, y]` of finite numbers).
    pub target_rejected: u64,
    /// Times the world lost its Zenoh router (lockstep waits for it and for every agent to
    /// come back, then sends the tick's observations again): `[tick, seconds until the
    /// swarm was whole again]`.
    pub router_outages: Vec<(u64, f64)>,
    /// Lockstep: observations sent again to an agent whose command was late or lost (the
    /// world asks again while it waits, and after a router outage). Absent from the files
    /// of earlier builds: 0.
    #[serde(default)]
    pub asked_again: u64,
    /// A ROS 2 world (`[world] backend = "ros2"`): ticks each robot was stopped because its
    /// newest pose was older than `world.pose_timeout_ms` (each also counted in `missed`).
    /// Absent from other worlds' files.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stale_poses: Vec<u64>,
}

impl WorldSummary {
    /// An empty account of a run of `n_agents` agents on swarm `swarm`.
    pub fn new(swarm: &str, mode: ClockMode, n_agents: usize) -> Self {
        Self {
            swarm: swarm.to_string(),
            mode,
            ticks: 0,
            wall_secs: 0.0,
            ticks_per_sec: 0.0,
            missed: vec![0; n_agents],
            rejected: 0,
            stale: 0,
            duplicates: 0,
            overruns: 0,
            liveliness: Vec::new(),
            non_finite: 0,
            faults: Vec::new(),
            target_rejected: 0,
            router_outages: Vec::new(),
            asked_again: 0,
            stale_poses: Vec::new(),
        }
    }
}

/// One agent's missed commands, as `world.json` writes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentMissed {
    /// Agent id.
    pub agent: usize,
    /// Commands the world counted missed.
    pub commands: u64,
}

/// `missed`: written labelled with each agent's id, read labelled or bare.
mod missed_per_agent {
    use serde::{de::Error as _, Deserialize, Deserializer, Serializer};

    use super::AgentMissed;

    pub fn serialize<S: Serializer>(missed: &[u64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(
            missed
                .iter()
                .enumerate()
                .map(|(agent, &commands)| AgentMissed { agent, commands }),
        )
    }

    /// An entry of either format.
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Entry {
        Labelled(AgentMissed),
        Bare(u64),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u64>, D::Error> {
        let entries = Vec::<Entry>::deserialize(d)?;
        entries
            .into_iter()
            .enumerate()
            .map(|(k, e)| match e {
                Entry::Bare(n) => Ok(n),
                Entry::Labelled(m) if m.agent == k => Ok(m.commands),
                Entry::Labelled(m) => Err(D::Error::custom(format!(
                    "missed[{k}] is for agent {}: the entries must be agents 0, 1, .. in order",
                    m.agent
                ))),
            })
            .collect()
    }
}

/// An agent's liveliness token came or went during the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LivelinessChange {
    /// The tick the world was at.
    pub tick: u64,
    /// Agent id.
    pub agent: usize,
    /// Whether it appeared (true) or vanished.
    pub present: bool,
    /// When the world learnt of it, s since the Unix epoch (to compare with the launcher's
    /// `faults.json`).
    pub unix_secs: f64,
}

/// How often a world-side fault acted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultTally {
    /// Index in `[[faults]]`.
    pub index: usize,
    /// Kind, written as in the config (`"drop"`, `"freeze"`, ...).
    pub kind: Kind,
    /// Window, ticks `[start, end)`.
    pub ticks: (u64, u64),
    /// Messages (or ticks, for freeze) it acted on.
    pub acted: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A summary with every field away from its default.
    fn full() -> WorldSummary {
        WorldSummary {
            ticks: 301,
            wall_secs: 0.1 + 0.2,
            ticks_per_sec: 1003.3333333333334,
            missed: vec![0, 3],
            rejected: 5,
            stale: 1,
            duplicates: 2,
            overruns: 4,
            liveliness: vec![LivelinessChange {
                tick: 100,
                agent: 1,
                present: false,
                unix_secs: 1765602900.123456,
            }],
            non_finite: 0,
            faults: vec![FaultTally {
                index: 2,
                kind: Kind::Freeze,
                ticks: (100, 200),
                acted: 100,
            }],
            target_rejected: 7,
            router_outages: vec![(150, 1.25)],
            asked_again: 6,
            ..WorldSummary::new("s-1", ClockMode::Realtime, 2)
        }
    }

    /// The keys and values as the world has always written them (`to_string_pretty`).
    const GOLDEN: &str = r#"{
  "swarm": "s-1",
  "mode": "realtime",
  "ticks": 301,
  "wall_secs": 0.30000000000000004,
  "ticks_per_sec": 1003.3333333333334,
  "missed": [
    {
      "agent": 0,
      "commands": 0
    },
    {
      "agent": 1,
      "commands": 3
    }
  ],
  "rejected": 5,
  "stale": 1,
  "duplicates": 2,
  "overruns": 4,
  "liveliness": [
    {
      "tick": 100,
      "agent": 1,
      "present": false,
      "unix_secs": 1765602900.123456
    }
  ],
  "non_finite": 0,
  "faults": [
    {
      "index": 2,
      "kind": "freeze",
      "ticks": [
        100,
        200
      ],
      "acted": 100
    }
  ],
  "target_rejected": 7,
  "router_outages": [
    [
      150,
      1.25
    ]
  ],
  "asked_again": 6
}"#;

    #[test]
    fn world_json_keeps_its_keys_and_values() {
        assert_eq!(serde_json::to_string_pretty(&full()).unwrap(), GOLDEN);
        let empty = WorldSummary::new("s", ClockMode::Lockstep, 1);
        let json = serde_json::to_value(&empty).unwrap();
        assert_eq!(json["mode"], "lockstep");
        assert_eq!(
            json["missed"],
            serde_json::json!([{"agent": 0, "commands": 0}])
        );
    }

    /// A file from before the labels (`"missed": [0, 3]`) reads the same; labels out of
    /// order are refused, naming the entry.
    #[test]
    fn missed_reads_bare_lists_of_earlier_files() {
        let mut value = serde_json::to_value(full()).unwrap();
        value["missed"] = serde_json::json!([0, 3]);
        let back: WorldSummary = serde_json::from_value(value.clone()).unwrap();
        assert_eq!(back, full());
        value["missed"] =
            serde_json::json!([{"agent": 1, "commands": 3}, {"agent": 0, "commands": 0}]);
        let e = serde_json::from_value::<WorldSummary>(value).unwrap_err();
        assert!(e.to_string().contains("missed[0] is for agent 1"), "{e}");
    }

    #[test]
    fn world_json_round_trips_bit_for_bit() {
        let summary = full();
        let text = serde_json::to_string_pretty(&summary).unwrap();
        let back: WorldSummary = serde_json::from_str(&text).unwrap();
        assert_eq!(back, summary);
        assert_eq!(back.wall_secs.to_bits(), summary.wall_secs.to_bits());
        assert_eq!(serde_json::to_string_pretty(&back).unwrap(), text);
    }

    /// A reader of some keys only (the benchmark's) reads it, and so does a newer reader of
    /// an older file with an extra key.
    #[test]
    fn unknown_keys_are_not_rejected() {
        let mut value = serde_json::to_value(full()).unwrap();
        value["later"] = serde_json::json!(1);
        let back: WorldSummary = serde_json::from_value(value).unwrap();
        assert_eq!(back, full());
    }

    /// A file from before `asked_again` reads, as 0.
    #[test]
    fn an_older_file_without_asked_again_reads() {
        let mut value = serde_json::to_value(full()).unwrap();
        value.as_object_mut().unwrap().remove("asked_again");
        let back: WorldSummary = serde_json::from_value(value).unwrap();
        assert_eq!(back.asked_again, 0);
    }
}
