//! Foxglove's view of a recording, checked with validators we did not write: a real
//! `enclose run` over Zenoh on loopback, its `recording.mcap` read with the `mcap` crate, and
//! every message on a `jsonschema` channel validated by `tests/foxglove/validate.js` (Node,
//! ajv) against the official JSON Schemas of the npm package `@foxglove/schemas`.
//!
//! Live, a run served with `--foxglove` is read by `tests/foxglove/live.js`, a client on the
//! npm package `@foxglove/ws-protocol`, and what it received goes through the same validator.
//!
//! Needs Node and npm: the packages of `tests/foxglove/package.json` are installed into
//! `target/npm` on first use (`tests/common/bootstrap.rs`); without Node or npm the tests fail
//! with the command to run.

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use crate::common::*;

/// One recorded message of a `jsonschema` channel.
struct Recorded {
    schema: String,
    topic: String,
    recorded_schema: serde_json::Value,
    data: serde_json::Value,
}

/// Every message of `recording`'s `jsonschema` channels, in order.
fn jsonschema_messages(recording: &Path) -> Vec<Recorded> {
    let bytes = std::fs::read(recording).unwrap();
    let mut schemas: HashMap<String, serde_json::Value> = HashMap::new();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let Some(schema) = m.channel.schema.as_ref() else {
            continue;
        };
        if schema.encoding != "jsonschema" {
            continue;
        }
        assert_eq!(m.channel.message_encoding, "json", "{}", m.channel.topic);
        let recorded_schema = schemas
            .entry(schema.name.clone())
            .or_insert_with(|| serde_json::from_slice(&schema.data).unwrap())
            .clone();
        out.push(Recorded {
            schema: schema.name.clone(),
            topic: m.channel.topic.clone(),
            recorded_schema,
            data: serde_json::from_slice(&m.data).unwrap(),
        });
    }
    out
}

/// Run the Node validator over `messages`; its summary and whether it passed.
fn validate(modules: &Path, dir: &Path, messages: &[Recorded]) -> (serde_json::Value, bool) {
    let input = dir.join("messages.ndjson");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&input).unwrap());
    for m in messages {
        let line = serde_json::json!({
            "schema": m.schema, "topic": m.topic,
            "recorded_schema": m.recorded_schema, "data": m.data,
        });
        writeln!(f, "{line}").unwrap();
    }
    f.flush().unwrap();
    drop(f);
    let mut cmd = Command::new("node");
    cmd.arg(repo().join("tests/foxglove/validate.js"))
        .arg(&input)
        .env("NODE_PATH", modules);
    let o = run_with_timeout(cmd, Duration::from_secs(120));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let summary = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "validator output is not JSON ({e}): {stdout}\n{}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
    (summary, o.status.success())
}

fn point(v: &serde_json::Value) -> (f64, f64) {
    (v["x"].as_f64().unwrap(), v["y"].as_f64().unwrap())
}

/// The largest distance between an agent and its place in the pattern placed at the fit,
/// in one recorded `SceneUpdate`.
fn off_pattern(scene: &serde_json::Value) -> f64 {
    let entity = |id: &str| {
        scene["entities"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["id"] == id)
            .unwrap_or_else(|| panic!("no entity {id}"))["spheres"]
            .as_array()
            .unwrap()
            .clone()
    };
    let (agents, pattern) = (entity("agents"), entity("pattern"));
    assert_eq!(agents.len(), 3);
    assert_eq!(pattern.len(), 4, "3 pattern places and the centroid");
    agents
        .iter()
        .zip(&pattern)
        .map(|(a, p)| {
            let (a, p) = (point(&a["pose"]["position"]), point(&p["pose"]["position"]));
            (a.0 - p.0).hypot(a.1 - p.1)
        })
        .fold(0.0, f64::max)
}

