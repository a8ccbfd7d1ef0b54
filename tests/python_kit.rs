//! The Python agent kit (`python/`, written from docs/wire.md) against the real thing: its
//! decoder gives the Rust decoder's verdict on the same golden and mutated bytes; its
//! Controller 1 example runs as one agent of a lockstep swarm of `enclose-agent`s with the
//! all-Rust trajectory to 1e-12; a law that returns NaN or raises sends nothing, which the
//! world counts as missed and the monitor reports, and the world never applies a NaN.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common::*;
use enclose_core::config::Config;
use enclose_core::wire::{self, Exclusion, Limits, Message, Observation, RunKey, State};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn rust_accepts(kind: &str, bytes: &[u8], key: &RunKey, on: &str, limits: &Limits) -> bool {
    fn ok<M: Message>(b: &[u8], k: &RunKey, on: &str, l: &Limits) -> bool {
        wire::decode::<M>(b, k, on, l).is_ok()
    }
    match kind {
        "observation" => ok::<Observation>(bytes, key, on, limits),
        "command" => ok::<wire::Command>(bytes, key, on, limits),
        "state" => ok::<State>(bytes, key, on, limits),
        "manifest" => wire::decode_manifest(bytes).is_ok(),
        other => panic!("{other}"),
    }
}

/// One mutation: bits, bytes, cut, extended, a huge varint; sealed again (so the body
/// decoder is reached) or not.
fn mutate(bytes: &[u8], rng: &mut ChaCha8Rng, reseal: Option<(&RunKey, &str)>) -> Vec<u8> {
    let mut b = match reseal {
        Some(_) => bytes[..bytes.len() - wire::TAG_BYTES].to_vec(),
        None => bytes.to_vec(),
    };
    let len = b.len();
    match rng.random_range(0..6) {
        0 => b[rng.random_range(0..len)] ^= 1 << rng.random_range(0..8),
        1 => b[rng.random_range(0..len)] = rng.random(),
        2 => b.truncate(rng.random_range(0..len)),
        3 => b.extend((0..rng.random_range(1..9)).map(|_| rng.random::<u8>())),
        4 => {
            let at = rng.random_range(0..len);
            b.splice(at..at, [0x80, 0x00]);
        }
        _ => {
            let at = rng.random_range(0..len);
            b[at] = [0x00, 0x01, 0x02, 0x7f, 0x80, 0xff][rng.random_range(0..6)];
        }
    }
    if let Some((key, on)) = reseal {
        let tag = key.tag(on, &b);
        b.extend_from_slice(&tag);
    }
    b
}

/// The captured command and state again, with failover exclusions in the command's report
/// and in every relayed entry (the captured run has none), so that the mutations reach them.
fn with_exclusions(
    golden: &[(String, String, Vec<u8>)],
    key: &RunKey,
    limits: &Limits,
) -> Vec<(String, String, Vec<u8>)> {
    let some = |tick: u64| {
        vec![
            Exclusion { agent: 0, tick },
            Exclusion {
                agent: 2,
                tick: tick.saturating_sub(1),
            },
        ]
    };
    let mut out = Vec::new();
    for (kind, on, bytes) in golden {
        let again = match kind.as_str() {
            "command" => {
                let mut c: wire::Command = wire::decode(bytes, key, on, limits).unwrap();
                let tick = c.header.tick;
                c.report.as_mut().unwrap().exclusions = some(tick);
                wire::encode(&c, key, on).unwrap()
            }
            "state" => {
                let mut st: State = wire::decode(bytes, key, on, limits).unwrap();
                for t in &mut st.telemetry {
                    t.exclusions = some(t.header.tick);
                }
                wire::encode(&st, key, on).unwrap()
            }
            _ => continue,
        };
        assert!(rust_accepts(kind, &again, key, on, limits));
        out.push((kind.clone(), on.clone(), again));
    }
    out
}

