//! `enclose replay recording.mcap`: run the monitor's analysis again over a recording and
//! write the same report, trajectory and plots.

use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{bail, Context, Result};
use enclose_core::config::Config;
use enclose_core::keys::Keys;
use enclose_core::wire::{Limits, Message, State, Telemetry};

use crate::analysis::Analyzer;
use crate::recording::{LivelinessRecord, METADATA_NAME};
use crate::report::write_outputs;
use crate::run::Outcome;
use crate::trajectory;

/// Replay `recording` into `out`.
pub fn replay(recording: &Path, out: &Path) -> Result<Outcome> {
    let bytes =
        std::fs::read(recording).with_context(|| format!("reading {}", recording.display()))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!(
            "{} is not an MCAP file (it does not start with the MCAP magic bytes)",
            recording.display()
        );
    }
    // The run's config is in a metadata record, outside the chunks.
    let mut meta: Option<(String, String)> = None;
    let records = mcap::read::LinearReader::new(&bytes)
        .with_context(|| format!("{} is not an MCAP file", recording.display()))?;
    for record in records {
        if let mcap::records::Record::Metadata(m) =
            record.with_context(|| format!("reading {}", recording.display()))?
        {
            if m.name == METADATA_NAME {
                let swarm = m.metadata.get("swarm").cloned().unwrap_or_default();
                let toml = m
                    .metadata
                    .get("config_toml")
                    .cloned()
                    .context("the recording's metadata has no config")?;
                meta = Some((swarm, toml));
            }
        }
    }
    let Some((swarm, toml)) = meta else {
        bail!(
            "{} holds no enclose run (no `{METADATA_NAME}` metadata)",
            recording.display()
        )
    };
    let config = Config::from_toml_str(&toml).context("the recording's config")?;
    let limits = Limits::of(&config);
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let csv_path = out.join("trajectory.csv");
    let mut csv = BufWriter::new(
        std::fs::File::create(&csv_path)
            .with_context(|| format!("creating {}", csv_path.display()))?,
    );
    writeln!(csv, "{}", trajectory::header(config.n_agents()))?;
    let mut analyzer = Analyzer::new(config);
    // Messages in the order the monitor processed them.
    for message in mcap::MessageStream::new(&bytes)? {
        let message = message.with_context(|| format!("reading {}", recording.display()))?;
        let topic = message.channel.topic.as_str();
        let data = &message.data;
        if topic.ends_with("/state") {
            let state: State = parse(data, &limits)?;
            let row = analyzer.push(&state);
            trajectory::write_row(&mut csv, &row)?;
        } else if topic.contains("/telemetry/") {
            let t: Telemetry = parse(data, &limits)?;
            analyzer.telemetry(&t);
        } else if topic.contains("/alive/agent/") {
            let l: LivelinessRecord = serde_json::from_slice(data)?;
            if let Some(id) = Keys::trailing_id(topic) {
                let tick = analyzer.last().map(|r| r.tick);
                analyzer.health.liveliness(id, l.present, l.at_secs, tick);
            }
        }
    }
    csv.flush()?;
    analyzer.mark_ended();
    let verdict = write_outputs(&analyzer, &swarm, &toml, out, 0.0, None)?;
    Ok(Outcome::of(verdict))
}

/// A recorded wire message: JSON, validated as the live monitor validated it.
fn parse<M: Message>(data: &[u8], limits: &Limits) -> Result<M> {
    let m: M = serde_json::from_slice(data)
        .with_context(|| format!("a recorded {} is not valid JSON", M::KIND))?;
    m.check(limits)
        .with_context(|| format!("a recorded {} is invalid", M::KIND))?;
    Ok(m)
}
