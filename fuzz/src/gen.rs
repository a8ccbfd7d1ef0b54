//! Structured inputs: valid messages of every type with random contents, and the same
//! messages with one field made invalid.

use enclose_core::contracts::status::{AgentNow, Status};
use enclose_core::wire::{
    Command, Exclusion, Header, Limits, Manifest, NodeId, Observation, Report, RunKey, State,
    Telemetry, RELAYED_PER_AGENT,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A finite number of any magnitude the wire may carry.
fn num(rng: &mut ChaCha8Rng) -> f64 {
    match rng.random_range(0..4) {
        0 => 0.0,
        1 => rng.random_range(-1.0..1.0),
        2 => rng.random_range(-1e6..1e6),
        _ => {
            f64::from_bits(rng.random::<u64>() & !(0x7ff << 52))
                * if rng.random() { 1.0 } else { -1.0 }
        }
    }
}

fn point(rng: &mut ChaCha8Rng) -> [f64; 2] {
    [num(rng), num(rng)]
}

fn tick(rng: &mut ChaCha8Rng, limits: &Limits) -> u64 {
    match rng.random_range(0..4) {
        0 => 0,
        1 => limits.steps,
        _ => rng.random_range(0..=limits.steps),
    }
}

fn header(rng: &mut ChaCha8Rng, sender: NodeId, tick: u64) -> Header {
    let seq = if rng.random() {
        rng.random()
    } else {
        rng.random_range(0..1000)
    };
    Header::new(sender, tick, seq)
}

fn agent(rng: &mut ChaCha8Rng, limits: &Limits) -> NodeId {
    NodeId::Agent(rng.random_range(0..limits.n_agents as u32))
}

/// A valid observation.
pub fn observation(rng: &mut ChaCha8Rng, limits: &Limits) -> Observation {
    let t = tick(rng, limits);
    // Half the time a partial view (`[sensing] range` and the like): some agents, by id.
    let seen: Option<Vec<u32>> = rng.random_bool(0.5).then(|| {
        let ids: Vec<u32> = (0..limits.n_agents as u32)
            .filter(|_| rng.random_bool(0.5))
            .collect();
        if ids.is_empty() {
            vec![rng.random_range(0..limits.n_agents as u32)]
        } else {
            ids
        }
    });
    let entries = seen.as_ref().map_or(limits.n_agents, Vec::len);
    Observation {
        header: header(rng, NodeId::World, t),
        agents: (0..entries).map(|_| point(rng)).collect(),
        seen,
        target: point(rng),
        last: t == limits.steps,
    }
}

/// Valid exclusions at tick `t`: some agents, sorted, each once, at ticks up to `t`.
fn exclusions(rng: &mut ChaCha8Rng, limits: &Limits, t: u64) -> Vec<Exclusion> {
    if rng.random_bool(0.5) {
        return Vec::new();
    }
    let mut e = Vec::new();
    for agent in 0..limits.n_agents as u32 {
        if rng.random_bool(0.3) {
            e.push(Exclusion {
                agent,
                tick: rng.random_range(0..=t),
            });
        }
    }
    e
}

/// Exclusions made invalid one way: too many, unsorted or repeated, an id out of range, or
/// a tick after the report's `t`.
fn spoil_exclusions(rng: &mut ChaCha8Rng, limits: &Limits, t: u64, e: &mut Vec<Exclusion>) {
    let n = limits.n_agents as u32;
    let any = |rng: &mut ChaCha8Rng| Exclusion {
        agent: rng.random_range(0..n),
        tick: rng.random_range(0..=t),
    };
    match rng.random_range(0..4) {
        0 => {
            *e = (0..=n)
                .map(|agent| Exclusion {
                    agent: agent % n,
                    tick: t,
                })
                .collect()
        }
        1 => {
            // Repeated: an empty list gets one entry twice, so it is never left valid.
            let x = e.first().copied().unwrap_or_else(|| any(rng));
            e.insert(0, x);
            if e.len() == 1 {
                e.push(x);
            }
        }
        2 => e.push(Exclusion {
            agent: n + rng.random_range(0..1000),
            tick: t,
        }),
        _ => e.push(Exclusion {
            agent: n - 1,
            tick: t + 1 + rng.random_range(0..1000),
        }),
    }
}

/// A valid command from agent `k`.
pub fn command(rng: &mut ChaCha8Rng, limits: &Limits, k: u32) -> Command {
    let t = tick(rng, limits);
    Command {
        header: header(rng, NodeId::Agent(k), t),
        velocity: point(rng),
        report: rng.random_bool(0.8).then(|| Report {
            alpha_o: num(rng),
            s_o: num(rng),
            rejected: rng.random(),
            degenerate: rng.random_range(0..10),
            exclusions: exclusions(rng, limits, t),
        }),
    }
}

/// Valid telemetry from agent `k`, as a state relays it.
pub fn telemetry(rng: &mut ChaCha8Rng, limits: &Limits, k: u32) -> Telemetry {
    let t = tick(rng, limits);
    Telemetry {
        header: header(rng, NodeId::Agent(k), t),
        alpha_o: num(rng),
        s_o: num(rng),
        rejected: rng.random(),
        degenerate: rng.random_range(0..10),
        exclusions: exclusions(rng, limits, t),
    }
}

/// A valid state.
pub fn state(rng: &mut ChaCha8Rng, limits: &Limits) -> State {
    let n = limits.n_agents;
    let t = tick(rng, limits);
    State {
        header: header(rng, NodeId::World, t),
        t: num(rng),
        target: point(rng),
        agents: (0..n).map(|_| point(rng)).collect(),
        velocities: (0..n).map(|_| point(rng)).collect(),
        scales: (0..n).map(|_| num(rng)).collect(),
        frames: (0..n).map(|_| num(rng)).collect(),
        missed: (0..rng.random_range(0..=n))
            .map(|_| rng.random_range(0..n as u32))
            .collect(),
        command_age: (0..n).map(|_| rng.random_range(0..5)).collect(),
        rejected: rng.random(),
        headings: if rng.random() {
            (0..n).map(|_| num(rng)).collect()
        } else {
            Vec::new()
        },
        saturated: (0..rng.random_range(0..=n))
            .map(|_| rng.random_range(0..n as u32))
            .collect(),
        telemetry: (0..rng.random_range(0..=RELAYED_PER_AGENT * n))
            .map(|_| {
                let k = rng.random_range(0..n as u32);
                telemetry(rng, limits, k)
            })
            .collect(),
        last: t == limits.steps,
    }
}

/// A valid manifest.
pub fn manifest(rng: &mut ChaCha8Rng, limits: &Limits) -> Manifest {
    let text: String = (0..rng.random_range(0..300))
        .map(|_| char::from(rng.random_range(0x20u8..0x7f)))
        .collect();
    let tick = rng.random();
    Manifest {
        header: header(rng, NodeId::World, tick),
        swarm: "fuzz".into(),
        n_agents: limits.n_agents as u32,
        config_toml: text,
        run_key: RunKey(rng.random()),
    }
}

/// One field of a message made invalid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Invalid {
    /// A NaN or an infinity somewhere.
    NotFinite,
    /// A tick after the run's last.
    LateTick,
    /// The `last` flag on the wrong tick.
    LastFlag,
    /// Another sender.
    Sender,
    /// A vector of the wrong length.
    Length,
}

