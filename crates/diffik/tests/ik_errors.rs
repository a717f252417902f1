//! Every bad input to IK is a clear error; not converging is not.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use diffik::ik::{
    check_target, target_from_row_major, IkMethod, IkOptions, IkStatus, TaskAxes, Q0_LIMIT_SLACK,
    TARGET_ROTATION_TOLERANCE,
};
use diffik::spatial::rot_z;
use diffik::{robots, Error, SE3};
use nalgebra::{Matrix3, Vector3};

fn panda_goal() -> (diffik::Model, SE3) {
    let model = robots::panda().unwrap();
    let mut data = model.data();
    let goal = model.fk(&mut data, &[0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6]).unwrap();
    (model, goal)
}

#[test]
fn non_finite_targets_are_errors() {
    let (model, goal) = panda_goal();
    let opts = IkOptions::default();
    let mut t = goal;
    t.translation.y = f64::NAN;
    match model.ik(&t, None, &opts).unwrap_err() {
        Error::NonFinite { what, index, .. } => assert_eq!((what.as_str(), index), ("target", 7)),
        e => panic!("{e}"),
    }
    let mut t = goal;
    t.rotation[(2, 1)] = f64::INFINITY;
    let err = model.ik(&t, None, &opts).unwrap_err();
    assert!(matches!(err, Error::NonFinite { index: 9, .. }), "{err}");
    assert!(err.to_string().contains("target must be finite"), "{err}");
}

#[test]
fn rotations_that_are_not_orthonormal_are_errors_beyond_the_tolerance() {
    let (model, goal) = panda_goal();
    let opts = IkOptions::default();
    // Scaled: not orthonormal.
    let t = SE3::new(goal.rotation * 1.01, goal.translation);
    let err = model.ik(&t, None, &opts).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::InvalidParameter { .. }) && msg.contains("not orthonormal"), "{msg}");
    assert!(msg.contains("tolerance"), "{msg}");
    // A reflection (det -1).
    let flip = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    let err = model.ik(&SE3::new(goal.rotation * flip, goal.translation), None, &opts).unwrap_err();
    assert!(err.to_string().contains("det R = -1"), "{err}");
    // Within the tolerance: accepted, made exactly orthonormal, solved.
    let mut nearly = goal.rotation;
    nearly[(0, 0)] += 0.1 * TARGET_ROTATION_TOLERANCE;
    let r = model.ik(&SE3::new(nearly, goal.translation), None, &opts).unwrap();
    assert!(r.success);
    let cleaned = check_target(&SE3::new(nearly, goal.translation), "target").unwrap();
    assert!((cleaned.rotation.transpose() * cleaned.rotation - Matrix3::identity()).amax() < 1e-14);
    // Just beyond it: refused.
    let mut off = goal.rotation;
    off[(0, 0)] += 10.0 * TARGET_ROTATION_TOLERANCE;
    assert!(model.ik(&SE3::new(off, goal.translation), None, &opts).is_err());
}

#[test]
fn row_major_targets_are_checked() {
    let err = target_from_row_major(&[0.0; 15], "target").unwrap_err();
    assert_eq!(err.to_string(), "expected 16 values in target (a 4 x 4 matrix), got 15");
    let mut m = [0.0; 16];
    for i in [0, 5, 10, 15] {
        m[i] = 1.0;
    }
    m[3] = 0.5;
    let t = target_from_row_major(&m, "target").unwrap();
    assert_eq!(t.translation, Vector3::new(0.5, 0.0, 0.0));
    let mut bad = m;
    bad[14] = 0.2;
    let err = target_from_row_major(&bad, "target").unwrap_err();
    assert!(err.to_string().contains("bottom row [0, 0, 0, 1]"), "{err}");
    let mut nan = m;
    nan[6] = f64::NAN;
    assert!(matches!(target_from_row_major(&nan, "target").unwrap_err(), Error::NonFinite { index: 6, .. }));
    let mut skew = m;
    skew[1] = 0.3;
    assert!(target_from_row_major(&skew, "target").unwrap_err().to_string().contains("not orthonormal"));
}

