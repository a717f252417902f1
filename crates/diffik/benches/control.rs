//! One control step on the Panda per controller: 64 fixed configurations
//! (joints uniform within the limits) and targets 2 cm and 0.1 rad from
//! their forward kinematics, cycled through so that each timing is a mean
//! over configurations. `step` returns the rates only (no singular values),
//! as a control loop calls it.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use diffik::control::{CartesianController, ControlOptions, Controller, Inverse, Law, QpController};
use diffik::{robots, SE3};
use nalgebra::{Vector3, Vector6};

fn inputs(model: &diffik::Model) -> Vec<(Vec<f64>, SE3)> {
    let qs = model.random_configurations(64, 7).unwrap_or_default();
    let mut data = model.data();
    qs.chunks(model.nq())
        .map(|q| {
            let mut t = model.fk(&mut data, q).unwrap_or_else(|_| SE3::identity());
            t.translation += Vector3::new(0.02, -0.01, 0.01);
            t.rotation *= diffik::spatial::exp_so3(&Vector3::new(0.1, 0.0, -0.05));
            (q.to_vec(), t)
        })
        .collect()
}

fn run(c: &mut Criterion, name: &str, ctrl: &mut dyn Controller, inputs: &[(Vec<f64>, SE3)]) {
    let mut i = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            let (q, t) = &inputs[i % inputs.len()];
            i += 1;
            ctrl.set_target(*t, Vector6::zeros());
            black_box(ctrl.step(black_box(q), 0.01).map(|v| v[0]).unwrap_or(0.0))
        })
    });
}

fn bench_control(c: &mut Criterion) {
    let Ok(model) = robots::panda() else { return };
    let model = Arc::new(model);
    let inputs = inputs(&model);
    let laws = [
        ("resolved_rate_pinv", Law::ResolvedRate, Inverse::Pinv { rcond: 1e-10 }),
        ("clik_dls", Law::Clik, Inverse::Dls { damping: 0.05 }),
        ("clik_pinv", Law::Clik, Inverse::Pinv { rcond: 1e-10 }),
        ("clik_adaptive", Law::Clik, Inverse::Adaptive { threshold: 0.05, lambda_max: 0.05 }),
        ("jacobian_transpose", Law::Transpose { alpha: None }, Inverse::default()),
    ];
    for (name, law, inverse) in laws {
        let options = ControlOptions { inverse, ..ControlOptions::default() };
        if let Ok(mut ctrl) = CartesianController::new(model.clone(), law, options) {
            run(c, name, &mut ctrl, &inputs);
        }
    }
    if let Ok(mut qp) = QpController::with_defaults(model.clone()) {
        run(c, "qp_default", &mut qp, &inputs);
    }
    if let Ok(mut qp) = collision_qp(&model) {
        run(c, "qp_self_collision_3_obstacles", &mut qp, &inputs);
    }
}

/// The default QP with a collision limit on the Panda's built-in capsules
/// (self-collision pairs) and three obstacles, influence 0.1 m.
fn collision_qp(model: &Arc<diffik::Model>) -> diffik::Result<QpController> {
    use diffik::collision::{CollisionModel, Shape};
    use diffik::control::{CollisionLimit, QpOptions};
    let mut cm = CollisionModel::builtin(model)?;
    let at = |x, y, z| SE3::new(nalgebra::Matrix3::identity(), Vector3::new(x, y, z));
    cm.add_obstacle("ball", Shape::sphere(0.06)?, at(0.45, 0.25, 0.35))?;
    cm.add_obstacle("box", Shape::cuboid(Vector3::new(0.05, 0.05, 0.05))?, at(0.3, -0.35, 0.5))?;
    cm.add_obstacle("post", Shape::capsule(0.04, 0.4)?, at(-0.35, 0.2, 0.4))?;
    let limit = CollisionLimit { collision: cm, influence: 0.1, safety: 0.02, gain: 0.5 };
    QpController::new(model.clone(), QpOptions { collision: Some(limit), ..QpOptions::defaults(model)? })
}

criterion_group!(benches, bench_control);
criterion_main!(benches);