#[test]
fn every_recorded_foxglove_message_meets_the_official_schema() {
    let modules = node_modules();
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(
        dir.path(),
        "fox.toml",
        &three_agents("fox", "fixed", 0.0, 400, "", ""),
    );
    let out = dir.path().join("out");
    let report = run_passing(&config, &out, "foxglove");
    let ticks = report["ticks"].as_u64().unwrap();
    assert_eq!(ticks, 401);
    let messages = jsonschema_messages(&out.join("recording.mcap"));
    let on = |topic: &'static str| messages.iter().filter(move |m| m.topic == topic);
    let scenes: Vec<_> = on("/enclose/scene").collect();
    assert_eq!(scenes.len() as u64, ticks, "one scene per tick");
    assert!(scenes.iter().all(|m| m.schema == "foxglove.SceneUpdate"));
    let paths = on("/enclose/paths").count();
    assert!((2..=130).contains(&paths), "{paths} path updates");
    assert_eq!(on("/enclose/invariants").count() as u64, ticks);

    let (summary, ok) = validate(&modules, dir.path(), &messages);
    assert!(ok, "validation failed: {summary:#}");
    assert_eq!(summary["valid"].as_u64(), Some(messages.len() as u64));
    assert_eq!(
        summary["by_schema"]["foxglove.SceneUpdate"].as_u64(),
        Some(ticks + paths as u64)
    );

    // The validator is not vacuous: one scene without its frame fails.
    let mut broken = Recorded {
        schema: scenes[0].schema.clone(),
        topic: scenes[0].topic.clone(),
        recorded_schema: scenes[0].recorded_schema.clone(),
        data: scenes[0].data.clone(),
    };
    broken.data["entities"][0]
        .as_object_mut()
        .unwrap()
        .remove("frame_id");
    let (summary, ok) = validate(&modules, dir.path(), &[broken]);
    assert!(!ok && summary["invalid"] == 1, "{summary:#}");

    // As the formation converges the agents come onto the pattern placed at the fit.
    let (first, last) = (
        off_pattern(&scenes[0].data),
        off_pattern(&scenes.last().unwrap().data),
    );
    eprintln!("agents off their placed pattern: {first} at tick 0, {last} at the end");
    assert!(last < 0.05 * first && last < 0.01, "{first} -> {last}");
    // The invariants as the report has them at the end.
    let frame = &on("/enclose/invariants").next_back().unwrap().data;
    assert_eq!(frame["tick"].as_u64(), Some(ticks - 1));
    for inv in report["invariants"].as_array().unwrap() {
        let key = inv["name"].as_str().unwrap().replace('-', "_");
        let status = frame["checks"][&key]["status"].as_i64();
        let want = match inv["status"].as_str().unwrap() {
            "holds" => 1,
            "violated" => -1,
            _ => 0,
        };
        assert_eq!(status, Some(want), "{key}: {frame:#}");
    }
}

/// A unicycle run's scene draws each robot's body, axle centre to controlled point, along
/// its heading (a line list of 2 points per robot, each segment `unicycle.offset` long),
/// and every message still meets the official schema.
#[test]
fn a_unicycle_runs_scene_draws_each_robot_along_its_heading() {
    let modules = node_modules();
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/unicycle.toml"))
        .unwrap()
        .replace("steps = 2000", "steps = 200");
    let config = write_config(dir.path(), "unicycle.toml", &text);
    let out = dir.path().join("out");
    run_passing(&config, &out, "foxglove-unicycle");
    let messages = jsonschema_messages(&out.join("recording.mcap"));
    let (summary, ok) = validate(&modules, dir.path(), &messages);
    assert!(ok, "validation failed: {summary:#}");
    let scenes: Vec<_> = messages
        .iter()
        .filter(|m| m.topic == "/enclose/scene")
        .collect();
    assert_eq!(scenes.len(), 201);
    for scene in [scenes[0], scenes[200]] {
        let agents = &scene.data["entities"][0];
        let body = &agents["lines"][0];
        assert_eq!(body["type"], 2, "a line list: {body:#}");
        let points = body["points"].as_array().unwrap();
        assert_eq!(points.len(), 16, "{body:#}");
        for (k, pair) in points.chunks(2).enumerate() {
            let (axle, tip) = (point(&pair[0]), point(&pair[1]));
            let sphere = point(&agents["spheres"][k]["pose"]["position"]);
            assert!((tip.0 - sphere.0).abs() < 1e-12 && (tip.1 - sphere.1).abs() < 1e-12);
            let length = (tip.0 - axle.0).hypot(tip.1 - axle.1);
            assert!((length - 0.2).abs() < 1e-9, "robot {k}: {length}");
        }
    }
}

