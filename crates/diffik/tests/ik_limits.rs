//! Joint limits, continuous joints, task masks and weights in IK.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use common::{builtins, cases, random_q, Rng, SEED};
use diffik::ik::{IkMethod, IkOptions, TaskAxes, ORIENTATION_ONLY, POSITION_ONLY};
use diffik::spatial::{angle_between, exp_so3, rot_z};
use diffik::{robots, DhConvention, DhRow, Model, SE3};
use nalgebra::Vector3;

fn random_pose(rng: &mut Rng, reach: f64) -> SE3 {
    let axis = rng.unit_vector3();
    let r = exp_so3(&(axis * rng.uniform(0.0, PI)));
    SE3::new(r, rng.vector3(-reach, reach))
}

/// Property: whatever the target (reachable or not), the method, the mask
/// and the start, the returned q is finite and within the limits, and its
/// reported errors are those of an independent FK.
#[test]
fn returned_configurations_are_within_limits_even_on_failure() {
    let mut rng = Rng::new(SEED);
    let methods = [IkMethod::LevenbergMarquardt, IkMethod::Newton, IkMethod::Transpose];
    for model in builtins() {
        let mut data = model.data();
        for case in 0..cases() {
            let method = methods[case % 3];
            let mut opts = IkOptions::for_method(method);
            opts.max_time = None;
            opts.max_restarts = 2;
            opts.max_iterations = opts.max_iterations.min(200);
            if case % 4 == 1 {
                opts.weights = POSITION_ONLY;
            }
            // Half the targets are random poses, mostly out of reach.
            let target = if case % 2 == 0 {
                model.fk(&mut data, &random_q(&model, &mut rng)).unwrap()
            } else {
                random_pose(&mut rng, 2.0)
            };
            let q0 = random_q(&model, &mut rng);
            let r = model.ik(&target, Some(&q0), &opts).unwrap();
            assert!(r.q.iter().all(|v| v.is_finite()), "{}: {r:?}", model.name());
            assert!(model.within_limits(&r.q), "{} case {case} ({}): {:?}", model.name(), method.name(), r.q);
            assert!(r.position_error.is_finite() && r.rotation_error.is_finite());
            assert_eq!(r.success, r.status.is_success());
            let pose = model.fk(&mut data, &r.q).unwrap();
            if opts.weights == POSITION_ONLY {
                assert!(((pose.translation - target.translation).norm() - r.position_error).abs() < 1e-9);
            } else {
                assert!(((pose.translation - target.translation).norm() - r.position_error).abs() < 1e-9);
                assert!((angle_between(&pose.rotation, &target.rotation) - r.rotation_error).abs() < 1e-7);
            }
        }
    }
}

#[test]
fn solutions_at_a_joint_limit_are_found_and_kept_inside() {
    // Panda targets from configurations with joints exactly at their limits.
    let model = robots::panda().unwrap();
    let mut data = model.data();
    let mut rng = Rng::new(SEED);
    let opts = IkOptions { max_time: None, ..IkOptions::default() };
    for case in 0..cases() {
        let mut q = random_q(&model, &mut rng);
        let j = case % 7;
        q[j] = if case % 2 == 0 { model.joints()[j].lower } else { model.joints()[j].upper };
        let target = model.fk(&mut data, &q).unwrap();
        let r = model.ik(&target, Some(&random_q(&model, &mut rng)), &opts).unwrap();
        assert!(r.success, "case {case}: {r:?}");
        assert!(model.within_limits(&r.q));
    }
}

