//! A run whose monitor was killed (a `monitor-crash`, or a monitor that died and was
//! replaced by `[monitor] restart`) must still end with a report of the whole run: its
//! successor recovered the ticks it missed from the world (`report.json` `takeover`), none
//! was lost, and the report reaches the last tick; in lockstep, where no state is dropped on
//! the way, it has every tick. Such a run that passed its verdict otherwise fails the cell
//! as `coverage`.

use enclose_core::config::ClockMode;
use enclose_core::contracts::faults::{Act, Process};

use super::files::RunFiles;

/// Whether the monitor of the run was killed or died (and so a successor wrote the report).
pub fn monitor_was_lost(files: &RunFiles) -> bool {
    files.faults.as_ref().is_some_and(|f| {
        f.done
            .iter()
            .any(|d| d.process == Process::Monitor && d.act == Act::Kill && d.ok)
            || f.revived.iter().any(|r| r.process == Process::Monitor)
    })
}

/// What the report of a run whose monitor was lost leaves uncovered, in words; none when it
/// covers every tick with the outage named (or the monitor was never lost).
pub fn uncovered(files: &RunFiles) -> Option<String> {
    if !monitor_was_lost(files) {
        return None;
    }
    let Some(r) = &files.report else {
        return Some("no report.json".into());
    };
    let Some(t) = &r.takeover else {
        return Some("the report does not name the monitor's outage (no `takeover`)".into());
    };
    if let Some(lost) = t.lost {
        return Some(format!("ticks {} were checked by no monitor", lost.words()));
    }
    if t.recovered.is_none() {
        return Some("nothing was recovered from the world's recent states".into());
    }
    let last = r.summary.last_tick.unwrap_or(0);
    if !r.complete {
        return Some(format!(
            "the report ends at tick {last}, before the run's last"
        ));
    }
    if r.mode == ClockMode::Lockstep && r.ticks != last + 1 {
        return Some(format!("{} ticks of 0..={last} in the report", r.ticks));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::contracts::faults::{Done, FaultsLog};

    #[test]
    fn only_a_run_whose_monitor_was_killed_must_name_the_outage() {
        let mut files = RunFiles::default();
        assert_eq!(uncovered(&files), None, "nothing done to the monitor");
        let kill = |process| Done {
            fault: 0,
            process,
            act: Act::Kill,
            planned_tick: 200,
            at_tick: 201,
            child: "x".into(),
            ok: true,
            unix_secs: 0.0,
            dropped: None,
        };
        files.faults = Some(FaultsLog {
            done: vec![kill(Process::Agent(1))],
            ..Default::default()
        });
        assert_eq!(uncovered(&files), None, "an agent's crash");
        files.faults = Some(FaultsLog {
            done: vec![kill(Process::Monitor)],
            ..Default::default()
        });
        assert_eq!(uncovered(&files).as_deref(), Some("no report.json"));
    }
}
