//! What the monitor says about a run, as the typed contracts of
//! [`enclose_core::contracts`]: the live status, `report.json`, and `report.md` (the same
//! in words, [`crate::markdown`]). All are views of the same checks.

use std::path::{Path, PathBuf};

use enclose_core::contracts::report::{
    InvariantReport, InvariantStatus, LawPrecondition, MonitorCost, Report, Transport, Verdict,
};
use enclose_core::contracts::status::{AgentNow, FaultNow, InvariantNow, Status};

use crate::analysis::Analyzer;
use crate::markdown::markdown;
use crate::verdict::verdict_with;
pub use crate::verdict::{fault_phrase, not_checked};
use enclose_core::contracts::failover::FailoverReport;

/// The verdict over everything so far: pass only for a complete run where every invariant
/// holds, or is `unknown` only because a declared fault lasted to the end; with failover,
/// where every failover check holds and the survivors pass after each exclusion.
pub fn verdict(analyzer: &Analyzer, invariants: &[InvariantReport]) -> Verdict {
    let failover = analyzer.failover().map(|f| f.report(analyzer.complete));
    whole_run_verdict(analyzer, invariants, failover.as_ref())
}

/// The whole run's verdict: the team's, and a fail if ticks were lost while the monitor was
/// down (a run not checked whole does not pass).
fn whole_run_verdict(
    analyzer: &Analyzer,
    invariants: &[InvariantReport],
    failover: Option<&FailoverReport>,
) -> Verdict {
    if analyzer.takeover().is_some_and(|t| t.lost.is_some()) {
        return Verdict::Fail;
    }
    verdict_with(analyzer, invariants, failover)
}

/// The tick rate of `ticks` ticks seen over `since_first_secs` of wall time since the first
/// of them: the ticks after the first per second (0 with one tick), so that the wait for
/// the first tick does not count.
pub fn ticks_per_sec(ticks: u64, since_first_secs: f64) -> f64 {
    ticks.saturating_sub(1) as f64 / since_first_secs.max(1e-9)
}

/// The live status, published about 10 times a second (documented in docs/monitor.md,
/// "Live status").
/// `since_first_tick_secs` is the monitor's wall time since the first tick it saw.
pub fn status(analyzer: &Analyzer, swarm: &str, since_first_tick_secs: f64) -> Status {
    let mut invariants = analyzer.invariants(false);
    invariants.extend(failover_now(analyzer));
    let last = analyzer.last();
    Status {
        swarm: swarm.to_string(),
        tick: last.map(|r| r.tick),
        steps: analyzer.config().clock.steps,
        t: last.map(|r| r.t),
        ticks_seen: analyzer.ticks,
        ticks_per_sec: ticks_per_sec(analyzer.ticks, since_first_tick_secs),
        complete: analyzer.complete,
        all_hold: invariants
            .iter()
            .all(|i| i.status != InvariantStatus::Violated),
        s_o: last.map(|r| r.s_o),
        alpha_o: last.map(|r| r.alpha_o),
        gamma: last.map(|r| r.gamma),
        gamma_minus: last.map(|r| r.gamma_minus),
        centroid_distance: last.map(|r| r.centroid_distance),
        outside_theory: analyzer
            .config()
            .law_preconditions()
            .into_iter()
            .filter(|p| !p.holds)
            .map(|p| format!("{}: {}", p.name, p.reason))
            .collect(),
        claims: analyzer.claims(),
        invariants: invariants
            .iter()
            .map(|i| InvariantNow {
                name: i.name.clone(),
                status: i.status,
                current: i.current,
                measured: i.measured,
                tolerance: i.tolerance,
                min_margin: i.min_margin,
                first_violation_tick: i.first_violation_tick,
                reading: i.reading,
            })
            .collect(),
        faults: analyzer
            .faults()
            .map(|f| FaultNow {
                index: f.index,
                kind: f.kind.clone(),
                active: last.is_some_and(|r| r.tick >= f.start_tick && r.tick < f.end_tick),
                recovered_tick: f.recovered_tick,
                reconvergence_secs: f.reconvergence_secs,
            })
            .collect(),
        agents: analyzer
            .health
            .agents
            .iter()
            .map(|a| AgentNow {
                id: a.id,
                alive: a.alive,
                telemetry: a.telemetry,
                missed_commands: a.missed_commands,
                rejected_observations: a.rejected_observations,
                max_command_age: a.max_command_age,
            })
            .collect(),
    }
}

