//! `enclose inject`: the wire-level fault injector. A separate process that joins a run,
//! follows its ticks, and during each `garbage` fault window publishes bad bytes on the
//! real keys: on `obs/<k>` (to agent k), on `cmd/<k>` (to the world), and, for the
//! `mutated` variety, on `state` (to the monitor, which also reads the agents' telemetry
//! there) too. It counts what
//! it sent by receiver and variety into `inject.json`, so a test can check that each
//! receiver rejected exactly that many.
//!
//! Every message except a replay is decoded with our own codec, as its receiver will,
//! before it is sent, and must be rejected by it (a generator bug would otherwise be
//! counted as an attack that got through); a replay is a genuine message of an earlier
//! tick, which the receivers must reject as not fresh (the agent) or count as stale (the
//! world).

mod aim;
mod capture;
mod garbage;
mod mutate;
mod window;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
pub use enclose_core::contracts::inject::Sent;
use enclose_core::faults::Garbage;
use enclose_core::keys::Keys;
use enclose_core::wire::{Limits, RunKey};
use enclose_node::join::Joined;
use enclose_node::session::{wire_encoding, DefaultRole, ZenohArgs};
use enclose_node::ZenohError;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use zenoh::pubsub::Subscriber;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

pub use aim::Aim;
use aim::{aims, rejected};
use capture::{capture, Captured};
use garbage::{garbage, Run};
use mutate::mutate;
use window::{windows, Due, Window};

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
    #[arg(long, default_value_t = 30.0, value_name = "SECS", value_parser = enclose_core::args::positive_secs)]
    pub wait_world: f64,
    /// Zenoh session settings.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Count one message of variety `v` sent, for the receiver of `aim`.
fn count(sent: &mut Sent, aim: Aim, v: Garbage) {
    sent.messages += 1;
    let by = sent.by_variety.entry(aim.label().to_string()).or_default();
    *by.entry(v.name().to_string()).or_default() += 1;
    match aim {
        Aim::Obs(k) => *sent.obs_per_agent.entry(k).or_default() += 1,
        Aim::Cmd(_) if v == Garbage::Replay => sent.cmd_replays += 1,
        Aim::Cmd(_) => sent.cmd_invalid += 1,
        Aim::State => sent.state += 1,
    }
}

/// Everything a round needs.
struct Injector {
    session: zenoh::Session,
    /// One publisher per key hit so far (cheaper per message than a session put).
    publishers: BTreeMap<String, zenoh::pubsub::Publisher<'static>>,
    keys: Keys,
    key: RunKey,
    limits: Limits,
    captured: Arc<Mutex<Captured>>,
    rng: ChaCha8Rng,
    sent: Sent,
    first_sent: Option<Instant>,
}

impl Injector {
    /// The bytes of one message of `variety` for `aim` at `tick`, and where to send them;
    /// `None` when nothing genuine was captured yet to replay or mutate.
    fn make(&mut self, variety: Garbage, aim: Aim, tick: u64) -> Result<Option<(Vec<u8>, String)>> {
        let on = aim.key(&self.keys);
        let captured = |first: bool| {
            self.captured.lock().ok().and_then(|c| {
                if first {
                    c.first.get(&aim).cloned()
                } else {
                    c.newest.get(&aim).cloned()
                }
            })
        };
        match variety {
            Garbage::Replay => Ok(captured(true).map(|b| (b, on))),
            Garbage::Mutated => {
                let Some(genuine) = captured(false) else {
                    return Ok(None);
                };
                // Another agent's key of the same kind, for a message moved there.
                let other = match aim {
                    Aim::Obs(k) if self.limits.n_agents > 1 => {
                        Some(Aim::Obs((k + 1) % self.limits.n_agents).key(&self.keys))
                    }
                    Aim::Cmd(k) if self.limits.n_agents > 1 => {
                        Some(Aim::Cmd((k + 1) % self.limits.n_agents).key(&self.keys))
                    }
                    _ => None,
                };
                for _ in 0..100 {
                    let m = mutate(
                        aim.kind(),
                        &genuine,
                        &on,
                        other.as_deref(),
                        &self.key,
                        &self.limits,
                        &mut self.rng,
                    )?;
                    let landed = self.keys.topic(&m.on).and_then(Aim::of).unwrap_or(aim);
                    if rejected(&m.bytes, landed, &m.on, &self.key, &self.limits) {
                        *self
                            .sent
                            .by_mutation
                            .entry(m.how.name().to_string())
                            .or_default() += 1;
                        return Ok(Some((m.bytes, m.on)));
                    }
                }
                bail!("100 mutations of a genuine {} in a row were accepted by our decoder: a bug in the injector", aim.label())
            }
            v => {
                let run = Run {
                    key: &self.key,
                    limits: self.limits,
                };
                let mut b = garbage(v, &run, aim, &on, tick, &mut self.rng)?;
                // Random bytes may, very rarely, spell a valid message: draw again.
                for _ in 0..100 {
                    if v != Garbage::RandomBytes || rejected(&b, aim, &on, &self.key, &self.limits)
                    {
                        break;
                    }
                    b = garbage(v, &run, aim, &on, tick, &mut self.rng)?;
                }
                if !rejected(&b, aim, &on, &self.key, &self.limits) {
                    bail!(
                        "generated {} garbage that our own decoder accepts: a bug in the injector",
                        v.name()
                    );
                }
                Ok(Some((b, on)))
            }
        }
    }

