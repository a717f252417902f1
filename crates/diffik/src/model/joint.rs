use nalgebra::Vector3;

/// How a joint moves. Fixed joints are folded into frame placements when a
/// model is built, so they never appear in `Model::joints`.
///
/// The one-value joints (revolute, continuous, prismatic, helical) move
/// about or along their axis and take one entry of `q` and of `v`. The
/// others are the bases of whole robots, with Pinocchio's conventions:
///
/// | kind | `q` | `v` (in the joint's moving frame) |
/// |------|-----|-----|
/// | free-flyer | `x, y, z, qx, qy, qz, qw` (7) | `vx, vy, vz, wx, wy, wz` (6) |
/// | planar | `x, y, yaw` (3; Pinocchio: `x, y, cos, sin`) | `vx, vy, wz` (3) |
/// | spherical | `qx, qy, qz, qw` (4) | `wx, wy, wz` (3) |
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum JointKind {
    /// Rotation about the axis, radians, within `[lower, upper]`.
    Revolute,
    /// Rotation about the axis without limits (`lower = -inf`, `upper = +inf`).
    Continuous,
    /// Translation along the axis, metres.
    Prismatic,
    /// Screw motion: rotation `q` about the axis and translation `pitch * q`
    /// along it (metres per radian), as in products of exponentials.
    Helical {
        /// Translation per radian of rotation, metres.
        pitch: f64,
    },
    /// Six degrees of freedom (a floating base): position and unit
    /// quaternion; the velocity is the body twist `[v; w]` of the moving
    /// frame, in that frame (Pinocchio's `JointModelFreeFlyer`).
    FreeFlyer,
    /// Motion in the joint frame's x-y plane (a mobile base): `x, y` (m) and
    /// `yaw` (rad) about z; the velocity `(vx, vy, wz)` in the moving frame.
    Planar,
    /// Any rotation about the joint's origin (a ball joint): a unit
    /// quaternion; the velocity is the angular velocity in the moving frame.
    Spherical,
}

impl JointKind {
    /// True for the one-value joints whose value is an angle (revolute,
    /// continuous, helical).
    pub fn is_angular(&self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous | JointKind::Helical { .. })
    }

    /// True for the joints with one entry in `q` and `v` (revolute,
    /// continuous, prismatic, helical).
    pub fn is_one_value(&self) -> bool {
        self.nq() == 1
    }

    /// Entries of the configuration `q`.
    pub fn nq(&self) -> usize {
        match self {
            JointKind::FreeFlyer => 7,
            JointKind::Planar => 3,
            JointKind::Spherical => 4,
            _ => 1,
        }
    }

    /// Entries of the velocity `v`.
    pub fn nv(&self) -> usize {
        match self {
            JointKind::FreeFlyer => 6,
            JointKind::Planar | JointKind::Spherical => 3,
            _ => 1,
        }
    }

    /// Short lowercase name, as in URDF.
    pub fn name(&self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Helical { .. } => "helical",
            JointKind::FreeFlyer => "free-flyer",
            JointKind::Planar => "planar",
            JointKind::Spherical => "spherical",
        }
    }
}

/// A joint whose value follows another's: `q = multiplier q_master +
/// offset` (URDF `<mimic>`). It has no entry of its own in `q` or `v`; its
/// motion joins the master's column of every Jacobian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    /// Index of the joint it follows (a one-value joint that mimics none).
    pub master: usize,
    /// Factor on the master's value.
    pub multiplier: f64,
    /// Added to it (rad or m).
    pub offset: f64,
}

/// A moving joint of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name (URDF `<joint name>`).
    pub name: String,
    /// The link this joint moves.
    pub child_link: String,
    /// How it moves.
    pub kind: JointKind,
    /// Unit axis, in the joint's own frame (URDF `<axis>`); `z` for the
    /// joints without an axis (free-flyer, planar, spherical).
    pub axis: Vector3<f64>,
    /// When it follows another joint, how.
    pub mimic: Option<Mimic>,
    /// Lower position limit (rad or m); `-inf` when unlimited. For the
    /// joints of several values it bounds each translation (free-flyer,
    /// planar; the rotations are never bounded).
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` when unlimited.
    pub upper: f64,
    /// Velocity limit (rad/s or m/s); `+inf` when not given.
    pub velocity: f64,
    /// Effort limit (N·m or N); `+inf` when not given.
    pub effort: f64,
}

impl Joint {
    /// True when both position limits are finite.
    pub fn is_bounded(&self) -> bool {
        self.lower.is_finite() && self.upper.is_finite()
    }
}
