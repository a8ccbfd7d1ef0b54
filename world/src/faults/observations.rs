//! The plan's half on observations: what goes out to each agent (corrupted, delayed, held
//! back, dropped, doubled). See [the plan](super).

use enclose_core::config::ClockMode;
use enclose_core::faults::{FaultKind, MAX_DELAY_TICKS};
use enclose_core::wire::Observation;
use rand::Rng;

use super::{FaultPlan, Outgoing};

impl FaultPlan {
    /// Corrupt agent k's observation by the noise bursts and outliers that hit it.
    fn corrupt(&mut self, tick: u64, k: usize, obs: &mut Observation) {
        for i in 0..self.faults.len() {
            if !self.faults[i].hits(tick, k) {
                continue;
            }
            match self.faults[i].kind.clone() {
                FaultKind::NoiseBurst { noise_std } => {
                    // Extra noise so that the total has std `noise_std`.
                    let extra = (noise_std * noise_std - self.base_noise * self.base_noise)
                        .max(0.0)
                        .sqrt();
                    let own = obs.index_of(k);
                    for (i, p) in obs.agents.iter_mut().enumerate() {
                        if Some(i) != own {
                            p[0] += extra * self.normal();
                            p[1] += extra * self.normal();
                        }
                    }
                    obs.target[0] += extra * self.normal();
                    obs.target[1] += extra * self.normal();
                    self.tallies[i].acted += 1;
                }
                FaultKind::Outlier {
                    probability,
                    magnitude,
                } if self.bernoulli(probability) => {
                    {
                        // One measurement of the others it sees plus the target.
                        let seen = obs.agents.len();
                        let mut j = self.rng.random_range(0..seen);
                        let phi = self.rng.random_range(0.0..std::f64::consts::TAU);
                        let e = [magnitude * phi.cos(), magnitude * phi.sin()];
                        if Some(j) == obs.index_of(k) {
                            j = seen; // the target stands in for our own entry
                        }
                        let p = if j == seen {
                            &mut obs.target
                        } else {
                            &mut obs.agents[j]
                        };
                        p[0] += e[0];
                        p[1] += e[1];
                        self.tallies[i].acted += 1;
                    }
                }
                _ => {}
            }
        }
    }

    /// What goes out to every agent at `tick`, given what each senses (`observations`,
    /// agent by agent). In realtime, delayed observations of earlier ticks that are due now
    /// go out too, after the fresh ones.
    pub fn outgoing(&mut self, tick: u64, observations: Vec<Observation>) -> Vec<Outgoing> {
        if self.faults.is_empty() {
            // No fault declared: no history to keep, nothing to draw.
            return observations
                .into_iter()
                .map(|obs| Outgoing {
                    messages: vec![obs],
                    answer_expected: true,
                    age: 0,
                })
                .collect();
        }
        let mut out: Vec<Outgoing> = observations
            .into_iter()
            .enumerate()
            .map(|(k, obs)| self.outgoing_to(tick, k, obs))
            .collect();
        if self.mode == ClockMode::Realtime && !self.queued.is_empty() {
            let (due, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.queued)
                .into_iter()
                .partition(|(at, ..)| *at <= tick);
            self.queued = later;
            for (_, k, m) in due {
                out[k].messages.push(m);
            }
        }
        out
    }

    /// What goes out to agent k at `tick`, given what it senses (`obs`): corrupted, delayed,
    /// held back, dropped or doubled by the faults that hit it, in their declared order.
    fn outgoing_to(&mut self, tick: u64, k: usize, mut obs: Observation) -> Outgoing {
        self.corrupt(tick, k, &mut obs);
        let mut o = Outgoing {
            messages: Vec::with_capacity(1),
            answer_expected: true,
            age: 0,
        };
        if self.mode == ClockMode::Lockstep {
            let history = &mut self.sent[k];
            if history.len() > MAX_DELAY_TICKS as usize {
                history.pop_front();
            }
            history.push_back(obs.clone());
        }
        let mut msg = Some(obs);
        let mut release = self.held[k].take();
        for i in 0..self.faults.len() {
            if !self.faults[i].hits(tick, k) {
                continue;
            }
            match self.faults[i].kind.clone() {
                // (Nothing to delay once an earlier fault has dropped it.)
                FaultKind::Delay { on, delay, jitter } if on.obs() && msg.is_some() => {
                    let d = self.delay_ticks(delay, jitter);
                    if d > 0 {
                        self.tallies[i].acted += 1;
                        msg = self.delayed(tick, k, d, msg.take(), &mut o.age);
                    }
                }
                // Hold this one back (unless one is being released now, or it is the
                // last, which must arrive).
                FaultKind::Reorder { probability }
                    if release.is_none()
                        && msg.as_ref().is_some_and(|m| !m.last)
                        && self.bernoulli(probability) =>
                {
                    self.held[k] = msg.take();
                    self.tallies[i].acted += 1;
                }
                FaultKind::Drop { on, probability }
                    if on.obs()
                        && msg.as_ref().is_some_and(|m| !m.last)
                        && self.bernoulli(probability) =>
                {
                    msg = None;
                    release = None;
                    self.tallies[i].acted += 1;
                }
                FaultKind::Duplicate { on, probability }
                    if on.obs() && msg.is_some() && self.bernoulli(probability) =>
                {
                    o.messages.extend(msg.clone());
                    self.tallies[i].acted += 1;
                }
                _ => {}
            }
        }
        o.answer_expected = msg.is_some();
        o.messages.extend(msg);
        o.messages.extend(release);
        o
    }

