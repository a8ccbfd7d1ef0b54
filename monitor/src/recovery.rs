//! A monitor that takes over from one that died (`enclose-monitor --successor`, which the
//! launcher passes to the monitor it starts in a dead one's place): it asks the world for
//! the states it still keeps (`enclose/<swarm>/recent/state`, the world's ring of its last
//! `[monitor] recovery_ticks` states), and its intake lets them in before the live ones
//! ([`crate::intake::Intake::open_recovering`]). The predecessor's analysis died with it,
//! so the successor's report is the run's only one: it covers the run from the oldest
//! state recovered, and names the ticks before it as lost ([`Takeover`](enclose_core::contracts::report::Takeover)).

use std::time::Duration;

use anyhow::Result;
use enclose_core::keys::Keys;
use enclose_node::join::Joined;
use enclose_node::ZenohError;
use zenoh::query::ConsolidationMode;
use zenoh::{Session, Wait};

use crate::intake::Intake;
use crate::takeover::Recovery;

/// How long a successor waits for the world's recent states.
pub const RECOVERY_TIMEOUT: Duration = Duration::from_secs(5);

/// The world's recent states, oldest first, as their bytes (checked by the intake, not
/// here): every reply to one query, or none if the world did not answer in `timeout`.
pub fn ask_for_recent_states(
    session: &Session,
    keys: &Keys,
    timeout: Duration,
) -> Result<Vec<Vec<u8>>> {
    let (tx, rx) = std::sync::mpsc::channel();
    // Every reply is on the same key: the default consolidation would keep only the last.
    session
        .get(keys.recent_states())
        .consolidation(ConsolidationMode::None)
        .timeout(timeout)
        .callback(move |reply| {
            if let Ok(sample) = reply.result() {
                let _ = tx.send(sample.payload().to_bytes().into_owned());
            }
        })
        .wait()
        .map_err(ZenohError::from)?;
    // The callback, and with it `tx`, is dropped once the query is done or timed out.
    Ok(rx.iter().collect())
}

/// A successor's start: the world's recent states, then what waited, into the intake.
pub fn recover<E>(session: &Session, keys: &Keys, intake: &Intake<E>, joined: &Joined) -> Recovery {
    let states = ask_for_recent_states(session, keys, RECOVERY_TIMEOUT).unwrap_or_else(|e| {
        tracing::warn!("asking the world for its recent states: {e:#}");
        Vec::new()
    });
    let heard = states.len();
    let recovered = intake.open_recovering(joined.run_key(), joined.limits(), states);
    let config = &joined.config;
    let ring_ticks = config.monitor.recovery_ticks(config.clock.dt_secs) as u64;
    tracing::info!(
        heard,
        ?recovered,
        ring_ticks,
        "took over from a monitor that died"
    );
    Recovery {
        ring_ticks,
        recovered,
    }
}
