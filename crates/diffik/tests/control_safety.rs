//! What the QP controller's hard limits guarantee at every step, whatever
//! the tasks ask (docs/control.md, "What is guaranteed"):
//!
//! - a joint outside a position limit is back inside within
//!   `distance / v_max + 2 dt` and stays inside;
//! - with an acceleration limit, positions, speeds and accelerations all
//!   hold at every step from a start at rest inside the limits (the braking
//!   bound), for targets in and out of reach;
//! - with a collision limit, the clearance at the next configuration, by a
//!   distance computed here in closed form (sphere to capsule segment), is
//!   never below the safety distance by more than the stated tolerance.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::sync::Arc;

use common::{cases, random_q, Rng, SEED};
use diffik::collision::{CollisionModel, Shape};
use diffik::control::{CollisionLimit, ControlStatus, Controller, QpController, QpLimit, QpOptions, PROMISE_TOLERANCE};
use diffik::{robots, Model, SE3};
use nalgebra::{Matrix3, Vector3, Vector6};

fn panda() -> Arc<Model> {
    Arc::new(robots::panda().unwrap())
}

fn fk(model: &Model, q: &[f64]) -> SE3 {
    model.fk(&mut model.data(), q).unwrap()
}

fn euler(q: &mut [f64], q_dot: &[f64], dt: f64) {
    for (qi, v) in q.iter_mut().zip(q_dot) {
        *qi += dt * v;
    }
}

#[test]
fn a_joint_outside_its_limit_returns_whatever_the_task_wants() {
    let model = panda();
    let (lower, upper, vmax) = (model.lower(), model.upper(), model.velocity_limit());
    let dt = 0.01;
    for j in 0..model.nv() {
        for upper_side in [true, false] {
            let mut qp = QpController::with_defaults(model.clone()).unwrap();
            let mut q = model.neutral();
            let (limit, out) = if upper_side { (upper[j], 0.05) } else { (lower[j], -0.05) };
            q[j] = limit + out;
            // the task pulls further out
            let mut pull = q.clone();
            pull[j] = limit + 6.0 * out;
            qp.set_target(fk(&model, &pull), Vector6::zeros());
            let inside = |q: &[f64]| q[j] >= lower[j] && q[j] <= upper[j];
            let bound = 0.05 / vmax[j] + 2.0 * dt;
            let mut t = 0.0;
            while !inside(&q) {
                let r = qp.solve(&q, dt).unwrap();
                let rate = r.q_dot[j];
                assert!(rate.abs() <= vmax[j], "joint {} rate {rate} above its speed limit", j + 1);
                euler(&mut q, r.q_dot.as_slice(), dt);
                t += dt;
                assert!(t <= bound, "joint {} still outside after {t} s (bound {bound} s)", j + 1);
            }
            for k in 0..200 {
                let r = qp.solve(&q, dt).unwrap();
                euler(&mut q, r.q_dot.as_slice(), dt);
                assert!(inside(&q), "joint {} left its limit again at step {k}: {}", j + 1, q[j]);
            }
        }
    }
}

#[test]
fn with_an_acceleration_limit_positions_speeds_and_accelerations_all_hold() {
    let model = panda();
    let n = model.nv();
    let (lower, upper, vmax) = (model.lower(), model.upper(), model.velocity_limit());
    let amax = vec![4.0; n];
    let mut limits = QpLimit::defaults(&model);
    limits.push(QpLimit::Acceleration { limits: amax.clone() });
    let mut rng = Rng::new(SEED ^ 0x5afe);
    let dt = 0.01;
    let runs = cases().div_ceil(10).clamp(3, 40);
    let mut pressed = 0;
    for run in 0..runs {
        let options = QpOptions { limits: limits.clone(), ..QpOptions::defaults(&model).unwrap() };
        let mut qp = QpController::new(model.clone(), options).unwrap();
        let mut q = random_q(&model, &mut rng);
        let mut prev = vec![0.0; n];
        for k in 0..300 {
            if k % 100 == 0 {
                // in reach, or pushed out of it
                let mut target = fk(&model, &random_q(&model, &mut rng));
                target.translation += rng.vector3(-1.0, 1.0) * rng.uniform(0.0, 1.0);
                qp.set_target(target, Vector6::zeros());
            }
            let r = qp.solve(&q, dt).unwrap();
            assert_ne!(r.status, ControlStatus::Infeasible, "run {run} step {k}: {:?}", r.active);
            for i in 0..n {
                let v = r.q_dot[i];
                assert!(v.abs() <= vmax[i], "run {run} step {k} joint {}: rate {v}", i + 1);
                assert!(
                    (v - prev[i]).abs() <= amax[i] * dt * (1.0 + 1e-12),
                    "run {run} step {k} joint {}: acceleration {}",
                    i + 1,
                    (v - prev[i]) / dt
                );
                prev[i] = v;
            }
            euler(&mut q, r.q_dot.as_slice(), dt);
            for i in 0..n {
                assert!(q[i] >= lower[i] && q[i] <= upper[i], "run {run} step {k} joint {}: {}", i + 1, q[i]);
                if (q[i] - lower[i]).min(upper[i] - q[i]) < 0.05 {
                    pressed += 1;
                }
            }
        }
    }
    assert!(pressed > 0, "the runs should come near the position limits");
}

