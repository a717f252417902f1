use crate::spatial::SE3;

/// Index of a frame of a [`crate::Model`], resolved once by name with
/// [`crate::Model::frame_id`] and valid for that model only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameId(pub(crate) usize);

impl FrameId {
    /// Position of the frame in [`crate::Model::frames`].
    pub fn index(&self) -> usize {
        self.0
    }
}

/// A named frame rigidly attached to the base or to the output of a joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame name: a link name, or a name given to a tool frame.
    pub name: String,
    /// Index of the last joint that moves this frame; `None` for the base.
    pub parent_joint: Option<usize>,
    /// Placement in the parent joint's internal (axis-aligned) frame.
    pub(crate) offset: SE3,
}

/// The mass of one link: `mass` (kg) at `com` (m, in the frame's axes from
/// its origin), as a URDF `<inertial>` gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// The link's frame.
    pub frame: FrameId,
    /// Mass, kg (positive).
    pub mass: f64,
    /// Centre of mass in the frame, m.
    pub com: nalgebra::Vector3<f64>,
}

impl Frame {
    /// Placement in the internal frame of [`Frame::parent_joint`] (see
    /// [`crate::Model::joint_placements`]), or in the base frame when it has none.
    pub fn placement(&self) -> &SE3 {
        &self.offset
    }
}
