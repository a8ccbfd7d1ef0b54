//! What the monitor derives from one tick's truth on its own: the record of
//! `trajectory.csv` and the live view (the optimal similarity, eq. 9 and 11, the costs, eq.
//! 14 and 15, the centroid's distance to the target), and the closest pairs.

use enclose_core::config::Config;
use enclose_core::contracts::report::Closest;
use enclose_core::cost::costs;
use enclose_core::wire::State;
use enclose_core::Vec2;

/// What the monitor derives from one tick, for `trajectory.csv` and the live view.
#[derive(Debug, Clone, PartialEq)]
pub struct TickRecord {
    pub tick: u64,
    /// Time, s.
    pub t: f64,
    /// Target position.
    pub target: Vec2,
    /// Agent positions.
    pub agents: Vec<Vec2>,
    /// Optimal rotation of the truth, eq. (9) (NaN if degenerate).
    pub alpha_o: f64,
    /// Optimal scale of the truth, eq. (11) (NaN if degenerate).
    pub s_o: f64,
    /// gamma, eq. (14).
    pub gamma: f64,
    /// gamma_minus, eq. (15).
    pub gamma_minus: f64,
    /// Distance from the agents' centroid to the target.
    pub centroid_distance: f64,
    /// Unicycles: the robots' headings, world frame, rad (`agents` are their offset
    /// points); empty for single integrators.
    pub headings: Vec<f64>,
}

impl TickRecord {
    /// What the monitor derives from one tick's truth.
    pub(crate) fn of(config: &Config, state: &State, agents: &[Vec2]) -> Self {
        let target = Vec2::new(state.target[0], state.target[1]);
        let centroid = agents.iter().sum::<Vec2>() / agents.len() as f64;
        let c = costs(&config.pattern, agents, target).ok();
        let (alpha_o, s_o) = c
            .map(|c| (c.fit.alpha_o, c.fit.s_o))
            .unwrap_or((f64::NAN, f64::NAN));
        let (gamma, gamma_minus) = c
            .map(|c| (c.gamma, c.gamma_minus))
            .unwrap_or((f64::NAN, f64::NAN));
        Self {
            tick: state.header.tick,
            t: state.t,
            target,
            agents: agents.to_vec(),
            alpha_o,
            s_o,
            gamma,
            gamma_minus,
            centroid_distance: (centroid - target).norm(),
            headings: state.headings.clone(),
        }
    }
}

/// The closest two agents and the agent closest to the target (`j = n`), at one tick.
pub(crate) fn closest(
    agents: &[Vec2],
    target: Vec2,
    tick: u64,
) -> (Option<Closest>, Option<Closest>) {
    let n = agents.len();
    let mut closest_target: Option<Closest> = None;
    let mut closest_agents: Option<Closest> = None;
    for i in 0..n {
        let d = (agents[i] - target).norm();
        if closest_target.is_none_or(|c| d < c.distance) {
            closest_target = Some(Closest {
                distance: d,
                tick,
                i,
                j: n,
            });
        }
        for j in (i + 1)..n {
            let d = (agents[i] - agents[j]).norm();
            if closest_agents.is_none_or(|c| d < c.distance) {
                closest_agents = Some(Closest {
                    distance: d,
                    tick,
                    i,
                    j,
                });
            }
        }
    }
    (closest_agents, closest_target)
}
