//! Built-in robots, written from their published kinematic parameters so
//! that nothing has to be downloaded.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use super::{DhConvention, DhRow, JointKind, Limits, Model, ModelBuilder};
use crate::error::{Error, Result};
use crate::spatial::SE3;

/// Names accepted by [`by_name`].
pub const NAMES: [&str; 8] =
    ["planar2", "planar3", "three_link", "spherical_wrist", "puma560", "panda", "ur5", "iiwa14"];

/// A built-in robot by name, with its default parameters; the error lists the names.
pub fn by_name(name: &str) -> Result<Model> {
    match name {
        "planar2" => planar2(1.0, 1.0),
        "planar3" => planar3(1.0, 1.0, 1.0),
        "three_link" => three_link(1.0, 1.0, 1.0),
        "spherical_wrist" => spherical_wrist(),
        "puma560" => puma560(),
        "panda" => panda(),
        "ur5" => ur5(),
        "iiwa14" => iiwa14(),
        _ => Err(Error::UnknownName {
            kind: "robot",
            name: name.to_string(),
            available: NAMES.iter().map(|s| s.to_string()).collect(),
        }),
    }
}

fn check_lengths(lengths: &[f64]) -> Result<()> {
    for (i, l) in lengths.iter().enumerate() {
        if !(l.is_finite() && *l > 0.0) {
            return Err(Error::invalid(
                "link length",
                format!("l{} = {l}; link lengths must be positive and finite", i + 1),
            ));
        }
    }
    Ok(())
}

fn continuous_row(a: f64, alpha: f64, d: f64) -> DhRow {
    DhRow { kind: JointKind::Continuous, ..DhRow::revolute(a, alpha, d) }
}

fn named(mut m: Model, name: &str) -> Model {
    m.name = name.to_string();
    m
}

/// Planar 2-link arm in the x-y plane, joints about z, continuous; the tip
/// frame `link2` sits at the end of link 2. `det J_pos = l1 l2 sin(theta2)`.
pub fn planar2(l1: f64, l2: f64) -> Result<Model> {
    check_lengths(&[l1, l2])?;
    let rows = [continuous_row(l1, 0.0, 0.0), continuous_row(l2, 0.0, 0.0)];
    Model::from_dh("planar2", &rows, DhConvention::Standard, None)
}

/// Planar 3-link arm in the x-y plane, joints about z, continuous.
pub fn planar3(l1: f64, l2: f64, l3: f64) -> Result<Model> {
    check_lengths(&[l1, l2, l3])?;
    let rows = [continuous_row(l1, 0.0, 0.0), continuous_row(l2, 0.0, 0.0), continuous_row(l3, 0.0, 0.0)];
    Model::from_dh("planar3", &rows, DhConvention::Standard, None)
}

/// The three-link spatial arm of the Cartesian-control notes: a waist about
/// the vertical z axis at height `l1`, then shoulder and elbow about
/// horizontal axes with links `l2`, `l3`; its position Jacobian is
/// `[[-s1(l2c2+l3c23), -c1(l2s2+l3s23), -l3c1s23], [c1(l2c2+l3c23), -s1(l2s2+l3s23), -l3s1s23], [0, l2c2+l3c23, l3c23]]`.
pub fn three_link(l1: f64, l2: f64, l3: f64) -> Result<Model> {
    check_lengths(&[l1, l2, l3])?;
    let rows = [continuous_row(0.0, FRAC_PI_2, l1), continuous_row(l2, 0.0, 0.0), continuous_row(l3, 0.0, 0.0)];
    Model::from_dh("three_link", &rows, DhConvention::Standard, None)
}

/// A roll-pitch-roll spherical wrist (joints 4, 5, 6 of the notes' arm):
/// joint4 about y, joint5 about the rotated z, joint6 about the rotated y,
/// all through one point. In the base frame (the notes' frame 3)
/// `J_rot = [[0, s4, -c4 s5], [1, 0, c5], [0, c4, s4 s5]]`, `det = -sin(theta5)`.
pub fn spherical_wrist() -> Result<Model> {
    let mut b = ModelBuilder::new("spherical_wrist", "base");
    let none = Limits::none();
    let o = SE3::identity();
    b.joint("joint4", JointKind::Continuous, "base", "link4", o, [0.0, 1.0, 0.0], none)?;
    b.joint("joint5", JointKind::Continuous, "link4", "link5", o, [0.0, 0.0, 1.0], none)?;
    b.joint("joint6", JointKind::Continuous, "link5", "link6", o, [0.0, 1.0, 0.0], none)?;
    b.build("link6")
}

