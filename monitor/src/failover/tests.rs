use super::*;
use enclose_core::contracts::report::InvariantStatus;
use enclose_core::wire::Header;

/// Five agents around a static target, failover on (window 10 ticks), 300 steps, and the
/// `[[faults]]` given.
fn config(extra: &str) -> Config {
    let text = format!(
        r#"name = "t"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [0.0, 1.5]]
initial = [[-1.1, -0.9], [1.2, -1.0], [0.9, 1.1], [-1.0, 1.2], [0.1, 1.6]]
[swarm.failover]
window = 10
[target]
motion = "static"
start = [0.0, 0.0]
[clock]
steps = 300
{extra}"#
    );
    Config::from_toml_str(&text).unwrap()
}

const CRASH_4: &str = "[[faults]]\nkind = \"crash\"\nstart = 1.0\nagents = [4]\n";

fn state(c: &Config, tick: u64) -> State {
    let n = c.n_agents();
    State {
        header: Header::new(NodeId::World, tick, tick),
        t: tick as f64 * c.clock.dt_secs,
        target: [0.0, 0.0],
        agents: c.initial.iter().map(|p| [p.x, p.y]).collect(),
        velocities: vec![[0.0, 0.0]; n],
        scales: vec![1.0; n],
        frames: vec![0.0; n],
        missed: vec![],
        command_age: vec![0; n],
        rejected: 0,
        headings: Vec::new(),
        saturated: Vec::new(),
        telemetry: Vec::new(),
        last: tick == c.clock.steps,
    }
}

fn telemetry(agent: u32, tick: u64, exclusions: &[(u32, u64)]) -> Telemetry {
    Telemetry {
        header: Header::new(NodeId::Agent(agent), tick, tick),
        alpha_o: 0.0,
        s_o: 1.0,
        rejected: 0,
        degenerate: 0,
        exclusions: exclusions
            .iter()
            .map(|&(agent, tick)| Exclusion { agent, tick })
            .collect(),
    }
}

/// Run `c` to its end; at every tick each agent of `lists` reports what it lists by then
/// (`(agent, excluded, tick)`: from `tick` on, `agent` lists `excluded` at `tick`).
fn drive(c: &Config, lists: &[(u32, u32, u64)]) -> Failover {
    let mut f = Failover::of(c).unwrap();
    for tick in 0..=c.clock.steps {
        for agent in 0..c.n_agents() as u32 {
            let mine: Vec<(u32, u64)> = lists
                .iter()
                .filter(|l| l.0 == agent && l.2 <= tick)
                .map(|l| (l.1, l.2))
                .collect();
            f.telemetry(&telemetry(agent, tick, &mine));
        }
        f.state(&state(c, tick));
    }
    f.mark_ended();
    f
}

fn measured(r: &FailoverReport, name: &str) -> f64 {
    r.checks.iter().find(|c| c.name == name).unwrap().measured
}

#[test]
fn every_survivor_on_one_tick_starts_the_survivors_checks_there() {
    let c = config(CRASH_4);
    let f = drive(&c, &[(0, 4, 111), (1, 4, 111), (2, 4, 111), (3, 4, 111)]);
    assert_eq!(f.first_agreed(), Some(111));
    let r = f.report(true);
    let e = &r.exclusions[0];
    assert_eq!((e.agent, e.agreed_tick, e.spread_ticks), (4, Some(111), 0));
    assert_eq!((e.by.clone(), e.fault), (vec![0, 1, 2, 3], Some(0)));
    assert_eq!(r.failures[0].delay_ticks, Some(11));
    assert!(r.checks.iter().all(|c| c.status == InvariantStatus::Holds));
    assert_eq!(r.segments.len(), 1);
    assert_eq!(r.segments[0].survivors, vec![0, 1, 2, 3]);
    assert_eq!(r.segments[0].from_tick, 111);
    assert!(r.closest_to_excluded.is_finite());
}

