//! What the monitor lets in, decided in Zenoh's callbacks before anything is queued: only
//! messages sealed by this run on the key they claim, each newer than the last of its kind
//! (the truth tick by tick, each agent's telemetry tick by tick). Everything else is
//! counted as rejected, by topic, and never reaches the analysis, the trajectory or the
//! recording: no message from outside the run changes the truth the monitor records.
//!
//! The agents' telemetry comes relayed in the state (wire schema 4): an admitted state is
//! queued as each of its relayed entries that is newer than the last of its agent, as a
//! telemetry message on `telemetry/<k>` (so the feed, the recording and replay see what
//! they saw when each agent published its own), then the state without them.
//!
//! The monitor subscribes before it joins (so that a restarted monitor misses nothing),
//! but it only knows the run's key once it has joined: until then messages wait, raw, in a
//! bounded buffer, and are checked in arrival order when the key comes.

use std::collections::BTreeMap;
use std::sync::mpsc::Sender;
use std::sync::Mutex;

pub use enclose_core::contracts::report::Rejected;
use enclose_core::contracts::report::TickSpan;
use enclose_core::keys::{Keys, Topic};
use enclose_core::wire::{Command, Fresh, Limits, Newest, NodeId, Observation, RunKey, State};
use enclose_node::intake::{owns_key, worth_logging, Seal};

use crate::feed::Message;

/// How many messages may wait for the run's key; more are rejected.
pub const EARLY_LIMIT: usize = 4096;

struct Gate {
    seal: Seal,
    state: Newest,
    telemetry: Vec<Newest>,
}

/// What waits for the run's key: `(key expression, bytes)` in arrival order.
type Early = Vec<(String, Vec<u8>)>;

enum Phase {
    /// The key is not known yet: what waits, in arrival order.
    Early(Early),
    Open(Gate),
}

struct Inner {
    phase: Phase,
    rejected: Rejected,
    /// The first reason of each kind, for the log.
    reasons: BTreeMap<&'static str, u64>,
}

/// The monitor's gate. Admitted messages go, in order, to `sink` as `wrap(topic, message)`.
pub struct Intake<E> {
    keys: Keys,
    inner: Mutex<Inner>,
    sink: Sender<E>,
    wrap: fn(Topic, Message) -> E,
}

