//! 10 — Whole robots: a humanoid on a free-flyer and a hand (Python twin: examples/10_whole_robot.py).
//!
//! Talos (example-robot-data's `talos_reduced.urdf`) loaded whole with a
//! free-flyer: q is the base position (m) and unit quaternion (x, y, z, w),
//! then the joint angles, in Pinocchio's order; v is the base twist in its
//! own frame, then the joint rates. Both feet and hands, the left foot's
//! Jacobian, the left leg cut out as a chain, the base moved by `integrate`,
//! one hand's pose and Jacobian in the other's frame, the centre of mass and
//! its Jacobian; then the Allegro hand's fingertips. The robot files are looked for under
//! `DIFFIK_ROBOT_DATA` (a path list), then Python's site-packages; without
//! them the example says so and stops.

use std::path::PathBuf;

use diffik::{Error, FloatingBase, Model, Reference, UrdfOptions, SE3};
use nalgebra::{Matrix3xX, Matrix6xX};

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

fn check(ok: bool, what: &str) -> Result<(), Error> {
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidParameter { name: "check".into(), reason: what.into() })
    }
}

/// Where joint `name`'s value starts in q.
fn idx_q(model: &Model, name: &str) -> Result<usize, Error> {
    let j = model.joint_id(name)?;
    model.idx_q(j).ok_or_else(|| Error::InvalidParameter {
        name: "joint".into(),
        reason: format!("'{name}' has no entry in q (a mimic joint)"),
    })
}

