//! Models from Denavit–Hartenberg tables, standard and modified (Craig).

use nalgebra::Vector3;

use super::{Frame, FrameId, Joint, JointKind, Model};
use crate::error::{check_finite, Error, Result};
use crate::spatial::{rot_x, rot_z, SE3};

/// Which Denavit–Hartenberg convention a table uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DhConvention {
    /// Standard (distal): `T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`; frame i sits at the end of link i.
    Standard,
    /// Modified (proximal, Craig): `T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)`;
    /// row i holds `a_{i-1}`, `alpha_{i-1}`, `d_i`, `theta_i`, and frame i sits on joint i.
    Modified,
}

/// One row of a DH table. The joint variable adds to `theta` (revolute) or
/// to `d` (prismatic), so `theta` and `d` double as joint offsets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Link length a, metres.
    pub a: f64,
    /// Link twist alpha, radians.
    pub alpha: f64,
    /// Link offset d, metres (offset of the variable for a prismatic joint).
    pub d: f64,
    /// Joint angle theta, radians (offset of the variable for a revolute joint).
    pub theta: f64,
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
}

impl DhRow {
    /// A revolute row with limits `[-pi, pi]` and no offset.
    pub fn revolute(a: f64, alpha: f64, d: f64) -> Self {
        let pi = std::f64::consts::PI;
        Self { kind: JointKind::Revolute, a, alpha, d, theta: 0.0, lower: -pi, upper: pi }
    }

    /// A prismatic row with limits `[0, 1]` m and no offset.
    pub fn prismatic(a: f64, alpha: f64, theta: f64) -> Self {
        Self { kind: JointKind::Prismatic, a, alpha, d: 0.0, theta, lower: 0.0, upper: 1.0 }
    }

    /// The same row with other limits.
    pub fn with_limits(mut self, lower: f64, upper: f64) -> Self {
        self.lower = lower;
        self.upper = upper;
        self
    }

    /// The same row with a joint offset (added to theta or d).
    pub fn with_offset(mut self, offset: f64) -> Self {
        match self.kind {
            JointKind::Prismatic => self.d = offset,
            _ => self.theta = offset,
        }
        self
    }
}

impl Model {
    /// A chain from a DH table. Frames: `base` (frame 0), `link1`..`linkN`
    /// (DH frames 1..N) and, with a `tool`, `tool`, which is then the tip;
    /// joints are named `joint1`..`jointN`.
    pub fn from_dh(name: &str, rows: &[DhRow], convention: DhConvention, tool: Option<SE3>) -> Result<Model> {
        if rows.is_empty() {
            return Err(Error::invalid("DH table", "it has no rows; give one row per joint"));
        }
        let mut joints = Vec::with_capacity(rows.len());
        let mut placements = Vec::with_capacity(rows.len());
        let mut frames = vec![Frame { name: "base".into(), parent_joint: None, offset: SE3::identity() }];
        let mut previous_tail = SE3::identity();
        for (i, r) in rows.iter().enumerate() {
            check_finite(&format!("DH row {}", i + 1), &[r.a, r.alpha, r.d, r.theta])?;
            let lower = if r.kind == JointKind::Continuous { f64::NEG_INFINITY } else { r.lower };
            let upper = if r.kind == JointKind::Continuous { f64::INFINITY } else { r.upper };
            if lower.is_nan() || upper.is_nan() || lower > upper {
                return Err(Error::invalid(
                    "DH limits",
                    format!("row {} has lower = {lower} > upper = {upper}", i + 1),
                ));
            }
            if matches!(r.kind, JointKind::Helical { .. }) {
                return Err(Error::invalid("DH row kind", "DH rows are revolute, continuous or prismatic"));
            }
            let along_z = SE3::new(rot_z(r.theta), Vector3::new(0.0, 0.0, r.d));
            let along_x = SE3::new(rot_x(r.alpha), Vector3::new(r.a, 0.0, 0.0));
            let (placement, tail) = match convention {
                DhConvention::Standard => (previous_tail.mul(&along_z), along_x),
                DhConvention::Modified => (along_x.mul(&along_z), SE3::identity()),
            };
            placements.push(placement);
            previous_tail = tail;
            joints.push(Joint {
                name: format!("joint{}", i + 1),
                child_link: format!("link{}", i + 1),
                kind: r.kind,
                axis: Vector3::z(),
                lower,
                upper,
                velocity: f64::INFINITY,
                effort: f64::INFINITY,
                mimic: None,
            });
            frames.push(Frame { name: format!("link{}", i + 1), parent_joint: Some(i), offset: tail });
        }
        let mut model = Model {
            name: name.to_string(),
            joints: joints.clone(),
            placements,
            topology: super::Topology::chain(rows.len()),
            layout: super::Layout::new(&joints)?,
            frames,
            tip: FrameId(rows.len()),
            implicit_tip: false,
            bodies: Vec::new(),
        };
        if let Some(tool) = tool {
            model = model.with_tool("tool", tool)?;
        }
        Ok(model)
    }
}
