//! The world's loops: start-up, lockstep, realtime, shutdown.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::{ClockMode, Config};
use enclose_core::faults::Actor;
use enclose_core::keys::{Keys, Role};
use enclose_core::session::DefaultRole;
use enclose_core::wire::{Header, Limits, Manifest, NodeId, RunKey};
use enclose_core::Vec2;
use serde::Serialize;
use zenoh::qos::{CongestionControl, Priority};

use crate::faults::{Arrival, FaultPlan, FaultTally, Outgoing, Pending};
use crate::intake::worth_logging;
use crate::link::{Event, Qos, WorldLink};
use crate::sim::Simulation;
use crate::WorldArgs;

/// What the world saw over a run; written to `world.json`.
#[derive(Debug, Clone, Serialize)]
pub struct WorldSummary {
    /// Swarm name.
    pub swarm: String,
    /// Clock mode.
    pub mode: String,
    /// Ticks run (steps + 1 when complete).
    pub ticks: u64,
    /// Wall time from tick 0 to the last tick, s.
    pub wall_secs: f64,
    /// Ticks per wall-clock second.
    pub ticks_per_sec: f64,
    /// Missed commands per agent.
    pub missed: Vec<u64>,
    /// Commands rejected (undecodable, invalid, wrong sender).
    pub rejected: u64,
    /// Commands that arrived for a tick other than the current one (lockstep) or older than
    /// the newest one held (realtime).
    pub stale: u64,
    /// Second commands for a tick already answered.
    pub duplicates: u64,
    /// Realtime: ticks the world itself started late by more than one period.
    pub overruns: u64,
    /// Liveliness changes of agents during the run.
    pub liveliness: Vec<LivelinessChange>,
    /// Velocities refused by the integrator because they were not finite (always 0: the
    /// wire rejects such commands first).
    pub non_finite: u64,
    /// The world-side faults and how often each acted.
    pub faults: Vec<FaultTally>,
    /// External target positions rejected (not JSON `[x, y]` of finite numbers).
    pub target_rejected: u64,
    /// Times the world lost its Zenoh router (lockstep waits for it and for every agent to
    /// come back): (tick, seconds until the swarm was whole again).
    pub router_outages: Vec<(u64, f64)>,
}

/// An agent's liveliness token came or went during the run.
#[derive(Debug, Clone, Serialize)]
pub struct LivelinessChange {
    /// The tick the world was at.
    pub tick: u64,
    /// Agent id.
    pub agent: usize,
    /// Whether it appeared (true) or vanished.
    pub present: bool,
    /// When the world learnt of it, s since the Unix epoch (to compare with the launcher's
    /// `faults.json`).
    pub unix_secs: f64,
}

/// Seconds since the Unix epoch, now.
fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Who is there.
#[derive(Debug)]
struct Presence {
    agents: Vec<bool>,
    monitors: BTreeSet<usize>,
    injectors: BTreeSet<usize>,
}

impl Presence {
    fn apply(&mut self, role: Role, id: usize, present: bool) -> bool {
        match role {
            Role::Agent if id < self.agents.len() => {
                let changed = self.agents[id] != present;
                self.agents[id] = present;
                changed
            }
            Role::Monitor => toggle(&mut self.monitors, id, present),
            Role::Injector => toggle(&mut self.injectors, id, present),
            _ => false,
        }
    }

    fn missing_agents(&self) -> Vec<usize> {
        (0..self.agents.len())
            .filter(|&k| !self.agents[k])
            .collect()
    }
}

/// Add or remove `id`; whether that changed the set.
fn toggle(set: &mut BTreeSet<usize>, id: usize, present: bool) -> bool {
    if present {
        set.insert(id)
    } else {
        set.remove(&id)
    }
}

