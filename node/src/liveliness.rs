//! Liveliness: the world's token watched, the world's states followed tick by tick, and how
//! long a process waits for a world whose token went before it concludes the run is over.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use enclose_core::config::Config;
use enclose_core::keys::{Keys, Role};
use enclose_core::wire::{Fresh, Newest, State};
use zenoh::pubsub::Subscriber;
use zenoh::sample::SampleKind;
use zenoh::Wait;

use crate::intake::Seal;
use crate::join::Joined;

/// Call `on_change(true)` when the world's liveliness token appears (or is already there)
/// and `on_change(false)` when it goes, for as long as the returned subscriber lives.
pub fn watch_world<F>(
    session: &zenoh::Session,
    keys: &Keys,
    on_change: F,
) -> zenoh::Result<Subscriber<()>>
where
    F: Fn(bool) + Send + Sync + 'static,
{
    session
        .liveliness()
        .declare_subscriber(keys.alive(Role::World, 0))
        .history(true)
        .callback(move |s| on_change(s.kind() == SampleKind::Put))
        .wait()
}

/// Call `on_tick(tick, last)` for every genuine state the world publishes, in increasing
/// tick order (anything not sealed by this run's world, or not newer than the last state
/// seen, is skipped), for as long as the returned subscriber lives. For processes that act
/// at given ticks (the launcher's process faults, the injector); `joined` gives the key.
pub fn follow_ticks<F>(
    session: &zenoh::Session,
    keys: &Keys,
    joined: &Joined,
    on_tick: F,
) -> zenoh::Result<Subscriber<()>>
where
    F: Fn(u64, bool) + Send + Sync + 'static,
{
    let seal = Seal::new(joined.run_key(), joined.limits());
    let newest = Mutex::new(Newest::default());
    session
        .declare_subscriber(keys.state())
        .callback(move |s| {
            let Ok(state) = seal.open::<State>(s.key_expr().as_str(), &s.payload().to_bytes())
            else {
                return;
            };
            let fresh = newest
                .lock()
                .map(|mut n| n.admit(state.header.tick) == Fresh::New)
                .unwrap_or(false);
            if fresh {
                on_tick(state.header.tick, state.last);
            }
        })
        .wait()
}

/// The shortest wait for a vanished world token: a genuine message in the meantime proves
/// the world is still there (a liveliness token is not authenticated, see ARCHITECTURE.md).
pub const MIN_WORLD_GRACE: Duration = Duration::from_secs(1);

/// How long a process waits for the world after its token went, and since when. Across a
/// declared router restart the token vanishes for a while, and a token is not
/// authenticated: the world has gone only when its token has and nothing genuine came from
/// it for the grace. Agents and the monitor leave on that; the world's token coming back,
/// or a genuine message, keeps them.
#[derive(Debug, Clone)]
pub struct WorldAbsence {
    grace: Duration,
    /// Since when the token is gone, moved on by every genuine message since.
    since: Option<Instant>,
    /// Whose log lines these are (an agent's id; none for the monitor).
    agent_id: Option<usize>,
}

impl WorldAbsence {
    /// The wait of the run `config` describes: long enough to ride out its declared router
    /// restarts ([`enclose_core::faults::world_grace_secs`]), never under [`MIN_WORLD_GRACE`].
    pub fn for_run(config: &Config, agent_id: Option<usize>) -> Self {
        let secs = enclose_core::faults::world_grace_secs(&config.faults, config.clock.dt_secs);
        Self {
            grace: Duration::from_secs_f64(secs).max(MIN_WORLD_GRACE),
            since: None,
            agent_id,
        }
    }

    /// How long the wait is.
    pub fn grace(&self) -> Duration {
        self.grace
    }

    /// Whether the world's token is gone (and the grace not yet run out).
    pub fn is_missing(&self) -> bool {
        self.since.is_some()
    }

    /// The world's token went (`present` false) or came back.
    pub fn token(&mut self, present: bool) {
        let grace = self.grace;
        match (present, self.agent_id) {
            (false, Some(agent_id)) => {
                tracing::warn!(
                    agent_id,
                    "the world's token is gone: waiting up to {grace:?} for it"
                )
            }
            (false, None) => {
                tracing::warn!("the world's token is gone: waiting up to {grace:?} for it")
            }
            (true, _) if self.since.is_none() => {}
            (true, Some(agent_id)) => tracing::info!(agent_id, "the world is back"),
            (true, None) => tracing::info!("the world is back"),
        }
        self.since = (!present).then(Instant::now);
    }

    /// Something genuine came from the world at `at`: while its token is gone, the grace
    /// runs from there.
    pub fn heard(&mut self, at: Instant) {
        if let Some(since) = &mut self.since {
            *since = (*since).max(at);
        }
    }

    /// When the grace runs out, while the token is gone.
    pub fn until(&self) -> Option<Instant> {
        self.since.map(|since| since + self.grace)
    }

    /// Whether the grace has run out at `now`: the world has gone. Said once: the wait is
    /// over after that.
    pub fn expire(&mut self, now: Instant) -> bool {
        let over = self.until().is_some_and(|until| now >= until);
        if over {
            self.since = None;
        }
        over
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn absence(grace_secs: u64) -> WorldAbsence {
        WorldAbsence {
            grace: Duration::from_secs(grace_secs),
            since: None,
            agent_id: Some(0),
        }
    }

    #[test]
    fn the_world_has_gone_once_its_token_has_and_nothing_came_for_the_grace() {
        let mut w = absence(2);
        assert!(
            !w.expire(Instant::now() + Duration::from_secs(60)),
            "a token there"
        );
        w.token(false);
        let since = w.until().unwrap() - Duration::from_secs(2);
        assert!(!w.expire(since + Duration::from_millis(1999)));
        // A genuine message moves the grace on; an older one does not move it back.
        w.heard(since + Duration::from_secs(1));
        w.heard(since);
        assert_eq!(w.until(), Some(since + Duration::from_secs(3)));
        assert!(!w.expire(since + Duration::from_millis(2999)));
        assert!(w.expire(since + Duration::from_secs(3)));
        assert!(!w.is_missing(), "said once");
        assert!(!w.expire(since + Duration::from_secs(9)));
    }

    #[test]
    fn the_token_back_ends_the_wait_and_a_message_without_the_wait_changes_nothing() {
        let mut w = absence(1);
        w.heard(Instant::now());
        assert_eq!(w.until(), None);
        w.token(false);
        assert!(w.is_missing());
        w.token(true);
        assert!(!w.is_missing());
        assert!(!w.expire(Instant::now() + Duration::from_secs(60)));
    }

    #[test]
    fn the_grace_rides_out_declared_router_restarts_and_is_never_under_a_second() {
        use enclose_core::config::fixture::three_agents;
        let quiet = Config::from_toml_str(&three_agents("t", 400)).unwrap();
        assert_eq!(WorldAbsence::for_run(&quiet, None).grace(), MIN_WORLD_GRACE);
        // 0.3 s of restart, plus the 10 s world_grace_secs adds.
        let restart = "[[faults]]\nkind = \"router-restart\"\nstart = 1.0\nduration = 0.3\n";
        let faulty = Config::from_toml_str(&(three_agents("t", 400) + restart)).unwrap();
        let grace = WorldAbsence::for_run(&faulty, Some(1)).grace();
        assert!((grace.as_secs_f64() - 10.3).abs() < 1e-9, "{grace:?}");
    }
}
