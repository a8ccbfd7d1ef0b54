//! The one way into the monitor's analysis, live and in replay alike: [`Feed::feed`] takes a
//! message on its topic and hands it, in the order it came, to the analysis
//! ([`Analyzer`]), `trajectory.csv` and `recording.mcap`. The live loop feeds what its
//! intake let in ([`crate::intake`]), the liveliness of the agents and its own status;
//! `enclose replay` feeds what the recording holds, in the order it was recorded, which is
//! this order. So the replayed analysis is the live one by construction.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use enclose_core::contracts::status::Status;
use enclose_core::keys::{Keys, Role, Topic};
use enclose_core::wire::{State, Telemetry};

use crate::analysis::Analyzer;
use crate::foxglove::{self, live::Live, scene, Views};
use crate::recording::{LivelinessRecord, Recorder, RecordingError};
use crate::tick::TickRecord;
use crate::trajectory;

/// One message for the monitor, whichever way it came.
#[derive(Debug, Clone)]
pub enum Message {
    /// The truth of one tick (on `state`).
    State(Box<State>),
    /// One agent's telemetry (on `telemetry/<k>`).
    Telemetry(Telemetry),
    /// An agent's liveliness token came or went (on `alive/agent/<k>`).
    Liveliness(LivelinessRecord),
    /// The monitor's own status (on `monitor/status`): recorded only.
    Status(Box<Status>),
    /// A genuine observation or command as it crossed the wire (on `obs/<k>`, `cmd/<k>`):
    /// recorded only.
    Wire(Vec<u8>),
}

impl Message {
    /// What kind of message, for errors.
    pub fn kind(&self) -> &'static str {
        match self {
            Message::State(_) => "state",
            Message::Telemetry(_) => "telemetry",
            Message::Liveliness(_) => "liveliness",
            Message::Status(_) => "status",
            Message::Wire(_) => "wire message",
        }
    }
}

/// What went wrong feeding the monitor.
#[derive(Debug, thiserror::Error)]
pub enum FeedError {
    /// `trajectory.csv` could not be created or written.
    #[error("writing {}: {source}", path.display())]
    Trajectory {
        path: PathBuf,
        source: std::io::Error,
    },
    /// `recording.mcap` could not be written.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// A message came on a topic that does not carry it.
    #[error("a {kind} on `{key}`, which does not carry one")]
    Misplaced {
        /// The message's kind.
        kind: &'static str,
        /// The key it came on.
        key: String,
    },
}

/// Whether the last tick of the run has been fed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fed {
    /// Not yet.
    More,
    /// The state of the last tick.
    LastTick,
}

/// The analysis, `trajectory.csv` and the recording, fed together.
pub struct Feed {
    analyzer: Analyzer,
    keys: Keys,
    /// `trajectory.csv`, until a write to it fails.
    csv: Option<BufWriter<File>>,
    csv_path: PathBuf,
    /// One row of `trajectory.csv`, written to `csv` whole, so that the file always ends
    /// at the end of a row, even when the monitor is killed.
    row: Vec<u8>,
    recorder: Option<Recorder>,
    /// The Foxglove views of the run, kept with the recording or the live server.
    views: Option<Views>,
    /// The live Foxglove server, if serving.
    live: Option<Live>,
}

impl Feed {
    /// Start `trajectory.csv` at `csv_path` (its header) and feed `analyzer` and
    /// `recorder` (if any) from here.
    pub fn new(
        analyzer: Analyzer,
        keys: Keys,
        csv_path: &Path,
        recorder: Option<Recorder>,
    ) -> Result<Self, FeedError> {
        let csv_error = |source| FeedError::Trajectory {
            path: csv_path.to_path_buf(),
            source,
        };
        let mut csv = BufWriter::new(File::create(csv_path).map_err(csv_error)?);
        let config = analyzer.config();
        let unicycles = config.model.unicycle().is_some();
        writeln!(csv, "{}", trajectory::header(config.n_agents(), unicycles)).map_err(csv_error)?;
        let views = recorder.as_ref().map(|_| Views::new(analyzer.config()));
        Ok(Self {
            views,
            analyzer,
            keys,
            csv: Some(csv),
            csv_path: csv_path.to_path_buf(),
            row: Vec::new(),
            recorder,
            live: None,
        })
    }

    /// Also serve each tick's Foxglove views live on `live`.
    pub fn serve_live(mut self, live: Live) -> Self {
        if self.views.is_none() {
            self.views = Some(Views::new(self.analyzer.config()));
        }
        self.live = Some(live);
        self
    }

    /// The analysis so far.
    pub fn analyzer(&self) -> &Analyzer {
        &self.analyzer
    }

    /// The analysis, to count what does not pass through the feed (the intake's
    /// rejections).
    pub fn analyzer_mut(&mut self) -> &mut Analyzer {
        &mut self.analyzer
    }