/// What `live.js` received, as validator input.
fn received(path: &Path) -> Vec<Recorded> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            Recorded {
                schema: v["schema"].as_str().unwrap().to_string(),
                topic: v["topic"].as_str().unwrap().to_string(),
                recorded_schema: v["recorded_schema"].clone(),
                data: v["data"].clone(),
            }
        })
        .collect()
}

#[test]
fn a_foxglove_client_subscribes_to_a_live_run_and_what_it_gets_meets_the_official_schema() {
    let modules = node_modules();
    let dir = tempfile::tempdir().unwrap();
    // 8 s at 100 Hz: the client needs 1 s of it.
    let config = write_config(
        dir.path(),
        "live.toml",
        &three_agents("foxlive", "fixed", 0.0, 800, "mode = \"realtime\"", ""),
    );
    let out = dir.path().join("out");
    let mut cmd = enclose();
    cmd.arg("run").arg(&config).arg("--out").arg(&out).args([
        "--swarm",
        &swarm("foxglove-live"),
        "--timeout",
        "120",
        "--foxglove",
        "127.0.0.1:0",
        // Quiet drops the progress lines, not the one that says where Foxglove connects.
        "--quiet",
    ]);
    let mut run = Proc::start("enclose run", cmd, &dir.path().join("run.log"));
    let mut lines = run.lines();
    // The monitor says where it serves (port 0: the one it got) before the first tick.
    let url = lines
        .by_ref()
        .map_while(Result::ok)
        .find_map(|l| {
            l.split_whitespace()
                .find(|w| w.starts_with("ws://"))
                .map(str::to_string)
        })
        .expect("the run ended without saying where Foxglove is served");
    let got = dir.path().join("live.ndjson");
    let mut node = Command::new("node");
    node.arg(repo().join("tests/foxglove/live.js"))
        .arg(&url)
        .arg(&got)
        .arg("100")
        .env("NODE_PATH", &modules);
    let o = run_with_timeout(node, Duration::from_secs(150));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "the client did not get its messages from {url}: {stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let summary: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    eprintln!("live client: {summary}");
    assert_eq!(summary["undecodable"], 0);
    for (topic, schema, schema_encoding) in [
        ("/enclose/scene", "foxglove.SceneUpdate", "jsonschema"),
        ("/enclose/paths", "foxglove.SceneUpdate", "jsonschema"),
        (
            "/enclose/invariants",
            "enclose.InvariantsFrame",
            "jsonschema",
        ),
    ] {
        let ch = summary["advertised"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["topic"] == topic)
            .unwrap_or_else(|| panic!("{topic} not advertised: {summary}"));
        assert_eq!(ch["encoding"], "json", "{ch}");
        assert_eq!(ch["schemaName"], schema, "{ch}");
        assert_eq!(ch["schemaEncoding"], schema_encoding, "{ch}");
    }

    // Every message the client got meets the official schema, and the scene is this run's.
    let messages = received(&got);
    // The file holds every message the client counted (its last ones were once lost).
    for (topic, n) in summary["received"].as_object().unwrap() {
        let written = messages.iter().filter(|m| &m.topic == topic).count();
        assert_eq!(Some(written as u64), n.as_u64(), "{topic}: {summary}");
    }
    let (checked, ok) = validate(&modules, dir.path(), &messages);
    assert!(ok, "validation failed: {checked:#}");
    assert_eq!(checked["valid"].as_u64(), Some(messages.len() as u64));
    let ticks: Vec<u64> = messages
        .iter()
        .filter(|m| m.topic == "/enclose/invariants")
        .map(|m| m.data["tick"].as_u64().unwrap())
        .collect();
    assert!(ticks.len() >= 100, "{} invariant frames", ticks.len());
    assert!(
        ticks.windows(2).all(|w| w[0] < w[1]),
        "ticks not increasing"
    );
    let scene = &messages
        .iter()
        .rfind(|m| m.topic == "/enclose/scene")
        .unwrap()
        .data;
    let off = off_pattern(scene);
    assert!(off.is_finite(), "{scene:#}");

    // The run goes on to pass with the client gone.
    for _ in lines.by_ref() {}
    let status = run.wait(Duration::from_secs(150));
    assert_eq!(status.code(), Some(0), "{}", out.display());
    assert_eq!(report(&out)["verdict"], "pass");
}