/// Unimation PUMA 560, standard DH, so that q = 0 is the Robotics Toolbox's
/// `qz` pose. Parameters and limits as in the Robotics Toolbox for Python's
/// `models.DH.Puma560` (after Corke & Armstrong-Helouvry, "A search for
/// consensus among model parameters reported for the PUMA 560 robot", ICRA 1994).
pub fn puma560() -> Result<Model> {
    let deg = PI / 180.0;
    let rows = [
        DhRow::revolute(0.0, FRAC_PI_2, 0.67183).with_limits(-160.0 * deg, 160.0 * deg),
        DhRow::revolute(0.4318, 0.0, 0.0).with_limits(-45.0 * deg, 225.0 * deg),
        DhRow::revolute(0.0203, -FRAC_PI_2, 0.15005).with_limits(-225.0 * deg, 45.0 * deg),
        DhRow::revolute(0.0, FRAC_PI_2, 0.4318).with_limits(-110.0 * deg, 170.0 * deg),
        DhRow::revolute(0.0, -FRAC_PI_2, 0.0).with_limits(-100.0 * deg, 100.0 * deg),
        DhRow::revolute(0.0, 0.0, 0.0).with_limits(-266.0 * deg, 266.0 * deg),
    ];
    Model::from_dh("puma560", &rows, DhConvention::Standard, None).map(|m| named(m, "puma560"))
}

/// Adds revolute joints `prefix{1..}` with URDF origins `(xyz, rpy)`, all
/// about their local z, limits `(lower, upper, velocity, effort)`.
fn z_chain(
    b: &mut ModelBuilder,
    joint: &dyn Fn(usize) -> String,
    link: &dyn Fn(usize) -> String,
    origins: &[([f64; 3], [f64; 3])],
    limits: &[[f64; 4]],
) -> Result<()> {
    for (i, ((xyz, rpy), l)) in origins.iter().zip(limits).enumerate() {
        let lim = Limits { lower: l[0], upper: l[1], velocity: l[2], effort: l[3] };
        let origin = SE3::from_xyz_rpy(*xyz, *rpy);
        b.joint(&joint(i + 1), JointKind::Revolute, &link(i), &link(i + 1), origin, [0.0, 0.0, 1.0], lim)?;
    }
    Ok(())
}

/// Franka Emika Panda arm; tip `panda_link8` (the flange), with the
/// `panda_hand` and `panda_hand_tcp` frames. Joint origins, limits,
/// velocity and effort limits from Franka's `franka_description` URDF
/// (the same numbers as Franka's published modified-DH table).
pub fn panda() -> Result<Model> {
    let mut b = ModelBuilder::new("panda", "panda_link0");
    let h = FRAC_PI_2;
    let origins = [
        ([0.0, 0.0, 0.333], [0.0, 0.0, 0.0]),
        ([0.0, 0.0, 0.0], [-h, 0.0, 0.0]),
        ([0.0, -0.316, 0.0], [h, 0.0, 0.0]),
        ([0.0825, 0.0, 0.0], [h, 0.0, 0.0]),
        ([-0.0825, 0.384, 0.0], [-h, 0.0, 0.0]),
        ([0.0, 0.0, 0.0], [h, 0.0, 0.0]),
        ([0.088, 0.0, 0.0], [h, 0.0, 0.0]),
    ];
    let limits = [
        [-2.8973, 2.8973, 2.175, 87.0],
        [-1.7628, 1.7628, 2.175, 87.0],
        [-2.8973, 2.8973, 2.175, 87.0],
        [-3.0718, -0.0698, 2.175, 87.0],
        [-2.8973, 2.8973, 2.61, 12.0],
        [-0.0175, 3.7525, 2.61, 12.0],
        [-2.8973, 2.8973, 2.61, 12.0],
    ];
    z_chain(&mut b, &|i| format!("panda_joint{i}"), &|i| format!("panda_link{i}"), &origins, &limits)?;
    b.frame("panda_link8", "panda_link7", SE3::from_xyz_rpy([0.0, 0.0, 0.107], [0.0; 3]))?;
    b.frame("panda_hand", "panda_link8", SE3::from_xyz_rpy([0.0; 3], [0.0, 0.0, -FRAC_PI_4]))?;
    b.frame("panda_hand_tcp", "panda_hand", SE3::from_xyz_rpy([0.0, 0.0, 0.1034], [0.0; 3]))?;
    b.build("panda_link8")
}

