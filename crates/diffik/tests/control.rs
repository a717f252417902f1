//! The notes' controllers on real paths: resolved rate drifts and CLIK does
//! not; pseudo-inverse rates spike through a wrist singularity while damping
//! keeps them bounded; pinv paths are straight and transpose paths are not;
//! velocity limits are met by one uniform scale.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::sync::Arc;

use diffik::control::{
    track, CartesianController, ControlOptions, ControlStatus, Controller, Inverse, Law, NullspaceTask, Path, TaskMask,
    TimeScaling, TrackLog, Trajectory,
};
use diffik::{robots, Model, SE3};
use nalgebra::{Vector3, Vector6};

fn never() -> bool {
    false
}

fn run(model: &Arc<Model>, law: Law, options: ControlOptions, traj: &Trajectory, dt: f64, q0: &[f64]) -> TrackLog {
    let mut c = CartesianController::new(model.clone(), law, options).unwrap();
    track(&mut c, traj, dt, q0, &never, &mut |_, _| {}).unwrap()
}

fn panda() -> Arc<Model> {
    Arc::new(robots::panda().unwrap())
}

fn with_inverse(inverse: Inverse) -> ControlOptions {
    ControlOptions { inverse, velocity_limits: Some(vec![f64::INFINITY; 7]), ..ControlOptions::default() }
}

/// A circle of radius 0.1 m in the tool's y-z plane, once round in 2 s.
fn circle(model: &Model, q0: &[f64]) -> Trajectory {
    let start = model.fk(&mut model.data(), q0).unwrap();
    let center = start.translation + Vector3::new(0.0, 0.1, 0.0);
    let path = Path::Circle { start, center, axis: Vector3::x(), angle: std::f64::consts::TAU };
    Trajectory::new(path, TimeScaling::Quintic { duration: 2.0 }).unwrap()
}

fn last(v: &[f64]) -> f64 {
    *v.last().unwrap()
}

#[test]
fn resolved_rate_drifts_on_a_circle_and_clik_does_not() {
    let model = panda();
    let q0 = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let traj = circle(&model, &q0);
    let dt = 0.01;
    let rr = run(&model, Law::ResolvedRate, with_inverse(Inverse::Pinv { rcond: 1e-10 }), &traj, dt, &q0);
    let clik = run(&model, Law::Clik, with_inverse(Inverse::Pinv { rcond: 1e-10 }), &traj, dt, &q0);
    let (rr_s, clik_s) = (rr.summary(), clik.summary());
    println!(
        "RMRC final {:.3e} max {:.3e}; CLIK final {:.3e} max {:.3e}",
        last(&rr.position_error),
        rr_s.max_position_error,
        last(&clik.position_error),
        clik_s.max_position_error
    );
    // Euler steps along a curve leave an error that accumulates: RMRC's stays at the end ...
    assert!(last(&rr.position_error) > 1e-3, "RMRC should drift: {:e}", last(&rr.position_error));
    // ... while CLIK's stays below the steady lag of a first-order loop, |a| dt / (2 K) (taken with a factor 2),
    // and ends on the path once the path stops.
    let a_max = (0..=200)
        .map(|i| traj.sample(i as f64 * 0.01).unwrap().acceleration.fixed_rows::<3>(0).norm())
        .fold(0.0, f64::max);
    let bound = a_max * dt / diffik::control::DEFAULT_GAIN;
    assert!(clik_s.max_position_error < bound, "CLIK error {:e} above {bound:e}", clik_s.max_position_error);
    assert!(last(&rr.position_error) > 10.0 * last(&clik.position_error));
}

