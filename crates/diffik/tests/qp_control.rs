//! The QP controller: equal to DLS without limits, never outside its joint
//! position, speed and acceleration limits over long random runs, back
//! inside from outside its limits at the speed limit, and a lower priority
//! level that never disturbs a higher one.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::sync::Arc;

use common::{cases, random_q, Rng, SEED};
use diffik::control::{
    CartesianController, ConstraintKind, ControlOptions, ControlStatus, Controller, FrameTask, Inverse, Law,
    QpController, QpLimit, QpOptions, QpTask,
};
use diffik::{robots, Model, Reference, SE3};
use nalgebra::{DVector, Vector3, Vector6};

fn panda() -> Arc<Model> {
    Arc::new(robots::panda().unwrap())
}

fn frame_task(model: &Model, cost: [f64; 6]) -> QpTask {
    let target = model.fk(&mut model.data(), &model.neutral()).unwrap();
    QpTask::Frame { task: FrameTask::new(model.tip(), target, 10.0), cost }
}

fn random_target(rng: &mut Rng, reach: f64) -> SE3 {
    let r =
        diffik::spatial::exp_so3(&Vector3::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)));
    let p = Vector3::new(rng.uniform(-reach, reach), rng.uniform(-reach, reach), rng.uniform(-0.2, reach));
    SE3::new(r, p)
}

#[test]
fn without_limits_the_qp_equals_damped_least_squares() {
    let model = panda();
    let lambda: f64 = 0.05;
    let options = QpOptions {
        levels: vec![vec![frame_task(&model, [1.0; 6])]],
        limits: vec![],
        damping: lambda * lambda,
        collision: None,
    };
    let mut qp = QpController::new(model.clone(), options).unwrap();
    let dls_options = ControlOptions {
        inverse: Inverse::Dls { damping: lambda },
        velocity_limits: Some(vec![f64::INFINITY; 7]),
        ..ControlOptions::default()
    };
    let mut dls = CartesianController::new(model.clone(), Law::Clik, dls_options).unwrap();
    let mut rng = Rng::new(SEED ^ 31);
    for _ in 0..cases() {
        let q = random_q(&model, &mut rng);
        let target = random_target(&mut rng, 0.8);
        let twist = Vector6::from_fn(|_, _| rng.uniform(-0.2, 0.2));
        qp.set_target(target, twist);
        dls.set_target(target, twist);
        let a = qp.solve(&q, 0.01).unwrap().q_dot.clone();
        let b = dls.solve(&q, 0.01).unwrap().q_dot.clone();
        assert!((&a - &b).amax() < 1e-9 * (1.0 + b.amax()), "{a} vs {b}");
    }
}

#[test]
fn long_random_runs_never_leave_the_limits() {
    let model = panda();
    let n = model.nv();
    let (lower, upper) = (model.lower(), model.upper());
    let vmax = model.velocity_limit();
    let amax = vec![15.0; n];
    let mut limits = QpLimit::defaults(&model);
    limits.push(QpLimit::Acceleration { limits: amax.clone() });
    let options = QpOptions { limits, ..QpOptions::defaults(&model).unwrap() };
    let mut qp = QpController::new(model.clone(), options).unwrap();
    let mut rng = Rng::new(SEED ^ 32);
    let dt = 0.01;
    let mut q = model.neutral();
    let mut prev = DVector::<f64>::zeros(n);
    let steps = 50 * cases();
    let (mut infeasible, mut active_position) = (0, 0);
    for k in 0..steps {
        if k % 50 == 0 {
            // unreachable and singular targets: far away, or at the stretched-out arm
            qp.set_target(random_target(&mut rng, 1.5), Vector6::zeros());
        }
        let r = qp.solve(&q, dt).unwrap();
        assert!(r.q_dot.iter().all(|v| v.is_finite()));
        if r.status == ControlStatus::Infeasible {
            infeasible += 1;
        }
        active_position += r
            .active
            .iter()
            .filter(|a| matches!(a.kind, ConstraintKind::PositionLower | ConstraintKind::PositionUpper))
            .count();
        for i in 0..n {
            let v = r.q_dot[i];
            assert!(v.abs() <= vmax[i], "step {k} joint {i}: rate {v} above {}", vmax[i]);
            if r.status != ControlStatus::Infeasible {
                assert!((v - prev[i]).abs() <= amax[i] * dt * (1.0 + 1e-12), "step {k} joint {i}: acceleration");
            }
            q[i] += dt * v;
            assert!(
                q[i] >= lower[i] && q[i] <= upper[i],
                "step {k} joint {i}: {} outside [{}, {}]",
                q[i],
                lower[i],
                upper[i]
            );
        }
        prev.copy_from(&r.q_dot);
    }
    println!("{steps} steps: {infeasible} infeasible, {active_position} active position bounds");
    assert!(active_position > 0, "the run should press against the position limits");
}

