//! The survivors from one agreed exclusion on, checked as a run of their own: the run's
//! config reduced to them (their places by the failover's rule, their frames, scales and
//! faults), and every tick of truth and every telemetry projected onto them, fed to an
//! [`Pipeline`] of that reduced run. Its invariants are then exactly the theory's for a team
//! of the survivors that started at the exclusion tick.

use enclose_core::config::Config;
use enclose_core::contracts::failover::SegmentReport;
use enclose_core::contracts::report::Verdict;
use enclose_core::failover::clear::Clearance;
use enclose_core::failover::{team::reduced_pattern, Rule, TeamError};
use enclose_core::sensing::{FrameSpec, ScaleSpec};
use enclose_core::wire::{NodeId, State, Telemetry};

use crate::pipeline::Pipeline;

/// The survivors' checks from `from_tick` on.
#[derive(Debug)]
pub struct Segment {
    /// The tick the checks start at.
    pub from_tick: u64,
    /// The tick the next segment took over at.
    pub until_tick: Option<u64>,
    /// Every robot excluded by then, by id.
    pub excluded: Vec<usize>,
    /// The survivors, by id (index `i` is survivor `i` of the reduced run).
    pub survivors: Vec<usize>,
    /// The run's normalising pair when one of it was excluded: the survivors' scales still
    /// come from it, taken from the full truth.
    lost_pair: Option<[usize; 2]>,
    /// `[swarm.failover] clearance`, m.
    clearance_m: f64,
    /// Ticks a survivor was near enough an excluded robot for the clearance rule to act.
    clearance_ticks: u64,
    /// gamma_minus at the newest tick no fault or hand-over disturbed, and its tick.
    end: Option<(u64, f64)>,
    analyzer: Pipeline,
}

/// `run` reduced to `survivors` (increasing ids), their places by `rule`.
pub fn reduced_config(run: &Config, survivors: &[usize], rule: Rule) -> Result<Config, TeamError> {
    let index = |id: usize| survivors.binary_search(&id).ok();
    let pick = |v: &[f64]| survivors.iter().map(|&j| v[j]).collect::<Vec<f64>>();
    let pattern = reduced_pattern(&run.pattern, survivors, rule)?;
    let mut c = run.clone();
    c.pattern_points = pattern.offsets().to_vec();
    c.pattern = pattern;
    c.initial = survivors.iter().map(|&j| run.initial[j]).collect();
    c.normalise = run
        .normalise
        .and_then(|[i, j]| Some([index(i)?, index(j)?]));
    if let FrameSpec::Given(v) = &run.sensing.frames {
        c.sensing.frames = FrameSpec::Given(pick(v));
    }
    if let ScaleSpec::Given(v) = &run.sensing.scales {
        c.sensing.scales = ScaleSpec::Given(pick(v));
    }
    // A fault on robots of whom none survive is no longer the survivors' business; one on
    // every robot, or on some survivors, stays, renumbered.
    c.faults = run
        .faults
        .iter()
        .filter_map(|f| {
            let mut f = f.clone();
            if !f.agents.is_empty() {
                f.agents = f.agents.iter().filter_map(|&k| index(k)).collect();
                if f.agents.is_empty() {
                    return None;
                }
            }
            Some(f)
        })
        .collect();
    c.failover = None;
    Ok(c)
}

impl Segment {
    /// The survivors of `excluded` from `from_tick` on.
    pub fn start(
        run: &Config,
        rule: Rule,
        excluded: Vec<usize>,
        from_tick: u64,
    ) -> Result<Self, TeamError> {
        let survivors: Vec<usize> = (0..run.n_agents())
            .filter(|j| !excluded.contains(j))
            .collect();
        let config = reduced_config(run, &survivors, rule)?;
        let lost_pair = run.normalise.filter(|_| config.normalise.is_none());
        let mut config = config;
        if lost_pair.is_some() {
            config.normalise = None;
        }
        let mut analyzer = Pipeline::new(config);
        analyzer.series.agent_ids = survivors.clone();
        Ok(Self {
            from_tick,
            until_tick: None,
            excluded,
            survivors,
            lost_pair,
            clearance_m: run.failover.map_or(0.0, |f| f.clearance_m),
            end: None,
            clearance_ticks: 0,
            analyzer,
        })
    }

