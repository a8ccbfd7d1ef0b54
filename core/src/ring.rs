//! The team as a ring around the target: each agent's distance to the target, its bearing,
//! the angular gaps to its neighbours. The `encircle` law steers by these; the monitor
//! measures them for every law (final radius and angular speed, gaps against `2 pi / N`).

use std::f64::consts::TAU;

use crate::Vec2;

/// The gaps from bearing `bearings[i]` to the nearest bearing counter-clockwise and to the
/// nearest clockwise, each in `(0, 2 pi]` (both `2 pi` with one agent).
pub fn gaps(bearings: &[f64], i: usize) -> (f64, f64) {
    let mut ccw = TAU;
    let mut cw = TAU;
    for (j, b) in bearings.iter().enumerate() {
        if j == i {
            continue;
        }
        let d = (b - bearings[i]).rem_euclid(TAU);
        if d > 0.0 {
            ccw = ccw.min(d);
            cw = cw.min(TAU - d);
        }
    }
    (ccw, cw)
}

/// The ring at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ring {
    /// Mean distance from the target.
    pub radius_mean: f64,
    /// Smallest distance from the target.
    pub radius_min: f64,
    /// Largest distance from the target.
    pub radius_max: f64,
    /// Largest `|gap - 2 pi / N|` over the counter-clockwise gaps, rad.
    pub gap_error_max: f64,
    /// Mean angular speed around the target over the last tick, rad/s (NaN without one).
    pub angular_speed: f64,
}

/// Bearings of `agents` around `target`.
pub fn bearings(agents: &[Vec2], target: Vec2) -> Vec<f64> {
    agents
        .iter()
        .map(|p| {
            let r = p - target;
            r.y.atan2(r.x)
        })
        .collect()
}

/// The ring of `agents` around `target`; with the previous tick's, `dt` before, its angular
/// speed.
pub fn measure(agents: &[Vec2], target: Vec2, previous: Option<(&[Vec2], Vec2)>, dt: f64) -> Ring {
    let n = agents.len().max(1) as f64;
    let radii: Vec<f64> = agents.iter().map(|p| (p - target).norm()).collect();
    let b = bearings(agents, target);
    let even = TAU / n;
    let gap_error_max = (0..agents.len())
        .map(|i| (gaps(&b, i).0 - even).abs())
        .fold(0.0, f64::max);
    let angular_speed = previous.map_or(f64::NAN, |(prev, prev_target)| {
        let pb = bearings(prev, prev_target);
        b.iter()
            .zip(&pb)
            .map(|(now, before)| crate::wrap_angle(now - before) / dt)
            .sum::<f64>()
            / n
    });
    Ring {
        radius_mean: radii.iter().sum::<f64>() / n,
        radius_min: radii.iter().copied().fold(f64::INFINITY, f64::min),
        radius_max: radii.iter().copied().fold(0.0, f64::max),
        gap_error_max,
        angular_speed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_even_ring_turning_has_no_gap_error_and_its_angular_speed() {
        let at = |phase: f64| -> Vec<Vec2> {
            (0..4)
                .map(|i| {
                    let a = phase + i as f64 * TAU / 4.0;
                    Vec2::new(1.0 + 2.0 * a.cos(), -1.0 + 2.0 * a.sin())
                })
                .collect()
        };
        let t = Vec2::new(1.0, -1.0);
        let (a, b) = (at(0.3), at(0.31));
        let r = measure(&b, t, Some((&a, t)), 0.01);
        assert!((r.radius_mean - 2.0).abs() < 1e-12 && r.gap_error_max < 1e-12);
        assert!((r.angular_speed - 1.0).abs() < 1e-9, "{r:?}");
        let (ccw, cw) = gaps(&bearings(&b, t), 0);
        assert!((ccw - TAU / 4.0).abs() < 1e-12 && (cw - TAU / 4.0).abs() < 1e-12);
        let uneven = [b[0], b[1], b[1] + Vec2::new(0.0, 0.1), b[3]];
        assert!(measure(&uneven, t, None, 0.01).gap_error_max > 0.01);
    }
}
