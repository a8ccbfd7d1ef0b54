//! `enclose inject`: the wire-level fault injector. A separate process that joins a run,
//! follows its ticks, and during each `garbage` fault window publishes bad bytes on the
//! real keys: on `obs/<k>` (to agent k) and on `cmd/<k>` (to the world). It counts what it
//! sent by variety into `inject.json`, so a test can check that the receivers rejected
//! exactly that many.
//!
//! Every generated message except a replay is decoded with our own codec before it is sent
//! and must be rejected by it (a generator bug would otherwise be counted as an attack that
//! got through); a replay is a genuine message of an earlier tick, which the receivers must
//! reject as not fresh (the agent) or count as stale (the world).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::faults::{FaultKind, Garbage};
use enclose_core::keys::Keys;
use enclose_core::session::{wire_encoding, DefaultRole, ZenohArgs};
use enclose_core::wire::{self, Command, Header, Limits, NodeId, Observation, SCHEMA_VERSION};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// Arguments of `enclose inject`.
#[derive(Debug, clap::Args)]
pub struct InjectArgs {
    /// Swarm name of the run to attack.
    #[arg(long, env = "ENCLOSE_SWARM", default_value = "default")]
    pub swarm: String,
    /// Folder for `inject.json` (what was sent) [default: print it only].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Seed of the random bytes [default: the run's seed].
    #[arg(long)]
    pub seed: Option<u64>,
    /// How long to wait for the world, s.
    #[arg(long, default_value_t = 30.0, value_name = "SECS")]
    pub wait_world: f64,
    /// Zenoh session settings.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Which receiver a message is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Aim {
    /// `obs/<k>`, read by agent k.
    Obs,
    /// `cmd/<k>`, read by the world.
    Cmd,
}

/// What the injector sent.
#[derive(Debug, Default, Clone, Serialize)]
pub struct Sent {
    /// Per receiver and variety, summed over agents.
    pub by_variety: BTreeMap<String, BTreeMap<String, u64>>,
    /// Observations sent to each agent (every one must be rejected by it).
    pub obs_per_agent: BTreeMap<usize, u64>,
    /// Commands the world must reject (every variety but replays).
    pub cmd_invalid: u64,
    /// Replayed genuine commands (the world counts them as stale).
    pub cmd_replays: u64,
    /// Rounds sent.
    pub rounds: u64,
    /// Varieties skipped because nothing genuine had been captured yet to replay.
    pub replays_skipped: u64,
}

/// A message an honest node would send now on `aim`'s key of agent `k`, encoded.
fn genuine(aim: Aim, k: usize, n: usize, tick: u64, nan: f64) -> Result<Vec<u8>> {
    Ok(match aim {
        Aim::Obs => wire::encode(&Observation {
            header: Header::new(NodeId::World, tick, tick),
            agents: vec![[nan, 0.5]; n],
            target: [0.25, nan],
            last: false,
        })?,
        Aim::Cmd => wire::encode(&Command {
            header: Header::new(NodeId::Agent(k as u32), tick, tick),
            velocity: [nan, 0.1],
        })?,
    })
}

