//! The fault kinds, one row each: the config's name, the option keys it takes, who carries
//! it out, whether it disturbs the motion, whether it hits agents, and how its options
//! become a [`FaultKind`]. A new kind is a row here and a variant of `FaultKind`.

use super::options::{Built, Options};
use super::{invalid, Actor, FaultError, FaultKind, Garbage, Kind, MAX_DELAY_TICKS};
use crate::clock::ClockMode;

/// One fault kind.
#[derive(Debug)]
pub struct KindSpec {
    /// Which kind.
    pub kind: Kind,
    /// The config's name of the kind.
    pub name: &'static str,
    /// The option keys it takes, besides `kind`, `start`, `duration`, `end` and `agents`.
    pub keys: &'static [&'static str],
    /// Who carries it out.
    pub actor: Actor,
    /// Whether it changes the swarm's motion, so that the theory's liveness claims (scale,
    /// angle, centroid, formation, agreement) are `unknown` while it lasts. Faults our own
    /// protocol must absorb (duplicates, garbage, a monitor restart) do not: the invariants
    /// must hold straight through them. Nor does a target jump: the target drops out of
    /// `s_o`, `alpha_o` and `gamma_minus`, and the centroid law (Theorem 5.4) predicts the
    /// chase exactly.
    pub disturbs_motion: bool,
    /// Whether it hits agents (`agents` selects them); if not, why `agents` is refused.
    pub hits_agents: bool,
    /// The message for an `agents` key on a kind that hits none.
    pub no_agents: &'static str,
    /// Its options, validated.
    pub(super) build: fn(&Options) -> Result<Built, FaultError>,
}

