//! Failover end to end (issue 25): the shipped failover configs run through `enclose run` as
//! real processes over Zenoh; what the agents decided is read from their own logs, what the
//! robots did from trajectory.csv; the monitor's account (report.json's `failover`) must agree
//! with both, and its verdict must be a pass.

use std::collections::BTreeMap;
use std::path::Path;

use crate::common::*;
use enclose_core::config::Config;
use enclose_core::contracts::failover::FailoverReport;
use enclose_core::contracts::report::{Report, Verdict};
use enclose_core::cost::costs;
use enclose_core::failover::team::reduced_pattern;
use enclose_core::Vec2;

/// Every "excluded" line of every agent's log: excluded agent -> [(observer, tick)].
fn exclusions(out: &Path) -> BTreeMap<usize, Vec<(usize, u64)>> {
    let mut all: BTreeMap<usize, Vec<(usize, u64)>> = BTreeMap::new();
    for entry in std::fs::read_dir(out.join("logs")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        for line in text
            .lines()
            .filter(|l| l.contains("failover: excluded agent"))
        {
            let field = |name: &str| -> u64 {
                let at = line
                    .find(&format!(" {name}="))
                    .unwrap_or_else(|| panic!("{name}: {line}"));
                line[at + name.len() + 2..]
                    .split(|c: char| !c.is_ascii_digit())
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap()
            };
            let excluded = field("excluded") as usize;
            all.entry(excluded)
                .or_default()
                .push((field("agent_id") as usize, field("tick")));
        }
    }
    all.values_mut().for_each(|v| v.sort_unstable());
    all
}

/// The run's positions, tick by tick: `(ticks, agents per tick, target per tick)`.
fn positions(out: &Path, n: usize) -> (Vec<u64>, Vec<Vec<Vec2>>, Vec<Vec2>) {
    let (header, rows) = trajectory(out);
    let at = |name: &str| column(&header, name);
    let ticks = rows.iter().map(|r| r[at("step")] as u64).collect();
    let agents = rows
        .iter()
        .map(|r| {
            (0..n)
                .map(|k| Vec2::new(r[at(&format!("agent{k}_x"))], r[at(&format!("agent{k}_y"))]))
                .collect()
        })
        .collect();
    let target = rows
        .iter()
        .map(|r| Vec2::new(r[at("target_x")], r[at("target_y")]))
        .collect();
    (ticks, agents, target)
}

/// `enclose run configs/NAME.toml` into a fresh folder: the config and the run's folder (in
/// the returned temporary directory). The run must pass.
fn run_shipped(name: &str) -> (Config, std::path::PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(name);
    let path = repo().join(format!("configs/{name}.toml"));
    let config = Config::from_toml_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    run_passing(&path, &out, name);
    (config, out, dir)
}

/// report.json's `failover`, with every check holding and every segment passing, and its
/// exclusions as the agents' logs have them (`found`: excluded -> [(observer, tick)]).
fn monitor_agrees(out: &Path, found: &BTreeMap<usize, Vec<(usize, u64)>>) -> FailoverReport {
    let text = std::fs::read_to_string(out.join("report.json")).unwrap();
    let report: Report = serde_json::from_str(&text).unwrap();
    assert_eq!(report.verdict, Verdict::Pass);
    let f = report
        .failover
        .expect("a failover run reports its failover");
    for c in &f.checks {
        assert!(c.holds, "{} measured {}", c.name, c.measured);
    }
    assert!(f.passes());
    let seen: BTreeMap<usize, Vec<usize>> = f
        .exclusions
        .iter()
        .map(|e| (e.agent, e.by.clone()))
        .collect();
    let logged: BTreeMap<usize, Vec<usize>> = found
        .iter()
        .map(|(k, v)| (*k, v.iter().map(|o| o.0).collect()))
        .collect();
    assert_eq!(seen, logged);
    for e in &f.exclusions {
        assert_eq!(e.spread_ticks, 0, "{e:?}");
        assert_eq!(e.agreed_tick, Some(found[&e.agent][0].1), "{e:?}");
        assert!(e.fault.is_some(), "{e:?}");
    }
    assert_eq!(f.segments.len(), found.len());
    f
}