#[test]
fn continuous_joints_wrap_to_minus_pi_pi() {
    // planar2's joints are continuous: a start of 7 rad is accepted and
    // the solution comes back in [-pi, pi].
    let arm = robots::planar2(1.0, 1.0).unwrap();
    let mut data = arm.data();
    let goal = arm.fk(&mut data, &[3.0, 2.5]).unwrap();
    let opts = IkOptions { weights: POSITION_ONLY, max_time: None, ..IkOptions::default() };
    let r = arm.ik(&goal, Some(&[7.0, -9.0]), &opts).unwrap();
    assert!(r.success);
    assert!(r.q.iter().all(|v| (-PI..=PI).contains(v)), "{:?}", r.q);
    let mut rng = Rng::new(SEED);
    for _ in 0..cases() {
        let goal = arm.fk(&mut data, &[rng.uniform(-PI, PI), rng.uniform(0.3, 2.8)]).unwrap();
        let q0 = [rng.uniform(-20.0, 20.0), rng.uniform(-20.0, 20.0)];
        let r = arm.ik(&goal, Some(&q0), &opts).unwrap();
        assert!(r.success && r.q.iter().all(|v| (-PI..=PI).contains(v)), "{r:?}");
    }
}

#[test]
fn joints_with_a_full_turn_of_range_stay_within_it() {
    // UR5: +-2 pi on five joints; solutions shifted by whole turns stay inside.
    let model = robots::ur5().unwrap();
    let mut data = model.data();
    let mut rng = Rng::new(SEED);
    let opts = IkOptions { max_time: None, ..IkOptions::default() };
    for _ in 0..cases() {
        let target = model.fk(&mut data, &random_q(&model, &mut rng)).unwrap();
        let q0: Vec<f64> = model.joints().iter().map(|j| if rng.unit() < 0.5 { j.lower } else { j.upper }).collect();
        let r = model.ik(&target, Some(&q0), &opts).unwrap();
        assert!(r.success, "{r:?}");
        assert!(model.within_limits(&r.q));
    }
}

#[test]
fn position_only_on_the_redundant_planar3() {
    let model = robots::planar3(1.0, 1.0, 1.0).unwrap();
    let mut data = model.data();
    let mut rng = Rng::new(SEED);
    let opts = IkOptions { weights: POSITION_ONLY, max_time: None, ..IkOptions::default() };
    for case in 0..cases() {
        let q_true = random_q(&model, &mut rng);
        let mut target = model.fk(&mut data, &q_true).unwrap();
        // Any orientation: position only ignores it.
        target.rotation = exp_so3(&(rng.unit_vector3() * rng.uniform(0.0, 3.0)));
        let r = model.ik(&target, Some(&random_q(&model, &mut rng)), &opts).unwrap();
        assert!(r.success, "case {case}: {r:?}");
        assert_eq!(r.rotation_error, 0.0);
        let pose = model.fk(&mut data, &r.q).unwrap();
        assert!((pose.translation - target.translation).norm() < 1e-6);
        // The full pose with that orientation is out of reach of a planar arm.
        let full = IkOptions { max_restarts: 2, max_time: None, ..IkOptions::default() };
        assert!(
            !model.ik(&target, None, &full).unwrap().success || angle_between(&target.rotation, &pose.rotation) < 1e-3
        );
    }
}

#[test]
fn orientation_only_on_the_spherical_wrist() {
    let model = robots::spherical_wrist().unwrap();
    let mut data = model.data();
    let mut rng = Rng::new(SEED);
    let opts = IkOptions { weights: ORIENTATION_ONLY, max_time: None, ..IkOptions::default() };
    for _ in 0..cases() {
        let mut target = model.fk(&mut data, &random_q(&model, &mut rng)).unwrap();
        target.translation += Vector3::new(5.0, -3.0, 2.0);
        let r = model.ik(&target, Some(&random_q(&model, &mut rng)), &opts).unwrap();
        assert!(r.success, "{r:?}");
        assert_eq!(r.position_error, 0.0);
        let pose = model.fk(&mut data, &r.q).unwrap();
        assert!(angle_between(&pose.rotation, &target.rotation) < 1e-6);
    }
}

/// The first five rows of the PUMA 560 table with a 0.1 m tool along z:
/// a 5-axis arm, which reaches a position and a tool direction but not the
/// roll about the tool axis.
fn five_axis_arm() -> Model {
    let rows = [
        DhRow::revolute(0.0, FRAC_PI_2, 0.67183),
        DhRow::revolute(0.4318, 0.0, 0.0),
        DhRow::revolute(0.0203, -FRAC_PI_2, 0.15005),
        DhRow::revolute(0.0, FRAC_PI_2, 0.4318),
        DhRow::revolute(0.0, -FRAC_PI_2, 0.0),
    ];
    let tool = SE3::from_translation(Vector3::new(0.0, 0.0, 0.1));
    Model::from_dh("five_axis", &rows, DhConvention::Standard, Some(tool)).unwrap()
}