    /// Agent k's observation `msg` of `tick` under a delay of `d > 0` ticks. Lockstep: the
    /// content of tick - d, stamped now so that it answers this tick (its age into `age`).
    /// Realtime: `msg` queued for tick + d, and nothing goes out now.
    fn delayed(
        &mut self,
        tick: u64,
        k: usize,
        d: u64,
        msg: Option<Observation>,
        age: &mut u64,
    ) -> Option<Observation> {
        match self.mode {
            ClockMode::Lockstep => {
                let h = &self.sent[k];
                let back = (d as usize).min(h.len() - 1);
                let mut old = h[h.len() - 1 - back].clone();
                if let Some(now) = &msg {
                    *age = tick - old.header.tick;
                    old.header = now.header;
                    old.last = now.last;
                }
                Some(old)
            }
            ClockMode::Realtime => {
                if let Some(m) = msg {
                    self.queued.push((tick + d, k, m));
                }
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{config, obs};
    use super::*;

    #[test]
    fn a_dropped_observation_is_not_waited_for() {
        let mut plan = FaultPlan::new(&config(
            "[[faults]]\nkind = \"drop\"\nstart = 0.1\nduration = 0.1\nagents = [1]\non = \"obs\"",
        ));
        let before = plan.outgoing(9, obs(9));
        assert!(before
            .iter()
            .all(|o| o.answer_expected && o.messages.len() == 1));
        let during = plan.outgoing(10, obs(10));
        assert!(during[1].messages.is_empty() && !during[1].answer_expected);
        assert!(during[0].answer_expected && during[2].answer_expected);
        assert_eq!(plan.tallies()[0].acted, 1);
        assert!(plan.outgoing(20, obs(20))[1].answer_expected);
    }

    #[test]
    fn a_lockstep_delay_sends_old_content_stamped_now() {
        let mut plan = FaultPlan::new(&config(
            "[[faults]]\nkind = \"delay\"\nstart = 0.05\nagents = [2]\non = \"obs\"\ndelay = 3",
        ));
        for tick in 0..5 {
            plan.outgoing(tick, obs(tick));
        }
        let out = plan.outgoing(5, obs(5));
        let m = &out[2].messages[0];
        assert_eq!(m.header.tick, 5);
        assert_eq!(m.agents[0][0], 2.0, "content of tick 2");
        assert_eq!(out[2].age, 3);
        assert_eq!(out[0].age, 0);
    }

    /// A dropped observation stays dropped when a delay also hits it: nothing old and
    /// unanswerable goes out (the world would wait for an answer that cannot come).
    #[test]
    fn a_delay_does_not_resurrect_a_dropped_observation() {
        let mut plan = FaultPlan::new(&config(
            "[[faults]]\nkind = \"drop\"\nstart = 0.0\nagents = [0]\non = \"obs\"\n\
             [[faults]]\nkind = \"delay\"\nstart = 0.0\nagents = [0]\non = \"obs\"\ndelay = 2",
        ));
        for tick in 0..10 {
            let out = plan.outgoing(tick, obs(tick));
            assert!(
                out[0].messages.is_empty() && !out[0].answer_expected,
                "tick {tick}"
            );
        }
    }

    #[test]
    fn random_faults_repeat_with_the_seed_and_reorder_holds_one_back() {
        let text = "[[faults]]\nkind = \"reorder\"\nstart = 0.0\nprobability = 0.5";
        let run = || {
            let mut plan = FaultPlan::new(&config(text));
            (0..50)
                .map(|t| {
                    plan.outgoing(t, obs(t))
                        .iter()
                        .map(|o| o.messages.iter().map(|m| m.header.tick).collect::<Vec<_>>())
                        .collect::<Vec<_>>()
                })
                .collect::<Vec<_>>()
        };
        let a = run();
        assert_eq!(a, run());
        // Somewhere an agent got nothing, and on the next tick the new one then the old one.
        let k = (1..50)
            .find(|&t| a[t][0].is_empty())
            .expect("p = 0.5 over 50 ticks holds one back");
        assert_eq!(a[k + 1][0], vec![k as u64 + 1, k as u64]);
    }
}
