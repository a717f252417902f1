//! 11 — A humanoid reaching with both hands, its feet fixed and its centre
//! of mass kept (QP controller; Python twin: examples/11_humanoid_reach.py).
//!
//! Talos (example-robot-data's `talos_reduced.urdf`) on a free-flyer: two
//! frame tasks pull the hands to targets 10 cm ahead (the left one 5 cm up
//! too), both soles are fixed frames (six equality rows each, kept in every
//! status, with drift feedback), a CoM task keeps the centre of mass where
//! it starts, a light posture keeps the rest near the stance, within the
//! joints' position and velocity limits. The rates `v` (nv) move `q` (nq)
//! through `Model::integrate`, which keeps the base quaternion unit. The
//! example prints each foot's drift, the hands' errors and the centre of
//! mass. The robot file is looked for under `DIFFIK_ROBOT_DATA` (a path
//! list), then Python's site-packages; without it the example says so and
//! stops.

use std::path::PathBuf;
use std::sync::Arc;

use diffik::control::{
    ComTask, ControlStatus, Controller, FixedFrame, FrameTask, QpConstraints, QpController, QpLimit, QpOptions, QpTask,
    DEFAULT_QP_DAMPING,
};
use diffik::{Error, FloatingBase, Model, Reference, UrdfOptions};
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

/// Where joint `name`'s value is in q.
fn idx_q(model: &Model, name: &str) -> Result<usize, Error> {
    let j = model.joint_id(name)?;
    model.idx_q(j).ok_or_else(|| invalid("joint", format!("'{name}' has no entry in q (a mimic joint)")))
}

fn main() -> Result<(), Error> {
    let Some(path) = robot_file("talos_data/robots/talos_reduced.urdf") else {
        println!(
            "example-robot-data is not installed (pip install example-robot-data, or set DIFFIK_ROBOT_DATA): \
             nothing to load; skipped"
        );
        return Ok(());
    };
    let options = UrdfOptions { floating_base: Some(FloatingBase::Free), ..Default::default() };
    let robot = Arc::new(Model::from_urdf_file(&path, &options)?);
    let mut data = robot.data();

    let mut q = robot.neutral();
    q[2] = 1.02; // the pelvis above the ground, m
    for side in ["left", "right"] {
        for (k, angle) in [("3", -0.41), ("4", 0.86), ("5", -0.45)] {
            q[idx_q(&robot, &format!("leg_{side}_{k}_joint"))?] = angle; // knees bent, rad
        }
    }
    let feet = [robot.frame_id("left_sole_link")?, robot.frame_id("right_sole_link")?];
    let hands = [robot.frame_id("gripper_left_base_link")?, robot.frame_id("gripper_right_base_link")?];
    let hand_names = ["gripper_left_base_link", "gripper_right_base_link"];

    // targets: each hand 10 cm forward, the left one 5 cm up too, orientations kept
    let mut targets = Vec::new();
    for (hand, shift) in hands.iter().zip([Vector3::new(0.10, 0.0, 0.05), Vector3::new(0.10, 0.0, 0.0)]) {
        let mut t = robot.fk_frame(&mut data, &q, *hand)?;
        t.translation += shift;
        targets.push(t);
    }

    let tasks = vec![
        QpTask::Frame { task: FrameTask::new(hands[0], targets[0], 2.0), cost: [1.0; 6] },
        QpTask::Frame { task: FrameTask::new(hands[1], targets[1], 2.0), cost: [1.0; 6] },
        QpTask::Com(ComTask::new(10.0, 2.0)), // held where the first step finds it
        QpTask::Posture { q_ref: q.clone(), cost: 1e-3, gain: 1.0 },
    ];
    let limits = vec![QpLimit::Position { gain: 0.5 }, QpLimit::Velocity { limits: robot.velocity_limit() }];
    let fixed = feet.iter().map(|&f| FixedFrame { gain: 0.5, ..FixedFrame::new(f) }).collect();
    let qp_options = QpOptions { levels: vec![tasks], limits, damping: DEFAULT_QP_DAMPING, collision: None };
    let mut qp = QpController::with_constraints(robot.clone(), qp_options, QpConstraints { fixed, support: None })?;

    let (dt, steps) = (0.01, 300);
    let feet0 = feet.iter().map(|&f| robot.fk_frame(&mut data, &q, f)).collect::<Result<Vec<_>, _>>()?;
    let com0 = robot.com(&mut data, &q)?;
    let mut worst_speed: f64 = 0.0;
    let mut step = vec![0.0; robot.nv()];
    for _ in 0..steps {
        let r = qp.solve(&q, dt)?; // the tasks carry their targets
        if r.status != ControlStatus::Ok {
            return Err(invalid("status", format!("a step ended {:?}", r.status)));
        }
        for (s, v) in step.iter_mut().zip(r.q_dot.iter()) {
            *s = v * dt;
        }
        let q_dot = r.q_dot.clone();
        for &f in &feet {
            let j = robot.frame_jacobian(&mut data, &q, f, Reference::World)?;
            worst_speed = worst_speed.max((j * &q_dot).fixed_rows::<3>(0).amax());
        }
        q = robot.integrate(&q, &step)?;
    }

    println!("Talos QP: {steps} steps of {dt} s, nq = {}, nv = {}", robot.nq(), robot.nv());
    for ((&f, t0), name) in feet.iter().zip(&feet0).zip(["left_sole_link", "right_sole_link"]) {
        let drift = (robot.fk_frame(&mut data, &q, f)?.translation - t0.translation).norm();
        println!("  {name:<16} drift {drift:.1e} m");
    }
    println!("  largest foot speed along the way {worst_speed:.1e} m/s (the drift feedback)");
    for ((&h, t), name) in hands.iter().zip(&targets).zip(hand_names) {
        let error = (robot.fk_frame(&mut data, &q, h)?.translation - t.translation).norm();
        println!("  {name:<24} {:.1} mm from its target", 1000.0 * error);
    }
    let com = robot.com(&mut data, &q)?;
    println!(
        "  centre of mass [{:.4}, {:.4}, {:.4}] m (moved {:.2} mm)",
        com.x,
        com.y,
        com.z,
        1000.0 * (com - com0).norm()
    );
    let quaternion = Vector3::new(q[3], q[4], q[5]).norm_squared() + q[6] * q[6];
    println!("  base quaternion norm - 1 = {:.1e}", quaternion.sqrt() - 1.0);
    Ok(())
}
