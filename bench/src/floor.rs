//! The floor: Zenoh's own round trip between two processes with our session settings.
//!
//! Like zenoh's `z_ping`/`z_pong`: the ping side (this process, opened as the world's
//! session is: a peer listening on the run's endpoint, or a client of the router) puts a
//! payload and waits on a FIFO subscriber for the echo; the pong side (a child process,
//! `enclose-bench pong`, a client like an agent) puts every ping back from its subscriber
//! callback. Publishers use `Block`, `DataHigh` and express: the lockstep QoS until 2026-12-20
//! (lockstep observations and commands are batched since; the floor is kept as it was so
//! that its ratios compare across the dates in BENCHMARKS.md).

use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_node::session::{DefaultRole, ZenohArgs};
use enclose_node::ZenohError;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use crate::stats::{dist, Dist};

/// Payload size of a ping, bytes (about a command and a small observation).
pub const PAYLOAD_BYTES: usize = 64;

/// The ping and pong keys of one measurement.
pub fn keys(tag: &str) -> (String, String) {
    (format!("bench/{tag}/ping"), format!("bench/{tag}/pong"))
}

/// A publisher with the lockstep QoS.
fn publisher(session: &zenoh::Session, key: String) -> Result<zenoh::pubsub::Publisher<'static>> {
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .priority(Priority::DataHigh)
        .express(true)
        .wait()
        .map_err(|e| ZenohError::from(e).into())
}

/// The pong side: echo every ping until the ping side's session goes (no ping for
/// `idle`), then exit.
pub fn pong(zenoh: &ZenohArgs, tag: &str, idle: Duration) -> Result<()> {
    let session = zenoh
        .open(DefaultRole::Connector, Duration::from_secs(30))
        .context("opening the pong session")?;
    let (ping_key, pong_key) = keys(tag);
    let publisher = publisher(&session, pong_key)?;
    // Until the first ping, wait longer: the ping side may still be starting.
    let last = std::sync::Arc::new(std::sync::Mutex::new(
        Instant::now() + Duration::from_secs(30),
    ));
    let seen = last.clone();
    let _sub = session
        .declare_subscriber(ping_key)
        .callback(move |sample| {
            if let Err(e) = publisher.put(sample.payload().clone()).wait() {
                tracing::warn!("pong: {e}");
            }
            *seen.lock().expect("pong lock") = Instant::now();
        })
        .wait()
        .map_err(ZenohError::from)?;
    while last.lock().expect("pong lock").elapsed() < idle {
        std::thread::sleep(Duration::from_millis(50));
    }
    session.close().wait().map_err(ZenohError::from)?;
    Ok(())
}

/// The ping side, on an already open session: wait until the pong side answers, warm up,
/// then time `count` round trips. Microseconds.
pub fn ping(session: &zenoh::Session, tag: &str, count: usize) -> Result<(Dist, Vec<f64>)> {
    let (ping_key, pong_key) = keys(tag);
    let publisher = publisher(session, ping_key)?;
    let sub = session
        .declare_subscriber(pong_key)
        .wait()
        .map_err(ZenohError::from)?;
    let payload = vec![0xa5u8; PAYLOAD_BYTES];
    // Until the pong side is there and its subscriber is known: a ping every 20 ms.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        publisher
            .put(payload.clone())
            .wait()
            .map_err(ZenohError::from)?;
        if sub
            .recv_timeout(Duration::from_millis(20))
            .map_err(ZenohError::from)?
            .is_some()
        {
            break;
        }
        if Instant::now() > deadline {
            bail!("no pong within 30 s");
        }
    }
    // Drain echoes of the start-up pings, then warm up.
    std::thread::sleep(Duration::from_millis(50));
    while sub.try_recv().map_err(ZenohError::from)?.is_some() {}
    let once = || -> Result<f64> {
        let t0 = Instant::now();
        publisher
            .put(payload.clone())
            .wait()
            .map_err(ZenohError::from)?;
        match sub
            .recv_timeout(Duration::from_secs(2))
            .map_err(ZenohError::from)?
        {
            Some(_) => Ok(t0.elapsed().as_secs_f64() * 1e6),
            None => bail!("a ping got no pong within 2 s"),
        }
    };
    for _ in 0..count.min(500) / 5 + 20 {
        once()?;
    }
    let mut rtts = Vec::with_capacity(count);
    for _ in 0..count {
        rtts.push(once()?);
    }
    let d = dist(rtts.clone()).context("no round trips")?;
    Ok((d, rtts))
}