/// Draw a way to make a message invalid.
pub fn invalid(rng: &mut ChaCha8Rng) -> Invalid {
    match rng.random_range(0..5) {
        0 => Invalid::NotFinite,
        1 => Invalid::LateTick,
        2 => Invalid::LastFlag,
        3 => Invalid::Sender,
        _ => Invalid::Length,
    }
}

fn bad_number(rng: &mut ChaCha8Rng) -> f64 {
    [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][rng.random_range(0..3)]
}

fn late(h: &mut Header, rng: &mut ChaCha8Rng, limits: &Limits) {
    h.tick = if rng.random() {
        u64::MAX
    } else {
        limits.steps + rng.random_range(1..1000)
    };
}

/// An observation that must be rejected.
pub fn bad_observation(rng: &mut ChaCha8Rng, limits: &Limits, how: Invalid) -> Observation {
    let mut m = observation(rng, limits);
    match how {
        Invalid::NotFinite => {
            let i = rng.random_range(0..m.agents.len());
            m.agents[i][rng.random_range(0..2)] = bad_number(rng);
        }
        Invalid::LateTick => late(&mut m.header, rng, limits),
        Invalid::LastFlag => m.last = !m.last,
        Invalid::Sender => {
            m.header.sender = if rng.random() {
                agent(rng, limits)
            } else {
                NodeId::Monitor
            }
        }
        Invalid::Length => match m.seen.as_mut() {
            // A partial view whose ids are out of order, out of the run, or one too many.
            Some(ids) => match rng.random_range(0..3) {
                0 if ids.len() > 1 => ids.swap(0, 1),
                1 => *ids.last_mut().expect("a view has an id") = limits.n_agents as u32,
                _ => ids.push(0),
            },
            None => {
                if rng.random() && !m.agents.is_empty() {
                    m.agents.pop();
                } else {
                    m.agents.push(point(rng));
                }
            }
        },
    }
    m
}

