//! One tick's robust fit: from each teammate's windowed residual, whose error is whose.
//!
//! Agent i sees teammate j move relative to itself. Summed over the window, the observed
//! relative displacement minus the predicted one is `r_j = eps_j - delta`, where `eps_j` is
//! j's own error (what j did not do of its command) and `delta` agent i's own (its command
//! not applied: dropped, frozen). With at least 3 teammates `delta` is fitted by least
//! squares, `delta = -mean(r_j)`, robustly: fit with every teammate, and while the worst
//! relative residual is above the threshold, refit without it (at most `floor((m - 1) / 2)`
//! of `m` teammates; ties go to the lowest id, so that every agent takes the same steps).
//! With fewer, `delta = 0` unless the teammates' residuals are one common mode: every one
//! above the threshold and all equal within it, which is agent i's own error.
//!
//! Relative residuals `e_j = |eps_j| / D_j` and `e_i = |delta| / D_i` divide by the
//! predicted motion `D` (summed over the window): frame- and scale-free, so every agent
//! computes the same numbers for the same tick up to rounding. Below `floor` the predicted
//! motion is negligible and the residual is undefined (`None`): never above the threshold.

use crate::Vec2;

/// One teammate's windowed residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Teammate {
    /// Its id.
    pub agent_id: usize,
    /// `r_j`: observed minus predicted relative displacement.
    pub residual: Vec2,
    /// `D_j`: its predicted (absolute) motion, in the same units.
    pub motion: f64,
}

/// What one tick's fit found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Verdict {
    /// The agent's own error `delta`.
    pub delta: Vec2,
    /// Each teammate's relative residual `e_j`, in the order given (`None`: undefined).
    pub relative: Vec<Option<f64>>,
    /// The agent's own relative residual `e_i`.
    pub own: Option<f64>,
    /// The teammates the fit kept (the others it rejected as outliers), in the order given.
    pub inliers: Vec<bool>,
}

fn relative(error: Vec2, motion: f64, floor: f64) -> Option<f64> {
    (motion >= floor && motion > 0.0).then(|| error.norm() / motion)
}

/// Fit `delta` over `teammates` (in id order) and say whose residual is whose. `own_motion`
/// is the agent's own predicted motion `D_i`.
pub fn fit(teammates: &[Teammate], own_motion: f64, threshold: f64, floor: f64) -> Verdict {
    let m = teammates.len();
    let mut inliers = vec![true; m];
    let delta = if m >= 3 {
        robust_delta(teammates, &mut inliers, threshold, floor)
    } else {
        common_mode(teammates, threshold, floor).unwrap_or_else(Vec2::zeros)
    };
    Verdict {
        delta,
        relative: teammates
            .iter()
            .map(|t| relative(t.residual + delta, t.motion, floor))
            .collect(),
        own: relative(delta, own_motion, floor),
        inliers,
    }
}

/// `delta = -mean(r_j)` over the inliers, rejecting the worst while it is above threshold.
fn robust_delta(teammates: &[Teammate], inliers: &mut [bool], threshold: f64, floor: f64) -> Vec2 {
    let m = teammates.len();
    let mut rejections = 0;
    loop {
        let kept = inliers.iter().filter(|k| **k).count() as f64;
        let delta = -teammates
            .iter()
            .zip(inliers.iter())
            .filter(|(_, k)| **k)
            .map(|(t, _)| t.residual)
            .sum::<Vec2>()
            / kept;
        if rejections >= (m - 1) / 2 {
            return delta;
        }
        // The worst inlier; strictly greater, so a tie goes to the lowest id.
        let mut worst: Option<(usize, f64)> = None;
        for (index, t) in teammates.iter().enumerate() {
            if !inliers[index] {
                continue;
            }
            if let Some(e) = relative(t.residual + delta, t.motion, floor) {
                if worst.is_none_or(|(_, w)| e > w) {
                    worst = Some((index, e));
                }
            }
        }
        match worst {
            Some((index, e)) if e > threshold => {
                inliers[index] = false;
                rejections += 1;
            }
            _ => return delta,
        }
    }
}

