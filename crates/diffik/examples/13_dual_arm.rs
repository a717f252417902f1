//! 13 — Two arms carrying one box: the hands' relative pose kept while the
//! box moves (QP controller; Python twin: examples/13_dual_arm.py).
//!
//! Baxter (example-robot-data's `baxter.urdf`) on its fixed base. A box 30
//! cm wide is held by both grippers facing each other; the grasp is found by
//! `Model::ik_targets`. Then the box moves and the QP follows: a frame task
//! per hand on its side of the box (the box's motion as the feed-forward
//! twist), and a relative task keeping the left gripper's pose in the right
//! gripper's frame as the first priority level. Lifted 10 cm and turned 20
//! degrees, the arms follow; pulled 10 cm further forward too, a wrist
//! reaches its limit: with the relative task the hands fall short together
//! and keep the grip, without it the box would be dropped. Each run prints
//! the grip error (the left gripper's position in the right one's frame)
//! and each hand's error. The robot file is looked for under
//! `DIFFIK_ROBOT_DATA` (a path list), then Python's site-packages; without
//! it the example says so and stops.

use std::path::PathBuf;
use std::sync::Arc;

use diffik::control::{
    ControlStatus, Controller, FrameTask, QpController, QpLimit, QpOptions, QpTask, RelativeTask, DEFAULT_QP_DAMPING,
};
use diffik::ik::targets::{MultiIkOptions, TargetSpec};
use diffik::{Error, FrameId, Model, UrdfOptions, SE3};
use nalgebra::{Matrix3, Rotation3, Vector3, Vector6};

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

/// The box's pose and linear and angular velocity at time t: a smooth move by
/// `shift` (m) and `turn` (rad) about the vertical in 2 s, then at rest.
fn box_at(box0: &SE3, t: f64, shift: Vector3<f64>, turn: f64) -> (SE3, Vector3<f64>, Vector3<f64>) {
    let duration = 2.0;
    let u = (t / duration).min(1.0);
    let s = 0.5 - 0.5 * (std::f64::consts::PI * u).cos();
    let s_dot = if u < 1.0 { 0.5 * std::f64::consts::PI / duration * (std::f64::consts::PI * u).sin() } else { 0.0 };
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), turn * s);
    (SE3::new(*rotation.matrix(), box0.translation + shift * s), shift * s_dot, Vector3::new(0.0, 0.0, turn * s_dot))
}

struct Scene {
    robot: Arc<Model>,
    hands: [FrameId; 2],
    grasp: [SE3; 2],
    box0: SE3,
    q_grasp: Vec<f64>,
}

