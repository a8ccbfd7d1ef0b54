//! The monitor's process loop: join the run, feed what the intake lets in to the [`Feed`]
//! until the last tick, publish the status and a progress line on the way, write the report.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use enclose_core::config::{default_run_dir, Config, Record};
use enclose_core::contracts::report::{MonitorCost, Verdict};
use enclose_core::keys::{Keys, Role, Topic};
use enclose_node::join::{join_run, Joined};
use enclose_node::liveliness::{watch_world, WorldAbsence};
use enclose_node::session::DefaultRole;
use enclose_node::ZenohError;
use zenoh::bytes::Encoding;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::analysis::Analyzer;
use crate::feed::{Fed, Feed, Message};
use crate::foxglove::live::Live;
use crate::intake::Intake;
use crate::progress::{progress, progress_line, verdict_line, Timers};
use crate::recording::{LivelinessRecord, Recorder};
use crate::recovery::recover;
use crate::report::{status, write_outputs};
use crate::MonitorArgs;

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

enum Event {
    /// What the intake let in.
    Heard(Topic, Box<Message>),
    World(bool),
    Agent(usize, bool),
}

/// CPU time (user + system) this process has used, s.
fn own_cpu_secs() -> Option<f64> {
    use nix::sys::resource::{getrusage, UsageWho};
    let u = getrusage(UsageWho::RUSAGE_SELF).ok()?;
    let secs = |t: nix::sys::time::TimeVal| t.tv_sec() as f64 + t.tv_usec() as f64 * 1e-6;
    Some(secs(u.user_time()) + secs(u.system_time()))
}

/// The monitor's Zenoh declarations, kept for as long as it watches.
struct Links {
    subscribers: Vec<Subscriber<()>>,
    status: Publisher<'static>,
}

impl Links {
    /// Subscribe first, so that nothing published after the world sees our token is lost;
    /// states that arrive before we know the run's key wait in the intake.
    fn declare(
        session: &Session,
        keys: &Keys,
        intake: &Arc<Intake<Event>>,
        tx: &mpsc::Sender<Event>,
    ) -> Result<Self> {
        // The agents' telemetry comes relayed in the state.
        let mut subscribers = vec![hear(session, intake, keys.state())?];
        let world_tx = tx.clone();
        subscribers.push(
            watch_world(session, keys, move |present| {
                let _ = world_tx.send(Event::World(present));
            })
            .map_err(ZenohError::from)?,
        );
        let agent_tx = tx.clone();
        subscribers.push(
            session
                .liveliness()
                .declare_subscriber(keys.alive_role(Role::Agent))
                .history(true)
                .callback(move |s| {
                    if let Some(id) = Keys::trailing_id(s.key_expr().as_str()) {
                        let _ = agent_tx.send(Event::Agent(id, s.kind() == SampleKind::Put));
                    }
                })
                .wait()
                .map_err(ZenohError::from)?,
        );
        let status = session
            .declare_publisher(keys.monitor_status())
            .encoding(Encoding::APPLICATION_JSON)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(ZenohError::from)?;
        Ok(Links {
            subscribers,
            status,
        })
    }
}

/// Offer everything heard on `key` to the intake.
fn hear(session: &Session, intake: &Arc<Intake<Event>>, key: String) -> Result<Subscriber<()>> {
    let intake = intake.clone();
    session
        .declare_subscriber(key)
        .callback(move |s| intake.offer(s.key_expr().as_str(), &s.payload().to_bytes()))
        .wait()
        .map_err(|e| ZenohError::from(e).into())
}

