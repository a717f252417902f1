//! The QP controller on whole robots: Talos on a free flyer (two hands to
//! targets, both feet fixed, the centre of mass and a posture kept, within
//! position and velocity limits), Baxter's two arms, Solo12's body over its
//! four feet (point contacts), the new tasks' rows against finite
//! differences through `Model::integrate`, the support polygon, and the
//! errors. Every check is made from the model's own kinematics, not from
//! the controller's report.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::sync::Arc;

use common::whole::{self, frame, pose, quaternion_defect, with_joints, within_limits};
use common::{cases, Rng, SEED};
use diffik::control::{
    ComTask, ControlStatus, Controller, FixedFrame, FrameTask, QpConstraints, QpController, QpLimit, QpOptions, QpTask,
    RelativeTask, SupportPolygon, TaskTarget,
};
use diffik::{FloatingBase, FrameId, Model, Reference, SE3};
use nalgebra::{DVector, Matrix3xX, Vector3, Vector6};

/// The robot of example-robot-data at `relative`, shared, or `None` (the test is skipped) when not installed.
fn load(relative: &str, floating: Option<FloatingBase>) -> Option<Arc<Model>> {
    whole::load(relative, floating).map(Arc::new)
}

/// Largest distance between two poses' origins and the rotation angle between them.
fn drift(a: &SE3, b: &SE3) -> (f64, f64) {
    let p = (a.translation - b.translation).norm();
    let r = a.rotation.transpose() * b.rotation;
    let angle = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    (p, angle)
}

fn talos_stance(m: &Model) -> Vec<f64> {
    let mut q = m.neutral();
    q[2] = 1.02;
    let legs = [("3", -0.411354), ("4", 0.859395), ("5", -0.448041)];
    let mut set: Vec<(String, f64)> = Vec::new();
    for side in ["left", "right"] {
        for (k, v) in legs {
            set.push((format!("leg_{side}_{k}_joint"), v));
        }
    }
    let set: Vec<(&str, f64)> = set.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    with_joints(m, q, &set)
}

/// `q` with every arm joint moved by up to `amplitude` (rad) within its limits.
fn arms_moved(m: &Model, q: &[f64], rng: &mut Rng, amplitude: f64) -> Vec<f64> {
    let mut q = q.to_vec();
    for (i, j) in m.joints().iter().enumerate() {
        if j.mimic.is_none() && j.kind.is_one_value() && j.name.starts_with("arm_") {
            let a = m.idx_q(i).unwrap();
            q[a] = (q[a] + rng.uniform(-amplitude, amplitude)).clamp(j.lower, j.upper);
        }
    }
    q
}

struct Talos {
    m: Arc<Model>,
    q0: Vec<f64>,
    feet: [FrameId; 2],
    hands: [FrameId; 2],
}

fn talos() -> Option<Talos> {
    let m = load("talos_data/robots/talos_reduced.urdf", Some(FloatingBase::Free))?;
    let q0 = talos_stance(&m);
    let feet = [frame(&m, "left_sole_link"), frame(&m, "right_sole_link")];
    let hands = [frame(&m, "gripper_left_base_link"), frame(&m, "gripper_right_base_link")];
    Some(Talos { m, q0, feet, hands })
}

/// Two hand tasks toward `targets`, the CoM held, a light posture; position and velocity limits; feet fixed.
fn talos_qp(t: &Talos, targets: [SE3; 2], fixed_gain: f64) -> QpController {
    let hand = |k: usize| QpTask::Frame { task: FrameTask::new(t.hands[k], targets[k], 2.0), cost: [1.0; 6] };
    let options = QpOptions {
        levels: vec![vec![
            hand(0),
            hand(1),
            QpTask::Com(ComTask::new(10.0, 2.0)),
            QpTask::Posture { q_ref: t.q0.clone(), cost: 1e-3, gain: 1.0 },
        ]],
        limits: QpLimit::defaults(&t.m),
        damping: 1e-6,
        collision: None,
    };
    let mut fixed: Vec<FixedFrame> = t.feet.iter().map(|&f| FixedFrame::new(f)).collect();
    for f in &mut fixed {
        f.gain = fixed_gain;
    }
    let constraints = QpConstraints { fixed, support: None };
    QpController::with_constraints(t.m.clone(), options, constraints).unwrap()
}

