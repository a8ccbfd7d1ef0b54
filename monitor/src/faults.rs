//! The run's declared faults as the monitor follows them, and what it saw of the tick
//! sequence: one of the two deciding observers ([`crate::observer`]). Each tick it follows
//! every fault ([`crate::outcome::FaultOutcome`]) and says whether the motion is outside the
//! theory at it (the predictor and every check read that); it counts the commands lost at
//! ticks no fault explains and the ticks that never came (those inside a declared router
//! restart apart).

use enclose_core::config::Config;
use enclose_core::contracts::report::FaultReport;
use enclose_core::faults::FaultKind;

use crate::facts::Facts;
use crate::outcome::{FaultOutcome, FaultView};

/// The declared faults followed, and the ticks and commands no fault explains.
#[derive(Debug, Clone)]
pub struct Faults {
    faults: Vec<FaultOutcome>,
    /// Each declared router restart's ticks, first and last.
    restarts: Vec<(u64, u64)>,
    dt_secs: f64,
    /// The centroid's distance to the target at the tick seen before.
    last_centroid: Option<f64>,
    /// Commands not applied at ticks no declared fault explains.
    missed_undeclared: u64,
    /// Ticks the monitor expected but did not see (gaps in the tick sequence).
    ticks_missing: u64,
    /// Ticks not seen while a declared router restart cut the monitor off.
    ticks_missing_excused: u64,
}

/// What the faults need of the run's start: known from its first tick.
#[derive(Debug, Clone, Copy)]
pub struct Start {
    /// The first tick the monitor saw.
    pub first_tick: u64,
    /// The formation error under which it counts as converged again.
    pub converged_error: f64,
}

impl Faults {
    /// The declared faults of `config`, none followed yet.
    pub fn of(config: &Config) -> Self {
        Self {
            faults: config.faults.iter().map(FaultOutcome::new).collect(),
            restarts: config
                .faults
                .iter()
                .filter(|f| matches!(f.kind, FaultKind::RouterRestart))
                .map(|f| (f.start_tick, f.end_tick))
                .collect(),
            dt_secs: config.clock.dt_secs,
            last_centroid: None,
            missed_undeclared: 0,
            ticks_missing: 0,
            ticks_missing_excused: 0,
        }
    }

    /// Follow one tick; whether a declared fault takes the motion outside the theory at it,
    /// or `superseded` (another analysis checks the team from this tick on). Commands lost
    /// at a tick neither explains count against `commands`.
    pub fn on_tick(&mut self, f: &Facts, start: Start, superseded: bool) -> bool {
        let centroid = f.record.centroid_distance;
        let view = FaultView {
            formation_error: f.formation_error,
            converged_error: start.converged_error,
            centroid,
            previous_centroid: self.last_centroid.replace(centroid),
            dt_secs: self.dt_secs,
            first_tick: start.first_tick,
        };
        let lost = f.commands_lost;
        let mut disturbed = false;
        for o in &mut self.faults {
            disturbed |= o.follow(f.tick(), lost, view);
        }
        disturbed |= superseded;
        if !disturbed {
            self.missed_undeclared += lost;
        }
        if let Some(unseen) = f.unseen {
            self.count_unseen(unseen);
        }
        disturbed
    }

    /// Count the ticks `from..=to` that never came.
    fn count_unseen(&mut self, (from, to): (u64, u64)) {
        // A gap that opens inside a declared router restart is the restart's.
        let restart = self.restarts.iter().any(|&(s, e)| (s..=e).contains(&from));
        if restart {
            self.ticks_missing_excused += to - from + 1;
        } else {
            self.ticks_missing += to - from + 1;
        }
        for o in &mut self.faults {
            o.unseen(from, to);
        }
    }

    /// The declared faults as followed so far.
    pub fn reports(&self) -> impl Iterator<Item = &FaultReport> {
        self.faults.iter().map(FaultOutcome::report)
    }

    /// Commands not applied at ticks no declared fault explains.
    pub fn commands_missed(&self) -> u64 {
        self.missed_undeclared
    }

    /// Ticks the monitor expected but did not see.
    pub fn ticks_missing(&self) -> u64 {
        self.ticks_missing
    }

    /// Ticks not seen while a declared router restart cut the monitor off.
    pub fn ticks_missing_excused(&self) -> u64 {
        self.ticks_missing_excused
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{config, facts_at, CONFIG};

    const START: Start = Start {
        first_tick: 0,
        converged_error: 0.05,
    };

    fn with_fault(fault: &str) -> Config {
        Config::from_toml_str(&(CONFIG.replace("steps = 3", "steps = 100") + fault)).unwrap()
    }

    #[test]
    fn a_lost_command_counts_only_where_no_fault_explains_it() {
        let config = with_fault(
            "[[faults]]\nkind = \"freeze\"\nstart = 0.02\nduration = 0.02\nagents = [0]\n",
        );
        let mut faults = Faults::of(&config);
        let mut disturbed = Vec::new();
        for tick in 0..6 {
            let mut f = facts_at(tick);
            f.commands_lost = 1;
            disturbed.push(faults.on_tick(&f, START, false));
        }
        // Ticks 2 and 3 are the freeze's; it recovers at tick 4 only if nothing is lost.
        assert_eq!(disturbed, vec![false, false, true, true, true, true]);
        assert_eq!(faults.commands_missed(), 2);
        assert_eq!(faults.reports().next().unwrap().commands_lost, 4);
    }

    #[test]
    fn a_superseded_tick_is_disturbed_and_its_losses_are_not_counted() {
        let mut faults = Faults::of(&config());
        let mut f = facts_at(0);
        f.commands_lost = 2;
        assert!(faults.on_tick(&f, START, true));
        assert_eq!(faults.commands_missed(), 0);
        assert!(!faults.on_tick(&f, START, false));
        assert_eq!(faults.commands_missed(), 2);
    }

    #[test]
    fn ticks_never_seen_are_missing_unless_a_router_restart_cut_the_monitor_off() {
        let config =
            with_fault("[[faults]]\nkind = \"router-restart\"\nstart = 0.2\nduration = 0.1\n");
        let mut faults = Faults::of(&config);
        let mut f = facts_at(9);
        f.unseen = Some((5, 8));
        faults.on_tick(&f, START, false);
        f.unseen = Some((21, 24));
        faults.on_tick(&f, START, false);
        assert_eq!(faults.ticks_missing(), 4);
        assert_eq!(faults.ticks_missing_excused(), 4);
        assert_eq!(faults.reports().next().unwrap().ticks_not_seen, 4);
    }
}