/// Every fault kind a config may name.
pub const KINDS: [KindSpec; 16] = [
    KindSpec {
        kind: Kind::Drop,
        name: "drop",
        keys: &["on", "probability"],
        actor: Actor::World,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: |o| {
            o.with(FaultKind::Drop {
                on: o.on(),
                probability: o.probability()?,
            })
        },
    },
    KindSpec {
        kind: Kind::Delay,
        name: "delay",
        keys: &["on", "delay", "jitter"],
        actor: Actor::World,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: delay,
    },
    KindSpec {
        kind: Kind::Duplicate,
        name: "duplicate",
        keys: &["on", "probability"],
        actor: Actor::World,
        disturbs_motion: false,
        hits_agents: true,
        no_agents: "",
        build: |o| {
            o.with(FaultKind::Duplicate {
                on: o.on(),
                probability: o.probability()?,
            })
        },
    },
    KindSpec {
        kind: Kind::Reorder,
        name: "reorder",
        keys: &["probability"],
        actor: Actor::World,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: |o| {
            o.with(FaultKind::Reorder {
                probability: o.probability()?,
            })
        },
    },
    KindSpec {
        kind: Kind::Freeze,
        name: "freeze",
        keys: &[],
        actor: Actor::World,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: |o| o.with(FaultKind::Freeze),
    },
    KindSpec {
        kind: Kind::NoiseBurst,
        name: "noise-burst",
        keys: &["noise_std"],
        actor: Actor::World,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: |o| {
            o.with(FaultKind::NoiseBurst {
                noise_std: o.positive("noise_std", o.raw.noise_std)?,
            })
        },
    },
    KindSpec {
        kind: Kind::Outlier,
        name: "outlier",
        keys: &["probability", "magnitude"],
        actor: Actor::World,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: |o| {
            o.with(FaultKind::Outlier {
                probability: o.probability()?,
                magnitude: o.positive("magnitude", o.raw.magnitude)?,
            })
        },
    },
    KindSpec {
        kind: Kind::TargetJump,
        name: "target-jump",
        keys: &["offset"],
        actor: Actor::World,
        disturbs_motion: false,
        hits_agents: true,
        no_agents: "",
        build: target_jump,
    },
    KindSpec {
        kind: Kind::Crash,
        name: "crash",
        keys: &["restart_after"],
        actor: Actor::Launcher,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: |o| {
            let (restart_after, end_tick) = o.restart()?;
            Ok(Built {
                kind: FaultKind::Crash { restart_after },
                end_tick,
            })
        },
    },
    KindSpec {
        kind: Kind::Pause,
        name: "pause",
        keys: &[],
        actor: Actor::Launcher,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: |o| o.with(FaultKind::Pause),
    },
    KindSpec {
        kind: Kind::MonitorCrash,
        name: "monitor-crash",
        keys: &["restart_after"],
        actor: Actor::Launcher,
        disturbs_motion: false,
        hits_agents: false,
        no_agents: "a monitor crash hits no agent",
        build: |o| {
            let (restart, end_tick) = o.restart()?;
            let restart_after = restart.ok_or_else(|| {
                invalid(
                    o.i,
                    "restart_after",
                    "is required by kind `monitor-crash` (the run needs a monitor for its verdict)",
                )
            })?;
            Ok(Built {
                kind: FaultKind::MonitorCrash { restart_after },
                end_tick,
            })
        },
    },
    KindSpec {
        kind: Kind::RouterRestart,
        name: "router-restart",
        keys: &[],
        actor: Actor::Launcher,
        disturbs_motion: true,
        hits_agents: false,
        no_agents: "a router restart hits every process",
        build: |o| {
            if o.raw.duration.is_none() && o.raw.end.is_none() {
                return Err(invalid(
                    o.i,
                    "duration",
                    "is required by kind `router-restart`: how long the router stays down",
                ));
            }
            o.with(FaultKind::RouterRestart)
        },
    },
    KindSpec {
        kind: Kind::Garbage,
        name: "garbage",
        keys: &["count", "varieties"],
        actor: Actor::Injector,
        disturbs_motion: false,
        hits_agents: true,
        no_agents: "",
        build: garbage,
    },
    KindSpec {
        kind: Kind::WrongLaw,
        name: "wrong-law",
        keys: &["law", "dalpha", "velocity"],
        actor: Actor::Agent,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: super::wrong::build,
    },
    KindSpec {
        kind: Kind::LinkLoss,
        name: "link-loss",
        keys: &["percent"],
        actor: Actor::Launcher,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: link_loss,
    },
    KindSpec {
        kind: Kind::Partition,
        name: "partition",
        keys: &[],
        actor: Actor::Launcher,
        disturbs_motion: true,
        hits_agents: true,
        no_agents: "",
        build: |o| {
            if o.raw.duration.is_none() && o.raw.end.is_none() {
                return Err(invalid(
                    o.i,
                    "duration",
                    "is required by kind `partition`: how long the link stays down before it heals",
                ));
            }
            o.with(FaultKind::Partition)
        },
    },
];

/// What `tc netem` would do on a link, which enclose does not offer: the kernels it is
/// built and tested on have no `sch_netem` (docs/faults.md, "Links between hosts").
pub(super) const NETEM: &str = "netem";

/// The message for a `kind = "netem"`.
pub(super) fn netem_refused() -> String {
    "`netem` (delay, jitter, duplication, reordering on a link by `tc netem`) is not offered: \
     the kernels enclose is tested on have no sch_netem, so it could not be checked. On links \
     use `link-loss` or `partition` (with `[network] hosts = \"netns\"`); for delay, \
     duplication and reordering use the world's `delay`, `duplicate` and `reorder`"
        .to_string()
}

/// `percent` of the packets in and out of the agents' hosts dropped, a whole number 1..=100.
fn link_loss(o: &Options) -> Result<Built, FaultError> {
    let p = o
        .raw
        .percent
        .ok_or_else(|| invalid(o.i, "percent", "is required by kind `link-loss` (1 to 100)"))?;
    if !(p.fract() == 0.0 && (1.0..=100.0).contains(&p)) {
        return Err(invalid(
            o.i,
            "percent",
            format!("must be a whole number of percent, 1 to 100, got {p}"),
        ));
    }
    o.with(FaultKind::LinkLoss { percent: p as u8 })
}

