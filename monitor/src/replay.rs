//! `enclose replay recording.mcap`: run the monitor's analysis again over a recording and
//! write the same report, trajectory and plots. Every recorded message goes, in the
//! recorded order, through the same [`Feed`] the live monitor fed it through.

use std::path::{Path, PathBuf};

use enclose_core::config::{Config, ConfigError};
use enclose_core::keys::{Keys, Role, SwarmNameError, Topic};
use enclose_core::wire::{Limits, Message as WireMessage, State, Telemetry, WireError};

use crate::analysis::Analyzer;
use crate::feed::{Feed, FeedError, Message};
use crate::recording::METADATA_NAME;
use crate::report::{write_outputs, OutputError};
use crate::run::Outcome;
use crate::torn;

/// What went wrong replaying a recording.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording could not be read.
    #[error("reading {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// It is not MCAP.
    #[error("{} is not an MCAP file ({why})", path.display())]
    NotMcap { path: PathBuf, why: String },
    /// It is MCAP, but holds no enclose run.
    #[error("{} holds no enclose run ({why})", path.display())]
    NoRun { path: PathBuf, why: String },
    /// Its config does not validate.
    #[error("the recording's config: {0}")]
    Config(#[from] ConfigError),
    /// Its swarm name is not one.
    #[error("the recording's swarm name: {0}")]
    Swarm(#[from] SwarmNameError),
    /// A recorded message is not what its topic carries.
    #[error("a recorded {kind} on `{topic}` is invalid: {why}")]
    Message {
        /// Its kind.
        kind: &'static str,
        /// Its channel.
        topic: String,
        why: String,
    },
    /// The trajectory could not be written, or a message came on the wrong topic.
    #[error(transparent)]
    Feed(#[from] FeedError),
    /// The report could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Replay `recording` into `out`.
/// What a replay found.
#[derive(Debug)]
pub struct Replayed {
    /// The replayed run's verdict.
    pub outcome: Outcome,
    /// Ticks the replayed report covers.
    pub ticks: u64,
    /// The recording was torn (its monitor was killed): what was kept of it.
    pub torn: Option<TornRecording>,
}

/// A torn recording, read up to its last complete record.
#[derive(Debug)]
pub struct TornRecording {
    /// Bytes kept, of the file's.
    pub kept: usize,
    /// The file's length.
    pub total: usize,
    /// Why it ends where it does.
    pub why: String,
    /// Where the torn original went, if the recording was repaired in place (else why not).
    pub repaired: Result<PathBuf, String>,
}

pub fn replay(recording: &Path, out: &Path) -> Result<Replayed, ReplayError> {
    let path = || recording.to_path_buf();
    let bytes = std::fs::read(recording).map_err(|source| ReplayError::Read {
        path: path(),
        source,
    })?;
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(ReplayError::NotMcap {
            path: path(),
            why: "it does not start with the MCAP magic bytes".into(),
        });
    }
    let (bytes, torn) = readable(recording, bytes);
    let (swarm, toml) = metadata(recording, &bytes)?;
    let config = Config::from_toml_str(&toml)?;
    let keys = Keys::new(&swarm)?;
    let limits = config.limits();
    std::fs::create_dir_all(out).map_err(|source| ReplayError::Read {
        path: out.to_path_buf(),
        source,
    })?;
    let mut feed = Feed::new(
        Analyzer::new(config),
        keys.clone(),
        &out.join("trajectory.csv"),
        None,
    )?;
    // Messages in the order the monitor processed them.
    let messages = mcap::MessageStream::new(&bytes).map_err(|e| ReplayError::NotMcap {
        path: path(),
        why: e.to_string(),
    })?;
    for message in messages {
        let message = message.map_err(|e| ReplayError::NotMcap {
            path: path(),
            why: e.to_string(),
        })?;
        let channel = message.channel.topic.as_str();
        let Some(topic) = keys.topic(channel) else {
            continue;
        };
        if let Some(m) = decode(topic, channel, &message.data, &limits)? {
            feed.feed(topic, m)?;
        }
    }
    let analyzer = feed.finish();
    let report = write_outputs(&analyzer, &swarm, &toml, out, 0.0, None)?;
    Ok(Replayed {
        outcome: Outcome::of(report.verdict),
        ticks: report.ticks,
        torn,
    })
}

/// The recording's bytes as stock readers can read them: a torn recording (its monitor was
/// killed) up to its last complete record with a valid end ([`torn`]), repaired in place
/// when its folder can be written (the original kept as `<file>.torn`).
fn readable(recording: &Path, bytes: Vec<u8>) -> (Vec<u8>, Option<TornRecording>) {
    let torn::Shape::Torn {
        complete,
        total,
        why,
    } = torn::shape(&bytes)
    else {
        return (bytes, None);
    };
    let fixed = torn::repaired(&bytes, complete);
    let repaired = torn::replace_with_repaired(recording, &fixed)
        .map_err(|e| format!("could not repair it in place: {e}"));
    let note = TornRecording {
        kept: complete,
        total,
        why,
        repaired,
    };
    (fixed, Some(note))
}

/// The run's swarm and config, from the metadata record outside the chunks.
fn metadata(recording: &Path, bytes: &[u8]) -> Result<(String, String), ReplayError> {
    let not_mcap = |e: mcap::McapError| ReplayError::NotMcap {
        path: recording.to_path_buf(),
        why: e.to_string(),
    };
    let mut meta = None;
    for record in mcap::read::LinearReader::new(bytes).map_err(not_mcap)? {
        if let mcap::records::Record::Metadata(m) = record.map_err(not_mcap)? {
            if m.name == METADATA_NAME {
                let swarm = m.metadata.get("swarm").cloned().unwrap_or_default();
                let toml = m.metadata.get("config_toml").cloned();
                meta = Some((swarm, toml));
            }
        }
    }
    match meta {
        Some((swarm, Some(toml))) => Ok((swarm, toml)),
        Some((_, None)) => Err(ReplayError::NoRun {
            path: recording.to_path_buf(),
            why: "the recording's metadata has no config".into(),
        }),
        None => Err(ReplayError::NoRun {
            path: recording.to_path_buf(),
            why: format!("no `{METADATA_NAME}` metadata"),
        }),
    }
}

/// A recorded message as the feed takes it, validated as the live monitor validated it;
/// none for a topic the monitor does not take.
fn decode(
    topic: Topic,
    channel: &str,
    data: &[u8],
    limits: &Limits,
) -> Result<Option<Message>, ReplayError> {
    let invalid = |kind: &'static str, why: String| ReplayError::Message {
        kind,
        topic: channel.to_string(),
        why,
    };
    let json = |kind| move |e: serde_json::Error| invalid(kind, format!("not valid JSON: {e}"));
    Ok(Some(match topic {
        Topic::State => Message::State(Box::new(wire::<State>(data, limits, channel)?)),
        Topic::Telemetry(_) => Message::Telemetry(wire::<Telemetry>(data, limits, channel)?),
        Topic::Alive(Role::Agent, _) => {
            Message::Liveliness(serde_json::from_slice(data).map_err(json("liveliness"))?)
        }
        Topic::MonitorStatus => Message::Status(Box::new(
            serde_json::from_slice(data).map_err(json("status"))?,
        )),
        Topic::Obs(_) | Topic::Cmd(_) => Message::Wire(data.to_vec()),
        Topic::Alive(..) | Topic::Manifest | Topic::Target => return Ok(None),
    }))
}

/// A recorded wire message: JSON, checked against the run's limits.
fn wire<M: WireMessage>(data: &[u8], limits: &Limits, channel: &str) -> Result<M, ReplayError> {
    let invalid = |why: String| ReplayError::Message {
        kind: M::KIND,
        topic: channel.to_string(),
        why,
    };
    let m: M = serde_json::from_slice(data).map_err(|e| invalid(format!("not valid JSON: {e}")))?;
    m.within_limits(limits)
        .map_err(|e: WireError| invalid(e.to_string()))?;
    Ok(m)
}