    /// Take one message heard on `topic`: record it, then analyse it.
    pub fn feed(&mut self, topic: Topic, message: Message) -> Result<Fed, FeedError> {
        if !carries(topic, &message) {
            return Err(FeedError::Misplaced {
                kind: message.kind(),
                key: key_of(&self.keys, topic),
            });
        }
        if let Some(r) = self.recorder.as_mut() {
            let key = key_of(&self.keys, topic);
            let recorded = match &message {
                Message::State(s) => r.record(&key, s.as_ref()),
                Message::Telemetry(t) => r.record(&key, t),
                Message::Liveliness(l) => r.record(&key, l),
                Message::Status(s) => r.record(&key, s.as_ref()),
                Message::Wire(bytes) => r.record_raw(&key, bytes),
            };
            self.keep_recording(recorded);
        }
        match (topic, message) {
            (_, Message::State(state)) => {
                let row = self.analyzer.push(&state);
                self.write_row(&row);
                let recorded = self.record_views(&row, state.last);
                self.keep_recording(recorded);
                if state.last {
                    return Ok(Fed::LastTick);
                }
            }
            (_, Message::Telemetry(t)) => self.analyzer.telemetry(&t),
            (Topic::Alive(_, id), Message::Liveliness(l)) => {
                let tick = self.analyzer.last().map(|r| r.tick);
                self.analyzer
                    .health
                    .liveliness(id, l.present, l.at_secs, tick);
            }
            // Recorded only.
            _ => {}
        }
        Ok(Fed::More)
    }

    /// A write to the recording failed (a full disk, most likely): stop recording, say so
    /// once with the tick, and go on checking. The verdict does not depend on the recording.
    fn keep_recording(&mut self, recorded: Result<(), RecordingError>) {
        if let Err(e) = recorded {
            self.recorder = None;
            let tick = self.analyzer.last().map_or(0, |r| r.tick);
            tracing::warn!("recording stopped at tick {tick}: {e}; the checks go on");
        }
    }

    /// Append `row` to `trajectory.csv`, whole; a failed write (a full disk) stops the file
    /// there, said once, and the checks go on.
    fn write_row(&mut self, row: &TickRecord) {
        let Some(csv) = self.csv.as_mut() else {
            return;
        };
        self.row.clear();
        let written =
            trajectory::write_row(&mut self.row, row).and_then(|()| csv.write_all(&self.row));
        if let Err(e) = written {
            // What the buffer still holds is dropped unwritten, and what a full disk took
            // of a row is cut off: the file ends with its last whole row.
            if let Some(csv) = self.csv.take() {
                drop(csv.into_parts());
            }
            let cut = trajectory::cut_to_last_row(&self.csv_path);
            tracing::warn!(
                "{} stopped at tick {}: {e}; the checks go on{}",
                self.csv_path.display(),
                row.tick,
                cut.err().map_or(String::new(), |e| format!(
                    " (its last row may be cut: {e})"
                ))
            );
        }
    }

    /// Record the Foxglove views of the tick just analysed and serve them live (with a
    /// recording or a live server only).
    fn record_views(&mut self, row: &TickRecord, last: bool) -> Result<(), RecordingError> {
        let Some(views) = self.views.as_mut() else {
            return Ok(());
        };
        let survivors = self
            .analyzer
            .failover()
            .and_then(|f| f.current())
            .and_then(|s| {
                Some(foxglove::Survivors {
                    excluded: &s.excluded,
                    record: s.analyzer().last()?,
                    pattern: s.analyzer().config().pattern.offsets(),
                })
            });
        let v = views.tick(row, last, &self.analyzer.invariants(false), survivors);
        if let Some(live) = self.live.as_mut() {
            live.publish(&v);
        }
        let Some(recorder) = self.recorder.as_mut() else {
            return Ok(());
        };
        let (name, schema) = (scene::SCENE_UPDATE_NAME, scene::SCENE_UPDATE_SCHEMA);
        recorder.record_well_known(foxglove::SCENE_TOPIC, name, schema, &v.scene)?;
        if let Some(paths) = &v.paths {
            recorder.record_well_known(foxglove::PATHS_TOPIC, name, schema, paths)?;
        }
        recorder.record(foxglove::INVARIANTS_TOPIC, &v.invariants)?;
        Ok(())
    }

    /// The run is over: flush `trajectory.csv`, finish the recording, and give the
    /// analysis back, marked ended. A file that cannot be finished (a full disk) is said,
    /// not fatal: the verdict is the analysis's.
    pub fn finish(self) -> Analyzer {
        let Feed {
            mut analyzer,
            csv,
            csv_path,
            recorder,
            live,
            ..
        } = self;
        if let Some(live) = live {
            live.stop();
        }
        if let Some(Err(e)) = csv.map(|mut c| c.flush()) {
            tracing::warn!("{} could not be finished: {e}", csv_path.display());
        }
        if let Some(Err(e)) = recorder.map(Recorder::finish) {
            tracing::warn!("recording.mcap could not be finished: {e}");
        }
        analyzer.mark_ended();
        analyzer
    }
}

/// Whether `topic` carries messages like `message`.
fn carries(topic: Topic, message: &Message) -> bool {
    matches!(
        (topic, message),
        (Topic::State, Message::State(_))
            | (Topic::Telemetry(_), Message::Telemetry(_))
            | (Topic::Alive(Role::Agent, _), Message::Liveliness(_))
            | (Topic::MonitorStatus, Message::Status(_))
            | (Topic::Obs(_) | Topic::Cmd(_), Message::Wire(_))
    )
}

/// The key expression of `topic`, as recorded.
fn key_of(keys: &Keys, topic: Topic) -> String {
    match topic {
        Topic::Obs(k) => keys.obs(k),
        Topic::Cmd(k) => keys.cmd(k),
        Topic::Telemetry(k) => keys.telemetry(k),
        Topic::State => keys.state(),
        Topic::Manifest => keys.manifest(),
        Topic::Target => keys.target(),
        Topic::MonitorStatus => keys.monitor_status(),
        Topic::Alive(role, k) => keys.alive(role, k),
    }
}
