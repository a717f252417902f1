//! 12 — A quadruped moving its body over four planted feet (multi-target IK,
//! then the QP controller; Python twin: examples/12_quadruped_body.py).
//!
//! Solo12 (example-robot-data's `solo12.urdf`) on a free-flyer, standing
//! with bent knees: q (19) is the base position (m) and unit quaternion
//! (x, y, z, w), then 12 joint angles; v (18) the base twist in its own axes,
//! then the joint rates. The body (`base_link`) is asked to move by (3, -2,
//! -3) cm and turn 5 degrees in yaw and 4 in pitch; the four feet are point
//! contacts (position only). First `Model::ik_targets` with the body as the
//! target and the feet fixed; then the QP: a frame task on the body, a
//! fixed frame per foot (`FixedFrame::point`, with drift feedback), a very
//! light posture. Each prints the body's error and each foot's drift. The
//! robot file is looked for under `DIFFIK_ROBOT_DATA` (a path list), then
//! Python's site-packages; without it the example says so and stops.

use std::path::PathBuf;
use std::sync::Arc;

use diffik::control::{
    ControlStatus, Controller, FixedFrame, FrameTask, QpConstraints, QpController, QpLimit, QpOptions, QpTask,
    DEFAULT_QP_DAMPING,
};
use diffik::ik::targets::{self, Mask, MultiIkOptions, TargetSpec};
use diffik::{Error, FloatingBase, FrameId, Model, UrdfOptions, SE3};
use nalgebra::{Rotation3, Vector3};

const ERD: &str = "cmeel.prefix/share/example-robot-data/robots";

/// `relative` under example-robot-data in `DIFFIK_ROBOT_DATA` or Python's site-packages.
fn robot_file(relative: &str) -> Option<PathBuf> {
    let mut roots: Vec<PathBuf> =
        std::env::var_os("DIFFIK_ROBOT_DATA").map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    let script = "import site; print('\\n'.join(site.getsitepackages() + [site.getusersitepackages()]))";
    if let Ok(out) = std::process::Command::new("python3").args(["-c", script]).output() {
        roots.extend(String::from_utf8_lossy(&out.stdout).lines().map(PathBuf::from));
    }
    roots.into_iter().map(|r| r.join(ERD).join(relative)).find(|p| p.is_file())
}

/// The library's error for a bad argument `name`, saying why.
fn invalid(name: &str, reason: String) -> Error {
    Error::InvalidParameter { name: name.into(), reason }
}

/// Where joint `name`'s value is in q.
fn idx_q(model: &Model, name: &str) -> Result<usize, Error> {
    let j = model.joint_id(name)?;
    model.idx_q(j).ok_or_else(|| invalid("joint", format!("'{name}' has no entry in q (a mimic joint)")))
}

/// The angle (rad) between two poses' rotations.
fn angle(a: &SE3, b: &SE3) -> f64 {
    let c = ((a.rotation.transpose() * b.rotation).trace() - 1.0) / 2.0;
    c.clamp(-1.0, 1.0).acos()
}

/// Prints the body's error (mm, deg) and each foot's drift (m) at q.
fn report(
    robot: &Model,
    q: &[f64],
    body: FrameId,
    target: &SE3,
    feet: &[(&str, FrameId, Vector3<f64>)],
) -> Result<(), Error> {
    let mut data = robot.data();
    let pose = robot.fk_frame(&mut data, q, body)?;
    let dp = 1000.0 * (pose.translation - target.translation).norm();
    println!("  body error {dp:.1e} mm, {:.1e} deg", angle(&pose, target).to_degrees());
    let mut line = String::from("  feet drift");
    for (name, f, p0) in feet {
        let drift = (robot.fk_frame(&mut data, q, *f)?.translation - p0).norm();
        line += &format!(" {name} {drift:.1e} m");
    }
    println!("{line}");
    Ok(())
}

