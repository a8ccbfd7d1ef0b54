//! The examples of docs/wire.md, captured off the wire of a real run, against our codec: every
//! one decodes (with the run key of the captured manifest, on its key expression), encodes
//! back to exactly the same bytes, and is printed in docs/wire.md, so the spec, the captured
//! bytes and the Rust encoder cannot drift apart.

use std::path::PathBuf;

use enclose_core::config::Config;
use enclose_core::wire::{self, Command, Limits, Message, NodeId, Observation, State};
use serde_json::Value;

fn docs() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../docs")
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn round_trip<M: Message + std::fmt::Debug>(
    bytes: &[u8],
    key: &wire::RunKey,
    on: &str,
    limits: &Limits,
) -> M {
    let m: M = wire::decode(bytes, key, on, limits).unwrap_or_else(|e| panic!("{on}: {e}"));
    assert_eq!(wire::encode(&m, key, on).unwrap(), bytes, "{on}: {m:?}");
    m
}

#[test]
fn the_captured_examples_are_what_our_encoder_writes_and_what_the_spec_shows() {
    let examples: Value =
        serde_json::from_str(&std::fs::read_to_string(docs().join("wire-examples.json")).unwrap())
            .unwrap();
    let spec = std::fs::read_to_string(docs().join("wire.md")).unwrap();
    let manifest_hex = examples["manifest"].as_str().unwrap();
    let manifest = wire::decode_manifest(&hex(manifest_hex)).unwrap();
    assert_eq!(wire::encode_manifest(&manifest).unwrap(), hex(manifest_hex));
    assert!(
        spec.contains(manifest_hex),
        "docs/wire.md lacks the manifest's bytes"
    );
    let key_hex: String = manifest
        .run_key
        .0
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert!(spec.contains(&key_hex), "docs/wire.md lacks the run key");
    assert_eq!(
        manifest.config_toml,
        std::fs::read_to_string(docs().join("wire-example.toml")).unwrap()
    );
    let config = Config::from_toml_str(&manifest.config_toml).unwrap();
    let limits = config.limits();
    let key = manifest.run_key;
    let mut seen = Vec::new();
    for m in examples["messages"].as_array().unwrap() {
        let (kind, on, h) = (
            m["type"].as_str().unwrap(),
            m["key_expr"].as_str().unwrap(),
            m["hex"].as_str().unwrap(),
        );
        assert!(spec.contains(h), "docs/wire.md lacks the {kind}'s bytes");
        let bytes = hex(h);
        match kind {
            "observation" => {
                let o: Observation = round_trip(&bytes, &key, on, &limits);
                assert_eq!(o.agents[0], [0.0, 0.0], "the agent's own entry is zero");
            }
            "command" => {
                let c: Command = round_trip(&bytes, &key, on, &limits);
                assert!(c.report.is_some(), "the command carries its report");
            }
            "state" => {
                // Lockstep: the state of tick 1 relays every agent's telemetry of tick 1.
                let s: State = round_trip(&bytes, &key, on, &limits);
                let mut from: Vec<_> = s.telemetry.iter().map(|t| t.header.sender).collect();
                from.sort_by_key(|n| format!("{n}"));
                assert_eq!(from, (0..3).map(NodeId::Agent).collect::<Vec<_>>());
                assert!(s.telemetry.iter().all(|t| t.header.tick == 1));
            }
            other => panic!("unknown example type {other}"),
        }
        // Sealed for its own key only.
        let elsewhere = on.replace("/0", "/1");
        if elsewhere != on {
            assert!(wire::decode::<Command>(&bytes, &key, &elsewhere, &limits).is_err());
        }
        seen.push(kind.to_string());
    }
    seen.sort();
    assert_eq!(seen, ["command", "observation", "state"]);
}