/// A line of the Panda's tool through the pose of the wrist singularity at
/// `q6 = 3.331` (sigma_min 1e-4 there), moving along the direction the
/// robot loses there (`u_min`: the tool turns about its angular part and
/// slides along its linear part), and the configuration near the
/// singularity that starts it (by IK).
fn through_wrist_singularity(model: &Model) -> (Trajectory, Vec<f64>) {
    let q_s = [0.0, 0.0, 0.0, -std::f64::consts::FRAC_PI_2, 0.0, 3.331, 0.0];
    let mut data = model.data();
    let singular = model.fk(&mut data, &q_s).unwrap();
    let j = model.jacobian(&mut data, &q_s, diffik::Reference::World).unwrap().clone();
    let svd = j.svd(true, false);
    let k = svd.singular_values.imin();
    let u = svd.u.unwrap().column(k).clone_owned();
    let (lin, ang) = (Vector3::new(u[0], u[1], u[2]), Vector3::new(u[3], u[4], u[5]));
    let at = |s: f64| {
        let r = diffik::spatial::exp_so3(&(ang * (0.3 * s))) * singular.rotation;
        SE3::new(r, singular.translation + lin * (0.1 * s))
    };
    let (start, end) = (at(-1.0), at(1.0));
    // The solution nearest q_s: the path from it runs through the singularity.
    let nearest = diffik::ik::IkOptions { prefer_nearest: true, ..Default::default() };
    let q0 = model.ik(&start, Some(&q_s), &nearest).unwrap();
    assert!(q0.success);
    let traj = Trajectory::new(Path::Line { start, end }, TimeScaling::Quintic { duration: 2.0 }).unwrap();
    (traj, q0.q)
}

#[test]
fn pinv_rates_spike_near_a_wrist_singularity_and_damping_keeps_them_bounded() {
    let model = panda();
    {
        let (traj, q0) = through_wrist_singularity(&model);
        let dt = 0.005;
        let rate = |inverse: Inverse| {
            let log = run(&model, Law::Clik, with_inverse(inverse), &traj, dt, &q0);
            let s = log.summary();
            (s.max_joint_rate, s.min_sigma, s.max_position_error)
        };
        let pinv = rate(Inverse::Pinv { rcond: 1e-10 });
        let dls = rate(Inverse::Dls { damping: 0.05 });
        let adaptive = rate(Inverse::Adaptive { threshold: 0.05, lambda_max: 0.05 });
        println!("max rate / min sigma / max error: pinv {pinv:?} dls {dls:?} adaptive {adaptive:?}");
        assert!(pinv.1 < 0.01, "the path should pass near the singularity: sigma_min {}", pinv.1);
        assert!(pinv.0 > 5.0 * dls.0 && pinv.0 > 5.0 * adaptive.0, "pinv {pinv:?} dls {dls:?} adaptive {adaptive:?}");
        // DLS: |q_dot| <= |v| / (2 lambda); the commanded |v| here is below 1 (m/s and rad/s stacked)
        assert!(dls.0 < 1.0 / (2.0 * 0.05), "{dls:?}");
        assert!(adaptive.0 < 1.0 / (2.0 * 0.05), "{adaptive:?}");
    }
}

/// Largest distance of the logged tip positions from the segment start-end.
fn deviation_from_segment(log: &TrackLog, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let d = (b - a).normalize();
    log.pose
        .iter()
        .map(|p| {
            let r = p.translation - a;
            (r - d * r.dot(&d)).norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn pinv_regulation_moves_the_tip_on_a_straight_line_and_transpose_does_not() {
    let model = panda();
    let q0 = [0.3, -0.4, 0.2, -2.0, 0.1, 1.9, 0.5];
    let mut q1 = q0;
    q1[0] += 0.5;
    q1[3] += 0.4;
    let mut data = model.data();
    let (start, target) = (model.fk(&mut data, &q0).unwrap(), model.fk(&mut data, &q1).unwrap());
    // a fixed target (the trajectory stands still): e decays as exp(-K t) along the straight line
    let hold =
        Trajectory::new(Path::Line { start: target, end: target }, TimeScaling::Quintic { duration: 1.0 }).unwrap();
    let options = |inverse| ControlOptions { mask: TaskMask::parse("position").unwrap(), ..with_inverse(inverse) };
    let pinv = run(&model, Law::Clik, options(Inverse::Pinv { rcond: 1e-10 }), &hold, 0.001, &q0);
    let jt = run(&model, Law::Transpose { alpha: None }, options(Inverse::Pinv { rcond: 1e-10 }), &hold, 0.001, &q0);
    let (a, b) = (start.translation, target.translation);
    let (dev_pinv, dev_jt) = (deviation_from_segment(&pinv, &a, &b), deviation_from_segment(&jt, &a, &b));
    println!(
        "deviation from the segment ({:.3} m long): pinv {dev_pinv:.2e} m, transpose {dev_jt:.2e} m",
        (b - a).norm()
    );
    assert!(dev_pinv < 1e-3 * (b - a).norm(), "pinv path {dev_pinv:e}");
    assert!(dev_jt > 10.0 * dev_pinv && dev_jt > 0.01 * (b - a).norm(), "transpose {dev_jt:e} vs pinv {dev_pinv:e}");
    // the transpose law converges too (its error energy never rises at a fixed target)
    assert!(
        last(&jt.position_error) < 0.5 * jt.position_error[0],
        "{} -> {}",
        jt.position_error[0],
        last(&jt.position_error)
    );
    for w in jt.position_error.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-9), "transpose error rose: {} -> {}", w[0], w[1]);
    }
}

