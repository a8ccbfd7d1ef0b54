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
use crate::sim::Simulation;

/// The fleet of a ROS 2 world and what the world keeps of it between ticks.
pub(crate) struct RealRobots {
    fleet: Fleet,
    pose_timeout: Duration,
    /// Each robot's heading from its newest pose, rad (a single integrator's body frame).
    yaws: Vec<f64>,
    /// Robots whose newest pose is too old at this tick.
    stale: Vec<bool>,
}

impl RealRobots {
    /// The `n` robots of `fleet`; a pose older than `pose_timeout` stops one.
    pub(crate) fn new(fleet: Fleet, pose_timeout: Duration, n: usize) -> Self {
        Self {
            fleet,
            pose_timeout,
            yaws: vec![0.0; n],
            stale: vec![false; n],
        }
    }

    /// Before tick 0: wait (within `waited`, `clock.startup_timeout`) for every robot's
    /// first pose.
    pub(crate) fn await_poses(&self, waited: Duration) -> Result<(), StartupError> {
        let missing = self.fleet.await_poses(Instant::now() + waited);
        if missing.is_empty() {
            return Ok(());
        }
        Err(StartupError::TimedOut {
            waited,
            missing: format!("the poses of robots {missing:?} (see `[world] pose_topic`)"),
        })
    }

    /// Place every robot with a fresh pose where it is in `sim`; mark the others stale
    /// (they stay where they were last seen).
    pub(crate) fn sense(&mut self, now: Instant, sim: &mut Simulation) {
        for (k, pose) in self.fleet.poses().into_iter().enumerate() {
            let fresh = pose.filter(|p| now.saturating_duration_since(p.at) <= self.pose_timeout);
            self.stale[k] = fresh.is_none();
            if let Some(p) = fresh {
                self.yaws[k] = p.yaw;
                sim.place(k, Vec2::new(p.x, p.y), p.yaw);
            }
        }
    }

    /// A robot whose pose is stale gets no command this tick: counted as missed (if it had
    /// one) and as a stale pose, into `world.json`'s `missed` and `stale_poses`.
    pub(crate) fn hold_stale(
        &self,
        answers: &mut [Option<Answer>],
        missed: &mut [u64],
        stale_poses: &mut [u64],
    ) {
        for (k, answer) in answers.iter_mut().enumerate() {
            if self.stale[k] {
                stale_poses[k] += 1;
                if answer.take().is_some() {
                    missed[k] += 1;
                }
            }
        }
    }

    /// Send each robot the command applied this tick (`velocities`, world frame, as
    /// `Simulation::world_velocities` made them): a unicycle its limited `v` and `omega`, a
    /// single integrator its velocity in its own body frame; no command, a zero Twist.
    pub(crate) fn drive(&mut self, velocities: &[Vec2], sim: &Simulation) {
        for (k, u) in velocities.iter().enumerate() {
            let twist = match sim.robots() {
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
                    let body = rotate(*u, -self.yaws[k]);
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
            if let Err(e) = self.fleet.send(k, &twist) {
                tracing::warn!("robot {k}: {e}");
            }
        }
    }

    /// Stop every robot (the run is over).
    pub(crate) fn stop(&mut self) {
        self.fleet.stop_all();
        tracing::info!("every robot sent a zero Twist");
    }
}