/// Watch one run to its end and write the report.
pub fn run_monitor(args: &MonitorArgs) -> Result<Outcome> {
    let keys = Keys::new(&args.swarm)?;
    // First, so that a port in use fails at once, and the URL is known before the run.
    let live = args.foxglove.map(serve_foxglove).transpose()?;
    let wait = Duration::from_secs_f64(args.wait_world.max(0.1));
    let deadline = Instant::now() + wait;
    let session = args
        .zenoh
        .open(DefaultRole::Connector, wait)
        .context("opening the monitor's Zenoh session")?;
    let (tx, rx) = mpsc::channel();
    let intake = Arc::new(Intake::new(keys.clone(), tx.clone(), |topic, m| {
        Event::Heard(topic, Box::new(m))
    }));
    let mut links = Links::declare(&session, &keys, &intake, &tx)?;
    drop(tx);
    let joined = join_run(&session, &keys, deadline, args.zenoh.lowlatency)?;
    let recovery = if args.successor {
        Some(recover(&session, &keys, &intake, &joined))
    } else {
        intake.open(joined.run_key(), joined.limits());
        None
    };
    let Joined { manifest, config } = joined;
    let record = args.record.unwrap_or(config.monitor.record);
    // Observations and commands only go into the recording.
    if record == Record::All {
        links
            .subscribers
            .push(hear(&session, &intake, keys.obs_all())?);
        links
            .subscribers
            .push(hear(&session, &intake, keys.cmd_all())?);
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&args.swarm, std::time::SystemTime::now()));
    let mut feed = open_outputs(
        &out,
        &config,
        &keys,
        record,
        &args.swarm,
        &manifest.config_toml,
    )?;
    if let Some(live) = live {
        feed = feed.serve_live(live);
    }
    if let Some(recovery) = recovery {
        feed.analyzer_mut().took_over(recovery);
    }
    let token = session
        .liveliness()
        .declare_token(keys.alive(Role::Monitor, 0))
        .wait()
        .map_err(ZenohError::from)?;
    tracing::info!(swarm = %args.swarm, out = %out.display(), "monitor joined");
    let mut watch = Watch {
        feed,
        intake,
        status: links.status,
        swarm: args.swarm.clone(),
        started: Instant::now(),
        first_tick: None,
        statuses: 0,
    };
    watch.until_the_end(&rx, args, &config)?;
    let outcome = watch.finish(&session, &keys, &out, &manifest.config_toml)?;
    drop(token);
    enclose_node::shutdown::close(&session);
    Ok(outcome)
}

/// Start the live Foxglove server and say where it is.
fn serve_foxglove(addr: std::net::SocketAddr) -> Result<Live> {
    let live = Live::serve(addr)?;
    progress(&format!(
        "foxglove: serving ws://{} (in Foxglove: Open connection, Foxglove WebSocket, this URL)",
        live.addr()
    ));
    Ok(live)
}

/// Create the run's folder, `config.toml`, and what the feed writes into it.
fn open_outputs(
    out: &Path,
    config: &Config,
    keys: &Keys,
    record: Record,
    swarm: &str,
    config_toml: &str,
) -> Result<Feed> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("config.toml"), config_toml).context("writing config.toml")?;
    let recorder = match record {
        Record::None => None,
        _ => {
            let path = out.join("recording.mcap");
            let earlier = crate::torn::set_aside(&path)
                .with_context(|| format!("setting aside the earlier {}", path.display()))?;
            if let Some((part, torn)) = earlier {
                tracing::info!(
                    part = %part.display(),
                    torn = torn.as_deref().unwrap_or("no"),
                    "an earlier monitor's recording is kept apart"
                );
            }
            match Recorder::create(&path, swarm, config_toml) {
                Ok(r) => Some(r),
                // A full disk: the checks do not need the recording.
                Err(e) => {
                    tracing::warn!("no recording: {e}; the checks go on");
                    None
                }
            }
        }
    };
    Ok(Feed::new(
        Analyzer::new(config.clone()),
        keys.clone(),
        &out.join("trajectory.csv"),
        recorder,
    )?)
}

/// What the monitor holds while it watches.
struct Watch {
    feed: Feed,
    intake: Arc<Intake<Event>>,
    status: Publisher<'static>,
    swarm: String,
    started: Instant,
    /// When the first tick came: the tick rate counts from there, not from the wait for it.
    first_tick: Option<Instant>,
    statuses: u64,
}

