//! Joining a run: wait for the world's liveliness token, fetch the manifest from its
//! queryable and validate the config it carries, as every process but the world does.

use std::time::{Duration, Instant};

use enclose_core::config::{Config, ConfigError};
use enclose_core::keys::{Keys, Role};
use enclose_core::wire::{self, Limits, Manifest, RunKey};
use zenoh::query::{ConsolidationMode, QueryTarget};
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// A run joined: its manifest and the validated config it carries.
#[derive(Debug, Clone)]
pub struct Joined {
    /// The manifest as served.
    pub manifest: Manifest,
    /// Its config, parsed and validated by the same code as the world's.
    pub config: Config,
}

impl Joined {
    /// What every message of this run is validated against.
    pub fn limits(&self) -> Limits {
        self.config.limits()
    }

    /// The key that seals every message of this run.
    pub fn run_key(&self) -> RunKey {
        self.manifest.run_key
    }
}

/// Join a run: wait for the world's liveliness token (an event, with history, so a world
/// that is already up counts), then fetch the manifest and validate its config.
/// `lowlatency` is whether this process's session uses the low-latency transport
/// ([`crate::session::ZenohArgs::lowlatency`]): if the run's `[transport] lowlatency` differs, joining fails.
/// Zenoh itself does not fail: a link between a low-latency end and a default one opens
/// with the default transport and no QoS, and nothing says so.
pub fn join_run(
    session: &zenoh::Session,
    keys: &Keys,
    deadline: Instant,
    lowlatency: bool,
) -> Result<Joined, ManifestError> {
    let watch = session
        .liveliness()
        .declare_subscriber(keys.alive(Role::World, 0))
        .history(true)
        .wait()
        .map_err(|e| ManifestError::Query(e.to_string()))?;
    loop {
        let wait = deadline.saturating_duration_since(Instant::now());
        match watch.recv_timeout(wait) {
            Ok(Some(sample)) if sample.kind() == SampleKind::Put => break,
            Ok(Some(_)) => continue,
            Ok(None) | Err(_) => {
                return Err(ManifestError::Timeout {
                    key: keys.alive(Role::World, 0),
                    last_problem: "no world liveliness token".into(),
                })
            }
        }
    }
    let manifest = fetch_manifest(session, keys, deadline)?;
    let config = Config::from_toml_str(&manifest.config_toml).map_err(ManifestError::BadConfig)?;
    if config.transport.lowlatency != lowlatency {
        return Err(ManifestError::Lowlatency {
            run: config.transport.lowlatency,
        });
    }
    Ok(Joined { manifest, config })
}

/// Fetch the run's manifest from the world's queryable, retrying until `deadline` (the
/// world may not be up yet). Each attempt waits at most one second for the replies; if two
/// processes answer with different manifests (two worlds on one swarm name, or an
/// impostor), that is an error rather than a guess.
pub fn fetch_manifest(
    session: &zenoh::Session,
    keys: &Keys,
    deadline: Instant,
) -> Result<Manifest, ManifestError> {
    let mut last_problem = String::from("no reply");
    loop {
        let remaining = deadline.saturating_duration_since(Instant::now());
        if remaining.is_zero() {
            return Err(ManifestError::Timeout {
                key: keys.manifest(),
                last_problem,
            });
        }
        let replies = session
            .get(keys.manifest())
            .target(QueryTarget::All)
            .consolidation(ConsolidationMode::None)
            .timeout(remaining.min(Duration::from_secs(1)))
            .wait()
            .map_err(|e| ManifestError::Query(e.to_string()))?;
        let started = Instant::now();
        let mut found: Option<Manifest> = None;
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => match wire::decode_manifest(&sample.payload().to_bytes()) {
                    Ok(m) => match &found {
                        Some(f) if !same_run(f, &m) => {
                            return Err(ManifestError::TwoWorlds {
                                key: keys.manifest(),
                            })
                        }
                        Some(_) => {}
                        None => found = Some(m),
                    },
                    Err(e) => last_problem = format!("bad manifest: {e}"),
                },
                Err(e) => last_problem = format!("error reply: {:?}", e.payload().to_bytes()),
            }
        }
        if let Some(m) = found {
            return Ok(m);
        }
        // No queryable yet: the query returned at once. Do not spin.
        if started.elapsed() < Duration::from_millis(100) {
            std::thread::sleep(
                Duration::from_millis(100).min(deadline.saturating_duration_since(Instant::now())),
            );
        }
    }
}

/// Two manifest replies describe the same run (the tick they were served at may differ).
fn same_run(a: &Manifest, b: &Manifest) -> bool {
    a.run_key == b.run_key
        && a.swarm == b.swarm
        && a.n_agents == b.n_agents
        && a.config_toml == b.config_toml
}

/// Why the manifest could not be had.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// Nobody answered in time.
    #[error("nothing on {key} before the deadline ({last_problem}): is the world running, with the same --swarm, reachable at the endpoint given?")]
    Timeout {
        /// Key queried.
        key: String,
        /// The last thing that went wrong.
        last_problem: String,
    },
    /// The query itself failed.
    #[error("querying the manifest: {0}")]
    Query(String),
    /// Two different manifests answered.
    #[error("two processes answer {key} with different runs: two worlds share this swarm name (give each run its own --swarm)")]
    TwoWorlds {
        /// Key queried.
        key: String,
    },
    /// The manifest's config does not validate (a world of another version?).
    #[error("the world's manifest holds an invalid config: {0}")]
    BadConfig(ConfigError),
    /// This process's `--lowlatency` differs from the run's `[transport] lowlatency`.
    #[error("{}", lowlatency_mismatch(*run))]
    Lowlatency {
        /// The run's `[transport] lowlatency` (this process has the other value).
        run: bool,
    },
}

fn lowlatency_mismatch(run: bool) -> &'static str {
    if run {
        "the run uses Zenoh's low-latency transport (`[transport] lowlatency = true` in its config) and this process was started without `--lowlatency`: start it with `--lowlatency` (or ENCLOSE_LOWLATENCY=true)"
    } else {
        "this process was started with `--lowlatency` and the run does not use the low-latency transport (its config has no `[transport] lowlatency = true`): drop `--lowlatency`, or set `lowlatency = true` under `[transport]` in the config and give `--lowlatency` to every process"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lowlatency_mismatch_names_the_flag_and_the_config_key() {
        for run in [true, false] {
            let e = ManifestError::Lowlatency { run }.to_string();
            assert!(e.contains("--lowlatency"), "{e}");
            assert!(e.contains("[transport]"), "{e}");
        }
    }
}