/// Run the world for `config` until the last tick, then wait for the monitor to finish.
pub fn run_world(args: &WorldArgs, config: &Config, config_text: &str) -> Result<WorldSummary> {
    let keys = Keys::new(&args.swarm)?;
    let n = config.n_agents();
    let session = args
        .zenoh
        .open(DefaultRole::Listener, config.clock.startup_timeout)
        .context("opening the world's Zenoh session")?;
    let qos = match config.clock.mode {
        ClockMode::Lockstep => Qos {
            congestion: CongestionControl::Block,
            priority: Priority::DataHigh,
        },
        ClockMode::Realtime => Qos {
            congestion: CongestionControl::Drop,
            priority: Priority::RealTime,
        },
    };
    let run_key = RunKey::random();
    tracing::info!(key = run_key.fingerprint(), "this run's key");
    let manifest = Manifest {
        header: Header::new(NodeId::World, 0, 0),
        swarm: args.swarm.clone(),
        n_agents: n as u32,
        config_toml: config_text.to_string(),
        run_key,
    };
    let external = matches!(
        config.target,
        enclose_core::target::TargetMotion::External { .. }
    );
    let mut link = WorldLink::open(&session, &keys, manifest, qos, external, Limits::of(config))?;
    if external {
        tracing::info!(
            "the target is external: publish its position as JSON [x, y] on {}",
            keys.target()
        );
    }
    let wait_monitor = config.clock.wait_for_monitor && !args.no_monitor;
    tracing::info!(swarm = %args.swarm, agents = n, mode = ?config.clock.mode, "world up, waiting for {n} agents{}", if wait_monitor { " and a monitor" } else { "" });

    let mut presence = Presence {
        agents: vec![false; n],
        monitors: BTreeSet::new(),
        injectors: BTreeSet::new(),
    };
    // A run with `garbage` faults needs its injector before tick 0.
    let wait_injector = config
        .faults
        .iter()
        .any(|f| f.kind.actor() == Actor::Injector);
    let deadline = Instant::now() + config.clock.startup_timeout;
    while !presence.missing_agents().is_empty()
        || (wait_monitor && presence.monitors.is_empty())
        || (wait_injector && presence.injectors.is_empty())
    {
        match link.next_event(deadline) {
            Some(Event::Liveliness { role, id, present }) => {
                if presence.apply(role, id, present) {
                    tracing::debug!(?role, id, present, "liveliness");
                }
            }
            Some(_) => {}
            None => {
                let missing = presence.missing_agents();
                let mut what = Vec::new();
                if !missing.is_empty() {
                    what.push(format!(
                        "agents {missing:?} (start them with `enclose-agent --id K --swarm {}`)",
                        args.swarm
                    ));
                }
                if wait_monitor && presence.monitors.is_empty() {
                    what.push("a monitor (or pass --no-monitor)".to_string());
                }
                if wait_injector && presence.injectors.is_empty() {
                    what.push(format!(
                        "the injector of its `garbage` faults (`enclose inject --swarm {}`)",
                        args.swarm
                    ));
                }
                bail!(
                    "start-up timed out after {:?} waiting for {}",
                    config.clock.startup_timeout,
                    what.join(" and ")
                );
            }
        }
    }
    let unmatched = link.wait_matching(wait_monitor, deadline)?;
    if !unmatched.is_empty() {
        bail!("agents {unmatched:?} hold a liveliness token but have no subscriber on their observation key");
    }
    tracing::info!("everyone is here: starting tick 0");

    let mut summary = WorldSummary {
        swarm: args.swarm.clone(),
        mode: format!("{:?}", config.clock.mode).to_lowercase(),
        ticks: 0,
        wall_secs: 0.0,
        ticks_per_sec: 0.0,
        missed: vec![0; n],
        rejected: 0,
        stale: 0,
        duplicates: 0,
        overruns: 0,
        liveliness: Vec::new(),
        non_finite: 0,
        faults: Vec::new(),
        router_outages: Vec::new(),
        target_rejected: 0,
    };
    // Runs through a router (the world a client of it) ride out a router restart.
    let via_router = link.has_router();
    if via_router {
        tracing::info!("connected through a Zenoh router");
    }
    let mut sim = Simulation::new(config);
    let mut plan = FaultPlan::new(config);
    for f in &config.faults {
        match f.kind.actor() {
            Actor::World => tracing::info!("fault declared: {}", f.label()),
            Actor::Launcher | Actor::Injector => tracing::info!(
                "fault declared: {} (carried out by the {}, not by the world)",
                f.label(),
                if f.kind.actor() == Actor::Launcher {
                    "launcher"
                } else {
                    "injector"
                }
            ),
        }
    }
    let started = Instant::now();
    match config.clock.mode {
        ClockMode::Lockstep => lockstep(
            config,
            &mut link,
            &mut sim,
            &mut plan,
            &mut presence,
            &mut summary,
            via_router.then_some(wait_monitor),
        )?,
        ClockMode::Realtime => realtime(
            config,
            &mut link,
            &mut sim,
            &mut plan,
            &mut presence,
            &mut summary,
        )?,
    }
    let dropped = link.dropped();
    summary.rejected = dropped.rejected;
    summary.stale += dropped.stale;
    summary.duplicates += dropped.duplicates;
    summary.non_finite = sim.non_finite();
    summary.target_rejected = link.external_target().1;
    summary.faults = plan.tallies().to_vec();
    summary.wall_secs = started.elapsed().as_secs_f64();
    summary.ticks_per_sec = summary.ticks as f64 / summary.wall_secs.max(1e-9);
    tracing::info!(
        ticks = summary.ticks,
        ticks_per_sec = format!("{:.0}", summary.ticks_per_sec),
        missed = summary.missed.iter().sum::<u64>(),
        rejected = summary.rejected,
        "last tick done"
    );
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join("world.json");
        std::fs::write(&path, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }

    // Let the monitor read the last state and write its report before we go: it leaves
    // when it is done, and agents leave when we do.
    if !presence.monitors.is_empty() {
        let deadline = Instant::now() + Duration::from_secs(60);
        while !presence.monitors.is_empty() {
            match link.next_event(deadline) {
                Some(Event::Liveliness { role, id, present }) => {
                    presence.apply(role, id, present);
                }
                Some(_) => {}
                None => {
                    tracing::warn!(
                        "the monitor did not finish within 60 s of the last tick; leaving anyway"
                    );
                    break;
                }
            }
        }
    }
    drop(link);
    if let Err(e) = zenoh::Wait::wait(session.close()) {
        tracing::warn!("closing the session: {e}");
    }
    Ok(summary)
}

