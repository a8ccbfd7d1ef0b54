//! The teammate predictor: the command the law gives every member of the team, as one agent
//! sees it in its own frame and scale.
//!
//! Section 6 (eq. 36-38): the fit is frame-covariant (`alpha_o` turns with the frame, `s_o`
//! does not) and translation-invariant, so agent i, re-centring its own observation on
//! teammate j and calling the law with j's place, gets exactly j's command rotated into i's
//! frame: `u^i_j = R_i R_j^T u_j`. With measurements up to one common scale (metric, equal
//! constant scales, or every agent normalising to the agreed pair, eq. 39-41) the scale is
//! the same in both frames, and so are the numbers.

use crate::law::{Law, LawError, Sight};
use crate::pattern_fit::{FitError, PatternFit};
use crate::Vec2;

/// Every member's command, in team order, from the team's positions and the target in one
/// agent's frame and scale (any origin) and the team's fit over those positions. `scratch`
/// and `out` are reused buffers; `out` gets one command per member.
#[allow(clippy::too_many_arguments)]
pub fn team_commands(
    law: &mut dyn Law,
    tick: u64,
    dt_secs: f64,
    positions: &[Vec2],
    target: Vec2,
    fit: &Result<PatternFit, FitError>,
    scratch: &mut Vec<Vec2>,
    out: &mut Vec<Vec2>,
) -> Result<(), LawError> {
    out.clear();
    for (member, &at) in positions.iter().enumerate() {
        scratch.clear();
        scratch.extend(positions.iter().map(|p| p - at));
        out.push(law.command(&Sight {
            seen: None,
            agent_id: member,
            tick,
            dt_secs,
            agents: scratch,
            target: target - at,
            fit,
        })?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Controller, Variant};
    use crate::law::LawSpec;
    use crate::pattern::Pattern;
    use crate::pattern_fit::fit;
    use crate::rotate;
    use crate::sensing::normalise_pair;
    use proptest::prelude::*;

    /// How the agents measure: metric, one unknown common scale, or each its own unknown
    /// scale with every agent normalising to the pair (0, 1).
    #[derive(Debug, Clone, Copy)]
    enum Scales {
        Metric,
        Equal(f64),
        Normalised,
    }

    fn scales() -> impl Strategy<Value = Scales> {
        prop_oneof![
            Just(Scales::Metric),
            (0.2..5.0f64).prop_map(Scales::Equal),
            Just(Scales::Normalised),
        ]
    }

    fn points(n: usize, range: f64) -> impl Strategy<Value = Vec<Vec2>> {
        prop::collection::vec((-range..range, -range..range), n)
            .prop_map(|v| v.into_iter().map(|(x, y)| Vec2::new(x, y)).collect())
    }

    /// What agent k senses: `r_k R(theta_k) (q - q_k)`, normalised if the run says so.
    fn sense(
        q: &[Vec2],
        target: Vec2,
        k: usize,
        theta: f64,
        r: f64,
        normalise: bool,
    ) -> Option<(Vec<Vec2>, Vec2)> {
        let mut rel: Vec<Vec2> = q.iter().map(|p| rotate(p - q[k], theta) * r).collect();
        let mut t = rotate(target - q[k], theta) * r;
        if normalise {
            normalise_pair(&mut rel, &mut t, [0, 1]).ok()?;
        }
        Some((rel, t))
    }

    proptest! {
        /// The predictor equals the law's own command, run by the teammate in its own frame
        /// (`Controller::command`), to 1e-12, for every law, member and observer.
        #[test]
        fn the_predictor_is_each_teammates_own_command_in_the_observers_frame(
            pattern in (3usize..9).prop_flat_map(|n| points(n, 3.0)),
            seed_q in points(9, 4.0),
            target in (-4.0..4.0f64, -4.0..4.0f64),
            frames in prop::collection::vec(-3.1..3.1f64, 9),
            own_scales in prop::collection::vec(0.3..3.0f64, 9),
            scales in scales(),
            law_ix in 0usize..3,
        ) {
            let Ok(pattern) = Pattern::new(&pattern) else { return Ok(()) };
            let n = pattern.n_agents();
            let q = &seed_q[..n];
            let target = Vec2::new(target.0, target.1);
            let (name, variant) = [
                ("fixed", Variant::Fixed),
                ("rotating", Variant::Rotating),
                ("rotating-sampled", Variant::RotatingSampled),
            ][law_ix];
            let spec = LawSpec::new(name, &pattern, 0.01, Some(1.5), Some(0.4), Default::default()).unwrap();
            let controller = Controller::new(variant, 1.5, 0.4, 0.01).unwrap();
            let scale_of = |k: usize| match scales {
                Scales::Metric => 1.0,
                Scales::Equal(r) => r,
                Scales::Normalised => own_scales[k],
            };
            let normalise = matches!(scales, Scales::Normalised);
            let mut law = spec.build().unwrap();
            let (mut scratch, mut predicted) = (Vec::new(), Vec::new());
            for i in 0..n {
                let Some((seen, t)) = sense(q, target, i, frames[i], scale_of(i), normalise) else { return Ok(()) };
                let f = fit(&pattern, &seen);
                if f.is_err() { return Ok(()) }
                team_commands(law.as_mut(), 7, 0.01, &seen, t, &f, &mut scratch, &mut predicted).unwrap();
                for j in 0..n {
                    let (own, t_j) = sense(q, target, j, frames[j], scale_of(j), normalise).unwrap();
                    let u_j = controller.command(&pattern, j, &fit(&pattern, &own).unwrap(), t_j);
                    let expect = rotate(u_j, frames[i] - frames[j]);
                    let err = (predicted[j] - expect).norm();
                    prop_assert!(err <= 1e-12 * (1.0 + expect.norm()), "observer {i}, member {j}: {err:e}");
                }
                // The observer's own entry is its own command, bit for bit.
                let mine = controller.command(&pattern, i, f.as_ref().unwrap(), t);
                prop_assert_eq!(predicted[i], mine);
            }
        }
    }
}
