//! The secure deployment (`enclose secure-config`): clients only, user/password
//! authentication, a default-deny ACL on the router. A real client we did not write (Python
//! `eclipse-zenoh`) attacks it; each test asserts what reached the world.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common::secure::{secure_config, start_router, start_swarm, SecureSwarm};
use crate::common::*;

const CONFIG: &str = r#"name = "secure"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[target]
motion = "static"
start = [0.5, 0.3]
[clock]
mode = "realtime"
steps = 350
"#;

/// The secure files for `swarm` on a free port, a router started from them, and the
/// endpoint.
fn deploy(dir: &Path, swarm: &str) -> (Proc, String) {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    secure_config(dir, swarm, &endpoint, 3, &[]);
    (start_router(dir), endpoint)
}

fn credentials(dir: &Path, user: &str) -> String {
    std::fs::read_to_string(dir.join("users.txt"))
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix(&format!("{user}:")).map(str::to_string))
        .unwrap()
}

#[test]
fn a_client_without_credentials_cannot_connect() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let (mut router, endpoint) = deploy(dir.path(), "sec-none");
    let o = Command::new(&py)
        .arg(repo().join("tests/python/rogue_client.py"))
        .args([&endpoint, "sec-none", "no-credentials"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let v: serde_json::Value =
        serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["connected"], false, "{v}");
    // And with credentials the same client does connect: the refusal is the authentication.
    let o = Command::new(&py)
        .arg("-c")
        .arg(format!(
            "import json,zenoh\nc=zenoh.Config()\nc.insert_json5('mode','\"client\"')\nc.insert_json5('connect/endpoints',json.dumps(['{endpoint}']))\nc.insert_json5('connect/exit_on_failure','true')\nc.insert_json5('connect/timeout_ms','3000')\nc.insert_json5('transport/auth/usrpwd/user','\"monitor\"')\nc.insert_json5('transport/auth/usrpwd/password',json.dumps('{}'))\ns=zenoh.open(c)\nprint('ok')\ns.close()",
            credentials(dir.path(), "monitor")
        ))
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        "ok",
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    router.kill();
}

/// With agent 2's credentials a client cannot get a command onto agent 1's key: a probe
/// with the monitor's rights hears none of them, the world applies none (agent 1 never
/// jumps) and the run passes; its replays on its own key, once the run is under way (of
/// agent 2's first genuine command, and of a tick-0 command it sealed), reach the world
/// and are rejected as stale.
#[test]
fn agent_credentials_cannot_spoof_another_agent_and_replays_are_rejected() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let swarm = "sec-spoof";
    let (mut router, _endpoint) = deploy(dir.path(), swarm);
    let config = write_config(dir.path(), "run.toml", CONFIG);
    let out = dir.path().join("out");
    let cfg = |name: &str| {
        dir.path()
            .join(format!("{name}.json5"))
            .to_str()
            .unwrap()
            .to_string()
    };
    let mut world = Proc::start(
        "world",
        {
            let mut c = world();
            c.arg(&config)
                .args(["--swarm", swarm, "--zenoh-config", &cfg("world"), "--out"])
                .arg(&out);
            c
        },
        &dir.path().join("world.log"),
    );
    let mut agents: Vec<Proc> = (0..3)
        .map(|k| {
            let mut c = agent();
            c.args([
                "--id",
                &k.to_string(),
                "--swarm",
                swarm,
                "--zenoh-config",
                &cfg(&format!("agent-{k}")),
            ]);
            Proc::start(
                &format!("agent-{k}"),
                c,
                &dir.path().join(format!("agent-{k}.log")),
            )
        })
        .collect();
    let mut monitor = Proc::start(
        "monitor",
        {
            let mut c = monitor();
            c.args(["--swarm", swarm, "--zenoh-config", &cfg("monitor"), "--out"])
                .arg(&out);
            c
        },
        &dir.path().join("monitor.log"),
    );
    let endpoint = {
        let text = std::fs::read_to_string(dir.path().join("agent-2.json5")).unwrap();
        let start = text.find("tcp/").unwrap();
        text[start..start + text[start..].find('"').unwrap()].to_string()
    };
    let rogue = Command::new(&py)
        .arg(repo().join("tests/python/rogue_client.py"))
        .args([
            &endpoint,
            swarm,
            "spoof",
            "agent-2",
            &credentials(dir.path(), "agent-2"),
            "monitor",
            &credentials(dir.path(), "monitor"),
        ])
        .stderr(Stdio::inherit())
        .output()
        .unwrap();
    let out_text = String::from_utf8_lossy(&rogue.stdout);
    let v: serde_json::Value =
        serde_json::from_str(out_text.trim()).unwrap_or_else(|e| panic!("{e}: {out_text}"));
    assert_eq!(v["sent_forged"], 200, "{v}");
    assert_eq!(
        v["probe_forged"], 0,
        "forged commands reached a subscriber: {v}"
    );
    let verdict = monitor.wait(Duration::from_secs(120)).code();
    world.wait(Duration::from_secs(60));
    for a in agents.iter_mut() {
        a.wait(Duration::from_secs(60));
    }
    assert_eq!(
        verdict,
        Some(0),
        "the run failed: {}\nmonitor log:\n{}\nworld log:\n{}",
        failing_checks(&out),
        tail(&dir.path().join("monitor.log")),
        tail(&dir.path().join("world.log")),
    );
    let w: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("world.json")).unwrap()).unwrap();
    // Nothing forged arrived (it would have been applied: future ticks), nothing was
    // rejected; the replays on agent 2's own key did arrive and were stale.
    assert_eq!(w["rejected"], 0, "{w}");
    assert!(
        w["stale"].as_u64().unwrap() >= v["sent_replays"].as_u64().unwrap(),
        "{w}"
    );
    let (header, rows) = trajectory(&out);
    let x = column(&header, "agent1_x");
    let biggest = rows
        .windows(2)
        .map(|w| (w[1][x] - w[0][x]).abs())
        .fold(0.0, f64::max);
    assert!(
        biggest < 0.1,
        "agent 1 jumped by {biggest}: a forged command was applied"
    );
    router.kill();
}