#[test]
fn a_start_outside_a_position_limit_returns_at_the_speed_limit() {
    let model = panda();
    let mut qp = QpController::with_defaults(model.clone()).unwrap();
    let dt = 0.01;
    let mut q = model.neutral();
    let j = 3;
    q[j] = model.upper()[j] + 0.05;
    let v = model.velocity_limit()[j];
    let target = model.fk(&mut model.data(), &model.neutral()).unwrap();
    qp.set_target(target, Vector6::zeros());
    let mut steps = 0;
    while q[j] > model.upper()[j] {
        let r = qp.solve(&q, dt).unwrap();
        assert_eq!(r.status, ControlStatus::Ok, "every step is feasible");
        assert!(r.q_dot[j] >= -v && r.q_dot[j] < 0.0);
        for (qi, v) in q.iter_mut().zip(r.q_dot.iter()) {
            *qi += dt * v;
        }
        steps += 1;
        assert!(steps as f64 * dt <= 0.05 / v + 2.0 * dt, "still outside after {steps} steps");
    }
}

#[test]
fn a_second_level_never_disturbs_the_first() {
    let model = panda();
    let pos = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
    let rest = vec![0.5, 0.3, -0.4, -1.2, 0.6, 2.0, 0.0];
    let posture = QpTask::Posture { q_ref: rest, cost: 1.0, gain: 5.0 };
    let one = QpOptions { levels: vec![vec![frame_task(&model, pos)]], ..QpOptions::defaults(&model).unwrap() };
    let two = QpOptions {
        levels: vec![vec![frame_task(&model, pos)], vec![posture]],
        ..QpOptions::defaults(&model).unwrap()
    };
    let (mut a, mut b) =
        (QpController::new(model.clone(), one).unwrap(), QpController::new(model.clone(), two).unwrap());
    let mut rng = Rng::new(SEED ^ 33);
    let mut data = model.data();
    let mut moved = 0.0_f64;
    for _ in 0..cases() {
        let q = random_q(&model, &mut rng);
        let target = random_target(&mut rng, 0.6);
        a.set_target(target, Vector6::zeros());
        b.set_target(target, Vector6::zeros());
        let qa = a.solve(&q, 0.01).unwrap().q_dot.clone();
        let qb = b.solve(&q, 0.01).unwrap().q_dot.clone();
        let jp = model.jacobian(&mut data, &q, Reference::World).unwrap().fixed_rows::<3>(0).clone_owned();
        let (va, vb) = (&jp * &qa, &jp * &qb);
        assert!((va - vb).amax() < 1e-9 * (1.0 + va.amax()), "level 1 disturbed: {va} vs {vb}");
        moved = moved.max((&qa - &qb).amax());
    }
    assert!(moved > 1e-3, "the second level should change the rates ({moved})");
}

