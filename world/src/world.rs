//! The world as one value, [`World`]: it owns the link, the simulation, the fault plan, who
//! is there and the run's account, and runs the ticks as methods ([`crate::lockstep`],
//! [`crate::realtime`]). What the loops share is here: start-up, the observations of a
//! tick, the truth of a tick and its step, the end of the run.

use std::time::{Duration, Instant};

use enclose_core::config::{ClockMode, Config};
use enclose_core::contracts::world::WorldSummary;
use enclose_core::faults::Actor;
use enclose_core::Vec2;

use crate::ask_again::AnswerTime;
use crate::error::{StartupError, WorldError};
use crate::faults::{Answer, Applied, FaultPlan, Outgoing};
use crate::fleet::RealRobots;
use crate::link::{Event, Link, LinkError};
use crate::presence::Presence;
use crate::relay::Relay;
use crate::router::RouterWatch;
use crate::sim::{CommandAccount, Simulation};

/// One run of the world, over any [`Link`].
pub struct World<L: Link> {
    pub(crate) config: Config,
    pub(crate) link: L,
    pub(crate) sim: Simulation,
    pub(crate) plan: FaultPlan,
    pub(crate) presence: Presence,
    pub(crate) summary: WorldSummary,
    /// The telemetry of the commands admitted since the last state ([`crate::relay`]).
    pub(crate) relay: Relay,
    /// Lockstep through a router: the router's view ([`crate::router`]).
    pub(crate) router: Option<RouterWatch>,
    /// Wait for a monitor at start, after a router outage and at the end.
    pub(crate) with_monitor: bool,
    /// Lockstep: how long a tick's commands take, for when to ask again.
    pub(crate) answer_time: AnswerTime,
    /// A ROS 2 world: the real robots ([`crate::fleet`]); none in a simulated one.
    pub(crate) fleet: Option<RealRobots>,
}

impl<L: Link> World<L> {
    /// The world of `config` at t = 0 on swarm `swarm`, talking through `link`, with nobody
    /// there yet; `with_monitor`: a monitor is waited for.
    pub fn new(config: &Config, swarm: &str, with_monitor: bool, link: L) -> Self {
        let n = config.n_agents();
        Self {
            config: config.clone(),
            link,
            sim: Simulation::new(config),
            plan: FaultPlan::new(config),
            presence: Presence::new(n),
            summary: WorldSummary::new(swarm, config.clock.mode, n),
            relay: Relay::new(n),
            router: None,
            with_monitor,
            answer_time: AnswerTime::default(),
            fleet: None,
        }
    }

    /// The link.
    pub fn link(&self) -> &L {
        &self.link
    }

    /// The run's account so far (`world.json`).
    pub fn summary(&self) -> &WorldSummary {
        &self.summary
    }

    /// Who is there.
    pub fn presence(&self) -> &Presence {
        &self.presence
    }

    /// The link and the run's account, the world gone.
    pub fn into_parts(self) -> (L, WorldSummary) {
        (self.link, self.summary)
    }

    /// Start-up: wait (up to `clock.startup_timeout`) for every agent's token, a monitor's
    /// (if one is waited for) and the injector's (if `garbage` is declared), then for every
    /// route.
    pub fn await_everyone(&mut self) -> Result<(), StartupError> {
        // A run with `garbage` faults needs its injector before tick 0.
        let wait_injector = self
            .config
            .faults
            .iter()
            .any(|f| f.kind.actor() == Actor::Injector);
        let waited = self.config.clock.startup_timeout;
        let deadline = self.link.now() + waited;
        while self.still_waiting(wait_injector) {
            match self.link.next_event(deadline) {
                Some(Event::Liveliness { role, id, present }) => {
                    if self.presence.apply(role, id, present) {
                        tracing::debug!(?role, id, present, "liveliness");
                    }
                }
                Some(_) => {}
                None => {
                    let missing = self.who_is_missing(wait_injector);
                    return Err(StartupError::TimedOut { waited, missing });
                }
            }
        }
        let unmatched = self.link.wait_matching(self.with_monitor, deadline)?;
        if !unmatched.is_empty() {
            return Err(StartupError::Unmatched(unmatched));
        }
        Ok(())
    }