/// Universal Robots UR5 (CB series); tip `tool0`, with `ee_link` and the
/// ROS-Industrial `base` frame. UR's published DH values d1 = 0.089159,
/// a2 = 0.425, a3 = 0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823, laid
/// out as in ROS-Industrial's `ur_description` (`ur5_robot.urdf`).
pub fn ur5() -> Result<Model> {
    let mut b = ModelBuilder::new("ur5", "base_link");
    let h = FRAC_PI_2;
    let tau = 2.0 * PI;
    // (joint, child link, origin xyz, origin rpy, axis, [lower, upper, effort])
    type Row<'a> = (&'a str, &'a str, [f64; 3], [f64; 3], [f64; 3], [f64; 3]);
    let joints: [Row; 6] = [
        ("shoulder_pan_joint", "shoulder_link", [0.0, 0.0, 0.089159], [0.0; 3], [0.0, 0.0, 1.0], [-tau, tau, 150.0]),
        (
            "shoulder_lift_joint",
            "upper_arm_link",
            [0.0, 0.13585, 0.0],
            [0.0, h, 0.0],
            [0.0, 1.0, 0.0],
            [-tau, tau, 150.0],
        ),
        ("elbow_joint", "forearm_link", [0.0, -0.1197, 0.425], [0.0; 3], [0.0, 1.0, 0.0], [-PI, PI, 150.0]),
        ("wrist_1_joint", "wrist_1_link", [0.0, 0.0, 0.39225], [0.0, h, 0.0], [0.0, 1.0, 0.0], [-tau, tau, 28.0]),
        ("wrist_2_joint", "wrist_2_link", [0.0, 0.093, 0.0], [0.0; 3], [0.0, 0.0, 1.0], [-tau, tau, 28.0]),
        ("wrist_3_joint", "wrist_3_link", [0.0, 0.0, 0.09465], [0.0; 3], [0.0, 1.0, 0.0], [-tau, tau, 28.0]),
    ];
    let mut parent = "base_link";
    for (name, child, xyz, rpy, axis, l) in joints.iter() {
        let lim = Limits { lower: l[0], upper: l[1], velocity: 3.15, effort: l[2] };
        let lim = if name.starts_with("wrist") { Limits { velocity: 3.2, ..lim } } else { lim };
        b.joint(name, JointKind::Revolute, parent, child, SE3::from_xyz_rpy(*xyz, *rpy), *axis, lim)?;
        parent = child;
    }
    b.frame("ee_link", "wrist_3_link", SE3::from_xyz_rpy([0.0, 0.0823, 0.0], [0.0, 0.0, h]))?;
    b.frame("tool0", "wrist_3_link", SE3::from_xyz_rpy([0.0, 0.0823, 0.0], [-h, 0.0, 0.0]))?;
    b.frame("base", "base_link", SE3::from_xyz_rpy([0.0; 3], [0.0, 0.0, -PI]))?;
    b.build("tool0")
}

/// KUKA LBR iiwa 14 R820; tip `lbr_iiwa_link_7`. Link offsets 0.36, 0.42,
/// 0.40 m and position limits +-170/120/170/120/170/120/175 deg from KUKA's
/// data sheet, laid out as in the `kuka_iiwa/model.urdf` that pybullet ships;
/// velocity limits 85/85/100/75/130/135/135 deg/s and torque limits
/// 320/320/176/176/110/40/40 N·m from the same data sheet.
pub fn iiwa14() -> Result<Model> {
    let mut b = ModelBuilder::new("iiwa14", "lbr_iiwa_link_0");
    let (h, p) = (FRAC_PI_2, PI);
    let origins = [
        ([0.0, 0.0, 0.1575], [0.0, 0.0, 0.0]),
        ([0.0, 0.0, 0.2025], [h, 0.0, p]),
        ([0.0, 0.2045, 0.0], [h, 0.0, p]),
        ([0.0, 0.0, 0.2155], [h, 0.0, 0.0]),
        ([0.0, 0.1845, 0.0], [-h, p, 0.0]),
        ([0.0, 0.0, 0.2155], [h, 0.0, 0.0]),
        ([0.0, 0.081, 0.0], [-h, p, 0.0]),
    ];
    let deg = PI / 180.0;
    let pos = [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0];
    let vel = [85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0];
    let eff = [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0];
    let limits: Vec<[f64; 4]> = (0..7).map(|i| [-pos[i] * deg, pos[i] * deg, vel[i] * deg, eff[i]]).collect();
    z_chain(&mut b, &|i| format!("lbr_iiwa_joint_{i}"), &|i| format!("lbr_iiwa_link_{i}"), &origins, &limits)?;
    b.build("lbr_iiwa_link_7")
}
