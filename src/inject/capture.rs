//! The genuine messages the injector hears on the keys it targets: the first of each (for
//! replays) and the newest (for mutations).

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use anyhow::Result;
use enclose_core::keys::Keys;
use enclose_core::wire::{Limits, RunKey};
use zenoh::Wait;

use super::aim::{rejected, Aim};

/// Genuine messages heard on each targeted key: the first (for replays) and the newest
/// (for mutations).
#[derive(Debug, Default)]
pub struct Captured {
    /// The first genuine message heard on each key.
    pub first: BTreeMap<Aim, Vec<u8>>,
    /// The newest.
    pub newest: BTreeMap<Aim, Vec<u8>>,
}

/// The injector's open subscriptions.
pub type Subscribers = Vec<zenoh::pubsub::Subscriber<()>>;

/// Subscribe to every targeted key and keep what is genuine (our own messages come back
/// to us too, and must not be taken for genuine ones).
pub fn capture(
    session: &zenoh::Session,
    keys: &Keys,
    key: RunKey,
    limits: Limits,
    targets: &[usize],
) -> Result<(Arc<Mutex<Captured>>, Subscribers)> {
    let captured: Arc<Mutex<Captured>> = Arc::default();
    let mut subscribers = Vec::new();
    let mut aims: Vec<Aim> = targets
        .iter()
        .flat_map(|&k| [Aim::Obs(k), Aim::Cmd(k)])
        .collect();
    aims.push(Aim::State);
    for aim in aims {
        let store = captured.clone();
        let on = aim.key(keys);
        subscribers.push(
            session
                .declare_subscriber(on.clone())
                .callback(move |s| {
                    let bytes = s.payload().to_bytes();
                    if rejected(&bytes, aim, &on, &key, &limits) {
                        return;
                    }
                    if let Ok(mut c) = store.lock() {
                        c.first.entry(aim).or_insert_with(|| bytes.to_vec());
                        c.newest.insert(aim, bytes.into_owned());
                    }
                })
                .wait()
                .map_err(|e| anyhow::anyhow!("{e}"))?,
        );
    }
    Ok((captured, subscribers))
}