/// Fewer than 3 teammates: their residuals are the agent's own error only if every one is
/// above threshold and they are equal within it (relative to the smaller motion).
fn common_mode(teammates: &[Teammate], threshold: f64, floor: f64) -> Option<Vec2> {
    let first = teammates.first()?;
    for t in teammates {
        if relative(t.residual, t.motion, floor)? <= threshold {
            return None;
        }
        let apart = (t.residual - first.residual).norm();
        if apart > threshold * t.motion.min(first.motion) {
            return None;
        }
    }
    let mean = teammates.iter().map(|t| t.residual).sum::<Vec2>() / teammates.len() as f64;
    Some(-mean)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mate(agent_id: usize, residual: Vec2, motion: f64) -> Teammate {
        Teammate {
            agent_id,
            residual,
            motion,
        }
    }

    /// Errors e_k of each agent, as agent `me` sees them: r_j = e_j - e_me.
    fn seen_by(me: usize, errors: &[Vec2], motion: f64) -> (Vec<Teammate>, f64) {
        let mates = (0..errors.len())
            .filter(|&j| j != me)
            .map(|j| mate(j, errors[j] - errors[me], motion))
            .collect();
        (mates, motion)
    }

    #[test]
    fn one_stopped_teammate_is_found_by_everyone_with_the_same_number() {
        // Agent 3 of 8 did none of its motion (its error is minus its predicted motion 0.2).
        let mut errors = vec![Vec2::zeros(); 8];
        errors[3] = Vec2::new(-0.12, 0.16);
        for me in 0..8 {
            let (mates, own) = seen_by(me, &errors, 0.2);
            let v = fit(&mates, own, 0.5, 1e-9);
            for (t, e) in mates.iter().zip(&v.relative) {
                let expect = if t.agent_id == 3 { 1.0 } else { 0.0 };
                assert!(
                    (e.unwrap() - expect).abs() < 1e-12,
                    "{me} sees {}: {e:?}",
                    t.agent_id
                );
            }
            let own_expect = if me == 3 { 1.0 } else { 0.0 };
            assert!(
                (v.own.unwrap() - own_expect).abs() < 1e-12,
                "{me}: {:?}",
                v.own
            );
        }
    }

    #[test]
    fn two_failures_of_eight_are_both_rejected_and_three_of_eight_at_most() {
        let mut errors = vec![Vec2::zeros(); 8];
        errors[1] = Vec2::new(0.2, 0.0);
        errors[6] = Vec2::new(0.0, -0.2);
        let (mates, own) = seen_by(0, &errors, 0.2);
        let v = fit(&mates, own, 0.5, 1e-9);
        let kept: Vec<usize> = mates
            .iter()
            .zip(&v.inliers)
            .filter(|(_, k)| **k)
            .map(|(t, _)| t.agent_id)
            .collect();
        assert_eq!(kept, vec![2, 3, 4, 5, 7]);
        assert!(v.delta.norm() < 1e-15);
        // With 7 teammates at most 3 are rejected: a fourth stays in the fit.
        for k in [2, 4, 5] {
            errors[k] = Vec2::new(0.2, 0.2);
        }
        let (mates, own) = seen_by(0, &errors, 0.2);
        let v = fit(&mates, own, 0.5, 1e-9);
        assert_eq!(v.inliers.iter().filter(|k| !**k).count(), 3);
    }

    #[test]
    fn equal_residuals_are_a_tie_broken_by_the_lowest_id() {
        let mut errors = vec![Vec2::zeros(); 4];
        errors[1] = Vec2::new(0.2, 0.0);
        errors[2] = Vec2::new(-0.2, 0.0);
        let (mates, own) = seen_by(0, &errors, 0.2);
        // Three teammates: one rejection; the tie between 1 and 2 goes to 1.
        let v = fit(&mates, own, 0.5, 1e-9);
        assert_eq!(v.inliers, vec![false, true, true]);
    }

    #[test]
    fn with_two_teammates_a_common_mode_is_the_agents_own_error() {
        // Three agents; agent 0 is frozen: both teammates seem to move by minus its error.
        let mut errors = vec![Vec2::zeros(); 3];
        errors[0] = Vec2::new(-0.1, 0.05);
        let motion = errors[0].norm();
        let (mates, own) = seen_by(0, &errors, motion);
        let v = fit(&mates, own, 0.5, 1e-9);
        assert!((v.own.unwrap() - 1.0).abs() < 1e-12);
        assert!(v.relative.iter().all(|e| e.unwrap() < 1e-12));
        // Agent 1 sees agent 0 stopped and agent 2 fine: not a common mode.
        let (mates, own) = seen_by(1, &errors, motion);
        let v = fit(&mates, own, 0.5, 1e-9);
        assert_eq!(v.own, Some(0.0));
        assert!((v.relative[0].unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(v.relative[1], Some(0.0));
    }

    #[test]
    fn a_negligible_predicted_motion_leaves_the_residual_undefined() {
        let mates = [
            mate(1, Vec2::new(1e-3, 0.0), 1e-12),
            mate(2, Vec2::zeros(), 0.1),
            mate(3, Vec2::zeros(), 0.1),
        ];
        let v = fit(&mates, 1e-12, 0.5, 1e-9);
        assert_eq!(v.relative[0], None);
        assert_eq!(v.own, None);
        assert_eq!(
            v.inliers,
            vec![true; 3],
            "an undefined residual is never rejected"
        );
    }
}
