use nalgebra::{Matrix3, Vector3};

use super::{Frame, FrameId, Joint, JointKind, Layout, Model, Topology};
use crate::error::{check_finite, Error, Result};
use crate::spatial::{check_pose, SE3};

/// Position, velocity and effort limits of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Velocity limit (rad/s or m/s); `+inf` for none.
    pub velocity: f64,
    /// Effort limit (N·m or N); `+inf` for none.
    pub effort: f64,
}

impl Limits {
    /// Position limits only.
    pub fn position(lower: f64, upper: f64) -> Self {
        Self { lower, upper, velocity: f64::INFINITY, effort: f64::INFINITY }
    }

    /// No limits at all (continuous joints).
    pub fn none() -> Self {
        Self::position(f64::NEG_INFINITY, f64::INFINITY)
    }
}

/// Builds a [`Model`] joint by joint with URDF semantics: a joint's
/// `origin` places it in its parent link's frame, its `axis` is expressed in
/// its own frame, and its child link's frame is `origin * motion(q)`. A
/// joint may hang from any link added before it, so trees are built in
/// topological order; the joints keep the order they were added in.
///
/// ```
/// use diffik::{ModelBuilder, JointKind, Limits, SE3};
/// let mut b = ModelBuilder::new("arm", "base");
/// b.joint("j1", JointKind::Revolute, "base", "link1", SE3::identity(), [0.0, 0.0, 1.0], Limits::position(-3.0, 3.0))?;
/// b.frame("tool", "link1", SE3::from_xyz_rpy([0.5, 0.0, 0.0], [0.0; 3]))?;
/// let model = b.build("tool")?;
/// assert_eq!(model.nq(), 1);
/// # Ok::<(), diffik::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct ModelBuilder {
    name: String,
    joints: Vec<Joint>,
    placements: Vec<SE3>,
    parents: Vec<Option<usize>>,
    frames: Vec<Frame>,
    /// `(joint, master, multiplier, offset)` by name, resolved by `build`.
    mimics: Vec<(String, String, f64, f64)>,
    /// `(link, mass, centre of mass)`.
    inertials: Vec<(String, f64, Vector3<f64>)>,
}

impl ModelBuilder {
    /// A chain named `name` whose base frame is `base_link`.
    pub fn new(name: &str, base_link: &str) -> Self {
        let base = Frame { name: base_link.to_string(), parent_joint: None, offset: SE3::identity() };
        Self {
            name: name.to_string(),
            joints: Vec::new(),
            placements: Vec::new(),
            parents: Vec::new(),
            frames: vec![base],
            mimics: Vec::new(),
            inertials: Vec::new(),
        }
    }

    fn find(&self, name: &str) -> Result<&Frame> {
        self.frames.iter().find(|f| f.name == name).ok_or_else(|| Error::UnknownName {
            kind: "link",
            name: name.to_string(),
            available: self.frames.iter().map(|f| f.name.clone()).collect(),
        })
    }

    /// The index of the frame named `name`, if the builder has one.
    pub(crate) fn has_frame(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    fn check_new_name(&self, name: &str) -> Result<()> {
        if self.frames.iter().any(|f| f.name == name) {
            return Err(Error::invalid("frame name", format!("'{name}' is used twice; names must be unique")));
        }
        Ok(())
    }

    /// Adds a moving joint hanging from `parent_link` (any link or frame
    /// added so far: the last one continues a chain, an earlier one starts
    /// a branch).
    #[allow(clippy::too_many_arguments)]
    pub fn joint(
        &mut self,
        name: &str,
        kind: JointKind,
        parent_link: &str,
        child_link: &str,
        origin: SE3,
        axis: [f64; 3],
        limits: Limits,
    ) -> Result<&mut Self> {
        if self.joints.iter().any(|j| j.name == name) {
            return Err(Error::invalid("joint name", format!("'{name}' is used twice; names must be unique")));
        }
        self.check_new_name(child_link)?;
        let parent = self.find(parent_link)?.clone();
        check_finite(&format!("axis of joint '{name}'"), &axis)?;
        let origin = check_pose(&origin, &format!("origin of joint '{name}'"))?;
        let axis = unit_axis(name, axis)?;
        let limits = match kind {
            JointKind::Continuous => Limits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, ..limits },
            _ => limits,
        };
        check_limits(name, kind, &limits)?;
        if let JointKind::Helical { pitch } = kind {
            if !pitch.is_finite() {
                return Err(Error::invalid("pitch", format!("joint '{name}' has pitch {pitch}; it must be finite")));
            }
        }
        let align = z_to(&axis);
        self.placements.push(parent.offset.mul(&origin).mul(&SE3::new(align, Vector3::zeros())));
        self.parents.push(parent.parent_joint);
        self.joints.push(Joint {
            name: name.to_string(),
            child_link: child_link.to_string(),
            kind,
            axis,
            lower: limits.lower,
            upper: limits.upper,
            velocity: limits.velocity,
            effort: limits.effort,
            mimic: None,
        });
        self.frames.push(Frame {
            name: child_link.to_string(),
            parent_joint: Some(self.joints.len() - 1),
            offset: SE3::new(align.transpose(), Vector3::zeros()),
        });
        Ok(self)
    }