/// A command from agent `k` that must be rejected (`Sender`: an id out of range).
pub fn bad_command(rng: &mut ChaCha8Rng, limits: &Limits, k: u32, how: Invalid) -> Command {
    let mut m = command(rng, limits, k);
    let t = m.header.tick;
    match how {
        Invalid::Length if m.report.is_some() && rng.random() => {
            let r = m.report.as_mut().expect("checked");
            spoil_exclusions(rng, limits, t, &mut r.exclusions);
        }
        Invalid::NotFinite | Invalid::Length | Invalid::LastFlag => match &mut m.report {
            Some(r) if rng.random() => {
                if rng.random() {
                    r.alpha_o = bad_number(rng)
                } else {
                    r.s_o = bad_number(rng)
                }
            }
            _ => m.velocity[rng.random_range(0..2)] = bad_number(rng),
        },
        Invalid::LateTick => late(&mut m.header, rng, limits),
        Invalid::Sender => {
            m.header.sender = match rng.random_range(0..3) {
                0 => NodeId::World,
                1 => NodeId::Monitor,
                _ => NodeId::Agent(limits.n_agents as u32 + rng.random_range(0..1000)),
            }
        }
    }
    m
}

/// Telemetry from agent `k` that a state must not relay.
fn bad_telemetry(rng: &mut ChaCha8Rng, limits: &Limits, k: u32, how: Invalid) -> Telemetry {
    let mut m = telemetry(rng, limits, k);
    match how {
        Invalid::Length if rng.random() => {
            let t = m.header.tick;
            spoil_exclusions(rng, limits, t, &mut m.exclusions);
        }
        Invalid::NotFinite | Invalid::Length | Invalid::LastFlag => {
            if rng.random() {
                m.alpha_o = bad_number(rng)
            } else {
                m.s_o = bad_number(rng)
            }
        }
        Invalid::LateTick => late(&mut m.header, rng, limits),
        Invalid::Sender => m.header.sender = NodeId::Agent(limits.n_agents as u32 + 1),
    }
    m
}

/// A state whose relayed telemetry must make it rejected: one bad entry, or too many.
fn bad_relay(rng: &mut ChaCha8Rng, limits: &Limits, how: Invalid, m: &mut State) {
    let k = rng.random_range(0..limits.n_agents as u32);
    match how {
        Invalid::Length => {
            let max = RELAYED_PER_AGENT * limits.n_agents;
            while m.telemetry.len() <= max {
                m.telemetry.push(telemetry(rng, limits, k));
            }
        }
        _ => {
            let at = rng.random_range(0..=m.telemetry.len());
            m.telemetry.insert(at, bad_telemetry(rng, limits, k, how));
        }
    }
}