/// One attempt of the Python client at `endpoint`: whether it got a session.
fn tls_attempt(
    py: &Path,
    endpoint: &str,
    ca: &Path,
    identity: Option<(&Path, &str)>,
) -> serde_json::Value {
    let (cert, key, user, password) = match identity {
        Some((dir, user)) => (
            dir.join(format!("tls/{user}.pem")).display().to_string(),
            dir.join(format!("tls/{user}-key.pem"))
                .display()
                .to_string(),
            user.to_string(),
            credentials(dir, user),
        ),
        None => ("-".into(), "-".into(), "-".into(), "-".into()),
    };
    let o = Command::new(py)
        .arg(repo().join("tests/python/tls_client.py"))
        .arg(endpoint)
        .arg(ca)
        .args([&cert, &key, &user, &password])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// Mutual TLS (`secure-config --tls`) on `transport` (`tls` or `quic`): the router refuses a
/// client with no certificate, one whose certificate another CA signed, and a plaintext TCP
/// client, all of them with valid credentials; the same client with its own certificate gets
/// in. Returns the router's log.
fn mutual_tls_refuses(py: &Path, transport: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let other = tempfile::tempdir().unwrap();
    let port = free_port();
    let endpoint = format!("{transport}/127.0.0.1:{port}");
    let swarm = format!("sec-{transport}");
    secure_config(dir.path(), &swarm, &endpoint, 3, &["--tls"]);
    // Another deployment of the same swarm and endpoint: another CA.
    secure_config(other.path(), &swarm, &endpoint, 3, &["--tls"]);
    let mut router = start_router(dir.path());
    let ca = dir.path().join("tls/ca.pem");
    let ok = tls_attempt(py, &endpoint, &ca, Some((dir.path(), "agent-0")));
    assert_eq!(ok["connected"], true, "{ok}");
    let password = credentials(dir.path(), "agent-0");
    let anonymous = |endpoint: &str| {
        let o = Command::new(py)
            .arg(repo().join("tests/python/tls_client.py"))
            .arg(endpoint)
            .arg(&ca)
            .args(["-", "-", "agent-0", &password])
            .output()
            .unwrap();
        serde_json::from_str::<serde_json::Value>(String::from_utf8_lossy(&o.stdout).trim())
            .unwrap()
    };
    // No certificate, but the right password.
    let none = anonymous(&endpoint);
    assert_eq!(none["connected"], false, "{none}");
    // Signed by another CA (and that deployment's password for agent-0).
    let foreign = tls_attempt(py, &endpoint, &ca, Some((other.path(), "agent-0")));
    assert_eq!(foreign["connected"], false, "{foreign}");
    // Plaintext TCP to the router's port, with the right password.
    let plain = anonymous(&format!("tcp/127.0.0.1:{port}"));
    assert_eq!(plain["connected"], false, "{plain}");
    router.kill();
    std::fs::read_to_string(dir.path().join("router.log")).unwrap()
}

#[test]
fn mutual_tls_over_tcp_refuses_a_client_without_the_swarms_certificate_and_plaintext() {
    let log = mutual_tls_refuses(&python(), "tls");
    // Refused by TLS, for the reason each deserved (the router's log says why).
    for why in [
        "peer sent no certificates",
        "invalid peer certificate: BadSignature",
        "received corrupt message of type InvalidContentType",
    ] {
        assert!(log.contains(why), "no `{why}` in the router's log:\n{log}");
    }
}

#[test]
fn mutual_tls_over_quic_refuses_a_client_without_the_swarms_certificate_and_plaintext() {
    mutual_tls_refuses(&python(), "quic");
}

/// A whole swarm through the mutual-TLS router over QUIC (the default of `--tls`): each
/// process with its own generated client config (certificate, key, credentials inside), and
/// the run passes with no command missed and no link lost. (TLS over TCP is not run: zenoh
/// 1.10's TLS link breaks under this two-way load, zenoh issue 2557.)
#[test]
fn a_swarm_runs_through_mutual_tls() {
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("quic/127.0.0.1:{}", free_port());
    secure_config(dir.path(), "sec-tls-run", &endpoint, 3, &["--tls"]);
    let router = start_router(dir.path());
    secure_run(dir.path(), "sec-tls-run", router, &[]);
}

/// The secure profile (user/password, the ACL) on Zenoh's low-latency transport: the
/// router and every process given `--lowlatency`, and every link the router opens is one.
#[test]
fn a_secure_swarm_runs_on_the_lowlatency_transport() {
    let dir = tempfile::tempdir().unwrap();
    let swarm = "sec-ll-run";
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    secure_config(dir.path(), swarm, &endpoint, 3, &[]);
    let mut c = enclose();
    c.args(["router", "--zenoh-config", "router.json5", "--lowlatency"])
        .env("RUST_LOG", "info,zenoh_transport::unicast::manager=debug")
        .current_dir(dir.path());
    let mut router = Proc::start("router", c, &dir.path().join("router.log"));
    let line = router.lines().next().unwrap().unwrap();
    assert!(line.contains("listening"), "{line}");
    secure_run(dir.path(), swarm, router, &["--lowlatency"]);
    let log = std::fs::read_to_string(dir.path().join("router.log")).unwrap();
    let opened: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("New transport opened"))
        .collect();
    assert!(opened.len() >= 5, "world, 3 agents, monitor: {opened:?}");
    assert!(
        opened.iter().all(|l| l.contains("lowlatency: true")),
        "{opened:?}"
    );
}