/// A QP of `tasks` alone, nearly undamped and without limits, so that its rows are met exactly.
fn bare(m: &Arc<Model>, tasks: Vec<QpTask>) -> QpController {
    QpController::new(m.clone(), QpOptions { levels: vec![tasks], limits: vec![], damping: 1e-12, collision: None })
        .unwrap()
}

/// `q` moved along `v` by `h`.
fn along(m: &Model, q: &[f64], v: &DVector<f64>, h: f64) -> Vec<f64> {
    let d: Vec<f64> = v.iter().map(|x| x * h).collect();
    m.integrate(q, &d).unwrap()
}

#[test]
fn com_task_rows_match_finite_differences_through_integrate() {
    let Some(t) = talos() else { return };
    let m = &t.m;
    let mut rng = Rng::new(SEED ^ 0xc0);
    let mut data = m.data();
    for _ in 0..cases().min(5) {
        let mut q = arms_moved(m, &t.q0, &mut rng, 0.5);
        // a tilted, moved base: the free flyer's body twist counts
        let tilt: Vec<f64> = (0..m.nv()).map(|i| if i < 6 { rng.uniform(-0.3, 0.3) } else { 0.0 }).collect();
        q = m.integrate(&q, &tilt).unwrap();
        let c = m.com(&mut data, &q).unwrap();
        let target = c + rng.vector3(-0.05, 0.05);
        let mut task = ComTask::new(4.0, 3.0);
        task.target = Some(target);
        let mut qp = bare(m, vec![QpTask::Com(task)]);
        let v = qp.solve(&q, 0.01).unwrap().q_dot.clone();
        let h = 1e-6;
        let fd = (m.com(&mut data, &along(m, &q, &v, h)).unwrap() - m.com(&mut data, &along(m, &q, &v, -h)).unwrap())
            / (2.0 * h);
        // the rows sqrt(cost) J_c v = sqrt(cost) gain (c_d - c) are met: the CoM moves at gain (c_d - c)
        let want = (target - c) * 3.0;
        assert!((fd - want).norm() <= 1e-6 * (1.0 + want.norm()), "CoM rate {fd:?}, wanted {want:?}");
        // a (2,) target: z free
        let mut flat = ComTask::new(1.0, 3.0);
        flat.target = Some(target);
        flat.cost[2] = 0.0;
        let mut qp = bare(m, vec![QpTask::Com(flat)]);
        let v = qp.solve(&q, 0.01).unwrap().q_dot.clone();
        let mut j = Matrix3xX::zeros(m.nv());
        m.com_jacobian(&mut data, &q, &mut j).unwrap();
        let rate = &j * &v;
        assert!((rate.x - want.x).abs() <= 1e-6 && (rate.y - want.y).abs() <= 1e-6, "{rate:?} vs {want:?}");
    }
}

#[test]
fn relative_task_rows_match_finite_differences_through_integrate() {
    let Some(t) = talos() else { return };
    let m = &t.m;
    let mut rng = Rng::new(SEED ^ 0x4e1);
    let (hand, root) = (t.hands[0], t.hands[1]);
    for _ in 0..cases().min(5) {
        let q = arms_moved(m, &t.q0, &mut rng, 0.5);
        let tilt: Vec<f64> = (0..m.nv()).map(|i| if i < 6 { rng.uniform(-0.3, 0.3) } else { 0.0 }).collect();
        let q = m.integrate(&q, &tilt).unwrap();
        let rel = |q: &[f64]| pose(m, q, root).inverse().mul(&pose(m, q, hand));
        let now = rel(&q);
        let goal = rel(&arms_moved(m, &q, &mut rng, 0.2));
        let mut task = FrameTask::new(hand, goal, 2.0);
        task.target_twist = Vector6::new(0.01, -0.02, 0.0, 0.0, 0.05, 0.0);
        let state = task.state(now);
        let mut qp = bare(m, vec![QpTask::Relative(RelativeTask { task, root, cost: [1.0; 6] })]);
        let v = qp.solve(&q, 0.01).unwrap().q_dot.clone();
        let h = 1e-6;
        let (plus, minus) = (rel(&along(m, &q, &v, h)), rel(&along(m, &q, &v, -h)));
        let dp = (plus.translation - minus.translation) / (2.0 * h);
        let w = log_rotation(&(plus.rotation * minus.rotation.transpose())) / (2.0 * h);
        let fd = Vector6::new(dp.x, dp.y, dp.z, w.x, w.y, w.z);
        assert!((fd - state.velocity).norm() <= 1e-5 * (1.0 + state.velocity.norm()), "{fd:?} vs {:?}", state.velocity);
    }
}