#[test]
fn an_exclusion_made_alone_and_without_a_fault_is_a_disagreement_and_a_false_one() {
    let c = config("");
    let f = drive(&c, &[(0, 2, 50)]);
    assert_eq!(f.first_agreed(), None);
    let r = f.report(true);
    assert_eq!(r.exclusions[0].not_by, vec![1, 3, 4]);
    assert_eq!(measured(&r, "failover-agreement"), 1.0);
    assert_eq!(measured(&r, "failover-false-exclusions"), 1.0);
    assert!(!r.passes());
}

#[test]
fn a_declared_failure_never_excluded_fails_detection() {
    let c = config(CRASH_4);
    let r = drive(&c, &[]).report(true);
    assert_eq!(r.failures.len(), 1);
    assert_eq!(r.failures[0].excluded_tick, None);
    assert_eq!(measured(&r, "failover-detection"), 1.0);
    assert!(!r.passes());
}

#[test]
fn noise_free_lockstep_needs_one_tick_and_noise_allows_a_spread() {
    let lists = [(0, 4, 111), (1, 4, 111), (2, 4, 112), (3, 4, 112)];
    let exact = drive(&config(CRASH_4), &lists).report(true);
    assert_eq!(exact.exclusions[0].agreed_tick, Some(112));
    assert_eq!(measured(&exact, "failover-agreement"), 1.0);
    let noisy = config(&format!("[sensing]\nnoise_std = 0.001\n{CRASH_4}"));
    let noisy = drive(&noisy, &lists).report(true);
    assert_eq!(measured(&noisy, "failover-agreement"), 0.0);
}

#[test]
fn a_failure_shorter_than_the_horizon_need_not_be_found() {
    let c = config("[[faults]]\nkind = \"pause\"\nstart = 1.0\nduration = 0.05\nagents = [4]\n");
    let r = drive(&c, &[]).report(true);
    assert!(r.failures.is_empty());
    assert!(r.passes());
}

#[test]
fn the_survivors_config_renumbers_places_frames_and_faults() {
    let c = config(
        "[sensing]\nframes = [0.0, 0.1, 0.2, 0.3, 0.4]\n\
         [[faults]]\nkind = \"crash\"\nstart = 1.0\nagents = [2]\n\
         [[faults]]\nkind = \"pause\"\nstart = 2.0\nduration = 0.5\nagents = [3]\n",
    );
    let r = segment::reduced_config(&c, &[0, 1, 3, 4], enclose_core::failover::Rule::Keep).unwrap();
    assert_eq!(r.n_agents(), 4);
    assert_eq!(r.pattern.n_agents(), 4);
    assert_eq!(
        r.sensing.frames,
        enclose_core::sensing::FrameSpec::Given(vec![0.0, 0.1, 0.3, 0.4])
    );
    // The crash of agent 2 is gone; the pause of agent 3 is the survivors' agent 2.
    assert_eq!(r.faults.len(), 1);
    assert_eq!(r.faults[0].agents, vec![2]);
    assert!(r.failover.is_none());
    // The places are the survivors' own, re-centred.
    let sum: enclose_core::Vec2 = r.pattern.offsets().iter().sum();
    assert!(sum.norm() < 1e-12);
}

#[test]
fn a_robot_that_excludes_itself_late_does_not_spread_the_agreement() {
    let c = config(CRASH_4);
    let lists = [
        (0, 4, 111),
        (1, 4, 111),
        (2, 4, 111),
        (3, 4, 111),
        (4, 4, 290),
    ];
    let r = drive(&c, &lists).report(true);
    let e = &r.exclusions[0];
    assert_eq!((e.first_tick, e.last_tick, e.spread_ticks), (111, 111, 0));
    assert_eq!(e.by, vec![0, 1, 2, 3, 4]);
    // (The robots of these ticks stand still: the survivors' motion checks are not the
    // point here, the failover's own checks are.)
    assert!(r.checks.iter().all(|c| c.holds));
}
