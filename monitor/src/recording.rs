//! `recording.mcap`: every topic of the run as the monitor heard it, in MCAP (the format of
//! ROS 2 bags and Foxglove). Topics are the Zenoh key expressions. The truth, the telemetry,
//! the monitor's status and liveliness are JSON with a JSON Schema per type, so Foxglove can
//! plot any field; observations and commands are the raw postcard bytes as they crossed the
//! wire (encoding [`RAW_ENCODING`], the wire's own schema name), which is cheap and keeps
//! garbage as garbage. The run's config and swarm are in a metadata record named `enclose`, so that `enclose replay` can re-run the analysis.
//!
//! Next to them, for Foxglove with no setup, the scene of each tick as a well-known
//! `foxglove.SceneUpdate` and the invariants as plottable JSON ([`crate::foxglove`]), on
//! `/enclose/...` topics outside the run's key space, which replay skips.
//!
//! Messages are written in the order the monitor processed them, which is the order replay
//! feeds them back: replay reproduces the report.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Message encoding of the raw wire channels: the wire's schema name (`core/src/wire`).
pub const RAW_ENCODING: &str = enclose_core::wire::SCHEMA_NAME;

/// Name of the metadata record with the run's config.
pub const METADATA_NAME: &str = "enclose";

/// A liveliness change, as recorded on `enclose/<swarm>/alive/<role>/<k>`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LivelinessRecord {
    /// Appeared (true) or vanished.
    pub present: bool,
    /// Seconds since the monitor started.
    pub at_secs: f64,
}

/// How often the recording's current chunk is finished and written out, at most: a monitor
/// killed mid-run loses at most this much of its recording ([`crate::torn`] reads the rest).
pub const FLUSH_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

/// Writes `recording.mcap`.
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, u16>,
    sequence: u32,
    buf: Vec<u8>,
    flushed: std::time::Instant,
}

/// What went wrong writing `recording.mcap`.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created.
    #[error("creating {}: {source}", path.display())]
    Create {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    /// MCAP could not write a record.
    #[error("writing recording.mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message could not be put in JSON.
    #[error("writing recording.mcap: {0}")]
    Json(#[from] serde_json::Error),
}

type Result<T> = std::result::Result<T, RecordingError>;

/// The name (`enclose.<Type>`) and JSON Schema of a JSON message type, as recording.mcap and
/// the live Foxglove server declare it.
pub fn json_schema<T: JsonSchema>() -> (String, Vec<u8>) {
    let schema = schemars::schema_for!(T);
    (
        format!("enclose.{}", T::schema_name()),
        schema.as_value().to_string().into_bytes(),
    )
}

impl Recorder {
    /// Create the file and write the run's metadata.
    pub fn create(path: &Path, swarm: &str, config_toml: &str) -> Result<Self> {
        let file = File::create(path).map_err(|source| RecordingError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let mut writer = mcap::Writer::new(BufWriter::new(file))?;
        let metadata = BTreeMap::from([
            ("swarm".to_string(), swarm.to_string()),
            ("config_toml".to_string(), config_toml.to_string()),
            (
                "schema_version".to_string(),
                enclose_core::wire::SCHEMA_VERSION.to_string(),
            ),
        ]);
        writer.write_metadata(&mcap::records::Metadata {
            name: METADATA_NAME.to_string(),
            metadata,
        })?;
        Ok(Self {
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequence: 0,
            buf: Vec::new(),
            flushed: std::time::Instant::now(),
        })
    }

    fn channel<T: JsonSchema>(&mut self, topic: &str) -> Result<u16> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let name = T::schema_name().to_string();
        let schema_id = match self.schemas.get(&name) {
            Some(&id) => id,
            None => {
                let (full_name, schema) = json_schema::<T>();
                let id = self.writer.add_schema(&full_name, "jsonschema", &schema)?;
                self.schemas.insert(name, id);
                id
            }
        };
        let id = self
            .writer
            .add_channel(schema_id, topic, "json", &BTreeMap::new())?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    /// Record one message on `topic`, stamped with the wall clock now.
    pub fn record<T: Serialize + JsonSchema>(&mut self, topic: &str, msg: &T) -> Result<()> {
        let channel_id = self.channel::<T>(topic)?;
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        serde_json::to_writer(&mut buf, msg)?;
        let written = self.write(channel_id, &buf);
        self.buf = buf;
        written
    }

    /// Write one message on a known channel, stamped with the wall clock now.
    fn write(&mut self, channel_id: u16, data: &[u8]) -> Result<()> {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: now,
            publish_time: now,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer.write_to_known_channel(&header, data)?;
        // A finished chunk is complete on disk: a reader of a torn file keeps it.
        if self.flushed.elapsed() >= FLUSH_EVERY {
            self.writer.flush()?;
            self.flushed = std::time::Instant::now();
        }
        Ok(())
    }

    /// Record one message of a well-known Foxglove schema on `topic` (JSON, encoding
    /// `jsonschema`): `schema_name` as Foxglove names it (`foxglove.SceneUpdate`), `schema`
    /// its official JSON Schema.
    pub fn record_well_known<T: Serialize>(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
        msg: &T,
    ) -> Result<()> {
        let channel_id = match self.channels.get(topic) {
            Some(&id) => id,
            None => {
                let schema_id = match self.schemas.get(schema_name) {
                    Some(&id) => id,
                    None => {
                        let id =
                            self.writer
                                .add_schema(schema_name, "jsonschema", schema.as_bytes())?;
                        self.schemas.insert(schema_name.to_string(), id);
                        id
                    }
                };
                let id = self
                    .writer
                    .add_channel(schema_id, topic, "json", &BTreeMap::new())?;
                self.channels.insert(topic.to_string(), id);
                id
            }
        };
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        serde_json::to_writer(&mut buf, msg)?;
        let written = self.write(channel_id, &buf);
        self.buf = buf;
        written
    }

    /// Record the raw bytes of a wire message (postcard, as it crossed the wire, valid or
    /// not), on a channel without a schema. Observations and commands go this way: cheaper
    /// than JSON, and a malformed message is kept as it was.
    pub fn record_raw(&mut self, topic: &str, bytes: &[u8]) -> Result<()> {
        let channel_id = match self.channels.get(topic) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer
                    .add_channel(0, topic, RAW_ENCODING, &BTreeMap::new())?;
                self.channels.insert(topic.to_string(), id);
                id
            }
        };
        self.write(channel_id, bytes)
    }

    /// Write the summary and close the file.
    pub fn finish(mut self) -> Result<()> {
        self.writer.finish()?;
        Ok(())
    }
}