#[test]
fn initial_guesses_are_checked() {
    let (model, goal) = panda_goal();
    let opts = IkOptions::default();
    let err = model.ik(&goal, Some(&[0.0; 6]), &opts).unwrap_err();
    assert_eq!(err.to_string(), "expected 7 joint values in q0, got 6");
    let mut q0 = model.neutral();
    q0[3] = f64::NAN;
    let err = model.ik(&goal, Some(&q0), &opts).unwrap_err();
    assert!(matches!(err, Error::NonFinite { index: 3, .. }), "{err}");
    assert!(err.to_string().contains("panda_joint4"), "{err}");
    // Outside the limits: an error naming the joint, its value and limits...
    let mut q0 = vec![0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
    q0[1] = 2.0;
    let err = model.ik(&goal, Some(&q0), &opts).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("panda_joint2") && msg.contains("outside its limits") && msg.contains("1.7628"), "{msg}");
    // ... except within the rounding slack, where it is clamped.
    q0[1] = 1.7628 + 0.5 * Q0_LIMIT_SLACK;
    let r = model.ik(&goal, Some(&q0), &opts).unwrap();
    assert!(r.success && model.within_limits(&r.q));
}

#[test]
fn frames_of_another_model_and_unknown_names_are_errors() {
    let (model, goal) = panda_goal();
    let hand = model.frame_id("panda_hand").unwrap();
    let arm = robots::planar2(1.0, 1.0).unwrap();
    let opts = IkOptions { frame: Some(hand), ..IkOptions::default() };
    let err = arm.ik(&goal, None, &opts).unwrap_err();
    assert!(err.to_string().contains("not a frame of this model"), "{err}");
    // The frame option itself works on the model it belongs to.
    let mut data = model.data();
    let hand_goal = model.fk_frame(&mut data, &[0.1, -0.3, 0.2, -1.9, 0.1, 1.7, 0.5], hand).unwrap();
    let r = model.ik(&hand_goal, None, &opts).unwrap();
    assert!(r.success);
    assert!((model.fk_frame(&mut data, &r.q, hand).unwrap().translation - hand_goal.translation).norm() < 1e-6);
    let err = model.frame_id("panda_link99").unwrap_err();
    assert!(err.to_string().contains("panda_link8"), "{err}");
    let err = IkMethod::parse("gradient").unwrap_err();
    assert_eq!(err.to_string(), "unknown IK method 'gradient'; valid names: lm, newton, transpose");
    assert_eq!(IkMethod::parse("Newton-Raphson").unwrap(), IkMethod::Newton);
    assert_eq!(TaskAxes::parse("tool").unwrap(), TaskAxes::Target);
    assert!(TaskAxes::parse("elbow").unwrap_err().to_string().contains("base, target"));
}

