//! enclose-monitor: subscribes to a run's truth (which relays the agents' telemetry),
//! checks the theory's invariants tick by tick, publishes a JSON status about 10 times a second on
//! `enclose/<swarm>/monitor/status`, prints a progress line a second, and at the end writes
//! `trajectory.csv`, `report.json`, `report.md`, `plots.png`, `recording.mcap` and
//! `config.toml`.
//!
//! It is never waited for per tick: it subscribes, and the world only waits for it to be
//! there at start (and to finish its report at the end).
//!
//! A tick's path: Zenoh's callback offers the bytes to the [`intake`] (sealed and fresh, or
//! counted as rejected), which queues `(Topic, Message)`; the loop ([`run`]) hands it to
//! [`feed::Feed::feed`], which records it ([`recording`]) and gives it to
//! [`analysis::Analyzer::push`], a one-way [`pipeline`]: the tick's [`facts`] once, then
//! the declared faults ([`faults`]), with a partial view what each agent saw ([`views`]),
//! and the law's prediction of the step ([`predict`]) decide what the tick is, then every [`observer`] reads both (each invariant of the run,
//! [`invariant`], with its [`track_record::TrackRecord`]; health, series, the summary); the
//! row goes to `trajectory.csv`. `enclose replay` ([`replay`]) feeds a recording through the same
//! [`feed::Feed::feed`]; with a recording the feed also writes each tick's Foxglove views
//! ([`foxglove`]: a `foxglove.SceneUpdate` and the invariants as JSON). [`report`] and [`markdown`] are views of the checks: the live
//! status, `report.json` and `report.md`, as the types of `enclose_core::contracts`.

pub mod analysis;
pub mod claims;
pub mod estimates;
pub mod facts;
pub mod failover;
pub mod faults;
pub mod feed;
#[cfg(test)]
mod fixture;
pub mod foxglove;
pub mod health;
pub mod intake;
pub mod invariant;
pub mod markdown;
pub mod observer;
pub mod off_law;
mod outcome;
pub mod partial_view;
pub mod pipeline;
pub mod plots;
pub mod predict;
mod progress;
pub mod recording;
pub mod recovery;
pub mod replay;
pub mod report;
pub mod saturation;
pub mod series;
pub mod step;
pub mod summary;
pub mod table;
pub mod takeover;
pub mod tick;
pub mod tolerance;
pub mod torn;
pub mod track_record;
pub mod trajectory;
pub mod verdict;
pub mod views;
pub mod words;

pub mod run;

use std::path::PathBuf;

use clap::Parser;
use enclose_node::session::ZenohArgs;

pub use run::{run_monitor, Outcome};

/// Command-line arguments of `enclose-monitor`.
#[derive(Debug, Clone, Parser)]
#[command(
    name = "enclose-monitor",
    version,
    about = "Watches an enclose swarm: checks the invariants live and writes trajectory.csv, report.json, report.md, plots.png, recording.mcap and config.toml."
)]
pub struct MonitorArgs {
    /// Swarm name: every key is under `enclose/<swarm>/`.
    #[arg(long, env = "ENCLOSE_SWARM", default_value = "default")]
    pub swarm: String,
    /// Folder for trajectory.csv, report.json, report.md, plots.png, recording.mcap and
    /// config.toml [default: runs/<swarm>-<UTC time>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// How long to wait for the world at start, s.
    #[arg(long, value_name = "SECS", default_value_t = 60.0, value_parser = enclose_core::args::positive_secs)]
    pub wait_world: f64,
    /// Seconds between progress lines on stdout.
    #[arg(long, value_name = "SECS", default_value_t = 1.0, value_parser = enclose_core::args::positive_secs)]
    pub progress_secs: f64,
    /// What goes into recording.mcap: `all` topics, the `truth` (no observations and
    /// commands), or `none` [default: the config's `monitor.record`, else all].
    #[arg(long, value_name = "LEVEL")]
    pub record: Option<enclose_core::config::Record>,
    /// JSON status messages per second on `enclose/<swarm>/monitor/status` (0: none).
    #[arg(long, value_name = "HZ", default_value_t = 10.0, value_parser = enclose_core::args::rate_hz)]
    pub status_hz: f64,
    /// Serve the run live to Foxglove over its WebSocket protocol at ADDR (HOST:PORT; port
    /// 0 picks a free one, printed at start) [default ADDR: 127.0.0.1:8765, Foxglove's own
    /// "Open connection" default].
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = foxglove::live::DEFAULT_ADDR)]
    pub foxglove: Option<std::net::SocketAddr>,
    /// This monitor takes over from one that died (the launcher says so when it starts one
    /// in a dead one's place): ask the world for the states it still keeps, check them
    /// before the live ones, and say in the report what was recovered and what was lost.
    #[arg(long)]
    pub successor: bool,
    /// Zenoh session settings.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}