impl Watch {
    /// Take events until the last tick has been seen or the world is gone.
    fn until_the_end(
        &mut self,
        rx: &mpsc::Receiver<Event>,
        args: &MonitorArgs,
        config: &Config,
    ) -> Result<()> {
        let mut timers = Timers::new(args, self.started);
        let mut pending: VecDeque<Event> = VecDeque::new();
        let mut world_gone = false;
        // The world is gone only when its token is and no genuine state came for the grace.
        let mut world = WorldAbsence::for_run(config, None);
        loop {
            let event = match pending.pop_front() {
                Some(e) => Some(e),
                None => {
                    match rx.recv_timeout(timers.wake().saturating_duration_since(Instant::now())) {
                        Ok(e) => Some(e),
                        Err(mpsc::RecvTimeoutError::Timeout) => None,
                        Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    }
                }
            };
            if world.expire(Instant::now()) {
                world_gone = true;
                tracing::warn!(
                    "the world left before the last tick: its token is gone and nothing came from it for {:?}",
                    world.grace()
                );
                pending.extend(rx.try_iter());
            }
            match event {
                Some(Event::World(present)) => world.token(present),
                Some(e) => {
                    // A genuine state while the token is gone: the world is there.
                    if matches!(&e, Event::Heard(_, m) if matches!(**m, Message::State(_))) {
                        world.heard(Instant::now());
                    }
                    if self.handle(e)? == Fed::LastTick {
                        // The last state relays the last tick's telemetry: nothing the
                        // analysis needs comes after it; take what is already queued.
                        for e in rx.try_iter() {
                            self.handle(e)?;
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
            if timers.status_due(now) {
                self.publish_status()?;
            }
            if timers.progress_due(now) {
                if let Some(line) = progress_line(self.feed.analyzer(), self.since_first_tick()) {
                    progress(&line);
                }
            }
        }
        Ok(())
    }

    /// Seconds since the first tick came (0 before it).
    fn since_first_tick(&self) -> f64 {
        self.first_tick.map_or(0.0, |t| t.elapsed().as_secs_f64())
    }

    /// Take one event.
    fn handle(&mut self, event: Event) -> Result<Fed> {
        let fed = match event {
            Event::Heard(topic, message) => {
                let fed = self.feed.feed(topic, *message)?;
                if self.first_tick.is_none() && self.feed.analyzer().last().is_some() {
                    self.first_tick = Some(Instant::now());
                }
                fed
            }
            Event::Agent(id, present) => {
                let at_secs = self.started.elapsed().as_secs_f64();
                if !present {
                    let tick = self.feed.analyzer().last().map(|r| r.tick);
                    tracing::warn!(agent_id = id, ?tick, "agent's liveliness token is gone");
                }
                self.feed.feed(
                    Topic::Alive(Role::Agent, id),
                    Message::Liveliness(LivelinessRecord { present, at_secs }),
                )?
            }
            Event::World(_) => Fed::More,
        };
        Ok(fed)
    }

    /// Bring the monitor's own rejection counts up to date.
    fn count_rejected(&mut self) {
        let rejected = self.intake.rejected();
        self.feed.analyzer_mut().health.rejected(rejected);
    }

    /// Publish the status (dropped if the network is busy) and record it.
    fn publish_status(&mut self) -> Result<()> {
        self.count_rejected();
        let status = status(self.feed.analyzer(), &self.swarm, self.since_first_tick());
        self.statuses += 1;
        if let Err(e) = self.status.put(serde_json::to_string(&status)?).wait() {
            tracing::debug!("publishing the status: {e}");
        }
        self.feed
            .feed(Topic::MonitorStatus, Message::Status(Box::new(status)))?;
        Ok(())
    }

    /// The run is over: one last status, the report, the verdict.
    fn finish(
        mut self,
        session: &Session,
        keys: &Keys,
        out: &Path,
        config_toml: &str,
    ) -> Result<Outcome> {
        self.count_rejected();
        let since_first_tick = self.since_first_tick();
        let Watch {
            mut feed,
            swarm,
            started,
            statuses,
            ..
        } = self;
        // One last status, so a follower sees the end: never dropped. It is worked out on
        // the ended analysis and recorded before the recording closes, so even a run shorter
        // than a status period leaves one in recording.mcap.
        feed.analyzer_mut().mark_ended();
        let last_status = status(feed.analyzer(), &swarm, since_first_tick);
        feed.feed(
            Topic::MonitorStatus,
            Message::Status(Box::new(last_status.clone())),
        )?;
        let analyzer = feed.finish();
        if let Err(e) = session
            .put(keys.monitor_status(), serde_json::to_string(&last_status)?)
            .encoding(Encoding::APPLICATION_JSON)
            .congestion_control(CongestionControl::Block)
            .wait()
        {
            tracing::warn!("publishing the last status: {e}");
        }
        let wall = started.elapsed().as_secs_f64();
        let cpu_secs = own_cpu_secs();
        let monitor = MonitorCost {
            status_published: statuses,
            status_hz: statuses as f64 / wall.max(1e-9),
            cpu_secs,
            cpu_share: cpu_secs.map(|c| c / wall.max(1e-9)),
            wall_secs: wall,
        };
        tracing::info!(statuses, status_hz = format!("{:.1}", monitor.status_hz), cpu_secs = ?cpu_secs, "monitor done");
        let report = write_outputs(&analyzer, &swarm, config_toml, out, wall, Some(monitor))?;
        // A progress line of the end, so that a run shorter than a progress period has one.
        if let Some(line) = progress_line(&analyzer, since_first_tick) {
            progress(&line);
        }
        progress(&verdict_line(&report, &out.join("report.json")));
        if !analyzer.complete {
            tracing::warn!("the run ended before its last tick");
        }
        Ok(Outcome::of(report.verdict))
    }
}
