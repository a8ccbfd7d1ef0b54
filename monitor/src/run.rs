//! The monitor's process loop.

use std::io::{BufWriter, Write};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use enclose_core::config::{default_run_dir, Record};
use enclose_core::contracts::report::{InvariantStatus, MonitorCost, Verdict};
use enclose_core::keys::{Keys, Role};
use enclose_core::session::{join_run, watch_world, DefaultRole, Joined};
use enclose_core::wire::NodeId;
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::Wait;

use crate::analysis::Analyzer;
use crate::intake::{Heard, Intake};
use crate::recording::{LivelinessRecord, Recorder};
use crate::report::{status, write_outputs};
use crate::{trajectory, MonitorArgs};

/// The verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Every invariant held over a complete run.
    Pass,
    /// Something did not hold, or the run ended before its last tick.
    Fail,
}

impl Outcome {
    /// The outcome of a verdict.
    pub fn of(verdict: Verdict) -> Self {
        match verdict {
            Verdict::Pass => Outcome::Pass,
            Verdict::Fail => Outcome::Fail,
        }
    }
}

// Most events are `Heard`: the small ones gain nothing from boxing the large one.
#[allow(clippy::large_enum_variant)]
enum Event {
    /// What the intake let in.
    Heard(Heard),
    World(bool),
    Agent(usize, bool),
}