    /// Adds a joint of several values hanging from `parent_link`: a
    /// [`JointKind::FreeFlyer`] (a floating base), [`JointKind::Planar`] (a
    /// mobile base moving in `origin`'s x-y plane) or
    /// [`JointKind::Spherical`] (a ball joint). `translation` bounds the
    /// free-flyer's and planar joint's x, y (and z) in m; pass
    /// [`Limits::none`] for an unbounded base.
    pub fn base_joint(
        &mut self,
        name: &str,
        kind: JointKind,
        parent_link: &str,
        child_link: &str,
        origin: SE3,
        translation: Limits,
    ) -> Result<&mut Self> {
        if kind.is_one_value() {
            return Err(Error::invalid(
                "joint kind",
                format!("joint '{name}' is {}; add one-value joints with ModelBuilder::joint", kind.name()),
            ));
        }
        if self.joints.iter().any(|j| j.name == name) {
            return Err(Error::invalid("joint name", format!("'{name}' is used twice; names must be unique")));
        }
        self.check_new_name(child_link)?;
        let parent = self.find(parent_link)?.clone();
        let origin = check_pose(&origin, &format!("origin of joint '{name}'"))?;
        let ordered = translation.lower <= translation.upper && !translation.lower.is_nan();
        if !ordered || translation.velocity.is_nan() || translation.velocity <= 0.0 {
            return Err(Error::invalid(
                "joint limits",
                format!(
                    "joint '{name}' has translation limits [{}, {}] and velocity limit {}; pass lower <= upper \
                     and a positive velocity limit (Limits::none() for none)",
                    translation.lower, translation.upper, translation.velocity
                ),
            ));
        }
        self.placements.push(parent.offset.mul(&origin));
        self.parents.push(parent.parent_joint);
        self.joints.push(Joint {
            name: name.to_string(),
            child_link: child_link.to_string(),
            kind,
            axis: Vector3::z(),
            lower: translation.lower,
            upper: translation.upper,
            velocity: translation.velocity,
            effort: translation.effort,
            mimic: None,
        });
        self.frames.push(Frame {
            name: child_link.to_string(),
            parent_joint: Some(self.joints.len() - 1),
            offset: SE3::identity(),
        });
        Ok(self)
    }

    /// Makes joint `joint` follow joint `master`: `q_joint = multiplier
    /// q_master + offset` (URDF `<mimic>`); `joint` then has no entry of its
    /// own in `q`. Both are one-value joints, added before or after this
    /// call; names are resolved by [`ModelBuilder::build`].
    pub fn mimic(&mut self, joint: &str, master: &str, multiplier: f64, offset: f64) -> &mut Self {
        self.mimics.push((joint.to_string(), master.to_string(), multiplier, offset));
        self
    }

    /// Gives link `link` a mass (kg, positive and finite) at `com` (m, in the
    /// link's frame), as a URDF `<inertial>`; used by `com` and `com_jacobian`.
    pub fn inertial(&mut self, link: &str, mass: f64, com: [f64; 3]) -> Result<&mut Self> {
        self.find(link)?;
        check_finite(&format!("centre of mass of link '{link}'"), &com)?;
        if !(mass.is_finite() && mass > 0.0) {
            return Err(Error::invalid(
                "mass",
                format!("link '{link}' has mass {mass}; give a positive, finite mass in kg (or none)"),
            ));
        }
        self.inertials.push((link.to_string(), mass, Vector3::from(com)));
        Ok(self)
    }

    /// Adds a frame fixed to an existing frame (a URDF fixed joint, or a tool).
    pub fn frame(&mut self, name: &str, parent: &str, offset: SE3) -> Result<&mut Self> {
        self.check_new_name(name)?;
        let offset = check_pose(&offset, &format!("offset of frame '{name}'"))?;
        let parent = self.find(parent)?.clone();
        self.frames.push(Frame {
            name: name.to_string(),
            parent_joint: parent.parent_joint,
            offset: parent.offset.mul(&offset),
        });
        Ok(self)
    }