/// The first tick from which agent `k` never moves again.
fn stopped_from(ticks: &[u64], agents: &[Vec<Vec2>], k: usize) -> u64 {
    let moved = (1..agents.len())
        .rev()
        .find(|&i| agents[i][k] != agents[i - 1][k])
        .expect("it moved at first");
    ticks[moved]
}

/// Two agents SIGKILLed for good at different ticks while the target moves: each survivor
/// (and no one else) excludes each on one tick, `window` ticks after it stopped; after each
/// exclusion the survivors' gamma_minus over their reduced pattern falls below 1e-6 of its
/// value then; no survivor comes within 2r of a stopped robot.
#[test]
fn two_kills_are_excluded_by_every_survivor_on_one_tick_and_the_survivors_reform() {
    let (config, out, _dir) = run_shipped("failover-kill");
    let n = config.n_agents();
    let (ticks, agents, target) = positions(&out, n);
    assert_eq!(
        ticks.len() as u64,
        config.clock.steps + 1,
        "every tick recorded"
    );
    let found = exclusions(&out);
    assert_eq!(
        found.keys().copied().collect::<Vec<_>>(),
        vec![6, 7],
        "{found:?}"
    );
    let window = config.failover.unwrap().window_ticks;
    let mut survivors: Vec<usize> = (0..n).collect();
    let mut stops = Vec::new();
    for k in [6, 7] {
        survivors.retain(|&j| j != k);
        let stop = stopped_from(&ticks, &agents, k);
        let expect: Vec<(usize, u64)> = survivors.iter().map(|&j| (j, stop + window)).collect();
        assert_eq!(found[&k], expect, "agent {k} stopped from tick {stop}");
        stops.push((k, stop, stop + window));
    }
    let rule = config.failover.unwrap().rule;
    let mut members: Vec<usize> = (0..n).collect();
    for (i, &(k, _, excluded)) in stops.iter().enumerate() {
        members.retain(|&j| j != k);
        let pattern = reduced_pattern(&config.pattern, &members, rule).unwrap();
        let gamma = |tick: u64| {
            let row = ticks.iter().position(|&t| t == tick).unwrap();
            let q: Vec<Vec2> = members.iter().map(|&j| agents[row][j]).collect();
            costs(&pattern, &q, target[row]).unwrap().gamma_minus
        };
        let until = stops.get(i + 1).map_or(config.clock.steps, |s| s.1 - 1);
        let (g0, g1) = (gamma(excluded), gamma(until));
        assert!(
            g1 < 1e-6 * g0,
            "after agent {k}: gamma_minus {g1:e} at {until}, {g0:e} at {excluded}"
        );
    }
    let mut closest = f64::INFINITY;
    for (row, &tick) in ticks.iter().enumerate() {
        for &(k, stop, _) in &stops {
            for j in
                (0..n).filter(|&j| tick >= stop && !stops.iter().any(|s| s.0 == j && tick >= s.1))
            {
                closest = closest.min((agents[row][j] - agents[row][k]).norm());
            }
        }
    }
    let two_r = 2.0 * config.safety.agent_radius;
    assert!(
        closest > two_r,
        "a survivor came within {closest} of a stopped robot"
    );
    let f = monitor_agrees(&out, &found);
    assert!((f.closest_to_excluded - closest).abs() < 1e-9 || f.closest_to_excluded >= closest);
    // `enclose replay` of the recording comes to the same account.
    let replayed = out.join("replayed");
    let o = run_with_timeout(
        {
            let mut c = enclose();
            c.arg("replay")
                .arg(out.join("recording.mcap"))
                .arg("--out")
                .arg(&replayed);
            c
        },
        std::time::Duration::from_secs(120),
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let again: Report =
        serde_json::from_str(&std::fs::read_to_string(replayed.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(again.failover.as_ref(), Some(&f));
    for s in &f.segments {
        assert!(s.gamma_minus_end < 1e-6 * s.gamma_minus_start, "{s:?}");
    }
    eprintln!("closest approach to a stopped robot {closest:.4} (2r = {two_r}); stops and exclusions {stops:?}");
}

/// A liar with valid credentials that moves by another law from 5 s on: every agent (the
/// liar too, which sees its own error) excludes it, on one tick, and no one else.
#[test]
fn a_liar_is_excluded_by_every_agent_on_one_tick() {
    let (config, out, _dir) = run_shipped("failover-liar");
    let found = exclusions(&out);
    assert_eq!(
        found.keys().copied().collect::<Vec<_>>(),
        vec![3],
        "{found:?}"
    );
    let start = config.faults[0].start_tick;
    let tick = found[&3][0].1;
    let every: Vec<(usize, u64)> = (0..config.n_agents()).map(|j| (j, tick)).collect();
    assert_eq!(found[&3], every);
    assert!(
        tick > start && tick <= start + 100,
        "excluded at {tick}, lying from {start}"
    );
    let liar_log = std::fs::read_to_string(out.join("logs/agent-3.log")).unwrap();
    assert!(liar_log.contains("moves wrong on purpose"), "{liar_log}");
    let f = monitor_agrees(&out, &found);
    assert_eq!(f.failures[0].delay_ticks, Some(tick - start));
}

/// Five agents around a moving target, failover on; agent 2, from 2 s on, commands a
/// constant velocity instead of the law (`wrong-law`), with its own valid credentials.
const SECURE_LIAR: &str = r#"name = "secure-liar"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[1.0, 0.0], [0.31, 0.95], [-0.81, 0.59], [-0.81, -0.59], [0.31, -0.95]]
initial = [[1.3, 0.2], [0.1, 1.2], [-1.1, 0.4], [-0.7, -0.9], [0.5, -1.3]]
[swarm.failover]
window = 10
threshold = 0.05
[target]
motion = "linear"
start = [0.0, 0.0]
velocity = [0.1, 0.0]
[sensing]
frames = "random"
seed = 3
[clock]
mode = "lockstep"
steps = 600
[[faults]]
kind = "wrong-law"
start = 2.0
agents = [2]
velocity = [0.2, 0.1]
"#;

/// The secure profile (user/password, the default-deny ACL, one client config per process,
/// through a router): a teammate that lies about nothing but moves wrong is excluded the
/// same way as in the open profile, by every agent on one tick, and the survivors pass.
#[test]
fn a_liar_with_valid_credentials_is_excluded_in_the_secure_profile() {
    use crate::common::secure::{secure_config, start_router, start_swarm, SecureSwarm};
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    let swarm = swarm("fo-secure");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    secure_config(dir, &swarm, &endpoint, 5, &[]);
    let mut router = start_router(dir);
    let config = write_config(dir, "run.toml", SECURE_LIAR);
    let out = dir.join("out");
    let SecureSwarm {
        mut world,
        agents: _agents,
        mut monitor,
    } = start_swarm(dir, &swarm, &config, 5, &out, &[]);
    let code = monitor.wait(std::time::Duration::from_secs(180)).code();
    assert_eq!(
        world.wait(std::time::Duration::from_secs(60)).code(),
        Some(0)
    );
    router.kill();
    let text = std::fs::read_to_string(out.join("report.json")).unwrap();
    let report: Report = serde_json::from_str(&text).unwrap();
    let f = report
        .failover
        .clone()
        .expect("a failover run reports its failover");
    assert_eq!(f.exclusions.len(), 1, "{:?}", f.exclusions);
    let e = &f.exclusions[0];
    assert_eq!(e.agent, 2);
    assert!(
        e.by.iter().copied().filter(|&i| i != 2).eq([0, 1, 3, 4]),
        "{e:?}"
    );
    assert_eq!((e.spread_ticks, e.fault), (0, Some(0)), "{e:?}");
    let start = 200;
    assert!(
        e.agreed_tick.is_some_and(|t| t > start && t <= start + 20),
        "{e:?}"
    );
    assert_eq!(
        code,
        Some(0),
        "verdict {:?}: {:?}",
        report.verdict,
        f.checks
    );
    assert_eq!(report.verdict, Verdict::Pass);
}