fn log_rotation(r: &nalgebra::Matrix3<f64>) -> Vector3<f64> {
    let angle = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    let axis = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
    if angle < 1e-12 {
        return axis / 2.0;
    }
    axis * (angle / (2.0 * angle.sin()))
}

#[test]
fn drift_feedback_keeps_the_feet_closer() {
    let Some(t) = talos() else { return };
    let m = &t.m;
    let mut rng = Rng::new(SEED ^ 0x7a2);
    let reach = arms_moved(m, &t.q0, &mut rng, 0.6);
    let targets = [pose(m, &reach, t.hands[0]), pose(m, &reach, t.hands[1])];
    let run = |gain: f64| {
        let mut qp = talos_qp(&t, targets, gain);
        let mut q = t.q0.clone();
        let feet0 = [pose(m, &q, t.feet[0]), pose(m, &q, t.feet[1])];
        for _ in 0..100 {
            let r = qp.solve(&q, 0.01).unwrap();
            assert_eq!(r.status, ControlStatus::Ok);
            let v = r.q_dot.clone();
            q = along(m, &q, &v, 0.01);
        }
        (0..2).map(|k| drift(&pose(m, &q, t.feet[k]), &feet0[k]).0).fold(0.0, f64::max)
    };
    let (open, fed) = (run(0.0), run(0.5));
    println!("foot drift without feedback {open:e} m, with {fed:e} m");
    assert!(fed < open && fed < 1e-7, "feedback drift {fed:e} vs {open:e}");
}

#[test]
fn a_fixed_frame_in_the_air_is_held() {
    let Some(t) = talos() else { return };
    let m = &t.m;
    // the left hand held where it is, in the air, while the right one reaches
    let head = t.hands[0];
    let mut rng = Rng::new(SEED ^ 0x4ead);
    let reach = arms_moved(m, &t.q0, &mut rng, 0.4);
    let targets = [pose(m, &reach, t.hands[0]), pose(m, &reach, t.hands[1])];
    let mut qp = {
        let hand = |k: usize| QpTask::Frame { task: FrameTask::new(t.hands[k], targets[k], 2.0), cost: [1.0; 6] };
        let options =
            QpOptions { levels: vec![vec![hand(1)]], limits: QpLimit::defaults(m), damping: 1e-6, collision: None };
        let fixed = vec![FixedFrame::new(head), FixedFrame::new(t.feet[0]), FixedFrame::new(t.feet[1])];
        QpController::with_constraints(m.clone(), options, QpConstraints { fixed, support: None }).unwrap()
    };
    let mut data = m.data();
    let r = qp.solve(&t.q0, 0.01).unwrap();
    assert_eq!(r.status, ControlStatus::Ok);
    let v = r.q_dot.clone();
    for f in [head, t.feet[0], t.feet[1]] {
        let j = m.frame_jacobian(&mut data, &t.q0, f, Reference::World).unwrap();
        assert!((j * &v).amax() <= 1e-9);
    }
    assert!(v.amax() > 1e-3, "the right arm still moves");
}

#[test]
fn the_support_polygon_holds_the_com_over_the_feet() {
    let Some(t) = talos() else { return };
    let m = &t.m;
    let mut data = m.data();
    let c0 = m.com(&mut data, &t.q0).unwrap();
    let mut com = ComTask::new(10.0, 5.0);
    // far ahead of the feet: the polygon stops it
    com.target = Some(c0 + Vector3::new(0.5, 0.0, 0.0));
    let options = QpOptions {
        levels: vec![vec![QpTask::Com(com), QpTask::Posture { q_ref: t.q0.clone(), cost: 1e-3, gain: 1.0 }]],
        limits: QpLimit::defaults(m),
        damping: 1e-6,
        collision: None,
    };
    let margin = 0.02;
    let support = SupportPolygon::new(t.feet.to_vec(), margin);
    let fixed = t.feet.iter().map(|&f| FixedFrame::new(f)).collect();
    let mut qp =
        QpController::with_constraints(m.clone(), options, QpConstraints { fixed, support: Some(support.clone()) })
            .unwrap();
    let mut q = t.q0.clone();
    let mut held = 0;
    // the hull of the default squares under the feet, from the feet's poses (fixed)
    let front = t
        .feet
        .iter()
        .map(|&f| pose(m, &q, f).transform_point(&Vector3::new(0.05, 0.0, 0.0)).x)
        .fold(f64::MIN, f64::max);
    for _ in 0..200 {
        let r = qp.solve(&q, 0.01).unwrap();
        held += usize::from(r.active.iter().any(|a| a.kind == diffik::control::ConstraintKind::SupportPolygon));
        let v = r.q_dot.clone();
        q = along(m, &q, &v, 0.01);
        let c = m.com(&mut data, &q).unwrap();
        assert!(c.x <= front - margin + 1e-4, "the CoM left the polygon: x = {} > {}", c.x, front - margin);
    }
    let c = m.com(&mut data, &q).unwrap();
    println!("CoM x {} -> {} (edge at {})", c0.x, c.x, front - margin);
    assert!(c.x > front - margin - 0.01, "the CoM stopped short of the edge: {} vs {}", c.x, front - margin);
    assert!(held > 0, "the support polygon was never reported active");
}