fn delay(o: &Options) -> Result<Built, FaultError> {
    let unit = match o.run.mode {
        ClockMode::Lockstep => "ticks",
        ClockMode::Realtime => "ms",
    };
    let delay = o.raw.delay.unwrap_or(0.0);
    let jitter = o.raw.jitter.unwrap_or(0.0);
    if !(delay.is_finite() && delay >= 0.0) {
        return Err(invalid(o.i, "delay", format!("must be >= 0 {unit}")));
    }
    if !(jitter.is_finite() && jitter >= 0.0) {
        return Err(invalid(o.i, "jitter", format!("must be >= 0 {unit}")));
    }
    if delay + jitter <= 0.0 {
        return Err(invalid(
            o.i,
            "delay",
            format!(
                "give a delay (in {unit} in {:?} mode) or a jitter",
                o.run.mode
            ),
        ));
    }
    if o.run.mode == ClockMode::Lockstep && (delay + jitter) > MAX_DELAY_TICKS as f64 {
        return Err(invalid(
            o.i,
            "delay",
            format!("delay + jitter must be at most {MAX_DELAY_TICKS} ticks"),
        ));
    }
    o.with(FaultKind::Delay {
        on: o.on(),
        delay,
        jitter,
    })
}

/// Without an end the target stays where it jumped to (the window lasts to the run's end).
fn target_jump(o: &Options) -> Result<Built, FaultError> {
    let offset = o
        .raw
        .offset
        .ok_or_else(|| invalid(o.i, "offset", "is required by kind `target-jump`"))?;
    if !offset.iter().all(|v| v.is_finite()) {
        return Err(invalid(o.i, "offset", "must be finite"));
    }
    o.with(FaultKind::TargetJump { offset })
}

fn garbage(o: &Options) -> Result<Built, FaultError> {
    let count = o.raw.count.unwrap_or(1);
    if count == 0 {
        return Err(invalid(o.i, "count", "must be at least 1"));
    }
    let mut varieties = o
        .raw
        .varieties
        .clone()
        .unwrap_or_else(|| Garbage::ALL.to_vec());
    if varieties.is_empty() {
        return Err(invalid(
            o.i,
            "varieties",
            "is empty: omit it for every variety",
        ));
    }
    varieties.sort_unstable();
    varieties.dedup();
    o.with(FaultKind::Garbage { count, varieties })
}

#[cfg(test)]
mod tests {
    use super::super::tests::{key_of, with};
    use super::*;

    #[test]
    fn every_kind_has_one_row_and_the_names_are_unique() {
        let mut names: Vec<&str> = KINDS.iter().map(|s| s.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), KINDS.len());
        for s in &KINDS {
            assert_eq!(s.kind.spec().name, s.name);
            assert_eq!(s.hits_agents, s.no_agents.is_empty(), "{}", s.name);
        }
    }

    /// The link kinds' options, and `netem` refused by name with what to use instead.
    #[test]
    fn link_faults_name_their_keys_and_netem_is_refused() {
        let on = |f: &str| format!("{f}\n[network]\nhosts = \"netns\"");
        assert_eq!(
            key_of(&on("kind = \"link-loss\"\nstart = 1.0")),
            "faults[0].percent"
        );
        for bad in ["0", "101", "2.5"] {
            let f = format!("kind = \"link-loss\"\nstart = 1.0\npercent = {bad}");
            assert_eq!(key_of(&on(&f)), "faults[0].percent", "{bad}");
        }
        assert_eq!(
            key_of(&on("kind = \"partition\"\nstart = 1.0")),
            "faults[0].duration"
        );
        assert_eq!(
            key_of(&on(
                "kind = \"partition\"\nstart = 1.0\nduration = 1.0\npercent = 3"
            )),
            "faults[0].percent"
        );
        let c = with(&on(
            "kind = \"link-loss\"\nstart = 1.0\nduration = 2.0\npercent = 10\nagents = [2]",
        ))
        .unwrap();
        assert_eq!(c.faults[0].kind, FaultKind::LinkLoss { percent: 10 });
        assert_eq!((c.faults[0].start_tick, c.faults[0].end_tick), (100, 300));
        assert!(c.faults[0].kind.on_links());
        let e = with("kind = \"netem\"\nstart = 1.0")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("faults[0].kind") && e.contains("sch_netem") && e.contains("link-loss"),
            "{e}"
        );
    }
}