fn z(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// A progress line for people and for the launcher (stdout, not a log). Whoever reads it
/// may go away (a closed pipe): the monitor goes on, it never dies of its own progress.
fn progress(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

fn progress_line(analyzer: &Analyzer, elapsed_secs: f64) -> Option<String> {
    let r = analyzer.last()?;
    let steps = analyzer.config().clock.steps;
    let violated: Vec<String> = analyzer
        .invariants(false)
        .into_iter()
        .filter(|i| i.status == InvariantStatus::Violated)
        .map(|i| i.name)
        .collect();
    Some(format!(
        "tick {}/{} ({:.0}%)  {:.0} ticks/s  s_o {:.6}  alpha_o {:+.6}  gamma_minus {:.3e}  centroid-target {:.3e}  missed {}  {}",
        r.tick,
        steps,
        100.0 * r.tick as f64 / steps as f64,
        analyzer.ticks as f64 / elapsed_secs.max(1e-9),
        r.s_o,
        r.alpha_o,
        r.gamma_minus,
        r.centroid_distance,
        analyzer.health.missed_total(),
        if violated.is_empty() { "all invariants hold".to_string() } else { format!("VIOLATED: {}", violated.join(", ")) }
    ))
}

/// CPU time (user + system) this process has used, s.
fn own_cpu_secs() -> Option<f64> {
    use nix::sys::resource::{getrusage, UsageWho};
    let u = getrusage(UsageWho::RUSAGE_SELF).ok()?;
    let secs = |t: nix::sys::time::TimeVal| t.tv_sec() as f64 + t.tv_usec() as f64 * 1e-6;
    Some(secs(u.user_time()) + secs(u.system_time()))
}

/// What the monitor holds while it watches.
struct Watch {
    analyzer: Analyzer,
    intake: Arc<Intake<Event>>,
    keys: Keys,
    csv: BufWriter<std::fs::File>,
    recorder: Option<Recorder>,
    started: Instant,
}

impl Watch {
    fn record<T: serde::Serialize + schemars::JsonSchema>(
        &mut self,
        topic: &str,
        msg: &T,
    ) -> Result<()> {
        match self.recorder.as_mut() {
            Some(r) => r.record(topic, msg).context("writing recording.mcap"),
            None => Ok(()),
        }
    }

    /// Bring the monitor's own rejection counts up to date.
    fn count_rejected(&mut self) {
        let rejected = self.intake.rejected();
        self.analyzer.health.rejected(rejected);
    }

    /// Take one event; true once the last tick has been seen.
    fn handle(&mut self, event: Event) -> Result<bool> {
        match event {
            Event::Heard(Heard::State(state)) => {
                self.record(&self.keys.state(), &state)?;
                let row = self.analyzer.push(&state);
                trajectory::write_row(&mut self.csv, &row)?;
                return Ok(state.last);
            }
            Event::Heard(Heard::Telemetry(t)) => {
                if let NodeId::Agent(k) = t.header.sender {
                    self.record(&self.keys.telemetry(k as usize), &t)?;
                }
                self.analyzer.telemetry(&t);
            }
            Event::Heard(Heard::Wire(key, bytes)) => {
                if let Some(r) = self.recorder.as_mut() {
                    r.record_raw(&key, &bytes)
                        .context("writing recording.mcap")?;
                }
            }
            Event::Agent(id, present) => {
                let at_secs = self.started.elapsed().as_secs_f64();
                self.record(
                    &self.keys.alive(Role::Agent, id),
                    &LivelinessRecord { present, at_secs },
                )?;
                let tick = self.analyzer.last().map(|r| r.tick);
                self.analyzer.health.liveliness(id, present, at_secs, tick);
                if !present {
                    tracing::warn!(agent_id = id, ?tick, "agent's liveliness token is gone");
                }
            }
            Event::World(_) => {}
        }
        Ok(false)
    }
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
    let (world_tx, agent_tx) = (tx.clone(), tx.clone());
    let intake = Arc::new(Intake::new(keys.clone(), tx, Event::Heard));
    // Subscribe first, so that nothing published after the world sees our token is lost;
    // states that arrive before we know the run's key wait in the intake.
    let feed = |key: String| {
        let intake = intake.clone();
        session
            .declare_subscriber(key)
            .callback(move |s| intake.offer(s.key_expr().as_str(), &s.payload().to_bytes()))
            .wait()
            .map_err(z)
    };
    let _state = feed(keys.state())?;
    let _telemetry = feed(keys.telemetry_all())?;
    let _world = watch_world(&session, &keys, move |present| {
        let _ = world_tx.send(Event::World(present));
    })
    .map_err(z)?;
    let _agents = session
        .liveliness()
        .declare_subscriber(keys.alive_role(Role::Agent))
        .history(true)
        .callback(move |s| {
            if let Some(id) = Keys::trailing_id(s.key_expr().as_str()) {
                let _ = agent_tx.send(Event::Agent(id, s.kind() == SampleKind::Put));
            }
        })
        .wait()
        .map_err(z)?;
    let status_pub = session
        .declare_publisher(keys.monitor_status())
        .encoding(Encoding::APPLICATION_JSON)
        .congestion_control(CongestionControl::Drop)
        .wait()
        .map_err(z)?;
    let joined = join_run(&session, &keys, deadline)?;
    intake.open(joined.run_key(), joined.limits());
    let Joined { manifest, config } = joined;
    let n = config.n_agents();
    let record = args.record.unwrap_or(config.monitor.record);
    // Observations and commands only go into the recording.
    let _wire = if record != Record::All {
        None
    } else {
        Some((feed(keys.obs_all())?, feed(keys.cmd_all())?))
    };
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

    let recorder = if record == Record::None {
        None
    } else {
        Some(Recorder::create(
            &out.join("recording.mcap"),
            &args.swarm,
            &manifest.config_toml,
        )?)
    };
    let started = Instant::now();
    let mut watch = Watch {
        analyzer: Analyzer::new(config.clone()),
        intake: intake.clone(),
        keys: keys.clone(),
        csv,
        recorder,
        started,
    };
    let progress_every = Duration::from_secs_f64(args.progress_secs.max(0.05));
    let status_every =
        (args.status_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / args.status_hz));
    let mut next_progress = started + progress_every;
    let mut next_status = status_every.map(|d| started + d);
    let mut pending: std::collections::VecDeque<Event> = std::collections::VecDeque::new();
    let mut world_gone = false;
    // Across a declared router restart the world's token vanishes for a while. And a
    // liveliness token is not authenticated: the world is gone only when its token is and
    // no genuine state came for the grace (a second at least).
    let grace = Duration::from_secs_f64(enclose_core::faults::world_grace_secs(
        &config.faults,
        config.clock.dt_secs,
    ))
    .max(Duration::from_secs(1));
    let mut world_missing_since: Option<Instant> = None;
    let mut statuses = 0u64;
    loop {
        let wake = next_status.map_or(next_progress, |s| s.min(next_progress));
        let event = match pending.pop_front() {
            Some(e) => Some(e),
            None => match rx.recv_timeout(wake.saturating_duration_since(Instant::now())) {
                Ok(e) => Some(e),
                Err(mpsc::RecvTimeoutError::Timeout) => None,
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            },
        };
        if world_missing_since.is_some_and(|t| t.elapsed() > grace) {
            world_missing_since = None;
            world_gone = true;
            tracing::warn!(
                "the world left before the last tick: its token is gone and nothing came from it for {grace:?}"
            );
            while let Ok(e) = rx.try_recv() {
                pending.push_back(e);
            }
        }
        match event {
            Some(Event::World(false)) => {
                tracing::warn!("the world's token is gone: waiting up to {grace:?} for it");
                world_missing_since = Some(Instant::now());
            }
            Some(Event::World(true)) if world_missing_since.take().is_some() => {
                tracing::info!("the world is back");
            }
            Some(e) => {
                // A genuine state while the token is gone: the world is there.
                if let (Event::Heard(Heard::State(_)), Some(since)) =
                    (&e, world_missing_since.as_mut())
                {
                    *since = Instant::now();
                }
                let last_tick = watch.handle(e)?;
                if last_tick {
                    // The last tick: take what else is already here (telemetry of that
                    // tick may be on its way), then finish.
                    while let Ok(e) = rx.try_recv() {
                        watch.handle(e)?;
                    }
                    break;
                }
            }
            None => {}
        }
        if world_gone && pending.is_empty() {
            break;
        }
        let now = Instant::now();
        if next_status.is_some_and(|s| now >= s) {
            let every = status_every.expect("a status period exists when a status deadline does");
            next_status = Some(now + every);
            watch.count_rejected();
            let now = status(
                &watch.analyzer,
                &args.swarm,
                started.elapsed().as_secs_f64(),
            );
            statuses += 1;
            if let Err(e) = status_pub.put(serde_json::to_string(&now)?).wait() {
                tracing::debug!("publishing the status: {e}");
            }
            watch.record(&keys.monitor_status(), &now)?;
        }
        if now >= next_progress {
            next_progress = now + progress_every;
            if let Some(line) = progress_line(&watch.analyzer, started.elapsed().as_secs_f64()) {
                progress(&line);
            }
        }
    }
    watch.count_rejected();
    let Watch {
        mut analyzer,
        mut csv,
        mut recorder,
        ..
    } = watch;
    analyzer.mark_ended();
    csv.flush()?;
    // One last status, so a follower sees the end: never dropped.
    let last_status = status(&analyzer, &args.swarm, started.elapsed().as_secs_f64());
    if let Err(e) = session
        .put(keys.monitor_status(), serde_json::to_string(&last_status)?)
        .encoding(Encoding::APPLICATION_JSON)
        .congestion_control(CongestionControl::Block)
        .wait()
    {
        tracing::warn!("publishing the last status: {e}");
    }
    let invariants = analyzer.invariants(false);
    let wall = started.elapsed().as_secs_f64();
    let cpu_secs = own_cpu_secs();
    let monitor = MonitorCost {
        status_published: statuses,
        status_hz: statuses as f64 / wall.max(1e-9),
        cpu_secs,
        cpu_share: cpu_secs.map(|c| c / wall.max(1e-9)),
        wall_secs: wall,
    };
    tracing::info!(statuses, status_hz = format!("{:.1}", statuses as f64 / wall.max(1e-9)), cpu_secs = ?cpu_secs, "monitor done");
    let verdict = write_outputs(
        &analyzer,
        &args.swarm,
        &manifest.config_toml,
        &out,
        wall,
        Some(monitor),
    )?;
    if let Some(r) = recorder.take() {
        r.finish().context("finishing recording.mcap")?;
    }
    let report_path = out.join("report.json");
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
        verdict.shout(),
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
    Ok(Outcome::of(verdict))
}
