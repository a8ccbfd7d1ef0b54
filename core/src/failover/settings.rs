//! What `[swarm.failover]` sets, validated (by `config::failover`), apart from the
//! failover's machinery so that the config reads it without the machinery reading the config.

use super::team::Rule;

/// `[swarm.failover]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Ticks a residual must stay above the threshold before its agent is excluded.
    pub window_ticks: u64,
    /// Ticks summed in each residual (numerators and denominators apart).
    pub average_ticks: u64,
    /// The relative residual above which an agent counts as failing.
    pub threshold: f64,
    /// How the survivors re-form.
    pub rule: Rule,
    /// How near, m, a survivor may come to an excluded robot ([`super::clear`]); 0: off.
    pub clearance_m: f64,
}