fn note_liveliness(
    summary: &mut WorldSummary,
    presence: &mut Presence,
    tick: u64,
    role: Role,
    id: usize,
    present: bool,
) {
    if presence.apply(role, id, present) && role == Role::Agent {
        summary.liveliness.push(LivelinessChange {
            tick,
            agent: id,
            present,
            unix_secs: unix_now(),
        });
        if present {
            tracing::info!(agent_id = id, tick, "agent is back");
        } else {
            tracing::warn!(
                agent_id = id,
                tick,
                "agent is gone: its commands count as missed until it returns"
            );
        }
    }
}

/// Compute what every agent senses at `tick`, pass it through the fault plan and publish
/// it. Returns, per agent, whether an answer can come and how old the content is.
fn publish_observations(
    link: &mut WorldLink,
    sim: &mut Simulation,
    plan: &mut FaultPlan,
    tick: u64,
    last: bool,
) -> Result<Vec<Outgoing>> {
    link.set_tick(tick);
    sim.set_target_offset(plan.target_offset(tick));
    let mut outgoing = plan.outgoing(tick, sim.observe_all(tick, tick, last));
    for (k, o) in outgoing.iter_mut().enumerate() {
        for obs in o.messages.drain(..) {
            link.publish_obs(k, &obs)?;
        }
    }
    Ok(outgoing)
}

/// Take an external target's newest position for this tick (its observations and its state
/// must see the same target).
fn refresh_target(link: &WorldLink, sim: &mut Simulation) {
    if let (Some(p), _) = link.external_target() {
        sim.set_external_target(p);
    }
}

/// One agent's answer to a tick: velocity in its frame, the age of the observation it
/// answered (ticks) and when it arrived.
type Answer = Option<(Vec2, u64, Instant)>;