#[test]
fn the_kit_rejects_exactly_what_the_rust_decoder_rejects() {
    let py = python();
    let examples: Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("docs/wire-examples.json")).unwrap(),
    )
    .unwrap();
    let manifest_bytes = unhex(examples["manifest"].as_str().unwrap());
    let manifest = wire::decode_manifest(&manifest_bytes).unwrap();
    let key = manifest.run_key;
    let limits = Config::from_toml_str(&manifest.config_toml)
        .unwrap()
        .limits();
    let mut golden: Vec<(String, String, Vec<u8>)> = examples["messages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["type"].as_str().unwrap().to_string(),
                m["key_expr"].as_str().unwrap().to_string(),
                unhex(m["hex"].as_str().unwrap()),
            )
        })
        .collect();
    golden.extend(with_exclusions(&golden, &key, &limits));
    golden.push(("manifest".into(), String::new(), manifest_bytes));
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut cases = Vec::new();
    for round in 0..2500 {
        for (kind, on, bytes) in &golden {
            let b = match round {
                0 => bytes.clone(),
                _ if kind != "manifest" && rng.random_bool(0.5) => {
                    mutate(bytes, &mut rng, Some((&key, on)))
                }
                _ => mutate(bytes, &mut rng, None),
            };
            let accepted = rust_accepts(kind, &b, &key, on, &limits);
            cases.push((json!({"type": kind, "key_expr": on, "hex": hex(&b), "run_key": hex(&key.0), "n_agents": limits.n_agents, "steps": limits.steps}), accepted));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cases.jsonl");
    let mut f = std::fs::File::create(&path).unwrap();
    for (c, _) in &cases {
        writeln!(f, "{c}").unwrap();
    }
    drop(f);
    let out = Command::new(py)
        .args(["-m", "enclose_kit.selfcheck"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let verdicts: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(verdicts.len(), cases.len());
    let mut accepted = 0;
    for ((case, rust), kit) in cases.iter().zip(&verdicts) {
        assert_eq!(
            kit["accepted"].as_bool(),
            Some(*rust),
            "{case}: kit says {kit}"
        );
        accepted += usize::from(*rust);
    }
    // Both verdicts occur, often: the comparison can fail either way.
    assert!(
        accepted > 2500 && accepted < cases.len() - 2500,
        "{accepted} of {}",
        cases.len()
    );
}

/// fig2-example1, shortened: eight agents in random frames; a missing command is waited
/// for 1 s (no live agent of a loaded machine misses that).
fn eight_agents(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo().join("configs/fig2-example1.toml"))
        .unwrap()
        .replace("steps = 2000", "steps = 400\ncommand_timeout_ms = 1000");
    write_config(dir, "eight.toml", &text)
}

/// A run by hand with a Python agent as agent 2 and `enclose-agent` for the others.
fn with_python_agent(
    py: &std::path::Path,
    dir: &std::path::Path,
    config: &std::path::Path,
    script: &str,
    test: &str,
) -> (std::path::PathBuf, Option<i32>, String) {
    let run = ByHand::new(dir, test);
    let out = dir.join("out");
    let mut wor = run.world(config, &["--out", out.to_str().unwrap()]);
    let _agents = run.agents(&[0, 1, 3, 4, 5, 6, 7]);
    let mut py = Command::new(py)
        .arg(repo().join(script))
        .args(["--id", "2", "--swarm", &run.swarm, "--connect", &run.listen])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut mon = run.monitor(&["--out", out.to_str().unwrap()]);
    let verdict = mon.wait(Duration::from_secs(240)).code();
    assert_eq!(wor.wait(Duration::from_secs(60)).code(), Some(0), "world");
    let mut stderr = String::new();
    let done = wait_timeout::ChildExt::wait_timeout(&mut py, Duration::from_secs(30)).unwrap();
    if done.is_none() {
        let _ = py.kill();
    }
    let _ = std::io::Read::read_to_string(py.stderr.as_mut().unwrap(), &mut stderr);
    assert!(
        done.is_some_and(|s| s.success()),
        "the Python agent did not leave cleanly: {stderr}"
    );
    (out, verdict, stderr)
}

#[test]
fn the_python_controller_1_runs_as_one_agent_with_the_all_rust_trajectory() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let config = eight_agents(dir.path());
    let rust = dir.path().join("rust");
    run_passing(&config, &rust, "kit-rust");
    let (out, verdict, stderr) = with_python_agent(
        &py,
        dir.path(),
        &config,
        "python/examples/controller1.py",
        "kit",
    );
    assert_eq!(verdict, Some(0), "{stderr}");
    let (ha, a) = trajectory(&rust);
    let (hb, b) = trajectory(&out);
    assert_eq!(ha, hb);
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(&b)
        .flat_map(|(ra, rb)| ra.iter().zip(rb).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    eprintln!("largest difference from the all-Rust trajectory: {worst:.3e}");
    assert!(worst <= 1e-12, "{worst}");
}

/// `enclose run --agent 2=PROGRAM`: the launcher starts the Python example as agent 2 and
/// the run is the all-Rust run, byte for byte.
#[test]
fn the_launcher_runs_a_program_of_ours_as_one_agent() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let config = eight_agents(dir.path());
    let rust = dir.path().join("rust");
    run_passing(&config, &rust, "kit-launch-rust");
    let out = dir.path().join("python");
    let program = format!(
        "2={} {}",
        py.display(),
        repo().join("python/examples/controller1.py").display()
    );
    let mut cmd = enclose();
    cmd.arg("run").arg(&config).arg("--out").arg(&out).args([
        "--swarm",
        &swarm("kit-launch"),
        "--timeout",
        "240",
        "--agent",
        &program,
    ]);
    let o = run_with_timeout(cmd, Duration::from_secs(300));
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let log = std::fs::read_to_string(out.join("logs/agent-2.log")).unwrap_or_default();
    // The kit logs `agent 2 joined ...`; enclose-agent logs through tracing.
    assert!(
        log.contains("agent 2 joined") && !log.contains("INFO agent joined"),
        "agent 2 was not the Python program: {log}"
    );
    assert_eq!(
        std::fs::read(rust.join("trajectory.csv")).unwrap(),
        std::fs::read(out.join("trajectory.csv")).unwrap()
    );
}

#[test]
fn a_python_law_that_returns_nan_or_raises_sends_nothing_and_is_reported() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let config = eight_agents(dir.path());
    let (out, verdict, stderr) = with_python_agent(
        &py,
        dir.path(),
        &config,
        "tests/python/bad_agent.py",
        "kit-bad",
    );
    assert_eq!(verdict, Some(1), "the monitor must fail the run: {stderr}");
    assert!(stderr.contains("the law broke at tick 100"), "{stderr}");
    assert!(stderr.contains("is not finite"), "{stderr}");
    let world: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("world.json")).unwrap()).unwrap();
    assert_eq!(world_summary(&out).missed[2], 10, "{world}");
    assert_eq!(world["non_finite"], 0);
    assert_eq!(world["rejected"], 0, "nothing non-finite was even sent");
    let r = report(&out);
    assert_eq!(r["transport"]["missed_per_agent"][2], 10);
    assert_eq!(invariant(&r, "commands")["status"], "violated");
    assert_eq!(
        r["transport"]["agents"][2]["degenerate"], 10,
        "{}",
        r["transport"]["agents"][2]
    );
    let (_, rows) = trajectory(&out);
    assert!(rows.iter().flatten().all(|v| v.is_finite()));
}

