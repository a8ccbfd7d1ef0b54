//! Target motions, evaluated at each tick `t_k = k dt`.
//!
//! Every motion except `random-walk` is closed-form in `t`. The random walk is generated
//! tick by tick from its own seeded stream, so that the same seed gives the same path.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::Vec2;

/// How the target moves. Field names are the TOML keys under `[target]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "motion", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TargetMotion {
    /// Does not move.
    Static {
        /// Position.
        start: [f64; 2],
    },
    /// `q(t) = start + velocity t`.
    Linear {
        /// Position at t = 0.
        start: [f64; 2],
        /// Constant velocity.
        velocity: [f64; 2],
    },
    /// `q(t) = start + velocity t + amplitude .* sin(omega .* t + phase)`.
    Sinusoid {
        /// Centre at t = 0.
        start: [f64; 2],
        /// Drift velocity.
        #[serde(default)]
        velocity: [f64; 2],
        /// Amplitude per axis.
        amplitude: [f64; 2],
        /// Angular frequency per axis, rad/s.
        omega: [f64; 2],
        /// Phase per axis, rad.
        #[serde(default)]
        phase: [f64; 2],
    },
    /// `q(t) = center + radius (cos(omega t + phase), sin(omega t + phase))`.
    Circle {
        /// Centre.
        center: [f64; 2],
        /// Radius.
        radius: f64,
        /// Angular rate, rad/s.
        omega: f64,
        /// Phase, rad.
        #[serde(default)]
        phase: f64,
    },
    /// Piecewise linear through `points` at constant `speed`; with `loop = true` it returns
    /// to the first point and goes round again, otherwise it stops at the last.
    Waypoints {
        /// At least two points.
        points: Vec<[f64; 2]>,
        /// Speed along the path.
        speed: f64,
        /// Go round again after the last point.
        #[serde(default, rename = "loop")]
        looping: bool,
    },
    /// Constant speed with a heading that wanders: `heading += turn_std sqrt(dt) N(0,1)`
    /// each tick, from its own stream of the run's seed.
    RandomWalk {
        /// Position at t = 0.
        start: [f64; 2],
        /// Speed.
        speed: f64,
        /// Heading diffusion, rad/sqrt(s).
        #[serde(default = "default_turn_std")]
        turn_std: f64,
    },
    /// Driven from outside: the newest position published on `enclose/<swarm>/target`
    /// (JSON `[x, y]` or `{"x": .., "y": ..}`), `start` until the first one arrives. Not
    /// reproducible: where the target is at a tick depends on when the positions arrive.
    External {
        /// Position until the first external one.
        start: [f64; 2],
    },
}

fn default_turn_std() -> f64 {
    1.0
}

/// Why a motion is not usable; the message names the key under `[target]`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("target.{key}: {message}")]
pub struct MotionError {
    /// The TOML key under `[target]`.
    pub key: &'static str,
    /// What is wrong and what to do.
    pub message: String,
}

fn finite(key: &'static str, values: &[f64]) -> Result<(), MotionError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(MotionError {
            key,
            message: "must be finite numbers".into(),
        })
    }
}