/// Publish tick `tick`'s observations and wait until every live agent that can answer has
/// answered them, or `clock.command_timeout` has passed. Returns each agent's answer, and
/// whether one was expected (not when a fault held the observation back).
#[allow(clippy::too_many_arguments)]
fn exchange(
    config: &Config,
    link: &mut WorldLink,
    sim: &mut Simulation,
    plan: &mut FaultPlan,
    presence: &mut Presence,
    summary: &mut WorldSummary,
    tick: u64,
    last: bool,
) -> Result<(Vec<Answer>, Vec<bool>)> {
    let outgoing = publish_observations(link, sim, plan, tick, last)?;
    // An agent that (re)appears during the tick has not seen its observation: it is not
    // waited for until the next tick.
    let expected: Vec<bool> = outgoing.iter().map(|o| o.answer_expected).collect();
    let waiting: Vec<bool> = expected
        .iter()
        .zip(&presence.agents)
        .map(|(&e, &present)| e && present)
        .collect();
    let n = config.n_agents();
    let mut answers: Vec<Answer> = vec![None; n];
    let deadline = Instant::now() + config.clock.command_timeout;
    while (0..n).any(|k| presence.agents[k] && waiting[k] && answers[k].is_none()) {
        match link.next_event(deadline) {
            Some(Event::Command {
                agent_id,
                command,
                received,
            }) => {
                if command.header.tick != tick {
                    summary.stale += 1;
                } else if answers[agent_id].is_some() {
                    summary.duplicates += 1;
                } else {
                    answers[agent_id] = Some((
                        Vec2::new(command.velocity[0], command.velocity[1]),
                        outgoing[agent_id].age,
                        received,
                    ));
                }
            }
            Some(Event::Liveliness { role, id, present }) => {
                note_liveliness(summary, presence, tick, role, id, present)
            }
            None => break,
        }
    }
    Ok((answers, expected))
}

/// The router is gone: wait (up to `clock.startup_timeout`) until it is back and every
/// agent (and the monitor, if `with_monitor`) with it, so that no tick runs on a broken swarm.
fn await_reconnect(
    config: &Config,
    link: &mut WorldLink,
    presence: &mut Presence,
    summary: &mut WorldSummary,
    tick: u64,
    with_monitor: bool,
) {
    let lost = Instant::now();
    tracing::warn!(
        tick,
        "lost the Zenoh router: waiting up to {:?} for it and for every agent",
        config.clock.startup_timeout
    );
    let deadline = lost + config.clock.startup_timeout;
    loop {
        let whole = link.has_router()
            && presence.missing_agents().is_empty()
            && (!with_monitor || !presence.monitors.is_empty());
        if whole {
            break;
        }
        if Instant::now() >= deadline {
            tracing::warn!(
                tick,
                "the swarm is not whole again after {:?}: going on",
                config.clock.startup_timeout
            );
            break;
        }
        match link.next_event(Instant::now() + Duration::from_millis(20)) {
            Some(Event::Liveliness { role, id, present }) => {
                note_liveliness(summary, presence, tick, role, id, present)
            }
            Some(Event::Command { .. }) => summary.stale += 1,
            None => {}
        }
    }
    let secs = lost.elapsed().as_secs_f64();
    tracing::info!(tick, "the swarm is whole again after {secs:.3} s");
    summary.router_outages.push((tick, secs));
}

#[allow(clippy::too_many_arguments)]
fn lockstep(
    config: &Config,
    link: &mut WorldLink,
    sim: &mut Simulation,
    plan: &mut FaultPlan,
    presence: &mut Presence,
    summary: &mut WorldSummary,
    // Through a router: whether to wait for a monitor after an outage.
    router: Option<bool>,
) -> Result<()> {
    let steps = config.clock.steps;
    for tick in 0..=steps {
        let last = tick == steps;
        if let Some(with_monitor) = router {
            if !link.has_router() {
                await_reconnect(config, link, presence, summary, tick, with_monitor);
            }
        }
        refresh_target(link, sim);
        let (answers, expected) = exchange(config, link, sim, plan, presence, summary, tick, last)?;
        for (k, a) in answers.iter().enumerate() {
            if a.is_none() && expected[k] {
                summary.missed[k] += 1;
                if presence.agents[k] && worth_logging(summary.missed[k]) {
                    tracing::warn!(
                        agent_id = k,
                        tick,
                        "no command within {:?}: the agent does not move this tick",
                        config.clock.command_timeout
                    );
                }
            }
        }
        let applied = plan.apply(
            tick,
            answers
                .into_iter()
                .map(|a| a.map(|(u, age, _)| (u, age)))
                .collect(),
        );
        summary.duplicates += applied.duplicates;
        let missed: Vec<u32> = (0..applied.commands.len())
            .filter(|&k| applied.commands[k].is_none())
            .map(|k| k as u32)
            .collect();
        let velocities = sim.world_velocities(&applied.commands);
        let state = sim.state(
            tick,
            tick,
            &velocities,
            missed,
            applied.ages,
            link.dropped().rejected,
            last,
        );
        link.publish_state(&state)?;
        sim.step(&velocities);
        summary.ticks = tick + 1;
    }
    Ok(())
}

