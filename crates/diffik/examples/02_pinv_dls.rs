//! 02 — Pseudo-inverse against damped least squares near a singularity
//! (Python twin: examples/02_pinv_dls.py, where the scenario is explained).
//!
//! The planar 2-link arm (l1 = l2 = 1 m) is asked for a constant tip velocity
//! of 0.1 m/s along the arm towards the stretched pose theta2 = 0 (a boundary
//! singularity). Each method integrates its own joint angles with 10 ms Euler
//! steps: the pseudo-inverse's joint rates blow up near theta2 = 0, DLS
//! (lambda = 0.05) and adaptive DLS (threshold 0.1, lambda_max 0.05) stay
//! bounded. The solves use a `LinalgWorkspace`: no allocation per step.

use diffik::linalg::{LinalgWorkspace, DEFAULT_RCOND};
use diffik::{robots, Error, Reference};
use nalgebra::{DVector, Vector2};

#[derive(Clone, Copy)]
enum Method {
    Pinv,
    Dls,
    DlsAdaptive,
}

const NAMES: [&str; 3] = ["pinv", "dls", "dls_adaptive"];

/// Tip speed (m/s), DLS damping lambda and the adaptive threshold on sigma_min.
const SPEED: f64 = 0.1;
const LAMBDA: f64 = 0.05;
const THRESHOLD: f64 = 0.1;

fn main() -> Result<(), Error> {
    let robot = robots::planar2(1.0, 1.0)?;
    let mut data = robot.data();
    let mut ws = LinalgWorkspace::new(2, 2);
    let (dt, steps) = (0.01, 500);
    let theta1: f64 = 0.3;
    let theta2 = 2.0 * 0.8_f64.acos(); // reach 1.6 m
    let q0 = [theta1 - theta2 / 2.0, theta2];
    let x_dot = DVector::from_vec(vec![SPEED * theta1.cos(), SPEED * theta1.sin()]);

    // rows[method][step] = (theta2, ||q_dot||, ||J q_dot - x_dot||)
    let mut rows: Vec<Vec<(f64, f64, f64)>> = (0..3).map(|_| Vec::with_capacity(steps + 1)).collect();
    let mut q_dot = DVector::zeros(2);
    for (m, method) in [Method::Pinv, Method::Dls, Method::DlsAdaptive].into_iter().enumerate() {
        let mut q = q0;
        for _ in 0..=steps {
            let j = robot.jacobian(&mut data, &q, Reference::World)?.rows(0, 2).into_owned();
            match method {
                Method::Pinv => ws.solve_pinv(&j, &x_dot, DEFAULT_RCOND, &mut q_dot)?,
                Method::Dls => ws.solve_dls(&j, &x_dot, LAMBDA, &mut q_dot)?,
                Method::DlsAdaptive => {
                    ws.solve_dls_adaptive(&j, &x_dot, THRESHOLD, LAMBDA, &mut q_dot)?;
                }
            }
            let err = (&j * &q_dot - &x_dot).norm();
            rows[m].push((q[1], q_dot.norm(), err));
            let step = Vector2::new(q_dot[0], q_dot[1]) * dt;
            q = [q[0] + step.x, q[1] + step.y];
        }
    }

    println!("planar 2-link, tip velocity 0.1 m/s along the arm towards the stretched pose (theta2 = 0)");
    println!("columns per method: theta2 (rad), ||q_dot|| (rad/s), tracking error ||J q_dot - x_dot|| (m/s)");
    let mut header = format!("{:>6}", "t (s)");
    for name in NAMES {
        header += &format!(" | {name:^29}");
    }
    println!("{header}");
    println!("{}", "-".repeat(header.len()));
    for k in [0, 200, 300, 380, 395, 400, 401, 402, 403, 410, 450, 500] {
        let mut line = format!("{:6.2}", k as f64 * dt);
        for method_rows in &rows {
            if let Some((t2, rate, err)) = method_rows.get(k) {
                line += &format!(" | {t2:8.4} {rate:9.3} {err:10.2e}");
            }
        }
        println!("{line}");
    }
    let peak: Vec<f64> = rows.iter().map(|r| r.iter().map(|x| x.1).fold(0.0, f64::max)).collect();
    let summary: Vec<String> = NAMES.iter().zip(&peak).map(|(n, p)| format!("{n} {p:.3}")).collect();
    println!("peak ||q_dot|| (rad/s): {}", summary.join(", "));

    // ||q_dot|| <= ||x_dot|| / (2 lambda); adaptive: lambda_max / threshold = 1/2 enters the bound.
    let dls_bound = SPEED / (2.0 * LAMBDA);
    let adaptive_bound = SPEED / (2.0 * LAMBDA * (1.0 - (LAMBDA / THRESHOLD).powi(2)).sqrt());
    let ok = peak[0] > 10.0 * peak[1] && peak[1] <= dls_bound + 1e-12 && peak[2] <= adaptive_bound + 1e-12;
    if !ok {
        return Err(Error::Singular(format!("unexpected peak joint rates {peak:?}")));
    }
    Ok(())
}