impl TargetMotion {
    /// Check the parameters: finite numbers, positive speeds, at least two waypoints.
    pub fn validate(&self) -> Result<(), MotionError> {
        match self {
            TargetMotion::Static { start } | TargetMotion::External { start } => {
                finite("start", start)
            }
            TargetMotion::Linear { start, velocity } => {
                finite("start", start)?;
                finite("velocity", velocity)
            }
            TargetMotion::Sinusoid {
                start,
                velocity,
                amplitude,
                omega,
                phase,
            } => {
                finite("start", start)?;
                finite("velocity", velocity)?;
                finite("amplitude", amplitude)?;
                finite("omega", omega)?;
                finite("phase", phase)
            }
            TargetMotion::Circle {
                center,
                radius,
                omega,
                phase,
            } => {
                finite("center", center)?;
                finite("radius", &[*radius])?;
                finite("omega", &[*omega])?;
                finite("phase", &[*phase])?;
                if *radius < 0.0 {
                    return Err(MotionError {
                        key: "radius",
                        message: format!("must be >= 0, got {radius}"),
                    });
                }
                Ok(())
            }
            TargetMotion::Waypoints { points, speed, .. } => {
                if points.len() < 2 {
                    return Err(MotionError {
                        key: "points",
                        message: format!("needs at least 2 points, got {}", points.len()),
                    });
                }
                for p in points {
                    finite("points", p)?;
                }
                if !(speed.is_finite() && *speed > 0.0) {
                    return Err(MotionError {
                        key: "speed",
                        message: format!("must be > 0, got {speed}"),
                    });
                }
                Ok(())
            }
            TargetMotion::RandomWalk {
                start,
                speed,
                turn_std,
            } => {
                finite("start", start)?;
                if !(speed.is_finite() && *speed >= 0.0) {
                    return Err(MotionError {
                        key: "speed",
                        message: format!("must be >= 0, got {speed}"),
                    });
                }
                if !(turn_std.is_finite() && *turn_std >= 0.0) {
                    return Err(MotionError {
                        key: "turn_std",
                        message: format!("must be >= 0, got {turn_std}"),
                    });
                }
                Ok(())
            }
        }
    }

    /// A path generator for this motion, ticking at `dt_secs`.
    pub fn path(&self, dt_secs: f64, seed: u64) -> TargetPath {
        TargetPath::new(self.clone(), dt_secs, seed)
    }
}

/// The target's position tick by tick. Ask for ticks in increasing order (the random walk
/// is generated sequentially; the other motions are closed-form and may be asked anything).
#[derive(Debug, Clone)]
pub struct TargetPath {
    motion: TargetMotion,
    dt_secs: f64,
    walk: Option<Walk>,
    external: Option<Vec2>,
}

#[derive(Debug, Clone)]
struct Walk {
    rng: ChaCha8Rng,
    tick: u64,
    position: Vec2,
    heading: f64,
}

/// Stream id mixed into the run's seed for the random walk, so that the target's path does
/// not change when other uses of the seed (noise, frames) do.
const WALK_STREAM: u64 = 0x7461_7267_6574; // "target"

impl TargetPath {
    fn new(motion: TargetMotion, dt_secs: f64, seed: u64) -> Self {
        let walk = match &motion {
            TargetMotion::RandomWalk { start, .. } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed ^ WALK_STREAM);
                let heading =
                    rand::Rng::random_range(&mut rng, -std::f64::consts::PI..std::f64::consts::PI);
                Some(Walk {
                    rng,
                    tick: 0,
                    position: Vec2::new(start[0], start[1]),
                    heading,
                })
            }
            _ => None,
        };
        Self {
            motion,
            dt_secs,
            walk,
            external: None,
        }
    }

    /// An `external` target's newest position (ignored by the other motions).
    pub fn set_external(&mut self, position: Vec2) {
        self.external = Some(position);
    }

    /// Position at tick `k` (t = k dt).
    pub fn position(&mut self, tick: u64) -> Vec2 {
        let t = tick as f64 * self.dt_secs;
        let v = |a: [f64; 2]| Vec2::new(a[0], a[1]);
        match &self.motion {
            TargetMotion::Static { start } => v(*start),
            TargetMotion::External { start } => self.external.unwrap_or_else(|| v(*start)),
            TargetMotion::Linear { start, velocity } => v(*start) + v(*velocity) * t,
            TargetMotion::Sinusoid {
                start,
                velocity,
                amplitude,
                omega,
                phase,
            } => {
                v(*start)
                    + v(*velocity) * t
                    + Vec2::new(
                        amplitude[0] * (omega[0] * t + phase[0]).sin(),
                        amplitude[1] * (omega[1] * t + phase[1]).sin(),
                    )
            }
            TargetMotion::Circle {
                center,
                radius,
                omega,
                phase,
            } => {
                let a = omega * t + phase;
                v(*center) + Vec2::new(a.cos(), a.sin()) * *radius
            }
            TargetMotion::Waypoints {
                points,
                speed,
                looping,
            } => waypoint_at(points, *speed, *looping, t),
            TargetMotion::RandomWalk {
                speed, turn_std, ..
            } => {
                let (speed, turn_std, dt) = (*speed, *turn_std, self.dt_secs);
                let walk = self
                    .walk
                    .as_mut()
                    .expect("random walk state exists for random-walk motion");
                while walk.tick < tick {
                    walk.position +=
                        Vec2::new(walk.heading.cos(), walk.heading.sin()) * (speed * dt);
                    let z: f64 = StandardNormal.sample(&mut walk.rng);
                    walk.heading += turn_std * dt.sqrt() * z;
                    walk.tick += 1;
                }
                walk.position
            }
        }
    }

    /// The largest speed over ticks `0..=steps`, by finite differences of the path (the
    /// quantity Theorem 5.5 bounds).
    pub fn max_speed(&self, steps: u64) -> f64 {
        let mut path = self.clone();
        let mut prev = path.position(0);
        let mut max = 0.0f64;
        for k in 1..=steps {
            let q = path.position(k);
            max = max.max((q - prev).norm() / self.dt_secs);
            prev = q;
        }
        max
    }

    /// The largest acceleration over ticks `0..=steps`, by second differences of the path
    /// (0 with fewer than three ticks).
    pub fn max_acceleration(&self, steps: u64) -> f64 {
        let mut path = self.clone();
        let (mut before, mut prev) = (path.position(0), path.position(1));
        let mut max = 0.0f64;
        for k in 2..=steps {
            let q = path.position(k);
            max = max.max((q - 2.0 * prev + before).norm() / (self.dt_secs * self.dt_secs));
            (before, prev) = (prev, q);
        }
        max
    }
}