    /// Whether someone the world waits for at start-up is not there yet.
    fn still_waiting(&self, wait_injector: bool) -> bool {
        let p = &self.presence;
        !p.missing_agents().is_empty()
            || (self.with_monitor && p.monitors.is_empty())
            || (wait_injector && p.injectors.is_empty())
    }

    /// Who the world still waits for at start-up, and how to start them.
    fn who_is_missing(&self, wait_injector: bool) -> String {
        let swarm = &self.summary.swarm;
        let missing = self.presence.missing_agents();
        let mut what = Vec::new();
        if !missing.is_empty() {
            what.push(format!(
                "agents {missing:?} (start them with `enclose-agent --id K --swarm {swarm}`)"
            ));
        }
        if self.with_monitor && self.presence.monitors.is_empty() {
            what.push("a monitor (or pass --no-monitor)".to_string());
        }
        if wait_injector && self.presence.injectors.is_empty() {
            what.push(format!(
                "the injector of its `garbage` faults (`enclose inject --swarm {swarm}`)"
            ));
        }
        what.join(" and ")
    }

    /// Run every tick in the config's clock mode, then close the account (timing, what the
    /// link dropped, the faults' tallies).
    pub fn run(&mut self) -> Result<(), WorldError> {
        // Runs through a router (the world a client of it) ride out a router restart.
        let via_router = !self.link.routers().is_empty();
        if via_router {
            tracing::info!("connected through a Zenoh router");
        }
        log_faults(&self.config);
        let started = self.link.now();
        match self.config.clock.mode {
            ClockMode::Lockstep => {
                // A vanished token is checked with the router, within one command timeout.
                let clock = &self.config.clock;
                self.router = via_router.then(|| {
                    RouterWatch::new(
                        &self.link,
                        self.with_monitor,
                        clock.command_timeout,
                        clock.startup_timeout,
                    )
                });
                self.lockstep()?
            }
            ClockMode::Realtime => self.realtime()?,
        }
        self.finish(started);
        Ok(())
    }

    /// After the last tick: wait (up to `patience`) for the monitor to leave, which it
    /// does once its report is written.
    pub fn await_monitor_leaving(&mut self, patience: Duration) {
        let deadline = self.link.now() + patience;
        while !self.presence.monitors.is_empty() {
            match self.link.next_event(deadline) {
                Some(Event::Liveliness { role, id, present }) => {
                    self.presence.apply(role, id, present);
                }
                Some(_) => {}
                None => {
                    tracing::warn!(
                        "the monitor did not finish within {} s of the last tick; leaving anyway",
                        patience.as_secs()
                    );
                    break;
                }
            }
        }
    }

    /// Take an external target's newest position for this tick (its observations and its
    /// state must see the same target).
    pub(crate) fn refresh_target(&mut self) {
        if let (Some(p), _) = self.link.external_target() {
            self.sim.set_external_target(p);
        }
    }

    /// Compute what every agent senses at `tick`, pass it through the fault plan and
    /// publish it. Returns, per agent, what went out (kept, to send again after a router
    /// outage), whether an answer can come and how old the content is.
    pub(crate) fn publish_observations(
        &mut self,
        tick: u64,
        last: bool,
    ) -> Result<Vec<Outgoing>, LinkError> {
        self.link.set_tick(tick);
        self.sim.set_target_offset(self.plan.target_offset(tick));
        let outgoing = self
            .plan
            .outgoing(tick, self.sim.observe_all(tick, tick, last));
        for (k, o) in outgoing.iter().enumerate() {
            for obs in &o.messages {
                self.link.publish_observation(k, obs)?;
            }
        }
        Ok(outgoing)
    }