#[test]
fn five_of_six_axes_leave_the_tool_roll_free() {
    let model = five_axis_arm();
    let mut data = model.data();
    let mut rng = Rng::new(SEED);
    let opts = IkOptions {
        weights: [1.0, 1.0, 1.0, 1.0, 1.0, 0.0],
        axes: TaskAxes::Target,
        max_time: None,
        ..IkOptions::default()
    };
    let mut failures = Vec::new();
    let mut full_reached = 0;
    for case in 0..cases() {
        let reached = model.fk(&mut data, &random_q(&model, &mut rng)).unwrap();
        // Roll the target about its own z axis: the 5-axis arm cannot follow.
        let roll = rng.uniform(0.3, 2.5);
        let target = SE3::new(reached.rotation * rot_z(roll), reached.translation);
        let r = model.ik(&target, Some(&random_q(&model, &mut rng)), &opts).unwrap();
        if !r.success {
            // Seen once in 200 cases: a target near the elbow singularity
            // whose search ends 1.6e-6 m away.
            failures.push((case, r));
            continue;
        }
        let pose = model.fk(&mut data, &r.q).unwrap();
        assert!((pose.translation - target.translation).norm() < 1e-6);
        let z_gap = pose.rotation.column(2).angle(&target.rotation.column(2));
        assert!(z_gap < 1e-6, "tool axes {z_gap} apart");
        // The full six-axis task is out of reach near this solution. Another
        // branch of the arm (shoulder or wrist flipped) can end with a
        // different roll, so now and then the rolled target is reachable
        // after all: then the solution must be genuine.
        let full = IkOptions { max_restarts: 3, max_time: None, ..IkOptions::default() };
        let f = model.ik(&target, Some(&r.q), &full).unwrap();
        if f.success {
            let pose = model.fk(&mut data, &f.q).unwrap();
            assert!((pose.translation - target.translation).norm() < 1e-5, "case {case}: {f:?}");
            assert!(
                diffik::spatial::angle_between(&pose.rotation, &target.rotation) < 1e-4,
                "case {case}: roll {roll}: {f:?}"
            );
            full_reached += 1;
        }
    }
    // All of the default 20 cases; at most 1 % of larger sets.
    assert!(failures.len() <= cases() / 100, "{failures:?}");
    // Seen: 1 in 2000 rolled targets reachable by another branch.
    assert!(full_reached <= cases() / 100 + 1, "{full_reached} rolled targets reached with six axes");
}

#[test]
fn weights_trade_position_against_rotation() {
    // planar2 has two joints for the three in-plane components (x, y and
    // the angle about z): a target turned away from what the arm can do at
    // that position is a trade-off that the weights decide.
    let model = robots::planar2(1.0, 1.0).unwrap();
    let mut data = model.data();
    let reached = model.fk(&mut data, &[0.3, 1.2]).unwrap();
    let target = SE3::new(reached.rotation * rot_z(0.4), reached.translation);
    let base = IkOptions { max_restarts: 5, max_time: None, ..IkOptions::default() };
    let position_heavy = IkOptions { weights: [100.0, 100.0, 100.0, 1.0, 1.0, 1.0], ..base.clone() };
    let rotation_heavy = IkOptions { weights: [0.01, 0.01, 0.01, 1.0, 1.0, 1.0], ..base.clone() };
    let a = model.ik(&target, Some(&[0.3, 1.2]), &position_heavy).unwrap();
    let b = model.ik(&target, Some(&[0.3, 1.2]), &rotation_heavy).unwrap();
    assert!(!a.success && !b.success);
    assert!(a.position_error < 0.01 && a.rotation_error > 0.3, "{a:?}");
    assert!(b.rotation_error < 0.01 && b.position_error > 0.1, "{b:?}");
}
