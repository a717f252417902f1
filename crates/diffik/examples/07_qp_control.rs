//! 07 — QP control: joint limits, speed limits and an obstacle, against DLS
//! (Python twin: examples/07_qp_control.py; the same scenario and numbers).
//!
//! The Panda's tool moves 0.5 m sideways in 2 s and holds for 2 s, while a
//! ball of radius 5 cm sits halfway, 10 cm below the path. CLIK with DLS
//! and the plain QP drive the hand through the ball; the QP with the
//! collision limit gives way, keeps every capsule 2 cm from it, and still
//! reaches the end of the line.

use std::sync::Arc;

use diffik::collision::{CollisionModel, Shape, Side};
use diffik::control::{
    track, CartesianController, CollisionLimit, ControlOptions, Controller, Inverse, Law, QpController, QpOptions,
    TimeScaling, TrackLog, Waypoints,
};
use diffik::{robots, Model, SE3};
use nalgebra::{Matrix3, Vector3};

/// Closest distance of any robot capsule to the obstacles along the run (m).
fn closest(model: &Model, scene: &CollisionModel, log: &TrackLog) -> diffik::Result<f64> {
    let (mut data, mut cdata) = (model.data(), scene.data(model));
    let mut best = f64::INFINITY;
    for q in log.q.chunks(model.nv()) {
        model.forward_kinematics(&mut data, q)?;
        scene.compute(model, &data, &mut cdata, f64::INFINITY)?;
        for (pair, r) in scene.pairs().iter().zip(cdata.results()) {
            if matches!(pair.b, Side::Obstacle(_)) {
                best = best.min(r.distance);
            }
        }
    }
    Ok(best)
}

fn main() -> diffik::Result<()> {
    let robot = Arc::new(robots::panda()?);
    let q0 = [0.0, -0.2, 0.0, -2.0, 0.0, 1.9, 0.8];
    let start = robot.fk(&mut robot.data(), &q0)?;
    let mut end = start;
    end.translation += Vector3::new(0.0, 0.5, 0.0);
    let line = Waypoints::new(&[start, end, end], TimeScaling::Quintic { duration: 2.0 })?;
    let mut scene = CollisionModel::builtin(&robot)?;
    let ball = SE3::new(Matrix3::identity(), start.translation + Vector3::new(0.0, 0.25, -0.10));
    scene.add_obstacle("ball", Shape::sphere(0.05)?, ball)?;

    let dls = ControlOptions { inverse: Inverse::Dls { damping: 0.05 }, ..ControlOptions::default() };
    let guarded = QpOptions {
        collision: Some(CollisionLimit { collision: scene.clone(), influence: 0.10, safety: 0.02, gain: 0.5 }),
        ..QpOptions::defaults(&robot)?
    };
    let mut controllers: Vec<(&str, Box<dyn Controller>)> = vec![
        ("CLIK, DLS", Box::new(CartesianController::new(robot.clone(), Law::Clik, dls)?)),
        ("QP", Box::new(QpController::with_defaults(robot.clone())?)),
        ("QP + collision", Box::new(QpController::new(robot.clone(), guarded)?)),
    ];
    println!("{:<16} {:>10} {:>12} {:>10}", "controller", "max err mm", "final err mm", "closest mm");
    let mut clearances = Vec::new();
    for (name, ctrl) in &mut controllers {
        let log = track(ctrl.as_mut(), &line, 0.01, &q0, &|| false, &mut |_, _| {})?;
        let s = log.summary();
        let c = closest(&robot, &scene, &log)?;
        let last = log.position_error.last().copied().unwrap_or(0.0);
        println!("{name:<16} {:>10.2} {:>12.2} {:>10.1}", 1e3 * s.max_position_error, 1e3 * last, 1e3 * c);
        clearances.push(c);
    }
    if !(clearances[2] >= 0.02 && clearances[0] < 0.0) {
        eprintln!("the collision limit should keep 2 cm where DLS goes through the ball");
        std::process::exit(1);
    }
    Ok(())
}
