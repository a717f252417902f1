//! `Model::ik_all`: distinct solutions of one target, against closed forms.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use common::{cases, Rng, SEED};
use diffik::ik::{IkOptions, MERGE_TOLERANCE, POSITION_ONLY};
use diffik::spatial::angle_between;
use diffik::{robots, DhConvention, DhRow, Model, SE3};

fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

fn angle_gap(a: f64, b: f64) -> f64 {
    wrap(a - b).abs()
}

/// Both closed-form solutions of the planar 2-link arm for the tip at
/// `(x, y)`: `cos t2 = (x^2 + y^2 - l1^2 - l2^2) / (2 l1 l2)`, elbow
/// `t2 = +-acos(.)`, `t1 = atan2(y, x) - atan2(l2 sin t2, l1 + l2 cos t2)`.
fn planar2_closed_form(l1: f64, l2: f64, x: f64, y: f64) -> [[f64; 2]; 2] {
    let c2 = ((x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
    let mut out = [[0.0; 2]; 2];
    for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
        let t2 = sign * c2.acos();
        let t1 = y.atan2(x) - (l2 * t2.sin()).atan2(l1 + l2 * t2.cos());
        out[k] = [wrap(t1), wrap(t2)];
    }
    out
}

#[test]
fn planar2_elbow_up_and_down_are_the_closed_form_solutions() {
    let (l1, l2) = (1.0, 0.7);
    let arm = robots::planar2(l1, l2).unwrap();
    let mut data = arm.data();
    let mut rng = Rng::new(SEED);
    let options = IkOptions { weights: POSITION_ONLY, max_restarts: 30, max_time: None, ..IkOptions::default() };
    for case in 0..cases() {
        // Away from the stretched (t2 = 0) and folded (t2 = pi) singularities.
        let t2 = rng.uniform(0.2, PI - 0.2) * if rng.unit() < 0.5 { 1.0 } else { -1.0 };
        let q = [rng.uniform(-PI, PI), t2];
        let goal = arm.fk(&mut data, &q).unwrap();
        let all = arm.ik_all(&goal, None, &options, MERGE_TOLERANCE).unwrap();
        assert_eq!(all.len(), 2, "case {case}: q = {q:?}, found {:?}", all.iter().map(|r| &r.q).collect::<Vec<_>>());
        let expected = planar2_closed_form(l1, l2, goal.translation.x, goal.translation.y);
        for want in expected {
            let found = all.iter().any(|r| angle_gap(r.q[0], want[0]) < 1e-6 && angle_gap(r.q[1], want[1]) < 1e-6);
            assert!(
                found,
                "case {case}: closed-form solution {want:?} not among {:?}",
                all.iter().map(|r| &r.q).collect::<Vec<_>>()
            );
        }
        // Elbow up and elbow down: opposite signs of t2.
        assert!(all[0].q[1] * all[1].q[1] < 0.0);
        for r in &all {
            assert!(r.success && r.position_error <= 1e-6);
        }
    }
}

/// The PUMA 560 of the Robotics Toolbox's standard DH table, with every
/// joint limited to one turn [-pi, pi] so that all eight arm/elbow/wrist
/// solutions of a generic pose are reachable (the real limits exclude some).
fn puma_one_turn() -> Model {
    let rows = [
        DhRow::revolute(0.0, FRAC_PI_2, 0.67183),
        DhRow::revolute(0.4318, 0.0, 0.0),
        DhRow::revolute(0.0203, -FRAC_PI_2, 0.15005),
        DhRow::revolute(0.0, FRAC_PI_2, 0.4318),
        DhRow::revolute(0.0, -FRAC_PI_2, 0.0),
        DhRow::revolute(0.0, 0.0, 0.0),
    ];
    Model::from_dh("puma560_one_turn", &rows, DhConvention::Standard, None).unwrap()
}

#[test]
fn puma560_has_eight_distinct_solutions_for_a_generic_pose() {
    let puma = puma_one_turn();
    let mut data = puma.data();
    let options = IkOptions { max_restarts: 300, max_time: None, ..IkOptions::default() };
    for q in [[0.3, 0.4, -0.6, 0.5, 0.7, 0.2], [-1.0, 0.9, 0.3, -0.4, -1.1, 2.0]] {
        let goal = puma.fk(&mut data, &q).unwrap();
        let all = puma.ik_all(&goal, Some(&q), &options, MERGE_TOLERANCE).unwrap();
        assert_eq!(all.len(), 8, "from {q:?}: {:?}", all.iter().map(|r| &r.q).collect::<Vec<_>>());
        // The start itself is a solution, so the nearest one is it.
        assert!(all[0].q.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-6));
        for (i, r) in all.iter().enumerate() {
            let pose = puma.fk(&mut data, &r.q).unwrap();
            assert!((pose.translation - goal.translation).norm() < 1e-6, "solution {i}");
            assert!(angle_between(&pose.rotation, &goal.rotation) < 1e-6, "solution {i}");
            assert!(puma.within_limits(&r.q));
            for s in &all[..i] {
                let gap = r.q.iter().zip(&s.q).map(|(a, b)| angle_gap(*a, *b)).fold(0.0, f64::max);
                assert!(gap > 1e-2, "solutions repeat: {:?} and {:?}", r.q, s.q);
            }
        }
        // The wrist flip pairs the solutions: (t4 + pi, -t5, t6 + pi) for each arm.
        for r in &all {
            let flipped = [r.q[0], r.q[1], r.q[2], wrap(r.q[3] + PI), -r.q[4], wrap(r.q[5] + PI)];
            assert!(
                all.iter().any(|s| s.q.iter().zip(&flipped).all(|(a, b)| angle_gap(*a, *b) < 1e-5)),
                "no wrist-flipped twin of {:?}",
                r.q
            );
        }
    }
}

#[test]
fn the_built_in_puma560_solutions_lie_within_its_limits() {
    let puma = robots::puma560().unwrap();
    let mut data = puma.data();
    let q = [0.3, 0.4, -0.6, 1.5, 0.7, 0.2];
    let goal = puma.fk(&mut data, &q).unwrap();
    let options = IkOptions { max_restarts: 200, max_time: None, ..IkOptions::default() };
    let all = puma.ik_all(&goal, None, &options, MERGE_TOLERANCE).unwrap();
    assert!(all.len() >= 2 && all.len() <= 8, "{} solutions", all.len());
    for r in &all {
        assert!(puma.within_limits(&r.q), "{:?}", r.q);
        let pose = puma.fk(&mut data, &r.q).unwrap();
        assert!((pose.translation - goal.translation).norm() < 1e-6);
    }
}

#[test]
fn unreachable_targets_have_no_solutions_and_bad_tolerances_are_errors() {
    let arm = robots::planar2(1.0, 1.0).unwrap();
    let far = SE3::from_translation(nalgebra::Vector3::new(3.0, 0.0, 0.0));
    let options = IkOptions { weights: POSITION_ONLY, max_restarts: 5, max_time: None, ..IkOptions::default() };
    assert!(arm.ik_all(&far, None, &options, MERGE_TOLERANCE).unwrap().is_empty());
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = arm.ik_all(&far, None, &options, bad).unwrap_err();
        assert!(err.to_string().contains("merge_tolerance"), "{err}");
    }
}