/// With failover, its checks so far, then the invariants of the survivors in force, named
/// `survivors:<name>` (the live status shows them with the run's own).
fn failover_now(analyzer: &Analyzer) -> Vec<InvariantReport> {
    let Some(f) = analyzer.failover() else {
        return Vec::new();
    };
    let mut out = f.report(analyzer.complete).checks;
    if let Some(s) = f.current() {
        out.extend(s.analyzer().invariants(false).into_iter().map(|mut i| {
            i.name = format!("survivors:{}", i.name);
            i
        }));
    }
    out
}

/// `report.json`; `plots` says whether `plots.png` was drawn, `monitor` what watching cost
/// (live runs only).
pub fn report(
    analyzer: &Analyzer,
    swarm: &str,
    config_toml: &str,
    wall_secs: f64,
    plots: String,
    monitor: Option<MonitorCost>,
) -> Report {
    let mut invariants = analyzer.invariants(true);
    let dt = analyzer.config().clock.dt_secs;
    for i in &mut invariants {
        i.first_violation_t = i.first_violation_tick.map(|k| k as f64 * dt);
    }
    let cfg = analyzer.config();
    let h = &analyzer.health;
    let failover = analyzer.failover().map(|f| f.report(analyzer.complete));
    let verdict = whole_run_verdict(analyzer, &invariants, failover.as_ref());
    Report {
        verdict,
        not_checked: match verdict {
            Verdict::Pass => not_checked(analyzer, &invariants),
            Verdict::Fail => None,
        },
        claims: analyzer.claims(),
        name: cfg.name.clone(),
        swarm: swarm.to_string(),
        law: cfg.law.name().to_string(),
        mode: cfg.clock.mode,
        n_agents: cfg.n_agents(),
        ticks: analyzer.ticks,
        complete: analyzer.complete,
        invariants,
        summary: analyzer.summary(),
        law_preconditions: law_preconditions(cfg),
        faults: analyzer.faults().cloned().collect(),
        transport: Transport {
            missed_per_agent: h.agents.iter().map(|a| a.missed_commands).collect(),
            ticks_with_missed: h.ticks_with_missed,
            rejected_commands: h.world_rejected_commands,
            rejected_by_monitor: h.rejected_by_monitor,
            rejected_by_monitor_per_topic: h.monitor_rejected.clone(),
            telemetry_per_agent: h.agents.iter().map(|a| a.telemetry).collect(),
            rejected_observations_per_agent: h
                .agents
                .iter()
                .map(|a| a.rejected_observations)
                .collect(),
            telemetry_unmatched: h.telemetry_unmatched,
            ticks_missing: analyzer.ticks_missing(),
            agents: h.agents.clone(),
        },
        wall_secs,
        seed: cfg.sensing.seed,
        config: config_toml.to_string(),
        plots,
        monitor,
        saturation: analyzer.saturation.as_ref().map(|s| s.report().clone()),
        failover,
        takeover: analyzer.takeover(),
        partial_view: analyzer.partial_view(),
    }
}

/// What went wrong writing the report.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file could not be written.
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The report could not be put in JSON.
    #[error("writing report.json: {0}")]
    Json(#[from] serde_json::Error),
}