    /// The next segment takes over at `tick`: nothing of the survivors' motion is checked
    /// from it on here (what is judged over the run is left to the next segment).
    pub fn hand_over(&mut self, tick: u64) {
        self.until_tick = Some(tick);
        self.analyzer.supersede(tick);
        self.analyzer.series.frozen = true;
    }

    /// One tick of the run's truth.
    pub fn state(&mut self, state: &State) {
        if state.header.tick < self.from_tick {
            return;
        }
        let projected = self.project(state);
        let steering = self.steering_clear(state);
        self.clearance_ticks += u64::from(steering);
        let record = self.analyzer.push_with(&projected, steering);
        if !self.analyzer.disturbed_now() {
            self.end = Some((record.tick, record.gamma_minus));
        }
    }

    /// One agent's telemetry: a survivor's, renumbered, is checked against the survivors'
    /// truth.
    pub fn telemetry(&mut self, t: &Telemetry) {
        let NodeId::Agent(k) = t.header.sender else {
            return;
        };
        let Ok(i) = self.survivors.binary_search(&(k as usize)) else {
            return;
        };
        if t.header.tick < self.from_tick {
            return;
        }
        let mut t = t.clone();
        t.header.sender = NodeId::Agent(i as u32);
        self.analyzer.telemetry(&t);
    }

    /// Whether a survivor is near enough an excluded robot at this tick for the clearance
    /// rule to change its command (`enclose_core::failover::clear`): the law's step from it is
    /// not the paper's.
    fn steering_clear(&self, s: &State) -> bool {
        let c = self.clearance_m;
        let at = |k: usize| enclose_core::Vec2::new(s.agents[k][0], s.agents[k][1]);
        self.excluded.iter().any(|&j| {
            self.survivors
                .iter()
                .any(|&i| Clearance::acts_at(c, (at(i) - at(j)).norm()))
        })
    }

    /// The truth of the survivors only, numbered 0.. in id order.
    fn project(&self, s: &State) -> State {
        let ids = &self.survivors;
        let pick = |v: &[[f64; 2]]| ids.iter().map(|&j| v[j]).collect::<Vec<_>>();
        let renumber = |v: &[u32]| {
            v.iter()
                .filter_map(|&k| ids.binary_search(&(k as usize)).ok().map(|i| i as u32))
                .collect::<Vec<u32>>()
        };
        let scales = match self.lost_pair {
            Some([i, j]) => {
                let d = ((s.agents[i][0] - s.agents[j][0]).powi(2)
                    + (s.agents[i][1] - s.agents[j][1]).powi(2))
                .sqrt();
                vec![1.0 / d; ids.len()]
            }
            None => ids.iter().map(|&j| s.scales[j]).collect(),
        };
        State {
            header: s.header,
            t: s.t,
            target: s.target,
            agents: pick(&s.agents),
            velocities: pick(&s.velocities),
            scales,
            frames: ids.iter().map(|&j| s.frames[j]).collect(),
            missed: renumber(&s.missed),
            command_age: ids.iter().map(|&j| s.command_age[j]).collect(),
            rejected: s.rejected,
            headings: if s.headings.is_empty() {
                Vec::new()
            } else {
                ids.iter().map(|&j| s.headings[j]).collect()
            },
            saturated: renumber(&s.saturated),
            telemetry: Vec::new(),
            last: s.last,
        }
    }

    /// The run is over for the monitor.
    pub fn mark_ended(&mut self) {
        self.analyzer.mark_ended();
    }

    /// The survivors' analysis.
    pub fn analyzer(&self) -> &Pipeline {
        &self.analyzer
    }

    /// What the segment found.
    pub fn report(&self, complete: bool) -> SegmentReport {
        let a = &self.analyzer;
        let invariants = a.invariants(false);
        let verdict = if complete {
            crate::verdict::verdict_with(a, &invariants, None)
        } else {
            Verdict::Fail
        };
        let first = a.first();
        SegmentReport {
            from_tick: self.from_tick,
            until_tick: self.until_tick,
            excluded: self.excluded.clone(),
            survivors: self.survivors.clone(),
            verdict,
            gamma_minus_start: first.map_or(f64::NAN, |r| r.gamma_minus),
            gamma_minus_end: self.end.map_or(f64::NAN, |e| e.1),
            end_tick: self.end.map_or(self.from_tick, |e| e.0),
            not_checked: match verdict {
                Verdict::Pass => crate::verdict::not_checked(a, &invariants),
                Verdict::Fail => None,
            },
            clearance_ticks: self.clearance_ticks,
            invariants,
        }
    }
}