/// Bytes of one variety (not `Replay`) for agent `k`'s `aim` key.
pub fn garbage(
    variety: Garbage,
    aim: Aim,
    k: usize,
    n: usize,
    tick: u64,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<u8>> {
    Ok(match variety {
        Garbage::RandomBytes => {
            let len = rng.random_range(1..96);
            (0..len).map(|_| rng.random()).collect()
        }
        Garbage::Truncated => {
            let mut b = genuine(aim, k, n, tick, 1.0)?;
            b.truncate(b.len() / 2);
            b
        }
        Garbage::WrongSchema => {
            let mut b = genuine(aim, k, n, tick, 1.0)?;
            // The schema version is the first field, a one-byte varint for small values.
            debug_assert_eq!(b[0] as u16, SCHEMA_VERSION);
            b[0] = 0x63;
            b
        }
        Garbage::HugeLength => {
            // A genuine header, then a sequence length of 2^40 and a few bytes.
            let empty = wire::encode(&Observation {
                header: Header::new(
                    match aim {
                        Aim::Obs => NodeId::World,
                        Aim::Cmd => NodeId::Agent(k as u32),
                    },
                    tick,
                    tick,
                ),
                agents: Vec::new(),
                target: [0.0, 0.0],
                last: false,
            })?;
            // agents (1 byte: 0) + target (16) + last (1) follow the header.
            let mut b = empty[..empty.len() - 18].to_vec();
            b.extend_from_slice(&[0x80, 0x80, 0x80, 0x80, 0x80, 0x20]);
            b.extend((0..32).map(|_| rng.random::<u8>()));
            b
        }
        Garbage::Nan => genuine(aim, k, n, tick, f64::NAN)?,
        Garbage::Infinite => genuine(aim, k, n, tick, f64::INFINITY)?,
        Garbage::OutOfRangeId => match aim {
            Aim::Obs => wire::encode(&Observation {
                header: Header::new(NodeId::Agent(n as u32 + 7), tick, tick),
                agents: vec![[0.0, 0.0]; n],
                target: [0.0, 0.0],
                last: false,
            })?,
            Aim::Cmd => wire::encode(&Command {
                header: Header::new(NodeId::Agent(n as u32 + 7), tick, tick),
                velocity: [0.0, 0.0],
            })?,
        },
        Garbage::WrongSender => {
            let other = NodeId::Agent(((k + 1) % n.max(2)) as u32);
            match aim {
                // Only the world may send observations.
                Aim::Obs => wire::encode(&Observation {
                    header: Header::new(NodeId::Agent(k as u32), tick, tick),
                    agents: vec![[0.0, 0.0]; n],
                    target: [0.0, 0.0],
                    last: false,
                })?,
                Aim::Cmd => wire::encode(&Command {
                    header: Header::new(other, tick, tick),
                    velocity: [0.0, 0.0],
                })?,
            }
        }
        Garbage::Replay => bail!("a replay is a captured message, not generated"),
    })
}

/// Whether our own decoder rejects `bytes` on `aim`'s key of agent `k`, as the receiver
/// will (including the world's check that the sender owns the key).
fn rejected(bytes: &[u8], aim: Aim, k: usize, limits: &Limits) -> bool {
    match aim {
        Aim::Obs => wire::decode::<Observation>(bytes, limits).is_err(),
        Aim::Cmd => match wire::decode::<Command>(bytes, limits) {
            Ok(c) => c.header.sender != NodeId::Agent(k as u32),
            Err(_) => true,
        },
    }
}

/// The first genuine message seen on each targeted key, for replays.
type Captured = BTreeMap<(Aim, usize), Vec<u8>>;

/// One window's plan: rounds at evenly spread ticks.
struct Window {
    ticks: Vec<u64>,
    agents: Vec<usize>,
    varieties: Vec<Garbage>,
}

/// Run the injector until the run ends.
pub fn run(args: &InjectArgs) -> Result<Sent> {
    let keys = Keys::new(&args.swarm)?;
    let wait = Duration::from_secs_f64(args.wait_world.max(0.1));
    let session = args
        .zenoh
        .open(DefaultRole::Connector, wait)
        .context("opening the injector's Zenoh session")?;
    let joined = enclose_core::session::join_run(&session, &keys, Instant::now() + wait)
        .context("joining the run")?;
    let config = joined.config;
    let n = config.n_agents();
    let limits = Limits { n_agents: n };
    let mut windows: Vec<Window> = Vec::new();
    for f in &config.faults {
        if let FaultKind::Garbage { count, varieties } = &f.kind {
            let span = f.end_tick - f.start_tick;
            windows.push(Window {
                ticks: (0..*count as u64)
                    .map(|i| f.start_tick + i * span / *count as u64)
                    .collect(),
                agents: f.agents.clone(),
                varieties: varieties.clone(),
            });
        }
    }
    if windows.is_empty() {
        tracing::warn!("the run declares no `garbage` fault: nothing to inject");
    }
    // Genuine messages to replay: the first of each key we see.
    let captured: Arc<Mutex<Captured>> = Arc::default();
    let mut subscribers = Vec::new();
    let targets: Vec<usize> = {
        let mut t: Vec<usize> = windows.iter().flat_map(|w| w.agents.clone()).collect();
        t.sort_unstable();
        t.dedup();
        t
    };
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    for &k in &targets {
        for (aim, key) in [(Aim::Obs, keys.obs(k)), (Aim::Cmd, keys.cmd(k))] {
            let store = captured.clone();
            subscribers.push(
                session
                    .declare_subscriber(key)
                    .callback(move |s| {
                        if let Ok(mut m) = store.lock() {
                            m.entry((aim, k))
                                .or_insert_with(|| s.payload().to_bytes().into_owned());
                        }
                    })
                    .wait()
                    .map_err(z)?,
            );
        }
    }
    let (tx, ticks) = mpsc::channel();
    let _follow = enclose_core::session::follow_ticks(&session, &keys, n, move |t, last| {
        let _ = tx.send((t, last));
    })
    .map_err(z)?;
    let world_gone = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let gone = world_gone.clone();
    let _watch = enclose_core::session::watch_world(&session, &keys, move |present| {
        if !present {
            gone.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    })
    .map_err(z)?;
    // Last, as every process does: whoever sees the token can count on our subscriptions.
    let _token = session
        .liveliness()
        .declare_token(keys.alive(enclose_core::keys::Role::Injector, 0))
        .wait()
        .map_err(z)?;
    tracing::info!(
        swarm = %args.swarm,
        windows = windows.len(),
        "injector ready: {} agents targeted",
        targets.len()
    );

    let mut rng = ChaCha8Rng::seed_from_u64(args.seed.unwrap_or(config.sensing.seed) ^ 0x6761_7262);
    let mut sent = Sent::default();
    let count = |aim: Aim, k: usize, v: Garbage, sent: &mut Sent| {
        let by = sent
            .by_variety
            .entry(format!("{aim:?}").to_lowercase())
            .or_default();
        *by.entry(v.name().to_string()).or_default() += 1;
        match aim {
            Aim::Obs => *sent.obs_per_agent.entry(k).or_default() += 1,
            Aim::Cmd if v == Garbage::Replay => sent.cmd_replays += 1,
            Aim::Cmd => sent.cmd_invalid += 1,
        }
    };
    let mut newest = 0u64;
    loop {
        let (tick, last) = match ticks.recv_timeout(Duration::from_millis(200)) {
            Ok(t) => t,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if world_gone.load(std::sync::atomic::Ordering::Relaxed) {
                    break;
                }
                continue;
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        newest = newest.max(tick);
        for w in &mut windows {
            while w.ticks.first().is_some_and(|&t| t <= newest) {
                w.ticks.remove(0);
                sent.rounds += 1;
                for &k in &w.agents {
                    for &v in &w.varieties {
                        for aim in [Aim::Obs, Aim::Cmd] {
                            let bytes = if v == Garbage::Replay {
                                let old =
                                    captured.lock().ok().and_then(|m| m.get(&(aim, k)).cloned());
                                match old {
                                    Some(b) => b,
                                    None => {
                                        sent.replays_skipped += 1;
                                        continue;
                                    }
                                }
                            } else {
                                let mut b = garbage(v, aim, k, n, newest, &mut rng)?;
                                // Random bytes may, very rarely, spell a valid message: draw again.
                                for _ in 0..100 {
                                    if v != Garbage::RandomBytes || rejected(&b, aim, k, &limits) {
                                        break;
                                    }
                                    b = garbage(v, aim, k, n, newest, &mut rng)?;
                                }
                                if !rejected(&b, aim, k, &limits) {
                                    bail!("generated {} garbage that our own decoder accepts: a bug in the injector", v.name());
                                }
                                b
                            };
                            let key = match aim {
                                Aim::Obs => keys.obs(k),
                                Aim::Cmd => keys.cmd(k),
                            };
                            session
                                .put(key, bytes)
                                .encoding(wire_encoding())
                                .congestion_control(CongestionControl::Block)
                                .wait()
                                .map_err(z)?;
                            count(aim, k, v, &mut sent);
                        }
                    }
                }
            }
        }
        if last {
            break;
        }
    }
    tracing::info!(
        obs = sent.obs_per_agent.values().sum::<u64>(),
        cmd_invalid = sent.cmd_invalid,
        cmd_replays = sent.cmd_replays,
        "injector done"
    );
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)?;
        let path = dir.join("inject.json");
        std::fs::write(&path, serde_json::to_string_pretty(&sent)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    drop(subscribers);
    let _ = session.close().wait();
    Ok(sent)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every generated variety is rejected by our decoder on both keys: the injector's
    /// counts are then exactly what the receivers must reject.
    #[test]
    fn every_variety_is_rejected_by_our_decoder() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let limits = Limits { n_agents: 4 };
        for v in Garbage::ALL {
            if v == Garbage::Replay {
                continue;
            }
            for aim in [Aim::Obs, Aim::Cmd] {
                for _ in 0..200 {
                    let b = garbage(v, aim, 2, 4, 17, &mut rng).unwrap();
                    assert!(rejected(&b, aim, 2, &limits), "{v:?} on {aim:?} decodes");
                }
            }
        }
        // And an honest message is accepted, so the check can fail.
        let ok = genuine(Aim::Cmd, 2, 4, 17, 1.0).unwrap();
        assert!(!rejected(&ok, Aim::Cmd, 2, &limits));
        let ok = genuine(Aim::Obs, 2, 4, 17, 1.0).unwrap();
        assert!(!rejected(&ok, Aim::Obs, 2, &limits));
    }
}