#[test]
fn baxter_two_hands_reach_their_targets() {
    let Some(m) = load("baxter_description/urdf/baxter.urdf", None) else { return };
    let hands = [frame(&m, "left_gripper"), frame(&m, "right_gripper")];
    let mut rng = Rng::new(SEED ^ 0xba);
    let q0 = m.neutral();
    let mut goal = q0.clone();
    for (i, j) in m.joints().iter().enumerate() {
        if j.mimic.is_none() && j.kind.is_one_value() && j.lower.is_finite() {
            let a = m.idx_q(i).unwrap();
            goal[a] = (goal[a] + rng.uniform(-0.4, 0.4)).clamp(j.lower, j.upper);
        }
    }
    let targets = [pose(&m, &goal, hands[0]), pose(&m, &goal, hands[1])];
    let tasks = (0..2)
        .map(|k| QpTask::Frame { task: FrameTask::new(hands[k], targets[k], 5.0), cost: [1.0; 6] })
        .chain([QpTask::Posture { q_ref: q0.clone(), cost: 1e-4, gain: 1.0 }])
        .collect();
    let options = QpOptions { levels: vec![tasks], limits: QpLimit::defaults(&m), damping: 1e-6, collision: None };
    let mut qp = QpController::new(m.clone(), options).unwrap();
    let mut q = q0.clone();
    for _ in 0..300 {
        let v = qp.solve(&q, 0.01).unwrap().q_dot.clone();
        q = along(&m, &q, &v, 0.01);
        assert!(within_limits(&m, &q));
    }
    for k in 0..2 {
        let (p, r) = drift(&pose(&m, &q, hands[k]), &targets[k]);
        assert!(p < 1e-3 && r < 1e-2, "hand {k}: {p} m, {r} rad from its target");
    }
}

#[test]
fn solo12_body_moves_over_four_point_contacts() {
    let Some(m) = load("solo_description/robots/solo12.urdf", Some(FloatingBase::Free)) else { return };
    let mut q0 = m.neutral();
    q0[2] = 0.24;
    let q0 = with_joints(
        &m,
        q0,
        &[("FL_HFE", 0.8), ("FL_KFE", -1.6), ("FR_HFE", 0.8), ("FR_KFE", -1.6)]
            .into_iter()
            .chain([("HL_HFE", -0.8), ("HL_KFE", 1.6), ("HR_HFE", -0.8), ("HR_KFE", 1.6)])
            .collect::<Vec<_>>(),
    );
    let feet: Vec<FrameId> = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"].iter().map(|n| frame(&m, n)).collect();
    let body = frame(&m, "base_link");
    let start = pose(&m, &q0, body);
    let mut target = start;
    target.translation += Vector3::new(0.03, -0.02, -0.03);
    let options = QpOptions {
        levels: vec![vec![
            QpTask::Frame { task: FrameTask::new(body, target, 2.0), cost: [1.0; 6] },
            QpTask::Posture { q_ref: q0.clone(), cost: 1e-4, gain: 1.0 },
        ]],
        limits: QpLimit::defaults(&m),
        damping: 1e-6,
        collision: None,
    };
    // point contacts roll: the second-order drift of a step is fed back
    let fixed = feet.iter().map(|&f| FixedFrame { gain: 0.5, ..FixedFrame::point(f) }).collect();
    let mut qp = QpController::with_constraints(m.clone(), options, QpConstraints { fixed, support: None }).unwrap();
    let mut q = q0.clone();
    let feet0: Vec<SE3> = feet.iter().map(|&f| pose(&m, &q, f)).collect();
    for _ in 0..300 {
        let v = qp.solve(&q, 0.01).unwrap().q_dot.clone();
        q = along(&m, &q, &v, 0.01);
        assert!(within_limits(&m, &q) && quaternion_defect(&m, &q) < 1e-12);
    }
    let moved = (pose(&m, &q, body).translation - target.translation).norm();
    let slid =
        feet.iter().zip(&feet0).map(|(&f, p)| (pose(&m, &q, f).translation - p.translation).norm()).fold(0.0, f64::max);
    println!("body {moved} m from its target, feet slid {slid:e} m");
    assert!(moved < 1e-3, "the body is {moved} m from its target");
    assert!(slid < 1e-8, "a foot slid {slid:e} m");
}

