//! The world's loops: start-up, lockstep, realtime, shutdown.

use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use enclose_core::config::{ClockMode, Config};
use enclose_core::faults::Actor;
use enclose_core::keys::Keys;
use enclose_core::session::DefaultRole;
use enclose_core::wire::{Header, Limits, Manifest, NodeId, RunKey};
use enclose_core::Vec2;
use zenoh::qos::{CongestionControl, Priority};

use crate::faults::{Arrival, FaultPlan, Pending};
use crate::link::{Event, Qos, WorldLink};
use crate::lockstep::{exchange, lockstep, publish_observations, Parts};
use crate::outage::RouterWatch;
use crate::sim::Simulation;
use crate::summary::{Presence, WorldSummary};
use crate::WorldArgs;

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

    let mut presence = Presence::new(n);
    await_everyone(args, config, &link, &mut presence, wait_monitor)?;
    tracing::info!("everyone is here: starting tick 0");

    let mut summary = WorldSummary::new(
        &args.swarm,
        &format!("{:?}", config.clock.mode).to_lowercase(),
        n,
    );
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
    let mut parts = Parts {
        config,
        link: &mut link,
        sim: &mut sim,
        plan: &mut plan,
        presence: &mut presence,
        summary: &mut summary,
    };
    match config.clock.mode {
        ClockMode::Lockstep => {
            // A vanished token is checked with the router, within one command timeout.
            let router = via_router.then(|| {
                RouterWatch::new(
                    &session,
                    &keys,
                    wait_monitor,
                    config.clock.command_timeout,
                    config.clock.startup_timeout,
                )
            });
            lockstep(&mut parts, router)?
        }
        ClockMode::Realtime => realtime(&mut parts)?,
    }
    finish_summary(&mut summary, &link, &sim, &plan, started);
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join("world.json");
        std::fs::write(&path, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }

    // Let the monitor read the last state and write its report before we go: it leaves
    // when it is done, and agents leave when we do.
    await_monitor_leaving(&link, &mut presence);
    drop(link);
    if let Err(e) = zenoh::Wait::wait(session.close()) {
        tracing::warn!("closing the session: {e}");
    }
    Ok(summary)
}

/// After the last tick: what the link dropped, the faults' tallies and the timing go into
/// the summary.
fn finish_summary(
    summary: &mut WorldSummary,
    link: &WorldLink,
    sim: &Simulation,
    plan: &FaultPlan,
    started: Instant,
) {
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
}

/// Start-up: wait (up to `clock.startup_timeout`) for every agent's token, a monitor's (if
/// `wait_monitor`) and the injector's (if `garbage` is declared), then for every route.
fn await_everyone(
    args: &WorldArgs,
    config: &Config,
    link: &WorldLink,
    presence: &mut Presence,
    wait_monitor: bool,
) -> Result<()> {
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
    Ok(())
}

/// After the last tick: wait (up to 60 s) for the monitor to leave, which it does once its
/// report is written.
fn await_monitor_leaving(link: &WorldLink, presence: &mut Presence) {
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
}

/// Take an external target's newest position for this tick (its observations and its state
/// must see the same target).
pub(crate) fn refresh_target(link: &WorldLink, sim: &mut Simulation) {
    if let (Some(p), _) = link.external_target() {
        sim.set_external_target(p);
    }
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

/// Realtime: take every event waiting, keeping each agent's newest command (delayed ones
/// wait in `pending`).
fn drain_events(w: &mut Parts, tick: u64, newest: &mut [Newest], pending: &mut [Vec<Pending>]) {
    while let Some(event) = w.link.try_event() {
        match event {
            Event::Command {
                agent_id,
                command,
                received,
            } => {
                let u = Vec2::new(command.velocity[0], command.velocity[1]);
                let answers = command.header.tick;
                let slot = &mut newest[agent_id];
                match w.plan.arrival(tick, agent_id) {
                    Arrival::Drop => {}
                    Arrival::Delay(d) => pending[agent_id].push(Pending {
                        due: received + d,
                        tick: answers,
                        velocity: u,
                    }),
                    Arrival::Duplicate => {
                        offer(slot, w.summary, answers, u, received);
                        offer(slot, w.summary, answers, u, received);
                    }
                    Arrival::Accept => offer(slot, w.summary, answers, u, received),
                }
            }
            Event::Liveliness { role, id, present } => w
                .summary
                .note_liveliness(w.presence, tick, role, id, present),
        }
    }
}

/// Realtime: the commands applied over `[t_k, t_k+1)`, the agents without one, and the age
/// of each applied command.
fn realtime_commands(
    w: &mut Parts,
    tick: u64,
    newest: &[Newest],
    now: Instant,
) -> (Vec<Option<Vec2>>, Vec<u32>, Vec<u64>) {
    let n = newest.len();
    let mut missed = Vec::new();
    let mut ages = vec![0u64; n];
    let mut commands: Vec<Option<Vec2>> = vec![None; n];
    for k in 0..n {
        let frozen = w.plan.frozen(tick, k);
        match newest[k] {
            Some((t, u, at)) if now.duration_since(at) <= w.config.clock.agent_timeout => {
                if frozen {
                    missed.push(k as u32);
                } else {
                    ages[k] = tick.saturating_sub(t);
                    commands[k] = Some(u);
                }
            }
            _ => {
                w.summary.missed[k] += 1;
                missed.push(k as u32);
            }
        }
    }
    (commands, missed, ages)
}

fn realtime(w: &mut Parts) -> Result<()> {
    let n = w.config.n_agents();
    let steps = w.config.clock.steps;
    let period = Duration::from_secs_f64(w.config.clock.dt_secs);
    let mut newest: Vec<Newest> = vec![None; n];
    // Commands a delay fault holds back, per agent.
    let mut pending: Vec<Vec<Pending>> = vec![Vec::new(); n];
    // Prime: tick 0's observations go out and its commands come back before the clock
    // starts, so that no agent starts the run without a command.
    let (primed, _) = exchange(w, 0, steps == 0, None)?;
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
            w.summary.overruns += 1;
        }
        drain_events(w, tick, &mut newest, &mut pending);
        refresh_target(w.link, w.sim);
        let now = Instant::now();
        for (k, held) in pending.iter_mut().enumerate() {
            held.retain(|p| {
                if p.due <= now {
                    offer(&mut newest[k], w.summary, p.tick, p.velocity, p.due);
                    false
                } else {
                    true
                }
            });
        }
        let (commands, missed, ages) = realtime_commands(w, tick, &newest, now);
        let velocities = w.sim.world_velocities(&commands);
        let state = w.sim.state(
            tick,
            tick,
            &velocities,
            missed,
            ages,
            w.link.dropped().rejected,
            last,
        );
        w.link.set_tick(tick);
        w.link.publish_state(&state)?;
        if tick > 0 {
            publish_observations(w.link, w.sim, w.plan, tick, last)?;
        }
        w.sim.step(&velocities);
        w.summary.ticks = tick + 1;
    }
    Ok(())
}