    /// Follow the run's ticks and send each window's rounds as they come due, until the
    /// last tick or the world is gone.
    fn follow(&mut self, windows: &mut [Window], following: &Following) -> Result<()> {
        let mut newest = 0u64;
        'run: loop {
            let (tick, last) = match following.ticks.recv_timeout(Duration::from_millis(200)) {
                Ok(t) => t,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if following.world_gone.load(Ordering::Relaxed) {
                        break;
                    }
                    continue;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            newest = newest.max(tick);
            for w in windows.iter_mut() {
                loop {
                    match w.next(newest) {
                        Due::Nothing => break,
                        Due::Missed(rounds) => {
                            self.sent.unsent += rounds;
                            break;
                        }
                        Due::Round => self.round(w, newest)?,
                    }
                    // A long burst: keep up with the run, and stop with it.
                    if self.sent.rounds % 64 == 0 {
                        while let Ok((t, l)) = following.ticks.try_recv() {
                            newest = newest.max(t);
                            if l {
                                break 'run;
                            }
                        }
                    }
                }
            }
            if last {
                break;
            }
        }
        Ok(())
    }

    /// The publisher of `on`: blocking (nothing sent may be lost, or the receivers' counts
    /// could not be checked against ours), batched (not express) for throughput.
    fn publisher(&mut self, on: &str) -> Result<&zenoh::pubsub::Publisher<'static>> {
        if !self.publishers.contains_key(on) {
            let p = self
                .session
                .declare_publisher(on.to_string())
                .encoding(wire_encoding())
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            self.publishers.insert(on.to_string(), p);
        }
        Ok(&self.publishers[on])
    }

    /// One round of a window: every variety on every key of every targeted agent (and the
    /// state, for `mutated`).
    fn round(&mut self, window: &Window, tick: u64) -> Result<()> {
        self.sent.rounds += 1;
        for &v in &window.varieties {
            let mut targets: Vec<Aim> = window.agents.iter().flat_map(|&k| aims(v, k)).collect();
            if v == Garbage::Mutated {
                targets.push(Aim::State);
            }
            for aim in targets {
                let Some((bytes, on)) = self.make(v, aim, tick)? else {
                    self.sent.skipped += 1;
                    continue;
                };
                // Counted for the key it really lands on (a message moved to another agent's
                // key is that agent's to reject).
                let landed = self.keys.topic(&on).and_then(Aim::of).unwrap_or(aim);
                self.first_sent.get_or_insert_with(Instant::now);
                self.publisher(&on)?
                    .put(bytes)
                    .wait()
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                count(&mut self.sent, landed, v);
            }
        }
        if let Some(t) = self.first_sent {
            self.sent.sending_secs = t.elapsed().as_secs_f64();
        }
        Ok(())
    }
}

/// The run's ticks as the injector follows them, and whether the world is gone; the
/// subscriptions live as long as this.
struct Following {
    /// Each tick, and whether it is the last.
    ticks: Receiver<(u64, bool)>,
    world_gone: Arc<AtomicBool>,
    _ticks: Subscriber<()>,
    _world: Subscriber<()>,
}

impl Following {
    fn start(session: &zenoh::Session, keys: &Keys, joined: &Joined) -> Result<Self> {
        let (tx, ticks) = mpsc::channel();
        let follow =
            enclose_node::liveliness::follow_ticks(session, keys, joined, move |t, last| {
                let _ = tx.send((t, last));
            })
            .map_err(ZenohError::from)?;
        let world_gone = Arc::new(AtomicBool::new(false));
        let gone = world_gone.clone();
        let watch = enclose_node::liveliness::watch_world(session, keys, move |present| {
            if !present {
                gone.store(true, Ordering::Relaxed);
            }
        })
        .map_err(ZenohError::from)?;
        Ok(Self {
            ticks,
            world_gone,
            _ticks: follow,
            _world: watch,
        })
    }
}