#[test]
fn bad_input_is_a_clear_error() {
    let Some(t) = talos() else { return };
    let m = &t.m;
    let unknown = m.frame_id("left_sole").unwrap_err().to_string();
    assert!(unknown.contains("left_sole_link"), "{unknown}");
    // a target of another kind than the task's
    let mut qp = talos_qp(&t, [pose(m, &t.q0, t.hands[0]), pose(m, &t.q0, t.hands[1])], 0.0);
    let e = qp.set_target_of(2, TaskTarget::Pose(SE3::identity(), Vector6::zeros())).unwrap_err().to_string();
    assert!(e.contains("centre-of-mass"), "{e}");
    assert!(qp.set_target_of(9, TaskTarget::Posture(t.q0.clone())).unwrap_err().to_string().contains("4"));
    qp.set_target_of(2, TaskTarget::Com(Vector3::new(0.0, 0.0, 0.8), Vector3::zeros())).unwrap();
    // a posture subset names joints; a mimic or unknown one is refused with the names
    let e = QpTask::posture_of(m, &["no_joint"], t.q0.clone(), 1.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("leg_left_1_joint"), "{e}");
    // the simple controllers still refuse a floating base, saying the QP takes it
    let e = diffik::control::CartesianController::new(m.clone(), diffik::control::Law::Clik, Default::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("QP"), "{e}");
}

#[test]
fn talos_hands_reach_with_both_feet_fixed() {
    let Some(t) = talos() else { return };
    let m = &t.m;
    let mut rng = Rng::new(SEED ^ 0x7a1);
    let reach = arms_moved(m, &t.q0, &mut rng, 0.4);
    let targets = [pose(m, &reach, t.hands[0]), pose(m, &reach, t.hands[1])];
    let mut qp = talos_qp(&t, targets, 0.0);
    let dt = 0.01;
    let mut q = t.q0.clone();
    let feet0 = [pose(m, &q, t.feet[0]), pose(m, &q, t.feet[1])];
    let start_error: f64 = (0..2).map(|k| drift(&pose(m, &q, t.hands[k]), &targets[k]).0).sum();
    let mut data = m.data();
    let mut worst_twist: f64 = 0.0;
    for step in 0..200 {
        let v = qp.solve(&q, dt).unwrap().q_dot.clone();
        assert!(v.iter().all(|x| x.is_finite()), "step {step}: a rate is not finite");
        for &f in &t.feet {
            let j = m.frame_jacobian(&mut data, &q, f, Reference::World).unwrap();
            worst_twist = worst_twist.max((j * &v).amax());
        }
        let dq: Vec<f64> = v.iter().map(|x| x * dt).collect();
        q = m.integrate(&q, &dq).unwrap();
        assert!(within_limits(m, &q), "step {step}: a joint left its limits");
        assert!(quaternion_defect(m, &q) < 1e-12, "step {step}: the base quaternion is not unit");
    }
    let worst_drift = (0..2).map(|k| drift(&pose(m, &q, t.feet[k]), &feet0[k]).0).fold(0.0, f64::max);
    let end_error: f64 = (0..2).map(|k| drift(&pose(m, &q, t.hands[k]), &targets[k]).0).sum();
    println!("foot twist {worst_twist:e}, foot drift {worst_drift:e} m, hands {start_error} -> {end_error} m");
    assert!(worst_twist <= 1e-9, "a foot moved: |J v| = {worst_twist:e}");
    assert!(worst_drift < 1e-6, "a foot drifted {worst_drift:e} m in 200 steps");
    assert!(end_error < 0.2 * start_error, "the hands went from {start_error} m to {end_error} m");
}