fn waypoint_at(points: &[[f64; 2]], speed: f64, looping: bool, t: f64) -> Vec2 {
    let pts: Vec<Vec2> = points.iter().map(|p| Vec2::new(p[0], p[1])).collect();
    let mut legs: Vec<(Vec2, Vec2)> = pts.windows(2).map(|w| (w[0], w[1])).collect();
    if looping {
        legs.push((pts[pts.len() - 1], pts[0]));
    }
    let total: f64 = legs.iter().map(|(a, b)| (b - a).norm()).sum();
    if total <= 0.0 {
        return pts[0];
    }
    let mut s = speed * t;
    if looping {
        s = s.rem_euclid(total);
    } else if s >= total {
        return pts[pts.len() - 1];
    }
    for (a, b) in &legs {
        let len = (b - a).norm();
        if s <= len {
            return if len > 0.0 {
                a + (b - a) * (s / len)
            } else {
                *a
            };
        }
        s -= len;
    }
    legs.last().map(|l| l.1).unwrap_or(pts[0])
}

/// Largest external target message [`parse_external`] reads, bytes.
pub const MAX_EXTERNAL_BYTES: usize = 4096;

/// An external target's position from JSON: `[x, y]` or `{"x": x, "y": y}`, finite, at most
/// [`MAX_EXTERNAL_BYTES`] long. Anyone may publish it (`motion = "external"`): anything
/// else is `None`, to be counted as rejected.
pub fn parse_external(bytes: &[u8]) -> Option<Vec2> {
    #[derive(serde::Deserialize)]
    #[serde(untagged)]
    enum Json {
        Pair([f64; 2]),
        Named { x: f64, y: f64 },
    }
    if bytes.len() > MAX_EXTERNAL_BYTES {
        return None;
    }
    let p = match serde_json::from_slice::<Json>(bytes).ok()? {
        Json::Pair([x, y]) | Json::Named { x, y } => Vec2::new(x, y),
    };
    (p.x.is_finite() && p.y.is_finite()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn external_positions_are_json_pairs_or_points_of_finite_numbers() {
        assert_eq!(parse_external(b"[1.5, -2]"), Some(Vec2::new(1.5, -2.0)));
        assert_eq!(
            parse_external(br#"{"x": 0.25, "y": 3}"#),
            Some(Vec2::new(0.25, 3.0))
        );
        for bad in [
            &b"[1]"[..],
            b"[1, 2, 3]",
            b"{\"x\": 1}",
            b"[1e999, 0]",
            b"nope",
            b"",
        ] {
            assert_eq!(
                parse_external(bad),
                None,
                "{}",
                String::from_utf8_lossy(bad)
            );
        }
        let huge = format!("[1, {}2]", " ".repeat(MAX_EXTERNAL_BYTES));
        assert_eq!(parse_external(huge.as_bytes()), None);
    }

    #[test]
    fn closed_forms() {
        let m = TargetMotion::Sinusoid {
            start: [1.0, 2.0],
            velocity: [0.1, 0.0],
            amplitude: [0.5, 0.25],
            omega: [1.0, 2.0],
            phase: [0.0, 0.5],
        };
        let mut p = m.path(0.01, 0);
        let q = p.position(100);
        assert!((q.x - (1.0 + 0.1 + 0.5 * 1f64.sin())).abs() < 1e-12);
        assert!((q.y - (2.0 + 0.25 * (2.0f64 + 0.5).sin())).abs() < 1e-12);
        let mut c = TargetMotion::Circle {
            center: [0.0, 0.0],
            radius: 2.0,
            omega: 1.0,
            phase: 0.0,
        }
        .path(0.5, 0);
        assert!((c.position(0) - Vec2::new(2.0, 0.0)).norm() < 1e-12);
        assert!((c.position(1).norm() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn waypoints_loop_and_stop() {
        let pts = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        let mut once = TargetMotion::Waypoints {
            points: pts.clone(),
            speed: 1.0,
            looping: false,
        }
        .path(0.5, 0);
        assert!((once.position(1) - Vec2::new(0.5, 0.0)).norm() < 1e-12);
        assert!((once.position(3) - Vec2::new(1.0, 0.5)).norm() < 1e-12);
        assert!((once.position(100) - Vec2::new(1.0, 1.0)).norm() < 1e-12);
        let total = 2.0 + 2f64.sqrt();
        let mut round = TargetMotion::Waypoints {
            points: pts,
            speed: total,
            looping: true,
        }
        .path(1.0, 0);
        assert!(round.position(3).norm() < 1e-9);
    }

    /// A circle of radius r at omega: acceleration r omega^2 (to 1e-6 with dt = 1 ms); a
    /// line: none.
    #[test]
    fn max_acceleration_is_the_paths() {
        let circle = TargetMotion::Circle {
            center: [1.0, 2.0],
            radius: 0.5,
            omega: 2.0,
            phase: 0.3,
        };
        let a = circle.path(0.001, 0).max_acceleration(5000);
        assert!((a - 2.0).abs() < 1e-6, "{a}");
        let line = TargetMotion::Linear {
            start: [0.0, 0.0],
            velocity: [0.3, -0.1],
        };
        assert!(line.path(0.01, 0).max_acceleration(100) < 1e-9);
        assert_eq!(line.path(0.01, 0).max_acceleration(1), 0.0);
    }

    #[test]
    fn random_walk_is_seeded_and_keeps_its_speed() {
        let m = TargetMotion::RandomWalk {
            start: [0.0, 0.0],
            speed: 0.5,
            turn_std: 1.0,
        };
        let a: Vec<Vec2> = {
            let mut p = m.path(0.01, 7);
            (0..200).map(|k| p.position(k)).collect()
        };
        let b: Vec<Vec2> = {
            let mut p = m.path(0.01, 7);
            (0..200).map(|k| p.position(k)).collect()
        };
        let c: Vec<Vec2> = {
            let mut p = m.path(0.01, 8);
            (0..200).map(|k| p.position(k)).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!((m.path(0.01, 7).max_speed(200) - 0.5).abs() < 1e-9);
    }

    #[test]
    fn bad_parameters_name_the_key() {
        let e = TargetMotion::Waypoints {
            points: vec![[0.0, 0.0]],
            speed: 1.0,
            looping: false,
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.key, "points");
        let e = TargetMotion::Static {
            start: [f64::NAN, 0.0],
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.to_string(), "target.start: must be finite numbers");
    }
}