/// Realtime: the newest usable command of one agent, `(tick it answers, velocity, when it
/// arrived)`.
type Newest = Option<(u64, Vec2, Instant)>;

/// Keep `candidate` as agent k's newest command unless a newer one is held.
fn offer(newest: &mut Newest, summary: &mut WorldSummary, tick: u64, velocity: Vec2, at: Instant) {
    match *newest {
        Some((t, ..)) if t > tick => summary.stale += 1,
        Some((t, ..)) if t == tick => summary.duplicates += 1,
        _ => *newest = Some((tick, velocity, at)),
    }
}

fn realtime(
    config: &Config,
    link: &mut WorldLink,
    sim: &mut Simulation,
    plan: &mut FaultPlan,
    presence: &mut Presence,
    summary: &mut WorldSummary,
) -> Result<()> {
    let n = config.n_agents();
    let steps = config.clock.steps;
    let period = Duration::from_secs_f64(config.clock.dt_secs);
    let mut newest: Vec<Newest> = vec![None; n];
    // Commands a delay fault holds back, per agent.
    let mut pending: Vec<Vec<Pending>> = vec![Vec::new(); n];
    // Prime: tick 0's observations go out and its commands come back before the clock
    // starts, so that no agent starts the run without a command.
    let (primed, _) = exchange(config, link, sim, plan, presence, summary, 0, steps == 0)?;
    for (slot, answer) in newest.iter_mut().zip(primed) {
        *slot = answer.map(|(u, _, at)| (0, u, at));
    }
    let start = Instant::now();
    for tick in 0..=steps {
        let last = tick == steps;
        let due = start + period * tick as u32;
        let now = Instant::now();
        if now < due {
            std::thread::sleep(due - now);
        } else if now > due + period {
            summary.overruns += 1;
        }
        while let Some(event) = link.try_event() {
            match event {
                Event::Command {
                    agent_id,
                    command,
                    received,
                } => {
                    let u = Vec2::new(command.velocity[0], command.velocity[1]);
                    let answers = command.header.tick;
                    match plan.arrival(tick, agent_id) {
                        Arrival::Drop => {}
                        Arrival::Delay(d) => pending[agent_id].push(Pending {
                            due: received + d,
                            tick: answers,
                            velocity: u,
                        }),
                        Arrival::Duplicate => {
                            offer(&mut newest[agent_id], summary, answers, u, received);
                            offer(&mut newest[agent_id], summary, answers, u, received);
                        }
                        Arrival::Accept => {
                            offer(&mut newest[agent_id], summary, answers, u, received)
                        }
                    }
                }
                Event::Liveliness { role, id, present } => {
                    note_liveliness(summary, presence, tick, role, id, present)
                }
            }
        }
        refresh_target(link, sim);
        let now = Instant::now();
        for (k, held) in pending.iter_mut().enumerate() {
            held.retain(|p| {
                if p.due <= now {
                    offer(&mut newest[k], summary, p.tick, p.velocity, p.due);
                    false
                } else {
                    true
                }
            });
        }
        let mut missed = Vec::new();
        let mut ages = vec![0u64; n];
        let mut commands: Vec<Option<Vec2>> = vec![None; n];
        for k in 0..n {
            let frozen = plan.frozen(tick, k);
            match newest[k] {
                Some((t, u, at)) if now.duration_since(at) <= config.clock.agent_timeout => {
                    if frozen {
                        missed.push(k as u32);
                    } else {
                        ages[k] = tick.saturating_sub(t);
                        commands[k] = Some(u);
                    }
                }
                _ => {
                    summary.missed[k] += 1;
                    missed.push(k as u32);
                }
            }
        }
        let velocities = sim.world_velocities(&commands);
        let state = sim.state(
            tick,
            tick,
            &velocities,
            missed,
            ages,
            link.dropped().rejected,
            last,
        );
        link.set_tick(tick);
        link.publish_state(&state)?;
        if tick > 0 {
            publish_observations(link, sim, plan, tick, last)?;
        }
        sim.step(&velocities);
        summary.ticks = tick + 1;
    }
    Ok(())
}