fn main() -> Result<(), Error> {
    let Some(path) = robot_file("solo_description/robots/solo12.urdf") else {
        println!(
            "example-robot-data is not installed (pip install example-robot-data, or set DIFFIK_ROBOT_DATA): \
             nothing to load; skipped"
        );
        return Ok(());
    };
    let options = UrdfOptions { floating_base: Some(FloatingBase::Free), ..Default::default() };
    let robot = Arc::new(Model::from_urdf_file(&path, &options)?);
    let mut data = robot.data();

    let mut q0 = robot.neutral();
    q0[2] = 0.24; // the body 24 cm above the ground, m
    for (leg, s) in [("FL", 1.0), ("FR", 1.0), ("HL", -1.0), ("HR", -1.0)] {
        q0[idx_q(&robot, &format!("{leg}_HFE"))?] = 0.8 * s; // knees bent, front and hind legs mirrored
        q0[idx_q(&robot, &format!("{leg}_KFE"))?] = -1.6 * s;
    }
    let body = robot.frame_id("base_link")?;
    let mut feet = Vec::new();
    for name in ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"] {
        let f = robot.frame_id(name)?;
        feet.push((name, f, robot.fk_frame(&mut data, &q0, f)?.translation));
    }

    // The body's target: shifted by (3, -2, -3) cm, turned 5 deg in yaw then 4 deg in pitch (world axes).
    let body0 = robot.fk_frame(&mut data, &q0, body)?;
    let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), 5f64.to_radians())
        * Rotation3::from_axis_angle(&Vector3::y_axis(), 4f64.to_radians());
    let target = SE3::new(turn.matrix() * body0.rotation, body0.translation + Vector3::new(0.03, -0.02, -0.03));
    let away = (1000.0 * (target.translation - body0.translation).norm(), angle(&body0, &target).to_degrees());
    println!(
        "Solo12 on a free-flyer: nq = {}, nv = {}; the body's target {:.0} mm and {:.1} deg away",
        robot.nq(),
        robot.nv(),
        away.0,
        away.1
    );

    // 1. Multi-target IK: the body as the target, the four feet fixed as point contacts.
    let fixed: Vec<targets::FixedFrame> =
        feet.iter().map(|(_, f, _)| targets::FixedFrame::new(*f).with_mask(Mask::POSITION)).collect();
    let r = robot.ik_targets(&[TargetSpec::new(body, target)], &fixed, Some(&q0), &MultiIkOptions::default())?;
    println!("multi-target IK: {} in {} iterations, {:.2} ms", r.status, r.iterations, 1e3 * r.elapsed.as_secs_f64());
    report(&robot, &r.q, body, &target, &feet)?;

    // 2. The QP controller stepping there, 10 ms per step. 18 rates, 12
    // contact rows, 6 body rows: the body's motion fixes the joints' and the
    // posture only regularises (a heavier one leaves a steady offset).
    let tasks = vec![
        QpTask::Frame { task: FrameTask::new(body, target, 2.0), cost: [1.0; 6] },
        QpTask::Posture { q_ref: q0.clone(), cost: 1e-6, gain: 1.0 },
    ];
    let limits = vec![QpLimit::Position { gain: 0.5 }, QpLimit::Velocity { limits: robot.velocity_limit() }];
    let contacts = feet.iter().map(|(_, f, _)| FixedFrame { gain: 0.5, ..FixedFrame::point(*f) }).collect();
    let qp_options = QpOptions { levels: vec![tasks], limits, damping: DEFAULT_QP_DAMPING, collision: None };
    let mut qp =
        QpController::with_constraints(robot.clone(), qp_options, QpConstraints { fixed: contacts, support: None })?;
    let (dt, steps) = (0.01, 400);
    let mut q = q0.clone();
    for _ in 0..steps {
        let result = qp.solve(&q, dt)?;
        if result.status != ControlStatus::Ok {
            return Err(invalid("status", format!("a step ended {:?}", result.status)));
        }
        let step: Vec<f64> = result.q_dot.iter().map(|v| v * dt).collect();
        q = robot.integrate(&q, &step)?; // keeps the base quaternion unit
    }
    let decay = (-2.0 * steps as f64 * dt).exp(); // the task's law e_dot = -gain e, integrated
    println!(
        "QP: {steps} steps of {dt} s (gain 2/s: e^-8 of the start is {:.1e} mm, {:.1e} deg)",
        away.0 * decay,
        away.1 * decay
    );
    report(&robot, &q, body, &target, &feet)?;
    let diff = robot.difference(&r.q, &q)?;
    let largest = diff[6..].iter().fold(0.0f64, |m, d| m.max(d.abs()));
    println!("  joints differ from the IK's by at most {:.2} deg", largest.to_degrees());
    Ok(())
}