    /// Publish the truth of `tick` with the commands `applied` over `[t_k, t_k+1)`, relaying
    /// the telemetry of every command admitted since the last state.
    /// Returns the world-frame velocities, for [`step`](Self::step).
    pub(crate) fn publish_truth(
        &mut self,
        tick: u64,
        applied: Applied,
        last: bool,
    ) -> Result<Vec<Vec2>, LinkError> {
        self.summary.duplicates += applied.duplicates;
        let missed = (0..applied.commands.len())
            .filter(|&k| applied.commands[k].is_none())
            .map(|k| k as u32)
            .collect();
        let velocities = self.sim.world_velocities(&applied.commands);
        let account = CommandAccount {
            missed,
            command_age: applied.ages,
            rejected: self.link.dropped().rejected,
        };
        let mut state = self.sim.state(tick, &velocities, account, last);
        state.telemetry = self.relay.take();
        self.link.set_tick(tick);
        self.link.publish_state(&state)?;
        Ok(velocities)
    }

    /// This world's agents are `fleet`'s robots (`[world] backend = "ros2"`,
    /// [`crate::fleet`]); a pose older than `pose_timeout` stops one.
    pub fn with_fleet(mut self, fleet: enclose_ros2::Fleet, pose_timeout: Duration) -> Self {
        let n = self.sim.n_agents();
        self.summary.stale_poses = vec![0; n];
        self.fleet = Some(RealRobots::new(fleet, pose_timeout, n));
        self
    }

    /// Before tick 0 of a ROS 2 world: wait (within `clock.startup_timeout`) for every
    /// robot's first pose.
    pub fn await_fleet(&mut self) -> Result<(), StartupError> {
        match &self.fleet {
            Some(robots) => robots.await_poses(self.config.clock.startup_timeout),
            None => Ok(()),
        }
    }

    /// A ROS 2 world: every robot placed where its newest pose says, those with a stale
    /// one marked.
    pub(crate) fn sense_fleet(&mut self, now: Instant) {
        if let Some(robots) = &mut self.fleet {
            robots.sense(now, &mut self.sim);
        }
    }

    /// A ROS 2 world: no command for a robot whose pose is stale, counted.
    pub(crate) fn hold_stale(&mut self, answers: &mut [Option<Answer>]) {
        if let Some(robots) = &self.fleet {
            let s = &mut self.summary;
            robots.hold_stale(answers, &mut s.missed, &mut s.stale_poses);
        }
    }

    /// Step over `[t_k, t_k+1)`: `q += dt u` (real robots move themselves: they are sent
    /// their commands instead); tick `tick` is done.
    pub(crate) fn step(&mut self, tick: u64, velocities: &[Vec2]) {
        match &mut self.fleet {
            Some(robots) => robots.drive(velocities, &self.sim),
            None => self.sim.step(velocities),
        }
        self.summary.ticks = tick + 1;
    }

    /// After the last tick: what the link dropped, the faults' tallies and the timing go
    /// into the account.
    fn finish(&mut self, started: Instant) {
        if let Some(robots) = &mut self.fleet {
            robots.stop();
        }
        let s = &mut self.summary;
        let dropped = self.link.dropped();
        s.rejected = dropped.rejected;
        s.stale += dropped.stale;
        s.duplicates += dropped.duplicates;
        s.non_finite = self.sim.non_finite();
        s.target_rejected = self.link.external_target().1;
        s.faults = self.plan.tallies().to_vec();
        s.wall_secs = self.link.now().duration_since(started).as_secs_f64();
        s.ticks_per_sec = s.ticks as f64 / s.wall_secs.max(1e-9);
        tracing::info!(
            ticks = s.ticks,
            ticks_per_sec = format!("{:.0}", s.ticks_per_sec),
            missed = s.missed.iter().sum::<u64>(),
            rejected = s.rejected,
            "last tick done"
        );
    }
}

/// Say which faults the world applies and which others do.
fn log_faults(config: &Config) {
    for f in &config.faults {
        match f.kind.actor() {
            Actor::World => tracing::info!("fault declared: {}", f.label()),
            Actor::Launcher => tracing::info!(
                "fault declared: {} (carried out by the launcher, not by the world)",
                f.label()
            ),
            Actor::Injector => tracing::info!(
                "fault declared: {} (carried out by the injector, not by the world)",
                f.label()
            ),
            Actor::Agent => tracing::info!(
                "fault declared: {} (carried out by the agent itself, not by the world)",
                f.label()
            ),
        }
    }
}