impl<E> Intake<E> {
    /// A gate for swarm `keys` that sends what it admits to `sink`.
    pub fn new(keys: Keys, sink: Sender<E>, wrap: fn(Topic, Message) -> E) -> Self {
        Self {
            keys,
            inner: Mutex::new(Inner {
                phase: Phase::Early(Vec::new()),
                rejected: Rejected::default(),
                reasons: BTreeMap::new(),
            }),
            sink,
            wrap,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A message heard on `key_expr` (called from Zenoh's callbacks).
    pub fn offer(&self, key_expr: &str, bytes: &[u8]) {
        let mut inner = self.lock();
        let inner = &mut *inner;
        match &mut inner.phase {
            Phase::Early(buf) if buf.len() < EARLY_LIMIT => {
                buf.push((key_expr.to_string(), bytes.to_vec()))
            }
            Phase::Early(_) => {
                inner.rejected.before_join += 1;
                note(
                    &mut inner.reasons,
                    "before_join",
                    "the buffer before the join is full",
                );
            }
            Phase::Open(gate) => {
                self.let_in(
                    gate,
                    &mut inner.rejected,
                    &mut inner.reasons,
                    key_expr,
                    bytes,
                );
            }
        }
    }

    /// Check one message and send on what it lets in; whether it let anything in.
    fn let_in(
        &self,
        gate: &mut Gate,
        rejected: &mut Rejected,
        reasons: &mut BTreeMap<&'static str, u64>,
        key_expr: &str,
        bytes: &[u8],
    ) -> bool {
        let admitted = admit(&self.keys, gate, rejected, reasons, key_expr, bytes);
        let any = !admitted.is_empty();
        for (topic, m) in admitted {
            let _ = self.sink.send((self.wrap)(topic, m));
        }
        any
    }

    /// The gate of a run sealed with `key`, and what waited for it (the gate not open yet).
    fn gate_and_early(inner: &mut Inner, key: RunKey, limits: Limits) -> (Gate, Early) {
        let gate = Gate {
            seal: Seal::new(key, limits),
            state: Newest::default(),
            telemetry: vec![Newest::default(); limits.n_agents],
        };
        let early = match std::mem::replace(&mut inner.phase, Phase::Early(Vec::new())) {
            Phase::Early(buf) => buf,
            Phase::Open(_) => Vec::new(),
        };
        (gate, early)
    }

    /// The run's key is known: check what waited, in order, and open the gate.
    pub fn open(&self, key: RunKey, limits: Limits) {
        let mut inner = self.lock();
        let inner = &mut *inner;
        let (mut gate, early) = Self::gate_and_early(inner, key, limits);
        for (key_expr, bytes) in early {
            self.let_in(
                &mut gate,
                &mut inner.rejected,
                &mut inner.reasons,
                &key_expr,
                &bytes,
            );
        }
        inner.phase = Phase::Open(gate);
    }

    /// The same for a monitor that takes over from one that died: `recovered`, the states
    /// the world still kept (bytes as published on the state key), and what waited are let
    /// in together in tick order, so the missed ticks come before the live ones. A tick both
    /// recovered and heard live (the same bytes) counts once. The span of the recovered
    /// states let in, if any.
    pub fn open_recovering(
        &self,
        key: RunKey,
        limits: Limits,
        recovered: Vec<Vec<u8>>,
    ) -> Option<TickSpan> {
        let mut inner = self.lock();
        let inner = &mut *inner;
        let (mut gate, early) = Self::gate_and_early(inner, key, limits);
        let state_key = self.keys.state();
        let mut span: Option<TickSpan> = None;
        let mut previous: Option<(u64, Vec<u8>)> = None;
        for (tick, was_recovered, key_expr, bytes) in
            in_tick_order(&gate.seal, &state_key, recovered, early)
        {
            if let Some(t) = tick {
                if previous
                    .as_ref()
                    .is_some_and(|(p, b)| *p == t && *b == bytes)
                {
                    continue;
                }
            }
            let let_in = self.let_in(
                &mut gate,
                &mut inner.rejected,
                &mut inner.reasons,
                &key_expr,
                &bytes,
            );
            if let (Some(t), true, true) = (tick, let_in, was_recovered) {
                let first = span.map_or(t, |s| s.first);
                span = Some(TickSpan { first, last: t });
            }
            if let Some(t) = tick {
                previous = Some((t, bytes));
            }
        }
        inner.phase = Phase::Open(gate);
        span
    }

    /// What was rejected so far.
    pub fn rejected(&self) -> Rejected {
        self.lock().rejected.clone()
    }
}

/// `recovered` (heard as on `state_key`) and `early` in tick order, as `(tick, recovered,
/// key expression, bytes)`: each state's tick as its sealed header says, a recovered state
/// before a live copy of its tick; what is not a genuine state (no tick) last, in arrival
/// order, for the gate to reject.
fn in_tick_order(
    seal: &Seal,
    state_key: &str,
    recovered: Vec<Vec<u8>>,
    early: Early,
) -> Vec<(Option<u64>, bool, String, Vec<u8>)> {
    let tick = |key_expr: &str, bytes: &[u8]| {
        (key_expr == state_key)
            .then(|| seal.open::<State>(key_expr, bytes).ok())
            .flatten()
            .map(|s| s.header.tick)
    };
    let mut all: Vec<(Option<u64>, bool, String, Vec<u8>)> = recovered
        .into_iter()
        .map(|b| (tick(state_key, &b), true, state_key.to_string(), b))
        .chain(early.into_iter().map(|(k, b)| (tick(&k, &b), false, k, b)))
        .collect();
    // Stable: a recovered copy of a tick before its live copy, the rest in arrival order.
    all.sort_by_key(|(tick, recovered, _, _)| (tick.is_none(), *tick, !*recovered));
    all
}

/// Log the first few rejections of each kind, then every hundredth.
fn note(reasons: &mut BTreeMap<&'static str, u64>, kind: &'static str, why: &str) {
    let n = reasons.entry(kind).or_default();
    *n += 1;
    if worth_logging(*n) {
        tracing::warn!(topic = kind, rejected = *n, "dropped a message: {why}");
    }
}

/// What one message heard on `key_expr` lets in, in order: nothing, one message, or a
/// state's fresh relayed telemetry then the state.
fn admit(
    keys: &Keys,
    gate: &mut Gate,
    rejected: &mut Rejected,
    reasons: &mut BTreeMap<&'static str, u64>,
    key_expr: &str,
    bytes: &[u8],
) -> Vec<(Topic, Message)> {
    let Some(one) = admit_one(keys, gate, rejected, reasons, key_expr, bytes) else {
        return Vec::new();
    };
    let (Topic::State, Message::State(mut state)) = one else {
        return vec![one];
    };
    let mut out = Vec::with_capacity(state.telemetry.len() + 1);
    for t in std::mem::take(&mut state.telemetry) {
        // The state's check let in agents of this run only.
        let NodeId::Agent(k) = t.header.sender else {
            continue;
        };
        let k = k as usize;
        match gate.telemetry[k].admit(t.header.tick) {
            Fresh::New => out.push((Topic::Telemetry(k), Message::Telemetry(t))),
            _ => {
                rejected.telemetry += 1;
                let why = format!(
                    "relayed telemetry of agent {k}, tick {}, is not newer than the last",
                    t.header.tick
                );
                note(reasons, "telemetry", &why);
            }
        }
    }
    out.push((Topic::State, Message::State(state)));
    out
}

fn admit_one(
    keys: &Keys,
    gate: &mut Gate,
    rejected: &mut Rejected,
    reasons: &mut BTreeMap<&'static str, u64>,
    key_expr: &str,
    bytes: &[u8],
) -> Option<(Topic, Message)> {
    let seal = gate.seal;
    let topic = keys.topic(key_expr);
    let (count, kind, result): (&mut u64, &'static str, Result<Option<Message>, String>) =
        match topic {
            Some(Topic::State) => (
                &mut rejected.state,
                "state",
                seal.open::<State>(key_expr, bytes)
                    .map_err(|e| e.to_string())
                    .and_then(|s| match gate.state.admit(s.header.tick) {
                        Fresh::New => Ok(Some(Message::State(Box::new(s)))),
                        _ => Err(format!(
                            "state of tick {} is not newer than the last",
                            s.header.tick
                        )),
                    }),
            ),
            Some(Topic::Obs(_)) => (
                &mut rejected.obs,
                "obs",
                seal.open::<Observation>(key_expr, bytes)
                    .map(|_| Some(Message::Wire(bytes.to_vec())))
                    .map_err(|e| e.to_string()),
            ),
            Some(Topic::Cmd(k)) => (
                &mut rejected.cmd,
                "cmd",
                seal.open::<Command>(key_expr, bytes)
                    .map_err(|e| e.to_string())
                    .and_then(|c| owns_key(c.header.sender, Some(k)))
                    .map(|_| Some(Message::Wire(bytes.to_vec()))),
            ),
            // Not a key the monitor reads for the run (an id out of range lands here too).
            _ => (&mut rejected.state, "other", Ok(None)),
        };
    match result {
        Ok(m) => Some((topic?, m?)),
        Err(why) => {
            *count += 1;
            note(reasons, kind, &why);
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::wire::{self, Header, Telemetry};
    use std::sync::mpsc;

    const KEY: RunKey = RunKey([2; 16]);
    const LIMITS: Limits = Limits {
        n_agents: 2,
        steps: 20,
    };

    fn state(tick: u64) -> State {
        State {
            header: Header::new(NodeId::World, tick, tick),
            t: tick as f64 * 0.01,
            target: [0.0, 0.0],
            agents: vec![[0.0, 0.0], [1.0, 0.0]],
            velocities: vec![[0.0, 0.0]; 2],
            scales: vec![1.0; 2],
            frames: vec![0.0; 2],
            missed: vec![],
            command_age: vec![0; 2],
            rejected: 0,
            headings: Vec::new(),
            saturated: Vec::new(),
            telemetry: Vec::new(),
            last: tick == LIMITS.steps,
        }
    }

    fn telemetry(k: u32, tick: u64) -> Telemetry {
        Telemetry {
            header: Header::new(NodeId::Agent(k), tick, tick),
            alpha_o: 0.1,
            s_o: 1.0,
            rejected: 0,
            degenerate: 0,
            exclusions: Vec::new(),
        }
    }

    fn ticks(rx: &mpsc::Receiver<(Topic, Message)>) -> Vec<String> {
        rx.try_iter()
            .map(|(topic, m)| match m {
                Message::State(s) => format!("s{}", s.header.tick),
                Message::Telemetry(t) => format!("t{}@{}", t.header.tick, t.header.sender),
                _ => format!("{topic:?}"),
            })
            .collect()
    }

    #[test]
    fn only_fresh_sealed_messages_get_in_in_order_also_before_the_join() {
        let keys = Keys::new("m").unwrap();
        let (tx, rx) = mpsc::channel();
        let intake = Intake::new(keys.clone(), tx, |topic, m| (topic, m));
        let seal = |m: &State| wire::encode(m, &KEY, &keys.state()).unwrap();
        // Before the join: held, then checked in order.
        intake.offer(&keys.state(), &seal(&state(1)));
        intake.offer(&keys.state(), b"junk");
        intake.offer(&keys.state(), &seal(&state(2)));
        assert!(ticks(&rx).is_empty());
        intake.open(KEY, LIMITS);
        assert_eq!(ticks(&rx), ["s1", "s2"]);
        // A replay, a future tick, another run's key, a state moved to a command key.
        intake.offer(&keys.state(), &seal(&state(1)));
        intake.offer(&keys.state(), &seal(&state(21)));
        intake.offer(
            &keys.state(),
            &wire::encode(&state(9), &RunKey([5; 16]), &keys.state()).unwrap(),
        );
        intake.offer(&keys.cmd(0), &seal(&state(9)));
        assert!(ticks(&rx).is_empty());
        // Relayed telemetry: each entry newer than the last of its agent, before its state,
        // which comes without it.
        let relaying = |tick: u64, entries: &[(u32, u64)]| State {
            telemetry: entries.iter().map(|&(k, t)| telemetry(k, t)).collect(),
            ..state(tick)
        };
        intake.offer(
            &keys.state(),
            &seal(&relaying(3, &[(1, 3), (0, 2), (1, 3)])),
        );
        intake.offer(
            &keys.state(),
            &seal(&relaying(4, &[(0, 2), (1, 4), (0, 4)])),
        );
        let (got, states): (Vec<_>, Vec<_>) = rx
            .try_iter()
            .map(|(topic, m)| {
                let label = match &m {
                    Message::State(s) => format!("s{}", s.header.tick),
                    Message::Telemetry(t) => format!("t{}@{}", t.header.tick, t.header.sender),
                    _ => unreachable!(),
                };
                let emptied = matches!(&m, Message::State(s) if s.telemetry.is_empty());
                ((topic, label), emptied)
            })
            .unzip();
        let labels: Vec<_> = got.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(
            labels,
            [
                "t3@agent 1",
                "t2@agent 0",
                "s3",
                "t4@agent 1",
                "t4@agent 0",
                "s4"
            ]
        );
        assert_eq!(got[1].0, Topic::Telemetry(0));
        assert_eq!(states, [false, false, true, false, false, true]);
        assert_eq!(
            intake.rejected(),
            Rejected {
                state: 4,
                telemetry: 2,
                cmd: 1,
                ..Default::default()
            }
        );
    }

    #[test]
    fn a_successor_lets_the_recovered_ticks_in_before_the_live_ones_each_once() {
        let keys = Keys::new("m").unwrap();
        let (tx, rx) = mpsc::channel();
        let intake = Intake::new(keys.clone(), tx, |topic, m| (topic, m));
        let seal = |tick: u64| wire::encode(&state(tick), &KEY, &keys.state()).unwrap();
        // Heard live while it joined: ticks 5 and 6, and junk.
        intake.offer(&keys.state(), &seal(6));
        intake.offer(&keys.state(), b"junk");
        intake.offer(&keys.state(), &seal(5));
        // The world's ring: 2..=5, one forged state among them.
        let forged = wire::encode(&state(4), &RunKey([5; 16]), &keys.state()).unwrap();
        let recovered = vec![seal(2), seal(3), forged, seal(4), seal(5)];
        let span = intake.open_recovering(KEY, LIMITS, recovered);
        assert_eq!(span, Some(TickSpan { first: 2, last: 5 }));
        assert_eq!(ticks(&rx), ["s2", "s3", "s4", "s5", "s6"]);
        // The forged state and the junk are rejected; tick 5, recovered and live, is not.
        assert_eq!(intake.rejected().state, 2);
        intake.offer(&keys.state(), &seal(7));
        assert_eq!(ticks(&rx), ["s7"]);
        // Nothing recovered: no span, the live ones in tick order.
        let (tx, rx) = mpsc::channel();
        let intake = Intake::new(keys.clone(), tx, |topic, m| (topic, m));
        intake.offer(&keys.state(), &seal(9));
        assert_eq!(intake.open_recovering(KEY, LIMITS, Vec::new()), None);
        assert_eq!(ticks(&rx), ["s9"]);
    }
}
