//! 14 — A mobile manipulator reaching beyond its arm: base and arm moved
//! together (multi-target IK, QP; Python twin: examples/14_mobile_manipulator.py).
//!
//! Tiago (example-robot-data's `tiago.urdf`) with a planar base: q = (x, y,
//! theta) (m, m, rad), then the torso, arm, hand and head; the base's
//! velocity (vx, vy, w) is in its own axes. The arm starts tucked; the hand's
//! target is 1.5 m ahead at 0.8 m height, about 1.4 m from the shoulder.
//! `Model::ik_targets` with the base fixed falls short, with the base free
//! converges; the QP (a frame task on the hand, a posture on the torso and
//! arm only, the base's speed limited) drives there in 5 s, holonomic and
//! with the sideways speed limited to 1e-6 m/s (a differential drive). Each
//! prints the hand's error and how far the base moved. The robot file is
//! looked for under `DIFFIK_ROBOT_DATA` (a path list), then Python's
//! site-packages; without it the example says so and stops.

use std::path::PathBuf;
use std::sync::Arc;

use diffik::control::{
    ControlStatus, Controller, FrameTask, QpController, QpLimit, QpOptions, QpTask, DEFAULT_QP_DAMPING,
};
use diffik::ik::targets::{FixedFrame, MultiIkOptions, TargetSpec};
use diffik::{Error, FloatingBase, FrameId, Model, UrdfOptions, SE3};
use nalgebra::Vector3;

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

/// The hand's error (mm, deg) and the base's displacement (the planar joint's q[0..3]).
fn report(robot: &Model, label: &str, q: &[f64], q0: &[f64], hand: FrameId, target: &SE3) -> Result<(), Error> {
    let pose = robot.fk_frame(&mut robot.data(), q, hand)?;
    let dp = 1000.0 * (pose.translation - target.translation).norm();
    let da = (((pose.rotation.transpose() * target.rotation).trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    println!(
        "  {label:<34} hand error {dp:8.3} mm, {:6.3} deg; base moved ({:+.3}, {:+.3}) m, {:+5.1} deg",
        da.to_degrees(),
        q[0] - q0[0],
        q[1] - q0[1],
        (q[2] - q0[2]).to_degrees()
    );
    Ok(())
}

fn main() -> Result<(), Error> {
    let Some(path) = robot_file("tiago_description/robots/tiago.urdf") else {
        println!(
            "example-robot-data is not installed (pip install example-robot-data, or set DIFFIK_ROBOT_DATA): \
             nothing to load; skipped"
        );
        return Ok(());
    };
    let options = UrdfOptions { floating_base: Some(FloatingBase::Planar), ..Default::default() };
    let robot = Arc::new(Model::from_urdf_file(&path, &options)?);
    let mut data = robot.data();
    let hand = robot.frame_id("hand_grasping_frame")?;
    let mut q0 = robot.neutral(); // the base at the origin, facing x
    for (k, angle) in [0.2, -1.34, -0.2, 1.94, -1.57, 1.37, 0.0].into_iter().enumerate() {
        let j = robot.joint_id(&format!("arm_{}_joint", k + 1))?;
        let i = robot.idx_q(j).ok_or_else(|| invalid("joint", format!("arm_{}_joint has no entry in q", k + 1)))?;
        q0[i] = angle; // the arm tucked, rad
    }
    let mut target = robot.fk_frame(&mut data, &q0, hand)?;
    target.translation = Vector3::new(1.5, 0.0, 0.8); // the hand's orientation kept, 1.5 m ahead, m
    let shoulder = robot.fk_frame(&mut data, &q0, robot.frame_id("arm_1_link")?)?.translation;
    println!(
        "Tiago on a planar base, nq = {}: the target {:.2} m from the shoulder",
        robot.nq(),
        (target.translation - shoulder).norm()
    );

    // 1 and 2: multi-target IK, the base held, then free.
    let goal = [TargetSpec::new(hand, target)];
    let ik = MultiIkOptions { max_restarts: 100, ..MultiIkOptions::default() };
    let held = robot.ik_targets(&goal, &[FixedFrame::new(robot.frame_id("base_link")?)], Some(&q0), &ik)?;
    report(&robot, &format!("IK, base held: {}", held.status), &held.q, &q0, hand, &target)?;
    let free = robot.ik_targets(&goal, &[], Some(&q0), &ik)?;
    report(&robot, &format!("IK, base free: {}", free.status), &free.q, &q0, hand, &target)?;

    // 3 and 4: the QP, 5 s of 10 ms steps; the posture on the torso and arm only.
    let arm: Vec<String> = robot
        .joints()
        .iter()
        .map(|j| j.name.clone())
        .filter(|n| n.starts_with("torso_") || n.starts_with("arm_"))
        .collect();
    let arm: Vec<&str> = arm.iter().map(String::as_str).collect();
    for (label, sideways) in [("QP, holonomic base", 0.5), ("QP, differential drive (|vy| 1e-6)", 1e-6)] {
        let mut speed = robot.velocity_limit(); // (nv): the base's three entries are inf
        speed[..3].copy_from_slice(&[0.5, sideways, 1.0]); // vx, vy (m/s) and w (rad/s), in the base's axes
        let tasks = vec![
            QpTask::Frame { task: FrameTask::new(hand, target, 2.0), cost: [1.0; 6] },
            QpTask::posture_of(&robot, &arm, q0.clone(), 1e-3, 1.0)?,
        ];
        let limits = vec![QpLimit::Position { gain: 0.5 }, QpLimit::Velocity { limits: speed }];
        let options = QpOptions { levels: vec![tasks], limits, damping: DEFAULT_QP_DAMPING, collision: None };
        let mut qp = QpController::new(robot.clone(), options)?;
        let (mut q, dt) = (q0.clone(), 0.01);
        for _ in 0..500 {
            let r = qp.solve(&q, dt)?;
            if r.status != ControlStatus::Ok {
                return Err(invalid("status", format!("a step ended {:?}", r.status)));
            }
            let step: Vec<f64> = r.q_dot.iter().map(|v| v * dt).collect();
            q = robot.integrate(&q, &step)?;
        }
        report(&robot, label, &q, &q0, hand, &target)?;
    }
    Ok(())
}