/// Run the kit's Controller 1 example as agent 2 of `config`'s world: it must exit 1 before
/// joining, its error saying each of `says`.
fn kit_refuses(config: &str, test: &str, says: &[&str]) {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let run = ByHand::new(dir.path(), test);
    let _world = run.world(&repo().join(config), &[]);
    let mut py = Command::new(py);
    py.arg(repo().join("python/examples/controller1.py")).args([
        "--id",
        "2",
        "--swarm",
        &run.swarm,
        "--connect",
        &run.listen,
    ]);
    let o = run_with_timeout(py, Duration::from_secs(90));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(says.iter().all(|s| stderr.contains(s)), "{stderr}");
    assert!(!stderr.contains("joined"), "{stderr}");
}

/// The kit commands single integrators: in a unicycle run, whose commands are a robot's
/// inputs `[v, omega]`, it refuses to serve, names the model, and sends nothing.
#[test]
fn the_kit_refuses_a_unicycle_run_rather_than_send_a_velocity_as_inputs() {
    kit_refuses(
        "configs/unicycle.toml",
        "kit-unicycle",
        &["swarm.model is 'unicycle'", "enclose-agent"],
    );
}

/// The kit does not run failover: in a run with `[swarm.failover]` it refuses to serve, names
/// the key, and sends nothing (its agent would go on counting on robots that stopped).
#[test]
fn the_kit_refuses_a_failover_run() {
    kit_refuses(
        "configs/failover-kill.toml",
        "kit-failover",
        &["[swarm.failover]", "enclose-agent"],
    );
}