/// Write `plots.png`, `report.json` and `report.md` into `out`; returns the report.
pub fn write_outputs(
    analyzer: &Analyzer,
    swarm: &str,
    config_toml: &str,
    out: &Path,
    wall_secs: f64,
    monitor: Option<MonitorCost>,
) -> Result<Report, OutputError> {
    let cfg = analyzer.config();
    let claims = analyzer.claims();
    let outside: Vec<String> = law_preconditions(cfg)
        .into_iter()
        .filter(|p| !p.holds)
        .map(|p| p.name)
        .collect();
    let titles = crate::plots::Titles {
        main: format!(
            "{}: law {}, {} agents{}",
            cfg.name,
            cfg.law.name(),
            cfg.n_agents(),
            if outside.is_empty() {
                String::new()
            } else {
                format!(", outside its theory ({} fails)", outside.join(", "))
            }
        ),
        scale: claims
            .iter()
            .find(|c| c.name == "lemma-5.1")
            .map(|c| c.sentence.clone()),
        angle: claims
            .iter()
            .find(|c| c.name == "lemma-5.2")
            .map(|c| c.sentence.clone()),
        unequal_gains: outside.iter().any(|p| p == "equal-gains"),
    };
    let plots = match crate::plots::draw(&analyzer.series, &titles, &out.join("plots.png")) {
        Ok(()) => "plots.png".to_string(),
        Err(e) => {
            tracing::warn!("no plots: {e}");
            format!("not drawn: {e}")
        }
    };
    survivors_plots(analyzer, &titles, out);
    let report = report(analyzer, swarm, config_toml, wall_secs, plots, monitor);
    let md = markdown(&report, cfg);
    let mut unwritten = false;
    for (name, text) in [
        ("report.json", serde_json::to_string_pretty(&report)?),
        ("report.md", md.clone()),
    ] {
        let path = out.join(name);
        if let Err(e) = std::fs::write(&path, text) {
            tracing::warn!("{} could not be written: {e}", path.display());
            // A report cut short would read as another: none is better.
            let _ = std::fs::remove_file(&path);
            unwritten = true;
        }
    }
    if unwritten {
        print_unwritten(&md);
    }
    Ok(report)
}

/// With failover, the survivors' panels after each agreed exclusion, from its tick:
/// `plots-survivors-1.png`, ... (gamma_minus over their reduced pattern, and the rest).
fn survivors_plots(analyzer: &Analyzer, titles: &crate::plots::Titles, out: &Path) {
    let Some(f) = analyzer.failover() else {
        return;
    };
    for (k, s) in f.segments().iter().enumerate() {
        let ids: Vec<String> = s.survivors.iter().map(|j| j.to_string()).collect();
        let claims = s.analyzer().claims();
        let claim = |name: &str| {
            claims
                .iter()
                .find(|c| c.name == name)
                .map(|c| c.sentence.clone())
        };
        let titles = crate::plots::Titles {
            scale: claim("lemma-5.1"),
            angle: claim("lemma-5.2"),
            main: format!(
                "{}: survivors {} from tick {} (agents {:?} excluded), reduced pattern",
                analyzer.config().name,
                ids.join(", "),
                s.from_tick,
                s.excluded
            ),
            ..titles.clone()
        };
        let path = out.join(format!("plots-survivors-{}.png", k + 1));
        if let Err(e) = crate::plots::draw(&s.analyzer().series, &titles, &path) {
            tracing::warn!("no {}: {e}", path.display());
        }
    }
}

/// A report that did not fit on the disk goes to stdout (which the launcher shows): the
/// verdict and what held are never lost with the files. A closed stdout is ignored.
fn print_unwritten(md: &str) {
    use std::io::Write as _;
    let _ = writeln!(
        std::io::stdout(),
        "the report could not be written to disk; here it is:\n{md}"
    );
}

/// The law's preconditions for the run, as report.json and the status carry them.
pub fn law_preconditions(cfg: &enclose_core::config::Config) -> Vec<LawPrecondition> {
    cfg.law_preconditions()
        .into_iter()
        .map(|p| LawPrecondition {
            name: p.name.to_string(),
            holds: p.holds,
            reason: p.reason,
        })
        .collect()
}
