//! `inject.json`: what the wire-level injector (`enclose inject`) sent, by receiver and
//! variety. Written by the injector at its end (with `--out`); read by the campaign's
//! `unchanged` check and the tests, which hold each receiver's count of rejected messages
//! against what was sent to it.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// What the injector sent.
#[derive(Debug, Default, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sent {
    /// Messages sent in all.
    pub messages: u64,
    /// Per receiver key kind and variety, summed over agents.
    pub by_variety: BTreeMap<String, BTreeMap<String, u64>>,
    /// `mutated` messages by how they were mutated.
    pub by_mutation: BTreeMap<String, u64>,
    /// Observations sent to each agent (every one must be rejected by it).
    pub obs_per_agent: BTreeMap<usize, u64>,
    /// Commands the world must reject (every variety but replays).
    pub cmd_invalid: u64,
    /// Replayed genuine commands (the world counts them as stale).
    pub cmd_replays: u64,
    /// Messages on `state` (the monitor must reject every one).
    pub state: u64,
    /// Rounds sent.
    pub rounds: u64,
    /// Rounds not sent because their window was over before the injector got to them.
    pub unsent: u64,
    /// Replays and mutations skipped because nothing genuine had been captured yet.
    pub skipped: u64,
    /// Wall time from the first message to the last, s.
    pub sending_secs: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `obs_per_agent` is a map keyed by agent id, which JSON writes as strings.
    #[test]
    fn inject_json_round_trips_with_agent_ids_as_keys() {
        let mut sent = Sent {
            messages: 12,
            cmd_invalid: 9,
            sending_secs: 0.1 + 0.2,
            ..Sent::default()
        };
        sent.obs_per_agent.insert(3, 2);
        sent.by_variety
            .entry("cmd".into())
            .or_default()
            .insert("nan".into(), 9);
        let text = serde_json::to_string_pretty(&sent).unwrap();
        assert!(text.contains("\"3\": 2"), "{text}");
        let back: Sent = serde_json::from_str(&text).unwrap();
        assert_eq!(back, sent);
    }
}
