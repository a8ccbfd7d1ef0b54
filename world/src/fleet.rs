//! A world of real robots (`[world] backend = "ros2"`, realtime only): instead of
//! integrating, each tick places every agent where its robot's newest pose says
//! (`Simulation::place`, so that observations and the state are built from the poses
//! exactly as from simulated positions: frames, scales, noise), and sends each robot its
//! command as a `geometry_msgs/msg/Twist` (`enclose_ros2::Fleet`). A robot whose newest
//! pose is older than `world.pose_timeout_ms` is stopped (a zero Twist) and counted, as a
//! missed command and in `world.json`'s `stale_poses`; at the end every robot is stopped.

use std::time::{Duration, Instant};

use enclose_core::{rotate, Vec2};
use enclose_ros2::msg::{Twist, Vector3};
use enclose_ros2::Fleet;

use crate::error::StartupError;
use crate::faults::Answer;
use crate::link::Link;
use crate::world::World;

/// The fleet of a ROS 2 world and what the world keeps of it between ticks.
pub(crate) struct Robots {
    fleet: Fleet,
    pose_timeout: Duration,
    /// Each robot's heading from its newest pose, rad (a single integrator's body frame).
    yaws: Vec<f64>,
    /// Robots whose newest pose is too old at this tick.
    stale: Vec<bool>,
}

impl<L: Link> World<L> {
    /// This world's agents are `fleet`'s robots; a pose older than `pose_timeout` stops one.
    pub fn with_fleet(mut self, fleet: Fleet, pose_timeout: Duration) -> Self {
        let n = self.sim.n_agents();
        self.summary.stale_poses = vec![0; n];
        self.fleet = Some(Robots {
            fleet,
            pose_timeout,
            yaws: vec![0.0; n],
            stale: vec![false; n],
        });
        self
    }

    /// Before tick 0: wait (within `clock.startup_timeout`) for every robot's first pose.
    pub fn await_fleet(&mut self) -> Result<(), StartupError> {
        let Some(robots) = &self.fleet else {
            return Ok(());
        };
        let waited = self.config.clock.startup_timeout;
        let missing = robots.fleet.await_poses(Instant::now() + waited);
        if missing.is_empty() {
            return Ok(());
        }
        Err(StartupError::TimedOut {
            waited,
            missing: format!("the poses of robots {missing:?} (see `[world] pose_topic`)"),
        })
    }

    /// Place every robot with a fresh pose where it is; mark the others stale (they stay
    /// where they were last seen).
    pub(crate) fn sense_fleet(&mut self, now: Instant) {
        let Some(robots) = &mut self.fleet else {
            return;
        };
        for (k, pose) in robots.fleet.poses().into_iter().enumerate() {
            let fresh = pose.filter(|p| now.saturating_duration_since(p.at) <= robots.pose_timeout);
            robots.stale[k] = fresh.is_none();
            if let Some(p) = fresh {
                robots.yaws[k] = p.yaw;
                self.sim.place(k, Vec2::new(p.x, p.y), p.yaw);
            }
        }
    }

    /// A robot whose pose is stale gets no command this tick: counted as missed (if it had
    /// one) and as a stale pose.
    pub(crate) fn hold_stale(&mut self, answers: &mut [Option<Answer>]) {
        let Some(robots) = &self.fleet else {
            return;
        };
        for (k, answer) in answers.iter_mut().enumerate() {
            if robots.stale[k] {
                self.summary.stale_poses[k] += 1;
                if answer.take().is_some() {
                    self.summary.missed[k] += 1;
                }
            }
        }
    }

    /// Send each robot the command applied this tick (`velocities`, world frame, as
    /// `Simulation::world_velocities` made them): a unicycle its limited `v` and `omega`, a
    /// single integrator its velocity in its own body frame; no command, a zero Twist.
    pub(crate) fn drive_fleet(&mut self, velocities: &[Vec2]) {
        let Some(robots) = &mut self.fleet else {
            return;
        };
        for (k, u) in velocities.iter().enumerate() {
            let twist = match self.sim.robots() {
                Some(r) => r.applied()[k].map_or_else(Twist::default, |i| Twist {
                    linear: Vector3 {
                        x: i.v,
                        ..Default::default()
                    },
                    angular: Vector3 {
                        z: i.omega,
                        ..Default::default()
                    },
                }),
                None => {
                    let body = rotate(*u, -robots.yaws[k]);
                    Twist {
                        linear: Vector3 {
                            x: body.x,
                            y: body.y,
                            z: 0.0,
                        },
                        ..Default::default()
                    }
                }
            };
            if let Err(e) = robots.fleet.send(k, &twist) {
                tracing::warn!("robot {k}: {e}");
            }
        }
    }

    /// Whether the agents are real robots (then the world does not integrate).
    pub(crate) fn has_fleet(&self) -> bool {
        self.fleet.is_some()
    }

    /// Stop every robot (the run is over).
    pub(crate) fn stop_fleet(&mut self) {
        if let Some(robots) = &mut self.fleet {
            robots.fleet.stop_all();
            tracing::info!("every robot sent a zero Twist");
        }
    }
}
