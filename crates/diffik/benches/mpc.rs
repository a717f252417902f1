//! One MPC step on the Panda against the horizon length N = 5, 10, 20, 40
//! (10 ms steps): the tip following a target 5 cm and 0.1 rad away, the
//! model's position and speed limits and an acceleration limit of 20
//! rad/s^2, warm-started along the shifted plan as in a control loop. The
//! condensed dense QP has `7 N` variables and up to `28 N` rows, so a step
//! costs more than linearly in N (the Cholesky factorisation alone is cubic).

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use diffik::control::{Controller, MpcController, MpcOptions, MpcSolver, QpLimit};
use diffik::robots;
use nalgebra::{Vector3, Vector6};

fn bench_mpc(c: &mut Criterion) {
    let Ok(model) = robots::panda() else { return };
    let model = Arc::new(model);
    let q0 = vec![0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.78];
    let Ok(mut target) = model.fk(&mut model.data(), &q0) else { return };
    target.translation += Vector3::new(0.05, -0.02, 0.01);
    target.rotation *= diffik::spatial::exp_so3(&Vector3::new(0.1, 0.0, -0.05));
    for (name, solver) in [("mpc_step", MpcSolver::Banded), ("mpc_step_dense", MpcSolver::Dense)] {
        let mut group = c.benchmark_group(name);
        for horizon in [5, 10, 20, 40] {
            let Ok(defaults) = MpcOptions::defaults(&model) else { return };
            let mut limits = QpLimit::defaults(&model);
            limits.push(QpLimit::Acceleration { limits: vec![20.0; 7] });
            let options = MpcOptions { horizon, limits, solver, ..defaults };
            let Ok(mut mpc) = MpcController::new(model.clone(), options) else { return };
            mpc.set_target(target, Vector6::zeros());
            // a loop of 50 steps from q0, cycled: warm starts as in a control loop, not a settled robot
            let mut q = q0.clone();
            let mut k = 0;
            group.bench_with_input(BenchmarkId::from_parameter(horizon), &horizon, |b, _| {
                b.iter(|| {
                    if k % 50 == 0 {
                        q.copy_from_slice(&q0);
                        mpc.reset();
                        let _ = mpc.set_previous_rates(&[0.0; 7]);
                    }
                    k += 1;
                    let mut rates = [0.0; 7];
                    if let Ok(v) = mpc.step(black_box(&q), 0.01) {
                        rates.copy_from_slice(v.as_slice());
                    }
                    for (qi, v) in q.iter_mut().zip(rates.iter()) {
                        *qi += 0.01 * v;
                    }
                    black_box(rates[0])
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench_mpc);
criterion_main!(benches);
