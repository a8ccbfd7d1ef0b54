//! The monitor's process loop.

use std::io::{BufWriter, Write};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use enclose_core::config::default_run_dir;
use enclose_core::keys::{Keys, Role};
use enclose_core::session::{join_run, watch_world, DefaultRole, Joined};
use enclose_core::wire::{self, Limits, State, Telemetry};
use zenoh::Wait;

use crate::analysis::Analyzer;
use crate::{trajectory, MonitorArgs};

/// The verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Every invariant held over a complete run.
    Pass,
    /// Something did not hold, or the run ended before its last tick.
    Fail,
}

enum Event {
    State(Vec<u8>),
    Telemetry(Vec<u8>),
    World(bool),
}

fn z(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// A progress line for people and for the launcher (stdout, not a log).
#[allow(clippy::print_stdout)]
fn progress(line: &str) {
    println!("{line}");
    let _ = std::io::stdout().flush();
}

/// Watch one run to its end and write the report.
pub fn run_monitor(args: &MonitorArgs) -> Result<Outcome> {
    let keys = Keys::new(&args.swarm)?;
    let wait = Duration::from_secs_f64(args.wait_world.max(0.1));
    let deadline = Instant::now() + wait;
    let session = args
        .zenoh
        .open(DefaultRole::Connector, wait)
        .context("opening the monitor's Zenoh session")?;
    let (tx, rx) = mpsc::channel();
    let (state_tx, telemetry_tx, world_tx) = (tx.clone(), tx.clone(), tx);
    // Subscribe first, so that nothing published after the world sees our token is lost.
    let _state = session
        .declare_subscriber(keys.state())
        .callback(move |s| {
            let _ = state_tx.send(Event::State(s.payload().to_bytes().into_owned()));
        })
        .wait()
        .map_err(z)?;
    let _telemetry = session
        .declare_subscriber(keys.telemetry_all())
        .callback(move |s| {
            let _ = telemetry_tx.send(Event::Telemetry(s.payload().to_bytes().into_owned()));
        })
        .wait()
        .map_err(z)?;
    let _world = watch_world(&session, &keys, move |present| {
        let _ = world_tx.send(Event::World(present));
    })
    .map_err(z)?;
    // States that arrive before we know the config wait in the channel.
    let Joined { manifest, config } = join_run(&session, &keys, deadline)?;
    let n = config.n_agents();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&args.swarm, std::time::SystemTime::now()));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("config.toml"), &manifest.config_toml)
        .context("writing config.toml")?;
    let csv_path = out.join("trajectory.csv");
    let mut csv = BufWriter::new(
        std::fs::File::create(&csv_path)
            .with_context(|| format!("creating {}", csv_path.display()))?,
    );
    writeln!(csv, "{}", trajectory::header(n))?;
    let _token = session
        .liveliness()
        .declare_token(keys.alive(Role::Monitor, 0))
        .wait()
        .map_err(z)?;
    tracing::info!(swarm = %args.swarm, out = %out.display(), "monitor joined");

    let limits = Limits { n_agents: n };
    let mut analyzer = Analyzer::new(config.clone());
    let mut rejected = 0u64;
    let steps = config.clock.steps;
    let every = Duration::from_secs_f64(args.progress_secs.max(0.05));
    let started = Instant::now();
    let mut next_progress = started + every;
    let mut pending: std::collections::VecDeque<Event> = std::collections::VecDeque::new();
    let mut world_gone = false;
    loop {
        let event = match pending.pop_front() {
            Some(e) => Some(e),
            None => {
                match rx.recv_timeout(next_progress.saturating_duration_since(Instant::now())) {
                    Ok(e) => Some(e),
                    Err(mpsc::RecvTimeoutError::Timeout) => None,
                    Err(mpsc::RecvTimeoutError::Disconnected) => break,
                }
            }
        };
        match event {
            Some(Event::State(bytes)) => match wire::decode::<State>(&bytes, &limits) {
                Ok(state) => {
                    let record = analyzer.push(&state);
                    trajectory::write_row(&mut csv, &record)?;
                    if state.last {
                        break;
                    }
                }
                Err(e) => {
                    rejected += 1;
                    tracing::warn!(rejected, "dropped a state message: {e}");
                }
            },
            Some(Event::Telemetry(bytes)) => match wire::decode::<Telemetry>(&bytes, &limits) {
                Ok(t) => analyzer.telemetry(&t),
                Err(e) => {
                    rejected += 1;
                    tracing::warn!(rejected, "dropped a telemetry message: {e}");
                }
            },
            Some(Event::World(false)) => {
                world_gone = true;
                tracing::warn!("the world left before the last tick");
                // Take what the world sent before it left, then stop.
                while let Ok(e) = rx.try_recv() {
                    pending.push_back(e);
                }
            }
            Some(Event::World(true)) => {}
            None => {}
        }
        if world_gone && pending.is_empty() {
            break;
        }
        if Instant::now() >= next_progress {
            next_progress += every;
            if let Some(r) = analyzer.last() {
                let held = analyzer
                    .invariants()
                    .iter()
                    .filter(|i| !i.holds && i.name != "ticks")
                    .map(|i| i.name.clone())
                    .collect::<Vec<_>>();
                progress(&format!(
                    "tick {}/{} ({:.0}%)  {:.0} ticks/s  s_o {:.6}  alpha_o {:+.6}  gamma_minus {:.3e}  centroid-target {:.3e}  missed {}  {}",
                    r.tick,
                    steps,
                    100.0 * r.tick as f64 / steps as f64,
                    analyzer.ticks as f64 / started.elapsed().as_secs_f64(),
                    r.s_o,
                    r.alpha_o,
                    r.gamma_minus,
                    r.centroid_distance,
                    analyzer.missed.iter().sum::<u64>(),
                    if held.is_empty() { "all invariants hold".to_string() } else { format!("VIOLATED: {}", held.join(", ")) }
                ));
            }
        }
    }
    csv.flush()?;
    let invariants = analyzer.invariants();
    let pass = analyzer.complete && invariants.iter().all(|i| i.holds);
    let report = serde_json::json!({
        "verdict": if pass { "pass" } else { "fail" },
        "name": config.name,
        "swarm": args.swarm,
        "law": config.controller.law().name(),
        "mode": format!("{:?}", config.clock.mode).to_lowercase(),
        "n_agents": n,
        "ticks": analyzer.ticks,
        "complete": analyzer.complete,
        "invariants": invariants,
        "summary": analyzer.summary(),
        "transport": {
            "missed_per_agent": analyzer.missed,
            "ticks_with_missed": analyzer.ticks_with_missed,
            "rejected_commands": analyzer.world_rejected,
            "rejected_by_monitor": rejected,
            "telemetry_per_agent": analyzer.telemetry,
            "rejected_observations_per_agent": analyzer.agent_rejected,
            "ticks_missing": analyzer.ticks_missing,
        },
        "wall_secs": started.elapsed().as_secs_f64(),
        "seed": config.sensing.seed,
        "config": manifest.config_toml,
    });
    let report_path = out.join("report.json");
    std::fs::write(&report_path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", report_path.display()))?;
    let failed: Vec<String> = invariants
        .iter()
        .filter(|i| !i.holds)
        .map(|i| {
            format!(
                "{} (measured {:.3e}, tolerance {:.3e})",
                i.name, i.measured, i.tolerance
            )
        })
        .collect();
    progress(&format!(
        "verdict: {}  ticks {}{}  report {}",
        if pass { "PASS" } else { "FAIL" },
        analyzer.ticks,
        if failed.is_empty() {
            String::new()
        } else {
            format!("  failed: {}", failed.join("; "))
        },
        report_path.display()
    ));
    if !analyzer.complete {
        tracing::warn!("the run ended before its last tick");
    }
    drop(_token);
    if let Err(e) = session.close().wait() {
        tracing::debug!("closing the session: {e}");
    }
    Ok(if pass { Outcome::Pass } else { Outcome::Fail })
}