/// Follows the box for 3 s; prints the grip's and the hands' errors.
fn carry(scene: &Scene, shift: Vector3<f64>, turn_deg: f64, keep_grip: bool) -> Result<(), Error> {
    let (robot, hands, grasp) = (&scene.robot, scene.hands, scene.grasp);
    let relative = grasp[1].inverse().mul(&grasp[0]); // the left hand in the right one
    let mut second: Vec<QpTask> = (0..2)
        .map(|k| QpTask::Frame { task: FrameTask::new(hands[k], scene.box0.mul(&grasp[k]), 5.0), cost: [1.0; 6] })
        .collect();
    second.push(QpTask::Posture { q_ref: scene.q_grasp.clone(), cost: 1e-4, gain: 1.0 });
    let grip = QpTask::Relative(RelativeTask {
        task: FrameTask::new(hands[0], relative, 10.0),
        root: hands[1],
        cost: [1.0; 6],
    });
    let levels = if keep_grip { vec![vec![grip], second] } else { vec![second] };
    let limits = vec![QpLimit::Position { gain: 0.5 }, QpLimit::Velocity { limits: robot.velocity_limit() }];
    let mut qp =
        QpController::new(robot.clone(), QpOptions { levels, limits, damping: DEFAULT_QP_DAMPING, collision: None })?;

    let mut data = robot.data();
    let (mut q, dt, mut worst, mut last) = (scene.q_grasp.clone(), 0.01, 0.0f64, 0.0);
    let mut box_pose = scene.box0;
    for k in 0..300 {
        let (b, v, w) = box_at(&scene.box0, k as f64 * dt, shift, turn_deg.to_radians());
        box_pose = b;
        for (i, g) in grasp.iter().enumerate() {
            let t = b.mul(g); // the hand's side of the box; its origin moves at v + w x (p - p_box)
            let lin = v + w.cross(&(t.translation - b.translation));
            qp.set_task_target(i, t, Vector6::new(lin.x, lin.y, lin.z, w.x, w.y, w.z))?;
        }
        let r = qp.solve(&q, dt)?;
        if r.status != ControlStatus::Ok {
            return Err(invalid("status", format!("a step ended {:?}", r.status)));
        }
        let step: Vec<f64> = r.q_dot.iter().map(|x| x * dt).collect();
        q = robot.integrate(&q, &step)?;
        let left = robot.fk_frame(&mut data, &q, hands[0])?;
        let right = robot.fk_frame(&mut data, &q, hands[1])?;
        last = (right.inverse().mul(&left).translation - relative.translation).norm();
        worst = worst.max(last);
    }
    let mut errors = [0.0; 2];
    for k in 0..2 {
        let reached = robot.fk_frame(&mut data, &q, hands[k])?.translation;
        errors[k] = 1000.0 * (reached - box_pose.mul(&grasp[k]).translation).norm();
    }
    let label = if keep_grip { "relative task first" } else { "hands' tasks only  " };
    println!("  {label}: grip error {:6.3} mm at worst, {:6.3} mm at the end", 1000.0 * worst, 1000.0 * last);
    println!("    hands {:.1} and {:.1} mm from the box's sides", errors[0], errors[1]);
    Ok(())
}

fn main() -> Result<(), Error> {
    let Some(path) = robot_file("baxter_description/urdf/baxter.urdf") else {
        println!(
            "example-robot-data is not installed (pip install example-robot-data, or set DIFFIK_ROBOT_DATA): \
             nothing to load; skipped"
        );
        return Ok(());
    };
    let robot = Arc::new(Model::from_urdf_file(&path, &UrdfOptions::default())?);
    let hands = [robot.frame_id("left_gripper")?, robot.frame_id("right_gripper")?];
    // The grasp in the box's frame, rotations by their columns (the gripper's
    // x, y, z in the box's axes): z points at the box's centre, 15 cm away.
    let columns = |x: [f64; 3], y: [f64; 3], z: [f64; 3]| {
        Matrix3::from_columns(&[Vector3::from(x), Vector3::from(y), Vector3::from(z)])
    };
    let grasp = [
        SE3::new(columns([-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]), Vector3::new(0.0, 0.15, 0.0)),
        SE3::new(columns([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]), Vector3::new(0.0, -0.15, 0.0)),
    ];
    let box0 = SE3::from_translation(Vector3::new(0.6, 0.0, 0.15)); // 60 cm ahead, 15 cm up, m
    let targets = [TargetSpec::new(hands[0], box0.mul(&grasp[0])), TargetSpec::new(hands[1], box0.mul(&grasp[1]))];
    let options = MultiIkOptions { max_restarts: 100, ..MultiIkOptions::default() };
    let neutral = robot.neutral();
    let r = robot.ik_targets(&targets, &[], Some(&neutral), &options)?;
    if !r.success {
        return Err(invalid("grasp", format!("the grasp's IK ended {}", r.status)));
    }
    println!("Baxter, nq = {}: the grasp by multi-target IK, {} in {} iterations", robot.nq(), r.status, r.iterations);
    let scene = Scene { robot, hands, grasp, box0, q_grasp: r.q };

    println!("1. the box lifted 10 cm and turned 20 deg in 2 s:");
    carry(&scene, Vector3::new(0.0, 0.0, 0.10), 20.0, true)?;
    println!("2. and 10 cm further forward, beyond the arms' reach:");
    carry(&scene, Vector3::new(0.10, 0.0, 0.10), 20.0, true)?;
    carry(&scene, Vector3::new(0.10, 0.0, 0.10), 20.0, false)?;
    Ok(())
}