    /// Finishes the model with `tip` as its end-effector frame.
    pub fn build(&self, tip: &str) -> Result<Model> {
        let tip = self.find(tip).map_err(|e| match e {
            Error::UnknownName { name, available, .. } => Error::UnknownName { kind: "tip", name, available },
            other => other,
        })?;
        let index = self.frames.iter().position(|f| f.name == tip.name).unwrap_or(0);
        let mut joints = self.joints.clone();
        let by_name = |name: &str| {
            self.joints.iter().position(|j| j.name == name).ok_or_else(|| Error::UnknownName {
                kind: "joint",
                name: name.to_string(),
                available: self.joints.iter().map(|j| j.name.clone()).collect(),
            })
        };
        for (joint, master, multiplier, offset) in &self.mimics {
            let (j, m) = (by_name(joint)?, by_name(master)?);
            joints[j].mimic = Some(super::Mimic { master: m, multiplier: *multiplier, offset: *offset });
        }
        Ok(Model {
            name: self.name.clone(),
            layout: Layout::new(&joints)?,
            joints,
            placements: self.placements.clone(),
            topology: Topology::new(self.parents.clone())?,
            frames: self.frames.clone(),
            tip: FrameId(index),
            implicit_tip: false,
            bodies: self
                .inertials
                .iter()
                .filter_map(|(link, mass, com)| {
                    let f = self.frames.iter().position(|f| &f.name == link)?;
                    Some(super::Body { frame: FrameId(f), mass: *mass, com: *com })
                })
                .collect(),
        })
    }
}

/// `axis` scaled to unit length without overflow: divided by its largest
/// entry first, so that `[1e300, 1e300, 0]` gives its direction rather than
/// an infinite norm. An axis shorter than 1e-12 is refused as zero (a typo
/// more likely than a direction).
fn unit_axis(name: &str, axis: [f64; 3]) -> Result<Vector3<f64>> {
    let axis = Vector3::from(axis);
    let scale = axis.amax();
    let norm = if scale > 0.0 { scale * (axis / scale).norm() } else { 0.0 };
    if norm < 1e-12 {
        return Err(Error::invalid(
            "joint axis",
            format!("joint '{name}' has a zero axis; give a non-zero direction such as [0, 0, 1]"),
        ));
    }
    let unit = axis / scale;
    Ok(unit / unit.norm())
}

/// Limits a joint can have: ordered positions (strictly for joints that
/// are not continuous), velocity and effort limits positive or `+inf`.
pub(super) fn check_limits(name: &str, kind: JointKind, limits: &Limits) -> Result<()> {
    let ordered =
        if kind == JointKind::Continuous { limits.lower <= limits.upper } else { limits.lower < limits.upper };
    if limits.lower.is_nan() || limits.upper.is_nan() || !ordered {
        return Err(Error::invalid(
            "joint limits",
            format!(
                "joint '{name}' has lower = {} and upper = {}; lower must be below upper \
                 (use a continuous joint for one without limits, a fixed frame for one that cannot move)",
                limits.lower, limits.upper
            ),
        ));
    }
    for (what, v) in [("velocity", limits.velocity), ("effort", limits.effort)] {
        if v.is_nan() || v <= 0.0 {
            return Err(Error::invalid(
                format!("{what} limit"),
                format!("joint '{name}' has {what} limit {v}; it must be positive (or infinite for none)"),
            ));
        }
    }
    Ok(())
}

/// A rotation taking the z axis onto the unit vector `a`.
fn z_to(a: &Vector3<f64>) -> Matrix3<f64> {
    if a.z < 0.0 {
        // Half a turn about x (z -> -z), then the short rotation onto `a`
        // from there: b = Rx(pi)^T a lies in the upper half, where the
        // formula below is well conditioned.
        let flip = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        return flip * z_to_upper(&Vector3::new(a.x, -a.y, -a.z));
    }
    z_to_upper(a)
}

/// The smallest rotation taking z onto the unit vector `a`, for `a.z >= 0`
/// (so that `1 + a.z >= 1`).
fn z_to_upper(a: &Vector3<f64>) -> Matrix3<f64> {
    let k = Vector3::new(-a.y, a.x, 0.0); // z x a
    let kx = k.cross_matrix();
    Matrix3::identity() + kx + kx * kx / (1.0 + a.z)
}