fn main() -> Result<(), Error> {
    let (Some(talos_urdf), Some(hand_urdf)) = (
        robot_file("talos_data/robots/talos_reduced.urdf"),
        robot_file("allegro_hand_description/urdf/allegro_right_hand.urdf"),
    ) else {
        println!("example-robot-data is not installed (pip install example-robot-data): nothing to load; skipped");
        return Ok(());
    };

    // Talos on a free-flyer.
    let options = UrdfOptions { floating_base: Some(FloatingBase::Free), ..Default::default() };
    let talos = Model::from_urdf_file(&talos_urdf, &options)?;
    let mut data = talos.data();
    println!("Talos: {} joints, nq = {}, nv = {}", talos.joints().len(), talos.nq(), talos.nv());

    let mut q = talos.neutral();
    q[..3].copy_from_slice(&[0.1, -0.2, 1.02]); // base position, m
    q[3..7].copy_from_slice(&[0.0, 0.0, 0.25f64.sin(), 0.25f64.cos()]); // 0.5 rad about z
    q[idx_q(&talos, "leg_left_4_joint")?] = 0.6; // the left knee, rad
    let mut all: Vec<SE3> = Vec::new();
    talos.fk_all(&mut data, &q, &mut all)?; // every frame, in talos.frames() order
    for name in ["left_sole_link", "right_sole_link", "gripper_left_base_link", "gripper_right_base_link"] {
        let id = talos.frame_id(name)?;
        let pose = talos.fk_frame(&mut data, &q, id)?; // only the joints that move it
        check((pose.translation - all[id.index()].translation).norm() < 1e-12, "fk_frame equals fk_all")?;
        println!("  {name:<24} at {:.4?} m", pose.translation.as_slice());
    }

    // The left foot's Jacobian, 6 x nv: columns 0..6 the base twist's, zero for joints not moving it.
    let foot = talos.frame_id("left_sole_link")?;
    let j = talos.frame_jacobian(&mut data, &q, foot, Reference::World)?.clone();
    let support = talos.frame_support(foot);
    println!(
        "  left foot Jacobian {}x{}, moved by {} joints (the base and the leg)",
        j.nrows(),
        j.ncols(),
        support.len()
    );
    let arm = talos.idx_v(talos.joint_id("arm_right_1_joint")?).unwrap_or(0);
    check(j.columns(arm, 7).iter().all(|&x| x == 0.0), "the right arm does not move the left foot")?;

    // The left leg cut from the tree: its tip pose is the sole in the pelvis frame.
    let leg = talos.chain("base_link", "left_sole_link")?;
    let q_leg = leg.joint_names().iter().map(|n| idx_q(&talos, n).map(|i| q[i])).collect::<Result<Vec<_>, _>>()?;
    let pelvis = all[talos.frame_id("base_link")?.index()];
    let relative = pelvis.inverse().mul(&all[foot.index()]);
    let mut leg_data = leg.data();
    let from_leg = leg.fk(&mut leg_data, &q_leg)?;
    check((from_leg.translation - relative.translation).norm() < 1e-12, "the chain's tip is the relative pose")?;
    println!(
        "  the left leg as a chain: {} joints, sole at {:.4?} m in the pelvis",
        leg.nq(),
        relative.translation.as_slice()
    );

    // Moving the base: 0.5 m/s along its own x and 0.2 rad/s yaw for 0.1 s.
    let mut v = vec![0.0; talos.nv()];
    v[0] = 0.5 * 0.1;
    v[5] = 0.2 * 0.1;
    let q1 = talos.integrate(&q, &v)?;
    let back = talos.difference(&q, &q1)?;
    check(back.iter().zip(&v).all(|(a, b)| (a - b).abs() < 1e-12), "difference undoes integrate")?;
    let base = talos.frame_id("base_link")?;
    let moved = talos.fk_frame(&mut data, &q1, base)?.translation - pelvis.translation;
    println!("  after 0.1 s the base moved {:.4?} m", moved.as_slice());

    // One hand in the other: the left gripper's pose in the right gripper's
    // frame and its Jacobian 6 x nv, rows [p_dot; w] in the right gripper's
    // axes; the base, legs and torso move both hands alike (zero columns).
    let (left, right) = (talos.frame_id("gripper_left_base_link")?, talos.frame_id("gripper_right_base_link")?);
    let mut j_rel = Matrix6xX::zeros(talos.nv());
    let t_rel = talos.relative_jacobian(&mut data, &q, left, right, &mut j_rel)?;
    let expected = all[right.index()].inverse().mul(&all[left.index()]);
    check((t_rel.translation - expected.translation).norm() < 1e-12, "the relative pose is T_right^-1 T_left")?;
    check(j_rel.columns(0, 6).iter().all(|x| x.abs() < 1e-12), "the base does not move one hand in the other")?;
    let moving = (0..talos.nv()).filter(|&c| j_rel.column(c).iter().any(|x| x.abs() > 1e-12)).count();
    println!(
        "  left gripper in the right one at {:.4?} m; relative Jacobian {}x{}, {moving} non-zero columns (the two arms)",
        t_rel.translation.map(|x| (x * 1e4).round() / 1e4 + 0.0).as_slice(), // rounded; + 0.0 makes -0.0 0.0
        j_rel.nrows(),
        j_rel.ncols()
    );

    // The centre of mass (m, world) and its Jacobian 3 x nv: c_dot = J_c v.
    let mut j_com = Matrix3xX::zeros(talos.nv());
    let c = talos.com_jacobian(&mut data, &q, &mut j_com)?;
    let rotation = all[talos.frame_id("base_link")?.index()].rotation;
    check((j_com.columns(0, 3) - rotation).norm() < 1e-12, "the base's linear columns are its rotation")?;
    println!(
        "  centre of mass at {:.4?} m of {:.2} kg; its Jacobian {}x{}",
        c.as_slice(),
        talos.mass(),
        j_com.nrows(),
        j_com.ncols()
    );

    // The Allegro hand: its four fingertips.
    let hand = Model::from_urdf_file(&hand_urdf, &UrdfOptions::default())?;
    let mut hand_data = hand.data();
    let qh = hand.random_configurations(1, 3)?;
    println!("Allegro hand: {} joints", hand.nq());
    for name in ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"] {
        let pose = hand.fk_frame(&mut hand_data, &qh, hand.frame_id(name)?)?;
        println!("  {name:<14} at {:.4?} m", pose.translation.as_slice());
    }
    let tip = hand.frame_id("link_3.0_tip")?;
    let jt = hand.frame_jacobian(&mut hand_data, &qh, tip, Reference::World)?;
    let nonzero: Vec<usize> = (0..jt.ncols()).filter(|&c| jt.column(c).iter().any(|&x| x != 0.0)).collect();
    println!("  the first fingertip's Jacobian {}x{}: non-zero columns {nonzero:?}", jt.nrows(), jt.ncols());
    check(nonzero == hand.frame_support(tip), "the non-zero columns are the fingertip's support")?;
    Ok(())
}