/// Run the injector until the run ends.
pub fn run(args: &InjectArgs) -> Result<Sent> {
    let keys = Keys::new(&args.swarm)?;
    let wait = Duration::from_secs_f64(args.wait_world.max(0.1));
    let session = args
        .zenoh
        .open(DefaultRole::Connector, wait)
        .context("opening the injector's Zenoh session")?;
    let joined = enclose_node::join::join_run(
        &session,
        &keys,
        Instant::now() + wait,
        args.zenoh.lowlatency,
    )
    .context("joining the run")?;
    let (key, limits) = (joined.run_key(), joined.limits());
    let mut windows = windows(&joined.config);
    if windows.is_empty() {
        tracing::warn!("the run declares no `garbage` fault: nothing to inject");
    }
    let targets: Vec<usize> = {
        let mut t: Vec<usize> = windows.iter().flat_map(|w| w.agents.clone()).collect();
        t.sort_unstable();
        t.dedup();
        t
    };
    let (captured, subscribers) = capture(&session, &keys, key, limits, &targets)?;
    let following = Following::start(&session, &keys, &joined)?;
    // Last, as every process does: whoever sees the token can count on our subscriptions.
    let _token = session
        .liveliness()
        .declare_token(keys.alive(enclose_core::keys::Role::Injector, 0))
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    tracing::info!(
        swarm = %args.swarm,
        windows = windows.len(),
        "injector ready: {} agents targeted",
        targets.len()
    );
    let seed = args.seed.unwrap_or(joined.config.sensing.seed) ^ 0x6761_7262;
    let mut injector = Injector {
        session: session.clone(),
        publishers: BTreeMap::new(),
        keys: keys.clone(),
        key,
        limits,
        captured,
        rng: ChaCha8Rng::seed_from_u64(seed),
        sent: Sent::default(),
        first_sent: None,
    };
    injector.follow(&mut windows, &following)?;
    let mut sent = injector.sent;
    sent.unsent += windows.iter().map(Window::left).sum::<u64>();
    report(&sent, args.out.as_deref())?;
    drop(subscribers);
    let _ = session.close().wait();
    Ok(sent)
}

/// Say what was sent, and write it to `inject.json` in `out`.
fn report(sent: &Sent, out: Option<&Path>) -> Result<()> {
    if sent.unsent > 0 {
        tracing::warn!(
            unsent = sent.unsent,
            "rounds of the garbage faults not sent: the injector fell behind the run"
        );
    }
    tracing::info!(
        messages = sent.messages,
        obs = sent.obs_per_agent.values().sum::<u64>(),
        cmd_invalid = sent.cmd_invalid,
        cmd_replays = sent.cmd_replays,
        state = sent.state,
        secs = format!("{:.2}", sent.sending_secs),
        "injector done"
    );
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)?;
        let path = dir.join("inject.json");
        std::fs::write(&path, serde_json::to_string_pretty(sent)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{self, Command, Header, NodeId, Observation};

    const KEY: RunKey = RunKey([6; 16]);
    const LIMITS: Limits = Limits {
        n_agents: 4,
        steps: 100,
    };

    /// Every generated variety is rejected by our decoder on both keys: the injector's
    /// counts are then exactly what the receivers must reject.
    #[test]
    fn every_generated_variety_is_rejected_by_our_decoder() {
        let keys = Keys::new("t").unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let run = Run {
            key: &KEY,
            limits: LIMITS,
        };
        for v in Garbage::ALL {
            if matches!(v, Garbage::Replay | Garbage::Mutated) {
                continue;
            }
            for aim in [Aim::Obs(2), Aim::Cmd(2)] {
                let on = aim.key(&keys);
                for _ in 0..200 {
                    let b = garbage(v, &run, aim, &on, 17, &mut rng).unwrap();
                    assert!(
                        rejected(&b, aim, &on, &KEY, &LIMITS),
                        "{v:?} on {aim:?} decodes"
                    );
                }
            }
        }
    }

    /// Every mutation of a genuine message of each kind is rejected, and the genuine one is
    /// accepted (so the check can fail).
    #[test]
    fn mutations_of_genuine_messages_are_rejected() {
        let keys = Keys::new("t").unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let obs = Observation {
            seen: None,
            header: Header::new(NodeId::World, 40, 40),
            agents: vec![[0.5, -1.0]; 4],
            target: [0.1, 0.2],
            last: false,
        };
        let cmd = Command {
            header: Header::new(NodeId::Agent(2), 40, 39),
            velocity: [0.3, 0.4],
            report: None,
        };
        let genuine = [
            (Aim::Obs(2), wire::encode(&obs, &KEY, &keys.obs(2)).unwrap()),
            (Aim::Cmd(2), wire::encode(&cmd, &KEY, &keys.cmd(2)).unwrap()),
        ];
        let mut hows = std::collections::BTreeSet::new();
        for (aim, bytes) in &genuine {
            let on = aim.key(&keys);
            assert!(!rejected(bytes, *aim, &on, &KEY, &LIMITS));
            let other = match aim {
                Aim::Obs(_) => keys.obs(3),
                _ => keys.cmd(3),
            };
            for _ in 0..2000 {
                let m = mutate(
                    aim.kind(),
                    bytes,
                    &on,
                    Some(&other),
                    &KEY,
                    &LIMITS,
                    &mut rng,
                )
                .unwrap();
                let landed = keys.topic(&m.on).and_then(Aim::of).unwrap();
                hows.insert(m.how);
                if m.bytes == *bytes && m.on == on {
                    continue; // an unchanged field (a tick already 0): the injector draws again
                }
                assert!(
                    rejected(&m.bytes, landed, &m.on, &KEY, &LIMITS),
                    "{:?} accepted",
                    m.how
                );
            }
        }
        assert_eq!(hows.len(), 8, "every mutation was drawn: {hows:?}");
    }
}