/// Randomised scenes: a sphere obstacle somewhere on the straight line from
/// the tool to a target on the far side of it; the QP with the collision
/// limit keeps every robot capsule outside the safety distance at every
/// step, and the same QP without it comes closer (in most scenes, it hits).
#[test]
fn the_collision_limit_keeps_every_capsule_outside_the_safety_distance() {
    use diffik::collision::{CollisionModel, Shape};
    use diffik::control::CollisionLimit;
    let model = panda();
    let mut rng = Rng::new(SEED ^ 34);
    let (influence, safety, gain, dt) = (0.10, 0.02, 0.5, 0.01);
    let scenes = cases().div_ceil(10).clamp(4, 40);
    let (mut worst, mut free_hits) = (f64::INFINITY, 0);
    let capsules = CollisionModel::builtin(&model).unwrap();
    let mut scene = 0;
    while scene < scenes {
        let q0 = vec![rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3), 0.0, -2.0, 0.0, 1.9, 0.8];
        let start = model.fk(&mut model.data(), &q0).unwrap();
        let shift = Vector3::new(rng.uniform(-0.1, 0.1), rng.uniform(0.3, 0.45), rng.uniform(-0.1, 0.05));
        let mut target = start;
        target.translation += shift;
        let ball = start.translation + 0.5 * shift + Vector3::new(0.0, 0.0, rng.uniform(-0.02, 0.02));
        let mut cm = capsules.clone();
        cm.add_obstacle("ball", Shape::sphere(0.05).unwrap(), SE3::new(nalgebra::Matrix3::identity(), ball)).unwrap();
        // scenes start clear of the obstacle's influence (the damper's promise is about approaching)
        let mut data = model.data();
        model.forward_kinematics(&mut data, &q0).unwrap();
        let mut cdata = cm.data(&model);
        cm.compute(&model, &data, &mut cdata, f64::INFINITY).unwrap();
        let start_clearance = cm
            .pairs()
            .iter()
            .zip(cdata.results())
            .filter(|(p, _)| matches!(p.b, diffik::collision::Side::Obstacle(_)))
            .map(|(_, r)| r.distance)
            .fold(f64::INFINITY, f64::min);
        if start_clearance <= influence {
            continue;
        }
        scene += 1;
        let probe = cm.clone();
        let limit = CollisionLimit { collision: cm, influence, safety, gain };
        let with = QpOptions { collision: Some(limit), ..QpOptions::defaults(&model).unwrap() };
        let run = |options: QpOptions| {
            let mut qp = QpController::new(model.clone(), options).unwrap();
            qp.set_target(target, Vector6::zeros());
            let (mut q, mut data) = (q0.clone(), model.data());
            let mut cdata = probe.data(&model);
            let mut closest = f64::INFINITY;
            for _ in 0..200 {
                let r = qp.solve(&q, dt).unwrap();
                for (qi, v) in q.iter_mut().zip(r.q_dot.iter()) {
                    *qi += dt * v;
                }
                // an independent query at the new q: every robot-obstacle pair
                model.forward_kinematics(&mut data, &q).unwrap();
                probe.compute(&model, &data, &mut cdata, f64::INFINITY).unwrap();
                for (p, d) in cdata.results().iter().enumerate() {
                    if matches!(probe.pairs()[p].b, diffik::collision::Side::Obstacle(_)) {
                        closest = closest.min(d.distance);
                    }
                }
            }
            closest
        };
        let guarded = run(with);
        let free = run(QpOptions::defaults(&model).unwrap());
        println!("scene {scene}: closest {guarded:.4} m with the limit, {free:.4} m without");
        worst = worst.min(guarded);
        if free < safety {
            free_hits += 1;
        }
    }
    assert!(worst >= safety, "a capsule came within {worst} m of the obstacle (safety {safety} m)");
    assert!(free_hits * 2 >= scenes, "without the limit most scenes should come within d_s: {free_hits}/{scenes}");
}

/// `sigma_min`, `manipulability` and `damping` of a QP step mean what they
/// mean for the other controllers: of the rows the frame task controls (a
/// planar arm's x and y), and lambda (the square root of the QP's weight).
#[test]
fn result_fields_are_of_the_controlled_rows_and_lambda() {
    let model = Arc::new(robots::planar3(1.0, 1.0, 1.0).unwrap());
    let task = frame_task(&model, [1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    let options = QpOptions { levels: vec![vec![task]], ..QpOptions::defaults(&model).unwrap() };
    let mut qp = QpController::new(model.clone(), options).unwrap();
    let q = vec![0.3, 0.6, -0.4];
    let r = qp.solve(&q, 0.01).unwrap().clone();
    let mut data = model.data();
    let rows = model.jacobian(&mut data, &q, Reference::World).unwrap().rows(0, 2).clone_owned();
    let sigma = rows.clone().svd(false, false).singular_values;
    let want_min = sigma.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(want_min > 0.1, "the scenario should be well conditioned: {want_min}");
    assert!((r.sigma_min - want_min).abs() <= 1e-12 * (1.0 + want_min), "{} vs {want_min}", r.sigma_min);
    let want_w = (&rows * rows.transpose()).determinant().sqrt();
    assert!((r.manipulability - want_w).abs() <= 1e-12 * (1.0 + want_w), "{} vs {want_w}", r.manipulability);
    assert!((r.damping - diffik::control::DEFAULT_QP_DAMPING.sqrt()).abs() <= 1e-15, "{}", r.damping);
}
