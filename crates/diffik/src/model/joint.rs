use nalgebra::Vector3;

/// How a joint moves. Fixed joints are folded into frame placements when a
/// model is built, so they never appear in `Model::joints`.
#[derive(Debug, Clone, Copy, PartialEq)]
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
}

impl JointKind {
    /// True for the joints whose value is an angle.
    pub fn is_angular(&self) -> bool {
        !matches!(self, JointKind::Prismatic)
    }

    /// Short lowercase name, as in URDF.
    pub fn name(&self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Helical { .. } => "helical",
        }
    }
}

/// A moving joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name (URDF `<joint name>`).
    pub name: String,
    /// The link this joint moves.
    pub child_link: String,
    /// How it moves.
    pub kind: JointKind,
    /// Unit axis, in the joint's own frame (URDF `<axis>`).
    pub axis: Vector3<f64>,
    /// Lower position limit (rad or m); `-inf` when unlimited.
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
