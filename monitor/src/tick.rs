//! The row of `trajectory.csv` and of the live view: what [`crate::facts::Facts`] keeps of
//! one tick for the files and for the summary (the optimal similarity, eq. 9 and 11, the
//! costs, eq. 14 and 15, the centroid's distance to the target).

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
