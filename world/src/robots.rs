//! Unicycle robots in the world (`swarm.model = "unicycle"`): their headings, the limits
//! their actuators apply, and the exact arc each input pair drives over a tick
//! ([`enclose_core::unicycle`]). The simulation's positions are then the offset points the
//! law runs on.

use enclose_core::config::Model;
use enclose_core::unicycle::{Inputs, Unicycle};
use enclose_core::{rotate, Vec2};

/// The robots of a unicycle run.
#[derive(Debug, Clone)]
pub struct Robots {
    robot: Unicycle,
    headings: Vec<f64>,
    /// Heading change over the tick being applied, per robot.
    turns: Vec<f64>,
    /// Robots whose inputs over the tick being applied hit a limit.
    saturated: Vec<u32>,
    /// Each robot's inputs over the tick being applied, after the limits.
    applied: Vec<Option<Inputs>>,
}

impl Robots {
    /// The robots of `model`, if it is unicycles, and their offset points from the axle
    /// centres `initial`.
    pub fn new(model: &Model, initial: &[Vec2]) -> Option<(Self, Vec<Vec2>)> {
        let Model::Unicycle { robot, headings } = model else {
            return None;
        };
        let points = model.points(initial);
        let robots = Self {
            robot: *robot,
            headings: headings.clone(),
            turns: vec![0.0; headings.len()],
            saturated: Vec::new(),
            applied: vec![None; headings.len()],
        };
        Some((robots, points))
    }

    /// Headings now, world frame, rad.
    pub fn headings(&self) -> &[f64] {
        &self.headings
    }

    /// Robots whose inputs for the tick being applied were clamped.
    pub fn saturated(&self) -> &[u32] {
        &self.saturated
    }

    /// Each robot's inputs over the tick being applied, after the limits (`None`: it stands
    /// still).
    pub fn applied(&self) -> &[Option<Inputs>] {
        &self.applied
    }

    /// Robot k's heading is `heading` (a real robot's, as its pose says).
    pub fn set_heading(&mut self, k: usize, heading: f64) {
        self.headings[k] = heading;
    }

    /// What robot k senses of itself, in the world frame: its offset point from its axle
    /// centre, `l (cos theta_k, sin theta_k)` (which tells it its heading).
    pub fn own_offset(&self, k: usize) -> Vec2 {
        rotate(Vec2::new(self.robot.offset, 0.0), self.headings[k])
    }

    /// The world-frame velocity of each offset point over the tick from each robot's inputs
    /// `[v, omega]` (`None`: it stands still), after the actuators' limits; the turns and
    /// the saturated robots are kept for [`Robots::step`] and the state.
    pub fn velocities(&mut self, inputs: &[Option<Inputs>], dt: f64) -> Vec<Vec2> {
        self.saturated.clear();
        inputs
            .iter()
            .enumerate()
            .map(|(k, input)| {
                self.applied[k] = None;
                let Some(i) = *input else {
                    self.turns[k] = 0.0;
                    return Vec2::zeros();
                };
                let (applied, hit) = self.robot.limit(i);
                self.applied[k] = Some(applied);
                if hit {
                    self.saturated.push(k as u32);
                }
                let (d, turn) = self.robot.advance(self.headings[k], applied, dt);
                self.turns[k] = turn;
                d / dt
            })
            .collect()
    }

    /// Turn every robot by its input of the tick just applied.
    pub fn step(&mut self) {
        for (h, turn) in self.headings.iter_mut().zip(&self.turns) {
            *h = enclose_core::wrap_angle(*h + turn);
        }
    }
}
