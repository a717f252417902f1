//! The MPC's iteration cap ([`MpcOptions::max_iterations`]): a capped step
//! spends at most the cap, reports it, and keeps the first step's box
//! (position limits with the braking bound, speed and acceleration limits);
//! the cap is checked when built and when set.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::sync::Arc;

use diffik::control::{ControlStatus, Controller, MpcController, MpcOptions, QpLimit};
use diffik::{robots, Model};
use nalgebra::{Vector3, Vector6};

const DT: f64 = 0.01;

fn panda() -> Arc<Model> {
    Arc::new(robots::panda().unwrap())
}

fn options(model: &Model, amax: f64, cap: Option<usize>) -> MpcOptions {
    let mut limits = QpLimit::defaults(model);
    limits.push(QpLimit::Acceleration { limits: vec![amax; model.nv()] });
    MpcOptions { limits, max_iterations: cap, ..MpcOptions::defaults(model).unwrap() }
}

#[test]
fn a_capped_step_keeps_the_box_and_says_it_was_capped() {
    let model = panda();
    let (n, amax) = (model.nv(), 4.0);
    let (lower, upper, vmax) = (model.lower(), model.upper(), model.velocity_limit());
    let q0 = vec![0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let mut far = model.fk(&mut model.data(), &q0).unwrap();
    far.translation += Vector3::new(0.8, 0.0, 0.3);
    for cap in [1, 2, 4] {
        let mut m = MpcController::new(model.clone(), options(&model, amax, Some(cap))).unwrap();
        assert_eq!(m.max_iterations(), Some(cap));
        m.set_target(far, Vector6::zeros());
        let (mut q, mut prev, mut capped) = (q0.clone(), vec![0.0; n], 0);
        for step in 0..150 {
            let r = m.solve(&q, DT).unwrap().clone();
            let (_, its) = m.solver_iterations();
            assert!(its <= cap, "cap {cap}, step {step}: {its} iterations");
            if m.capped() {
                capped += 1;
                assert!(
                    matches!(r.status, ControlStatus::IterationLimit | ControlStatus::Infeasible),
                    "cap {cap}, step {step}: {:?}",
                    r.status
                );
            }
            for i in 0..n {
                let v = r.q_dot[i];
                assert!(v.is_finite() && v.abs() <= vmax[i] * (1.0 + 1e-12), "cap {cap}, step {step}, joint {i}");
                if r.status != ControlStatus::Infeasible {
                    assert!((v - prev[i]).abs() <= amax * DT * (1.0 + 1e-9), "cap {cap}, step {step}, joint {i}");
                }
                q[i] += DT * v;
                assert!(q[i] >= lower[i] && q[i] <= upper[i], "cap {cap}, step {step}: joint {i} at {}", q[i]);
                prev[i] = v;
            }
        }
        assert!(capped > 0, "cap {cap} was never reached");
    }
}

#[test]
fn the_cap_is_checked_when_built_and_when_set() {
    let model = panda();
    for bad in [0, diffik::control::mpc::MAX_ITERATIONS_CAP + 1] {
        let e = MpcController::new(model.clone(), options(&model, 10.0, Some(bad))).unwrap_err();
        assert!(e.to_string().contains("max_iterations"), "{e}");
    }
    let mut m = MpcController::new(model.clone(), options(&model, 10.0, None)).unwrap();
    assert_eq!(m.max_iterations(), None);
    assert!(m.set_max_iterations(Some(0)).is_err());
    assert_eq!(m.max_iterations(), None, "a refused cap changed the controller");
    m.set_max_iterations(Some(diffik::control::mpc::REAL_TIME_MAX_ITERATIONS)).unwrap();
    assert_eq!(m.max_iterations(), Some(8));
    m.set_max_iterations(None).unwrap();
    assert_eq!(m.max_iterations(), None);
}
