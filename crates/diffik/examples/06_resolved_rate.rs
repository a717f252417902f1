//! 06 — Resolved-rate control and its drift, against closed-loop IK (Python
//! twin: examples/06_resolved_rate.py; the same scenario and numbers).
//!
//! The Panda's tool goes once round a 0.1 m circle in 2 s at 100 Hz; each
//! controller integrates its own joint angles with Euler steps. Resolved rate
//! (`J^+ x_dot_d`) drifts off the circle; CLIK (`J^+ (x_dot_d + K e)`) does
//! not; the transpose law lags.

use std::sync::Arc;

use diffik::control::{
    track, CartesianController, ControlOptions, Inverse, Law, Path, TimeScaling, Trajectory, DEFAULT_GAIN,
};
use diffik::robots;
use nalgebra::Vector3;

fn main() -> diffik::Result<()> {
    let robot = Arc::new(robots::panda()?);
    let q0 = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let start = robot.fk(&mut robot.data(), &q0)?;
    let circle = Trajectory::new(
        Path::Circle {
            start,
            center: start.translation + Vector3::new(0.0, 0.1, 0.0),
            axis: Vector3::x(),
            angle: std::f64::consts::TAU,
        },
        TimeScaling::Quintic { duration: 2.0 },
    )?;
    let options = ControlOptions {
        inverse: Inverse::Pinv { rcond: 1e-10 },
        gain: [DEFAULT_GAIN; 6],
        velocity_limits: Some(vec![f64::INFINITY; 7]),
        ..ControlOptions::default()
    };
    println!("{:<14} {:>10} {:>12} {:>15}", "controller", "max err mm", "final err mm", "max rate rad/s");
    let mut finals = Vec::new();
    for (name, law) in
        [("resolved rate", Law::ResolvedRate), ("CLIK", Law::Clik), ("transpose", Law::Transpose { alpha: None })]
    {
        let mut c = CartesianController::new(robot.clone(), law, options.clone())?;
        let log = track(&mut c, &circle, 0.01, &q0, &|| false, &mut |_, _| {})?;
        let s = log.summary();
        let last = log.position_error.last().copied().unwrap_or(0.0);
        println!("{name:<14} {:>10.3} {:>12.3} {:>15.3}", 1e3 * s.max_position_error, 1e3 * last, s.max_joint_rate);
        finals.push(last);
    }
    if finals[0] <= 10.0 * finals[1] {
        eprintln!("resolved rate should drift ten times further than CLIK");
        std::process::exit(1);
    }
    Ok(())
}