/// The closed-form distance from a ball to every sphere and capsule of the
/// robot at `q` (m; negative inside).
fn clearance(model: &Model, cm: &CollisionModel, q: &[f64], center: &Vector3<f64>, radius: f64) -> f64 {
    let mut data = model.data();
    model.forward_kinematics(&mut data, q).unwrap();
    let mut best = f64::INFINITY;
    for g in cm.geometries() {
        let pose = model.frame_pose(&data, g.frame).unwrap().mul(&g.placement);
        let (a, b, r) = match &g.shape {
            Shape::Capsule { a, b, radius } => (pose.transform_point(a), pose.transform_point(b), *radius),
            Shape::Sphere { radius } => (pose.translation, pose.translation, *radius),
            _ => continue,
        };
        let ab = b - a;
        let t = if ab.norm_squared() > 0.0 { ((center - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
        best = best.min((center - (a + ab * t)).norm() - r - radius);
    }
    best
}

/// Scenes built as the path of a tool that a ball blocks from below or at
/// its height; every step's clearance at the real next configuration stays
/// at the safety distance (to the tolerance), and the rates do not chatter
/// once the arm is held by the ball.
#[test]
fn the_collision_limit_keeps_the_true_clearance_at_every_step() {
    let model = panda();
    let (influence, safety, gain, dt) = (0.10, 0.02, 0.5, 0.01);
    let mut rng = Rng::new(SEED ^ 0xba11);
    let base = CollisionModel::builtin(&model).unwrap();
    let scenes = cases().div_ceil(10).clamp(4, 30);
    let (mut worst, mut close, mut scene, mut tries) = (f64::INFINITY, 0, 0, 0);
    while scene < scenes {
        tries += 1;
        assert!(tries < 100 * scenes, "too few scenes start clear of the ball");
        let q0 = vec![
            rng.uniform(-0.4, 0.4),
            rng.uniform(-0.3, 0.1),
            rng.uniform(-0.2, 0.2),
            rng.uniform(-2.3, -1.9),
            rng.uniform(-0.1, 0.1),
            rng.uniform(1.7, 2.0),
            0.65,
        ];
        let start = fk(&model, &q0);
        let shift = Vector3::new(rng.uniform(0.25, 0.4), rng.uniform(-0.15, 0.15), 0.0);
        let radius = rng.uniform(0.03, 0.06);
        let center = start.translation + 0.5 * shift - Vector3::new(0.0, 0.0, rng.uniform(0.0, 0.12));
        if clearance(&model, &base, &q0, &center, radius) <= influence {
            continue;
        }
        scene += 1;
        let mut cm = base.clone();
        cm.add_obstacle("ball", Shape::sphere(radius).unwrap(), SE3::new(Matrix3::identity(), center)).unwrap();
        let limit = CollisionLimit { collision: cm, influence, safety, gain };
        let options = QpOptions { collision: Some(limit), ..QpOptions::defaults(&model).unwrap() };
        let mut qp = QpController::new(model.clone(), options).unwrap();
        let mut target = start;
        target.translation += shift;
        qp.set_target(target, Vector6::zeros());
        let mut q = q0.clone();
        let mut reversals = 0;
        let mut last = vec![0.0; 7];
        for k in 0..400 {
            let r = qp.solve(&q, dt).unwrap();
            let v = r.q_dot.as_slice().to_vec();
            euler(&mut q, &v, dt);
            let d = clearance(&model, &base, &q, &center, radius);
            assert!(d >= safety - PROMISE_TOLERANCE - 1e-9, "scene {scene} step {k}: clearance {d} below {safety}");
            worst = worst.min(d);
            let (dot, nv, nl) = (
                v.iter().zip(&last).map(|(a, b)| a * b).sum::<f64>(),
                v.iter().map(|a| a * a).sum::<f64>().sqrt(),
                last.iter().map(|a| a * a).sum::<f64>().sqrt(),
            );
            if k >= 200 && dot < -0.5 * nv * nl && nv > 0.3 {
                reversals += 1;
            }
            last = v;
        }
        if worst < safety + 0.005 {
            close += 1;
        }
        assert!(reversals <= 5, "scene {scene}: the rates reversed {reversals} times in the last 2 s");
    }
    println!("{scenes} scenes, closest {worst:.6} m, {close} came within 5 mm of the safety distance");
    assert!(close > 0, "some scenes should press against the ball");
}