#[test]
fn invalid_options_are_errors_that_name_the_option() {
    let (model, goal) = panda_goal();
    let d = IkOptions::default();
    let cases: Vec<(&str, IkOptions)> = vec![
        ("weights", IkOptions { weights: [1.0, 1.0, -1.0, 1.0, 1.0, 1.0], ..d.clone() }),
        ("weights", IkOptions { weights: [1.0, f64::NAN, 1.0, 1.0, 1.0, 1.0], ..d.clone() }),
        ("weights", IkOptions { weights: [0.0; 6], ..d.clone() }),
        ("position_tolerance", IkOptions { position_tolerance: 0.0, ..d.clone() }),
        ("rotation_tolerance", IkOptions { rotation_tolerance: f64::NAN, ..d.clone() }),
        ("step_tolerance", IkOptions { step_tolerance: -1.0, ..d.clone() }),
        ("max_step", IkOptions { max_step: 0.0, ..d.clone() }),
        ("damping", IkOptions { damping: 0.0, ..d.clone() }),
        ("damping_bias", IkOptions { damping_bias: f64::INFINITY, ..d.clone() }),
        ("max_iterations", IkOptions { max_iterations: 0, ..d.clone() }),
        ("max_time", IkOptions { max_time: Some(std::time::Duration::ZERO), ..d.clone() }),
        ("stall_window", IkOptions { stall_window: 9, ..d.clone() }),
        ("stall_ratio", IkOptions { stall_ratio: 1.5, ..d.clone() }),
        ("limit_avoidance", IkOptions { limit_avoidance: -0.1, ..d.clone() }),
    ];
    for (name, opts) in cases {
        let err = model.ik(&goal, None, &opts).unwrap_err();
        match &err {
            Error::InvalidParameter { name: n, .. } => assert_eq!(n, name, "{err}"),
            e => panic!("{name}: {e}"),
        }
        assert!(model.ik_batch(&[goal], None, &opts).is_err());
        assert!(model.ik_all(&goal, None, &opts, 1e-3).is_err());
    }
}

#[test]
fn batch_inputs_are_checked_item_by_item() {
    let (model, goal) = panda_goal();
    let opts = IkOptions::default();
    let mut bad = goal;
    bad.translation.x = f64::INFINITY;
    let targets = [goal, goal, goal, bad];
    match model.ik_batch(&targets, None, &opts).unwrap_err() {
        Error::NonFinite { what, .. } => assert_eq!(what, "targets[3]"),
        e => panic!("{e}"),
    }
    let err = model.ik_batch(&[goal, goal], Some(&[0.0; 10]), &opts).unwrap_err();
    assert!(err.to_string().contains("expected 14 q0 values"), "{err}");
    let mut q0 = [model.neutral(), model.neutral()].concat();
    q0[8] = 5.0;
    let err = model.ik_batch(&[goal, goal], Some(&q0), &opts).unwrap_err();
    assert!(err.to_string().contains("q0[1]"), "{err}");
}

#[test]
fn not_converging_is_a_status_not_an_error() {
    let (model, goal) = panda_goal();
    let far = SE3::new(rot_z(0.3), Vector3::new(3.0, 0.0, 0.5));
    let opts = IkOptions { max_restarts: 3, max_time: None, ..IkOptions::default() };
    let r = model.ik(&far, None, &opts).unwrap();
    assert!(!r.success);
    assert!(matches!(r.status, IkStatus::Stalled | IkStatus::MaxIterations));
    assert_eq!(r.restarts, 3);
    assert!(r.q.iter().all(|v| v.is_finite()) && model.within_limits(&r.q));
    assert!(r.position_error > 1.0 && r.position_error.is_finite());
    // Absurdly far: still a status, with finite numbers.
    let absurd = SE3::from_translation(Vector3::new(1e200, -1e200, 1e200));
    for method in [IkMethod::LevenbergMarquardt, IkMethod::Newton, IkMethod::Transpose] {
        let o = IkOptions { max_restarts: 1, max_time: None, max_iterations: 50, ..IkOptions::for_method(method) };
        let r = model.ik(&absurd, None, &o).unwrap();
        assert!(!r.success && r.q.iter().all(|v| v.is_finite()) && model.within_limits(&r.q), "{r:?}");
        assert!(r.position_error.is_finite() && r.rotation_error.is_finite(), "{r:?}");
    }
    // A time budget that runs out is a status too.
    let hurried =
        IkOptions { max_time: Some(std::time::Duration::from_nanos(1)), max_restarts: 1000, ..IkOptions::default() };
    let r = model.ik(&far, None, &hurried).unwrap();
    assert_eq!(r.status, IkStatus::Timeout);
    assert!(r.restarts < 1000);
    // Names of the statuses, as Python shows them.
    let names: Vec<&str> = IkStatus::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(names, ["converged", "max_iterations", "stalled", "timeout", "collision"]);
    let _ = goal;
}