#[test]
fn velocity_limits_scale_the_rates_uniformly_and_hold_exactly() {
    let model = panda();
    let limits = vec![0.3; 7];
    let options = ControlOptions { velocity_limits: Some(limits.clone()), ..ControlOptions::default() };
    let mut c = CartesianController::new(model.clone(), Law::Clik, options).unwrap();
    let mut free = CartesianController::new(model.clone(), Law::Clik, with_inverse(Inverse::default())).unwrap();
    let q = [0.1, -0.2, 0.3, -1.8, 0.2, 1.5, 0.4];
    let target = SE3::new(nalgebra::Matrix3::identity(), Vector3::new(0.5, 0.2, 0.4));
    for ctrl in [&mut c as &mut dyn Controller, &mut free] {
        ctrl.set_target(target, Vector6::zeros());
    }
    let scaled = c.solve(&q, 0.01).unwrap().clone();
    let raw = free.solve(&q, 0.01).unwrap().clone();
    assert_eq!(scaled.status, ControlStatus::Scaled);
    assert!(scaled.scale < 1.0 && scaled.scale > 0.0);
    let expected = &raw.q_dot * scaled.scale;
    assert!((&scaled.q_dot - &expected).amax() < 1e-12, "direction kept");
    assert!(scaled.q_dot.iter().zip(&limits).all(|(v, l)| v.abs() <= *l), "{:?}", scaled.q_dot);
    assert!(scaled.q_dot.iter().zip(&limits).any(|(v, l)| v.abs() == *l), "one joint at its limit exactly");
}

#[test]
fn planar_three_link_under_constrained_position_control() {
    // the notes' 3-link planar arm: 3 joints, a 2-D position task (x, y)
    let model = Arc::new(robots::planar3(1.0, 1.0, 1.0).unwrap());
    let q0 = [0.3, 0.8, 0.6];
    let start = model.fk(&mut model.data(), &q0).unwrap();
    let mut end = start;
    end.translation += Vector3::new(-0.6, 0.5, 0.0);
    let traj = Trajectory::new(Path::Line { start, end }, TimeScaling::Quintic { duration: 2.0 }).unwrap();
    let mask = TaskMask::new([true, true, false, false, false, false]).unwrap();
    let options = ControlOptions { mask, velocity_limits: Some(vec![f64::INFINITY; 3]), ..ControlOptions::default() };
    let log = run(&model, Law::Clik, options, &traj, 0.01, &q0);
    let s = log.summary();
    assert!(s.max_position_error < 2e-3, "{s:?}");
    assert!(s.min_sigma > 0.1, "a 2 x 3 task away from the boundary: {s:?}");
}

