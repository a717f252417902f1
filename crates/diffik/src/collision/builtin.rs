//! Capsule sets for the built-in robots `panda`, `ur5` and `iiwa14`, in the
//! link frames of [`crate::robots`].

use std::f64::consts::FRAC_PI_4;

use nalgebra::Vector3;

use super::model::{CollisionModel, Geometry};
use super::shapes::Shape;
use crate::error::{Error, Result};
use crate::spatial::SE3;
use crate::Model;

/// Robots with a built-in capsule set.
pub const BUILTIN_CAPSULE_ROBOTS: [&str; 3] = ["panda", "ur5", "iiwa14"];

/// One capsule: link frame, placement rotation (rpy) of the capsule's frame in
/// the link frame, segment ends in that frame, radius.
type Row = (&'static str, [f64; 3], [f64; 3], [f64; 3], f64);

/// A capsule centred at `c` along axis `axis` (0 = x, 1 = y, 2 = z) with
/// segment `length`: the `collision_capsule` form of franka_description.
fn along(c: [f64; 3], axis: usize, length: f64) -> ([f64; 3], [f64; 3]) {
    let (mut a, mut b) = (c, c);
    a[axis] -= 0.5 * length;
    b[axis] += 0.5 * length;
    (a, b)
}

fn panda() -> Vec<Row> {
    // franka_description (Franka Robotics), robots/common/franka_arm.xacro and
    // franka_hand.xacro: the self-collision capsules ("*_sc" links, the
    // `collision_capsule` macro of robots/common/utils.xacro: centre, axis,
    // radius, and length between the two cap centres), safety_distance = 0.
    // Link 7's capsules sit in a frame turned by rpy (0, 0, pi/4) from
    // panda_link7, as the xacro's `link7_sc` joint does.
    let c = |link: &'static str, rpy: [f64; 3], centre: [f64; 3], axis: usize, length: f64, radius: f64| {
        let (a, b) = along(centre, axis, length);
        (link, rpy, a, b, radius)
    };
    let none = [0.0; 3];
    let l7 = [0.0, 0.0, FRAC_PI_4];
    vec![
        c("panda_link0", none, [-0.075, 0.0, 0.06], 0, 0.03, 0.06),
        c("panda_link1", none, [0.0, 0.0, -0.1915], 2, 0.283, 0.06),
        c("panda_link2", none, [0.0, 0.0, 0.0], 2, 0.12, 0.06),
        c("panda_link3", none, [0.0, 0.0, -0.145], 2, 0.15, 0.06),
        c("panda_link4", none, [0.0, 0.0, 0.0], 2, 0.12, 0.06),
        c("panda_link5", none, [0.0, 0.0, -0.26], 2, 0.10, 0.06),
        c("panda_link5", none, [0.0, 0.08, -0.13], 2, 0.14, 0.025),
        c("panda_link6", none, [0.0, 0.0, -0.03], 2, 0.08, 0.05),
        c("panda_link7", l7, [0.0, 0.0, 0.01], 2, 0.14, 0.04),
        c("panda_link7", l7, [0.06, 0.0, 0.082], 0, 0.01, 0.03),
        c("panda_hand", none, [0.0, 0.0, 0.04], 1, 0.1, 0.04),
        c("panda_hand", none, [0.0, 0.0, 0.10], 1, 0.1, 0.02),
    ]
}

fn ur5() -> Vec<Row> {
    // Segments join the joint-frame origins of `robots::ur5` (UR's published
    // DH values d1 = 0.089159, a2 = 0.425, a3 = 0.39225, d4 = 0.10915,
    // d5 = 0.09465, d6 = 0.0823, with the shoulder and elbow offsets 0.13585
    // and 0.1197 of ROS-Industrial's ur5 description). The base radius is
    // half the 149 mm footprint of UR's UR5 technical specifications; the
    // other radii are this project's estimates that enclose the joint
    // housings and tubes (about 120 mm across at the shoulder and elbow,
    // 90 mm at the wrist), not published figures.
    let n = [0.0; 3];
    vec![
        ("base_link", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.04], 0.075),
        ("shoulder_link", n, [0.0, 0.0, 0.0], [0.0, 0.13585, 0.0], 0.06),
        ("upper_arm_link", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.425], 0.06),
        ("upper_arm_link", n, [0.0, 0.0, 0.425], [0.0, -0.1197, 0.425], 0.055),
        ("forearm_link", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.39225], 0.045),
        ("wrist_1_link", n, [0.0, 0.0, 0.0], [0.0, 0.093, 0.0], 0.045),
        ("wrist_2_link", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.09465], 0.045),
        ("wrist_3_link", n, [0.0, 0.0, 0.0], [0.0, 0.07, 0.0], 0.04),
    ]
}

fn iiwa14() -> Vec<Row> {
    // Segments join the joint-frame origins of `robots::iiwa14` (link offsets
    // 0.36, 0.42, 0.40 m of KUKA's LBR iiwa 14 R820 data sheet, split at the
    // joint frames of pybullet's kuka_iiwa/model.urdf); the flange end is
    // 0.045 m past joint 7 (the data sheet's 0.126 m from joint 6 to the
    // flange less the urdf's 0.081 m to joint 7). Radii are this project's
    // estimates enclosing the link housings (about 140 mm across at the base
    // and shoulder, 120 mm at the elbow and wrist), not published figures.
    let n = [0.0; 3];
    vec![
        ("lbr_iiwa_link_0", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.1575], 0.08),
        ("lbr_iiwa_link_1", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.2025], 0.07),
        ("lbr_iiwa_link_2", n, [0.0, 0.0, 0.0], [0.0, 0.2045, 0.0], 0.07),
        ("lbr_iiwa_link_3", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.2155], 0.065),
        ("lbr_iiwa_link_4", n, [0.0, 0.0, 0.0], [0.0, 0.1845, 0.0], 0.065),
        ("lbr_iiwa_link_5", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.2155], 0.06),
        ("lbr_iiwa_link_6", n, [0.0, 0.0, 0.0], [0.0, 0.081, 0.0], 0.06),
        ("lbr_iiwa_link_7", n, [0.0, 0.0, 0.0], [0.0, 0.0, 0.045], 0.05),
    ]
}

impl CollisionModel {
    /// The built-in capsule set of a built-in robot (`panda`, `ur5`,
    /// `iiwa14`, chosen by the model's name), with the default
    /// self-collision pairs; the error lists the robots that have one.
    pub fn builtin(model: &Model) -> Result<CollisionModel> {
        let rows = match model.name() {
            "panda" => panda(),
            "ur5" => ur5(),
            "iiwa14" => iiwa14(),
            other => {
                return Err(Error::UnknownName {
                    kind: "robot with a built-in capsule set",
                    name: other.to_string(),
                    available: BUILTIN_CAPSULE_ROBOTS.iter().map(|s| s.to_string()).collect(),
                })
            }
        };
        let mut geometries = Vec::with_capacity(rows.len());
        let mut counts: Vec<(&str, usize)> = Vec::new();
        for (link, rpy, a, b, radius) in rows {
            let k = match counts.iter_mut().find(|(l, _)| *l == link) {
                Some((_, n)) => {
                    *n += 1;
                    *n - 1
                }
                None => {
                    counts.push((link, 1));
                    0
                }
            };
            geometries.push(Geometry {
                name: format!("{link}_{k}"),
                frame: model.frame_id(link)?,
                placement: SE3::from_xyz_rpy([0.0; 3], rpy),
                shape: Shape::capsule_between(Vector3::from(a), Vector3::from(b), radius)?,
            });
        }
        CollisionModel::new(model, geometries, None)
    }
}