/// A lockstep run of 3 agents through `router`, every process with its client config of
/// `dir` and `flags`; it must pass with no command missed and no link lost.
fn secure_run(dir: &Path, swarm: &str, mut router: Proc, flags: &[&str]) {
    let text = CONFIG.replace("realtime", "lockstep");
    let text = if flags.contains(&"--lowlatency") {
        format!("{text}[transport]\nlowlatency = true\n")
    } else {
        text
    };
    let config = write_config(dir, "run.toml", &text);
    let out = dir.join("out");
    let SecureSwarm {
        mut world,
        agents: _agents,
        mut monitor,
    } = start_swarm(dir, swarm, &config, 3, &out, flags);
    assert_eq!(
        monitor.wait(Duration::from_secs(120)).code(),
        Some(0),
        "the run failed"
    );
    assert_eq!(world.wait(Duration::from_secs(60)).code(), Some(0));
    let r = report(&out);
    assert_eq!(r["ticks"], 351);
    assert_eq!(
        r["transport"]["missed_per_agent"],
        serde_json::json!([0, 0, 0])
    );
    let world: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("world.json")).unwrap()).unwrap();
    let lost = world["liveliness"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["present"] == false)
        .count();
    assert_eq!(lost, 0, "a link was lost: {}", world["liveliness"]);
    router.kill();
}

/// Presence cannot be forged: with agent 2's credentials a client may declare its own
/// liveliness token, and the router refuses the tokens of agent 1, the world and the monitor
/// (a forged agent token would keep a dead agent "present", forged world or monitor tokens
/// would fake them). The monitor's credentials, which hear every token, hear only agent 2's,
/// and the world's, which ask the router who is there, are told only of agent 2.
#[test]
fn presence_cannot_be_forged_with_another_subjects_credentials() {
    let py = python();
    let dir = tempfile::tempdir().unwrap();
    let swarm = "sec-presence";
    let (mut router, endpoint) = deploy(dir.path(), swarm);
    let o = run_with_timeout(
        {
            let mut c = Command::new(&py);
            c.arg(repo().join("tests/python/forge_presence.py")).args([
                endpoint.as_str(),
                swarm,
                "agent-2",
                &credentials(dir.path(), "agent-2"),
                "2",
                "monitor",
                &credentials(dir.path(), "monitor"),
                "world",
                &credentials(dir.path(), "world"),
            ]);
            c
        },
        Duration::from_secs(90),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}\nrouter log:\n{}",
        String::from_utf8_lossy(&o.stderr),
        tail(&dir.path().join("router.log"))
    );
    let v: serde_json::Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    let keys = |field: &str| -> Vec<String> {
        v[field]
            .as_array()
            .unwrap_or_else(|| panic!("no {field}: {v}"))
            .iter()
            .map(|k| k.as_str().unwrap().to_string())
            .collect()
    };
    let own = v["own"].as_str().unwrap();
    let (heard, queried, forged) = (keys("heard"), keys("queried"), keys("forged"));
    assert_eq!(forged.len(), 3, "{v}");
    // The rogue's own token went through both ways: the probe could have heard the others.
    assert!(heard.iter().any(|k| k == own), "{v}");
    assert!(queried.iter().any(|k| k == own), "{v}");
    for key in &forged {
        assert!(
            !heard.contains(key) && !queried.contains(key),
            "a forged token reached the monitor's credentials: {key}: {v}"
        );
    }
    router.kill();
}
