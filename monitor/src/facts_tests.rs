use super::*;
use crate::fixture::{config, facts_at, facts_of, state};

#[test]
fn the_centroid_and_its_distance_are_worked_out_once_and_agree() {
    let f = facts_at(0);
    let q = config().initial;
    let centroid = (q[0] + q[1] + q[2]) / 3.0;
    assert!((f.centroid - centroid).norm() < 1e-15);
    assert_eq!(
        f.record.centroid_distance,
        (f.centroid - f.record.target).norm()
    );
    // |z| = s_o c_s (eq. 11).
    let c_s = config().pattern.c_s();
    assert!((f.z.norm() / c_s - f.record.s_o).abs() < 1e-12);
}

#[test]
fn a_missed_command_is_not_applied_and_counts_as_acting_on_its_own_tick() {
    let c = config();
    let v = vec![Vec2::new(0.1, 0.0); 3];
    let mut s = state(4, &c.initial, &v, false);
    s.command_age = vec![2, 2, 2];
    s.missed = vec![1];
    let f = facts_of(&c, &s, None);
    assert_eq!(f.applied, vec![Some(v[0]), None, Some(v[2])]);
    assert_eq!(f.acted_on_age, vec![2, 0, 2]);
    assert_eq!(f.commands_lost, 1);
}

#[test]
fn the_target_speed_and_ring_speed_need_the_tick_just_before() {
    let c = config();
    let zero = vec![Vec2::zeros(); 3];
    let first = facts_of(&c, &state(0, &c.initial, &zero, false), None);
    assert_eq!(first.target_speed, None);
    let mut s = state(1, &c.initial, &zero, false);
    s.target = [1.01, 0.7];
    let next = facts_of(&c, &s, Some(&first));
    assert!(
        (next.target_speed.unwrap() - 1.0).abs() < 1e-9,
        "0.01 m in 0.01 s"
    );
    assert_eq!(next.unseen, None);
    // After a gap there is no step to measure a speed over.
    let later = facts_of(&c, &state(3, &c.initial, &zero, false), Some(&first));
    assert_eq!(later.target_speed, None);
    assert_eq!(later.unseen, Some((1, 2)));
}

#[test]
fn normalising_gives_every_agent_the_scale_of_the_pair() {
    let mut c = config();
    c.normalise = Some([0, 1]);
    let zero = vec![Vec2::zeros(); 3];
    let f = facts_of(&c, &state(0, &c.initial, &zero, false), None);
    let d = (c.initial[0] - c.initial[1]).norm();
    assert_eq!(f.agent_scales, vec![1.0 / d; 3]);
    assert_eq!(f.gain_ratio, 1.0 / d);
}

#[test]
fn a_degenerate_fit_has_an_infinite_formation_error_and_nan_similarity() {
    let c = config();
    let same = vec![Vec2::new(1.0, 1.0); 3];
    let f = facts_of(&c, &state(0, &same, &same, false), None);
    assert!(f.record.s_o.is_nan() || f.record.s_o == 0.0);
    assert_eq!(f.formation_error, f64::INFINITY);
}

#[test]
fn the_closest_pairs_are_over_every_agent_and_the_target() {
    let f = facts_at(5);
    let (a, t) = (f.closest_agents.unwrap(), f.closest_target.unwrap());
    assert_eq!(a.tick, 5);
    assert_eq!(t.j, 3, "j = n names the target");
    let q = config().initial;
    let min_pair = [(0, 1), (0, 2), (1, 2)]
        .iter()
        .map(|&(i, j)| (q[i] - q[j]).norm())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(a.distance, min_pair);
}