#[test]
fn manipulability_gradient_matches_finite_differences() {
    use diffik::control::nullspace::manipulability_gradient;
    let model = panda();
    let mut data = model.data();
    let mut rng = common::Rng::new(common::SEED ^ 77);
    for mask in [TaskMask::parse("pose").unwrap(), TaskMask::parse("position").unwrap()] {
        for _ in 0..common::cases() {
            let q = common::random_q(&model, &mut rng);
            let (w, grad) = manipulability_gradient(&model, &mut data, &q, model.tip(), &mask).unwrap();
            let h = 1e-6;
            for k in 0..7 {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                let wp = manipulability_gradient(&model, &mut data, &qp, model.tip(), &mask).unwrap().0;
                let wm = manipulability_gradient(&model, &mut data, &qm, model.tip(), &mask).unwrap().0;
                let fd = (wp - wm) / (2.0 * h);
                assert!((grad[k] - fd).abs() < 1e-7 * (1.0 + w), "k {k}: {} vs {fd}", grad[k]);
            }
        }
    }
}

fn objectives(model: &Model) -> Vec<(&'static str, NullspaceTask)> {
    let rest = vec![0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.7];
    vec![
        ("posture", NullspaceTask::Posture { q_rest: rest, gain: 2.0 }),
        ("joint limits", NullspaceTask::JointLimits { gain: 50.0 }),
        ("manipulability", NullspaceTask::Manipulability { gain: 20.0 }),
        (
            "avoid point",
            NullspaceTask::AvoidPoint {
                frame: model.frame_id("panda_link4").unwrap(),
                point: Vector3::zeros(),
                obstacle: Vector3::new(0.2, 0.25, 0.55),
                influence: 0.4,
                gain: 2.0,
            },
        ),
    ]
}

/// The value each objective lowers (posture distance, Liegeois cost,
/// -manipulability, -distance of the elbow to the obstacle).
fn cost(model: &Model, task: &NullspaceTask, q: &[f64]) -> f64 {
    let mut data = model.data();
    match task {
        NullspaceTask::Posture { q_rest, .. } => q.iter().zip(q_rest).map(|(a, b)| (a - b).powi(2)).sum(),
        NullspaceTask::JointLimits { .. } => model
            .joints()
            .iter()
            .zip(q)
            .map(|(j, v)| ((v - 0.5 * (j.upper + j.lower)) / (j.upper - j.lower)).powi(2))
            .sum(),
        NullspaceTask::Manipulability { .. } => {
            -diffik::control::nullspace::manipulability_gradient(model, &mut data, q, model.tip(), &TaskMask::default())
                .unwrap()
                .0
        }
        NullspaceTask::AvoidPoint { frame, obstacle, .. } => {
            -(model.fk_frame(&mut data, q, *frame).unwrap().translation - obstacle).norm()
        }
    }
}

#[test]
fn nullspace_objectives_leave_the_tip_motion_unchanged_and_lower_their_cost() {
    let model = panda();
    let q0 = vec![0.4, 0.3, -0.3, -2.2, 0.3, 2.2, 0.2];
    let target = model.fk(&mut model.data(), &q0).unwrap();
    let hold =
        Trajectory::new(Path::Line { start: target, end: target }, TimeScaling::Quintic { duration: 2.0 }).unwrap();
    for inverse in [Inverse::Pinv { rcond: 1e-10 }, Inverse::Dls { damping: 0.05 }] {
        for (name, task) in objectives(&model) {
            let with = ControlOptions { nullspace: vec![task.clone()], ..with_inverse(inverse.clone()) };
            let mut plain = CartesianController::new(model.clone(), Law::Clik, with_inverse(inverse.clone())).unwrap();
            let mut extra = CartesianController::new(model.clone(), Law::Clik, with).unwrap();
            // one step at random configurations: J (q_dot_with - q_dot_without) = 0
            let mut rng = common::Rng::new(common::SEED ^ 5);
            let mut data = model.data();
            for _ in 0..common::cases() {
                let q = common::random_q(&model, &mut rng);
                for c in [&mut plain as &mut dyn Controller, &mut extra] {
                    c.set_target(target, Vector6::new(0.05, 0.0, -0.02, 0.0, 0.1, 0.0));
                }
                let a = plain.solve(&q, 0.01).unwrap().q_dot.clone();
                let b = extra.solve(&q, 0.01).unwrap().q_dot.clone();
                let j = model.jacobian(&mut data, &q, diffik::Reference::World).unwrap();
                let tip_change = (j * (&b - &a)).amax();
                assert!(
                    tip_change < 1e-9 * (1.0 + (&b - &a).amax()),
                    "{name} {inverse:?}: tip moved by {tip_change:e}"
                );
            }
            // a run at a fixed target: the tip stays, the cost falls
            let log = run(
                &model,
                Law::Clik,
                ControlOptions { nullspace: vec![task.clone()], ..with_inverse(inverse.clone()) },
                &hold,
                0.01,
                &q0,
            );
            let q_end = &log.q[log.q.len() - 7..];
            let (before, after) = (cost(&model, &task, &q0), cost(&model, &task, q_end));
            println!(
                "{name} {}: cost {before:.4} -> {after:.4}, tip error {:.1e}",
                inverse.name(),
                log.summary().max_position_error
            );
            assert!(after < before - 1e-3 * before.abs().max(1e-2), "{name}: {before} -> {after}");
            assert!(log.summary().max_position_error < 1e-3, "{name}: {:?}", log.summary());
        }
    }
}

