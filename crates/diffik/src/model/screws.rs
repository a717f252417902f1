//! Models from screw axes (products of exponentials, as in Lynch & Park,
//! Modern Robotics).

use nalgebra::Vector3;

use super::{JointKind, Limits, Model, ModelBuilder};
use crate::error::{check_finite, Error, Result};
use crate::spatial::{check_pose, SE3};

/// A joint's screw axis in Modern Robotics' order `(omega, v)`: a unit
/// `omega` for a revolute or helical joint (pitch `omega . v`), or
/// `omega = 0` and a unit `v` for a prismatic one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewAxis {
    /// Angular part.
    pub omega: [f64; 3],
    /// Linear part.
    pub v: [f64; 3],
}

impl ScrewAxis {
    /// From the six numbers `(wx, wy, wz, vx, vy, vz)`.
    pub fn from_array(s: [f64; 6]) -> Self {
        Self { omega: [s[0], s[1], s[2]], v: [s[3], s[4], s[5]] }
    }
}

impl Model {
    /// A chain from screw axes in the space frame at the home pose and the
    /// home pose `home` of the tip. Frames: `base`, `link1`..`linkN`, `ee`
    /// (the tip). Joints have no limits.
    pub fn from_space_screws(name: &str, home: SE3, screws: &[ScrewAxis]) -> Result<Model> {
        let home = check_pose(&home, "home")?;
        if screws.is_empty() {
            return Err(Error::invalid("screw axes", "there are none; give one screw axis per joint"));
        }
        let mut b = ModelBuilder::new(name, "base");
        let mut previous = Vector3::zeros();
        let mut parent = "base".to_string();
        for (i, s) in screws.iter().enumerate() {
            check_finite(&format!("screw axis {}", i + 1), &[s.omega, s.v].concat())?;
            let w = Vector3::from(s.omega);
            let v = Vector3::from(s.v);
            let (kind, axis, point) = if w.norm() > 1e-12 {
                if (w.norm() - 1.0).abs() > 1e-9 {
                    return Err(Error::invalid(
                        "screw axis",
                        format!("axis {} has |omega| = {}; omega must be a unit vector or zero", i + 1, w.norm()),
                    ));
                }
                let pitch = w.dot(&v);
                let kind = if pitch.abs() < 1e-15 { JointKind::Continuous } else { JointKind::Helical { pitch } };
                (kind, w, w.cross(&v))
            } else {
                if (v.norm() - 1.0).abs() > 1e-9 {
                    return Err(Error::invalid(
                        "screw axis",
                        format!("axis {} has omega = 0 and |v| = {}; a prismatic axis needs a unit v", i + 1, v.norm()),
                    ));
                }
                (JointKind::Prismatic, v, previous)
            };
            let child = format!("link{}", i + 1);
            let origin = SE3::from_translation(point - previous);
            let limits = Limits::none();
            b.joint(&format!("joint{}", i + 1), kind, &parent, &child, origin, axis.into(), limits)?;
            previous = point;
            parent = child;
        }
        let tip = SE3::from_translation(-previous).mul(&home);
        b.frame("ee", &parent, tip)?;
        b.build("ee")
    }

    /// A chain from screw axes in the tip frame at the home pose (body form).
    pub fn from_body_screws(name: &str, home: SE3, screws: &[ScrewAxis]) -> Result<Model> {
        let home = check_pose(&home, "home")?;
        let space: Vec<ScrewAxis> = screws
            .iter()
            .map(|s| {
                let w = home.rotation * Vector3::from(s.omega);
                let v = home.rotation * Vector3::from(s.v) + home.translation.cross(&w);
                ScrewAxis { omega: w.into(), v: v.into() }
            })
            .collect();
        Self::from_space_screws(name, home, &space)
    }
}