/// A state that must be rejected.
pub fn bad_state(rng: &mut ChaCha8Rng, limits: &Limits, how: Invalid) -> State {
    let mut m = state(rng, limits);
    let n = limits.n_agents;
    if how != Invalid::LastFlag && rng.random_bool(0.25) {
        bad_relay(rng, limits, how, &mut m);
        return m;
    }
    match how {
        Invalid::NotFinite => match rng.random_range(0..5) {
            0 => m.t = bad_number(rng),
            1 => m.velocities[rng.random_range(0..n)][1] = bad_number(rng),
            2 => m.scales[rng.random_range(0..n)] = bad_number(rng),
            3 => m.headings = (0..n).map(|_| bad_number(rng)).collect(),
            _ => m.frames[rng.random_range(0..n)] = bad_number(rng),
        },
        Invalid::LateTick => late(&mut m.header, rng, limits),
        Invalid::LastFlag => m.last = !m.last,
        Invalid::Sender => m.header.sender = agent(rng, limits),
        Invalid::Length => match rng.random_range(0..5) {
            0 => m.scales.push(1.0),
            1 => {
                m.command_age.pop();
            }
            2 => m.headings = vec![0.0; n + 1],
            3 => m.saturated.push(n as u32 + rng.random_range(0..10)),
            _ => m.missed.push(n as u32 + rng.random_range(0..10)),
        },
    }
    m
}

/// A JSON external target position, valid or not: `(text, whether it is valid)`.
pub fn target_json(rng: &mut ChaCha8Rng) -> (String, bool) {
    let (x, y) = (num(rng), num(rng));
    match rng.random_range(0..6) {
        0 => (format!("[{x:?}, {y:?}]"), true),
        1 => (format!("{{\"x\": {x:?}, \"y\": {y:?}}}"), true),
        2 => (format!("[{x:?}]"), false),
        3 => (format!("[{x:?}, {y:?}, 1]"), false),
        4 => ("[1e999, 0]".into(), false),
        _ => (format!("{{\"x\": {x:?}}}"), false),
    }
}

/// A status like `base` with random contents: any tick, any number of agents, any values.
pub fn status(rng: &mut ChaCha8Rng, base: &Status) -> Status {
    let mut s = base.clone();
    s.tick = rng.random::<bool>().then(|| rng.random_range(0..=s.steps));
    s.ticks_seen = rng.random();
    s.ticks_per_sec = num(rng);
    s.complete = rng.random();
    s.all_hold = rng.random();
    s.s_o = rng.random::<bool>().then(|| num(rng));
    s.gamma = rng.random::<bool>().then(|| num(rng));
    for i in &mut s.invariants {
        i.current = num(rng);
        i.min_margin = if rng.random() { f64::NAN } else { num(rng) };
    }
    let template = base.agents.first().cloned();
    if let Some(a) = template {
        let n = rng.random_range(0..64);
        s.agents = (0..n)
            .map(|id| AgentNow {
                id,
                alive: rng.random::<bool>().then(|| rng.random()),
                telemetry: rng.random(),
                missed_commands: rng.random_range(0..1000),
                ..a.clone()
            })
            .collect();
    }
    s
}

/// The JSON of a status made invalid in one place: a field removed, a count negative, a
/// number given as a string, or not an object at all.
pub fn bad_status_json(rng: &mut ChaCha8Rng, json: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(json);
    let bad = match rng.random_range(0..4) {
        0 => text.replacen("\"swarm\":", "\"swam\":", 1),
        1 => text.replacen("\"steps\":", "\"steps\":-", 1),
        2 => text.replacen("\"complete\":", "\"complete\":\"yes\",\"x\":", 1),
        _ => format!("[{text}]"),
    };
    bad.into_bytes()
}
