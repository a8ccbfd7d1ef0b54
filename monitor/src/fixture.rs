//! The tests' shared run: three agents under `fixed` around a static target, and
//! hand-built states and facts of it.

use enclose_core::config::Config;
use enclose_core::wire::{Header, NodeId, State};
use enclose_core::Vec2;

use crate::facts::{gamma_minus_scale, Facts};
use crate::observer::Decided;
use crate::step::Step;

/// The base config: `fixed`, three agents near their places, a static target, 3 steps.
pub const CONFIG: &str = r#"
name = "t"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [2.0, 0.0], [1.0, 2.0]]
initial = [[0.1, 0.2], [2.3, -0.1], [0.9, 2.2]]
[target]
motion = "static"
start = [1.0, 0.7]
[clock]
steps = 3
"#;

/// The base config, parsed.
pub fn config() -> Config {
    Config::from_toml_str(CONFIG).unwrap()
}

/// The truth of `tick` (at `t = 0.01 tick`), the target where the base config has it.
pub fn state(tick: u64, agents: &[Vec2], velocities: &[Vec2], last: bool) -> State {
    State {
        header: Header::new(NodeId::World, tick, tick),
        t: tick as f64 * 0.01,
        target: [1.0, 0.7],
        agents: agents.iter().map(|a| [a.x, a.y]).collect(),
        velocities: velocities.iter().map(|a| [a.x, a.y]).collect(),
        scales: vec![1.0; agents.len()],
        frames: vec![0.0; agents.len()],
        missed: vec![],
        command_age: vec![0; agents.len()],
        rejected: 0,
        headings: Vec::new(),
        saturated: Vec::new(),
        telemetry: Vec::new(),
        last,
    }
}

/// The facts of `state` in a run of `config`, after the tick `previous`.
pub fn facts_of(config: &Config, state: &State, previous: Option<&Facts>) -> Facts {
    let gm_scale = gamma_minus_scale(&config.pattern, config.n_agents());
    Facts::of(config, gm_scale, state, previous.map(|p| &p.record))
}

/// The facts of the base run's agents standing still at their initial places at `tick`.
pub fn facts_at(tick: u64) -> Facts {
    let config = config();
    let q = config.initial.clone();
    let zero = vec![Vec2::zeros(); q.len()];
    facts_of(&config, &state(tick, &q, &zero, false), None)
}

/// The run up to `last_tick`, with no fault and nothing lost; `finished` or not.
pub fn run_view(last_tick: u64, finished: bool) -> crate::invariant::RunView {
    crate::invariant::RunView {
        last_tick,
        last_gamma_minus: 0.0,
        finished,
        complete: finished,
        unresolved_fault: false,
        unresolved_from_tick: None,
        commands_missed: 0,
        ticks_missing: 0,
        last_ring: None,
    }
}

/// What the deciders made of a tick no fault disturbed, with `step` and no departures.
pub fn quiet(step: &Step) -> Decided<'_> {
    Decided {
        step,
        disturbed: false,
        departures: &[],
        views: None,
    }
}