#[test]
fn a_second_priority_task_never_changes_the_first_and_gets_what_is_left() {
    use diffik::control::{FrameTask, PriorityController};
    let model = panda();
    let position = TaskMask::parse("position").unwrap();
    let elbow = model.frame_id("panda_link4").unwrap();
    let mut rng = common::Rng::new(common::SEED ^ 41);
    let mut data = model.data();
    let (mut sum_with, mut sum_without) = (0.0, 0.0);
    for _ in 0..common::cases() {
        let q = common::random_q(&model, &mut rng);
        let mut tip = model.fk(&mut data, &q).unwrap();
        tip.translation += Vector3::new(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05));
        let mut knee = model.fk_frame(&mut data, &q, elbow).unwrap();
        knee.translation += Vector3::new(0.0, 0.0, 0.05);
        let task = |frame, target| FrameTask { mask: position, ..FrameTask::new(frame, target, 5.0) };
        let inverse = Inverse::Pinv { rcond: 1e-10 };
        let unlimited = Some(vec![f64::INFINITY; 7]);
        let mut one =
            PriorityController::new(model.clone(), vec![task(model.tip(), tip)], inverse.clone(), unlimited.clone())
                .unwrap();
        let mut two =
            PriorityController::new(model.clone(), vec![task(model.tip(), tip), task(elbow, knee)], inverse, unlimited)
                .unwrap();
        let a = one.solve(&q, 0.01).unwrap().q_dot.clone();
        let b = two.solve(&q, 0.01).unwrap().q_dot.clone();
        let j_tip = model.jacobian(&mut data, &q, diffik::Reference::World).unwrap().fixed_rows::<3>(0).clone_owned();
        let j_elbow = model
            .frame_jacobian(&mut data, &q, elbow, diffik::Reference::World)
            .unwrap()
            .fixed_rows::<3>(0)
            .clone_owned();
        let (ta, tb) = (&j_tip * &a, &j_tip * &b);
        assert!((ta - tb).amax() < 1e-9 * (1.0 + ta.amax()), "task 1 changed");
        // the elbow's velocity error is no larger with its own task (it gets the best of what task 1 leaves)
        let pose = model.fk_frame(&mut data, &q, elbow).unwrap();
        let want = (knee.translation - pose.translation) * 5.0;
        let (ea, eb) = ((&j_elbow * &a - want).norm(), (&j_elbow * &b - want).norm());
        assert!(eb <= ea * (1.0 + 1e-9) + 1e-12, "elbow: {eb} vs {ea}");
        sum_with += eb;
        sum_without += ea;
    }
    // what task 1 leaves (4 of the 7 joints' directions) serves the elbow: its error drops on average
    println!("elbow velocity error: {sum_without:.3} alone, {sum_with:.3} with its own task (sums)");
    assert!(sum_with < 0.6 * sum_without, "the second task should help: {sum_with} vs {sum_without}");
}
