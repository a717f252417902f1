//! The robot description: an immutable kinematic tree of joints (a serial
//! chain being the tree without branches) with named frames, built from
//! URDF, DH tables, screw axes, code, or the built-ins.

mod builder;
mod configuration;
mod cut;
mod dh;
mod frame;
mod joint;
mod layout;
mod rng;
pub mod robots;
mod screws;
mod serial;
mod tree;
mod urdf;
mod xml_guard;

pub use builder::{Limits, ModelBuilder};
pub use configuration::QUATERNION_NORM_TOLERANCE;
pub(crate) use configuration::{free_flyer_pose, planar_pose, unit as unit_quaternion};
pub use dh::{DhConvention, DhRow};
pub use frame::{Body, Frame, FrameId};
pub use joint::{Joint, JointKind, Mimic};
pub(crate) use layout::Layout;
pub(crate) use rng::Rng;
pub use screws::ScrewAxis;
pub(crate) use tree::Topology;
pub use urdf::{FloatingBase, UrdfOptions, ROOT_JOINT, WORLD_FRAME};
pub(crate) use xml_guard::check as check_urdf_text;
pub use xml_guard::MAX_URDF_DEPTH;

use crate::error::{Error, Result};
use nalgebra::Vector3;

use crate::spatial::{check_pose, SE3};
use crate::Data;

/// `(axis, along, rho, radius)` of [`Model::elbow_reach`]: the circle's axis (unit, in the frame's
/// axes), its centre's offset along it (m), its radius (m) and the reach of the point on it (m).
pub type ElbowCircle = (Vector3<f64>, f64, f64, f64);

/// A robot: a tree of `nq` one-degree-of-freedom joints hanging from a base
/// frame, with a frame for every link (and every tool or sensor fixed to
/// one). A serial arm is the tree without branches. Joints are in
/// topological order, each after the joint it hangs from
/// ([`Model::parents`]); a URDF's are in Pinocchio's order for the same
/// file. The tip frame is what `fk` and `jacobian` use when no frame is
/// named.
///
/// Immutable once built and `Send + Sync`: share one `Model` between threads
/// and give each query its own [`Data`] from [`Model::data`].
///
/// Internally each joint moves about (or along) the z axis of its own frame;
/// the placements fold the fixed joints and the rotation that takes z to the
/// joint axis, so forward kinematics is one 3x4 product per joint.
#[derive(Debug, Clone)]
pub struct Model {
    pub(crate) name: String,
    pub(crate) joints: Vec<Joint>,
    /// Placement of joint i's internal frame in its parent joint's (or the base's).
    pub(crate) placements: Vec<SE3>,
    /// Each joint's parent and support path.
    pub(crate) topology: Topology,
    /// Where each joint's values are in `q` and `v`.
    pub(crate) layout: Layout,
    /// The links' masses (URDF `<inertial>`), for the centre of mass.
    pub(crate) bodies: Vec<Body>,
    /// True when no one named the tip of this branching tree (a URDF loaded
    /// whole): then the layers that default to the tip ask for a frame.
    pub(crate) implicit_tip: bool,
    pub(crate) frames: Vec<Frame>,
    pub(crate) tip: FrameId,
}

impl Model {
    /// Robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of values in a configuration `q`.
    pub fn nq(&self) -> usize {
        self.layout.nq
    }

    /// Number of velocity variables `v` (the columns of a Jacobian); `nq`
    /// unless the model has a free-flyer or spherical joint.
    pub fn nv(&self) -> usize {
        self.layout.nv
    }

    /// First entry of joint `joint`'s values in `q` (Pinocchio's `idx_q`);
    /// a mimic joint's is its master's. `None` for an index out of range.
    pub fn idx_q(&self, joint: usize) -> Option<usize> {
        self.layout.idx_q.get(joint).copied()
    }

    /// First entry of joint `joint`'s values in `v` (Pinocchio's `idx_v`).
    pub fn idx_v(&self, joint: usize) -> Option<usize> {
        self.layout.idx_v.get(joint).copied()
    }

    /// The index of the joint named `name`; the error lists the names.
    pub fn joint_id(&self, name: &str) -> Result<usize> {
        self.joints.iter().position(|j| j.name == name).ok_or_else(|| Error::UnknownName {
            kind: "joint",
            name: name.to_string(),
            available: self.joint_names(),
        })
    }

    /// True when every joint has one value of its own (no mimic joint, no
    /// free-flyer, planar or spherical joint): `q[i]` and `v[i]` are joint
    /// `i`'s, as on a serial arm.
    pub fn has_one_value_joints(&self) -> bool {
        self.layout.simple
    }

    /// Refuses a model whose joints are not all one-value joints, for the
    /// layers that take only those yet (`what` names the layer).
    pub(crate) fn require_one_value_joints(&self, what: &str) -> Result<()> {
        if self.layout.simple {
            return Ok(());
        }
        let odd: Vec<String> = self
            .joints
            .iter()
            .filter(|j| j.mimic.is_some() || !j.kind.is_one_value())
            .map(|j| format!("'{}' ({})", j.name, if j.mimic.is_some() { "mimic" } else { j.kind.name() }))
            .take(4)
            .collect();
        Err(Error::invalid(
            "model",
            format!(
                "{what} takes models whose joints each have one value of their own, and this one has {}; load it \
                 without a floating base and with mimic joints as joints of their own (mimic=False), or cut the \
                 chain you drive with model.chain(base, tip)",
                odd.join(", ")
            ),
        ))
    }

    /// The moving joints, base to tip.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The joint each joint hangs from, in joint order (`None`: the base).
    /// A parent always comes before its children.
    pub fn parents(&self) -> &[Option<usize>] {
        self.topology.parents()
    }

    /// True when the joints form one serial chain (joint `i` hangs from
    /// joint `i - 1`), false for a tree with branches.
    pub fn is_chain(&self) -> bool {
        self.topology.is_chain()
    }

    /// The joints that move joint `joint`: its path from the base,
    /// ascending, `joint` last (Pinocchio's `supports`). Empty for an index
    /// out of range.
    pub fn support(&self, joint: usize) -> &[usize] {
        self.topology.support(joint)
    }

    /// The joints that move `frame`: its parent joint's support (empty for
    /// a frame fixed to the base).
    pub fn frame_support(&self, frame: FrameId) -> &[usize] {
        match self.frames.get(frame.0).and_then(|f| f.parent_joint) {
            Some(j) => self.topology.support(j),
            None => &[],
        }
    }

    /// Joint names, in joint order.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// A name for each entry of `v` (nv): a one-value joint's own name; a
    /// free-flyer's `name.vx`, `.vy`, `.vz`, `.wx`, `.wy`, `.wz` (body
    /// axes); a planar joint's `name.vx`, `.vy`, `.wz`; a spherical joint's
    /// `name.wx`, `.wy`, `.wz`. Mimic joints have no entry. On a model of
    /// one-value joints these are [`Model::joint_names`].
    pub fn velocity_names(&self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.nv());
        for j in self.joints.iter().filter(|j| j.mimic.is_none()) {
            let parts: &[&str] = match j.kind {
                JointKind::FreeFlyer => &["vx", "vy", "vz", "wx", "wy", "wz"],
                JointKind::Planar => &["vx", "vy", "wz"],
                JointKind::Spherical => &["wx", "wy", "wz"],
                _ => &[],
            };
            if parts.is_empty() {
                out.push(j.name.clone());
            } else {
                out.extend(parts.iter().map(|p| format!("{}.{p}", j.name)));
            }
        }
        out
    }

    /// Placement of each joint's internal frame in its parent joint's
    /// internal frame (the base frame for a joint on the base), in joint
    /// order. Each internal frame has its z axis along the joint axis, so
    /// the pose of joint i is the product of `placement_k M(q_k)` over its
    /// support `k` (for a chain, `placement_0 M(q_0) ... placement_i M(q_i)`), with
    /// `M(q)` a rotation about z by `q` (revolute, continuous), a
    /// translation along z by `q` (prismatic), or both (helical, `pitch q`).
    pub fn joint_placements(&self) -> &[SE3] {
        &self.placements
    }

    /// Every frame: the base first, then link and tool frames.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Frame names, in [`Model::frames`] order.
    pub fn frame_names(&self) -> Vec<String> {
        self.frames.iter().map(|f| f.name.clone()).collect()
    }

    /// The tip (end-effector) frame that `fk` and `jacobian` use by default.
    pub fn tip(&self) -> FrameId {
        self.tip
    }

    /// The base frame (always frame 0).
    pub fn base(&self) -> FrameId {
        FrameId(0)
    }

    /// Resolves a frame name; the error lists the names that exist.
    pub fn frame_id(&self, name: &str) -> Result<FrameId> {
        self.frames.iter().position(|f| f.name == name).map(FrameId).ok_or_else(|| Error::UnknownName {
            kind: "frame",
            name: name.to_string(),
            available: self.frame_names(),
        })
    }

    /// The frame behind an id; an id this model did not make (from another
    /// model with more frames) is an error, not another frame.
    pub fn frame(&self, id: FrameId) -> Result<&Frame> {
        self.frames.get(id.0).ok_or_else(|| {
            Error::invalid(
                "frame id",
                format!(
                    "{} is not a frame of this model, which has {}; resolve names with this model's frame_id",
                    id.0,
                    self.frames.len()
                ),
            )
        })
    }

    /// A sphere that holds every position `frame` can reach: its centre (in
    /// the base frame) and radius, m. The centre is the origin of the first
    /// joint's frame, fixed in the base; each link adds the fixed distance
    /// between the origins of consecutive joint frames, a prismatic (or
    /// helical) joint its largest travel. `None` when a travel is unlimited.
    /// A target farther than the radius from the centre is out of reach.
    pub fn reach(&self, frame: FrameId) -> Result<(Vector3<f64>, f64)> {
        let f = self.frame(frame)?;
        let Some(last) = f.parent_joint else {
            return Ok((f.offset.translation, 0.0));
        };
        let radius = self.joint_reach(last)? + f.offset.translation.norm();
        Ok((self.placements[self.root_of(last)].translation, radius))
    }

    /// How far the origin of joint `last` can be from the first joint of
    /// its support: the links between them plus the largest travels of the
    /// prismatic and helical joints on the way.
    fn joint_reach(&self, last: usize) -> Result<f64> {
        let travel = |j: &Joint| match j.kind {
            JointKind::Prismatic => j.lower.abs().max(j.upper.abs()),
            JointKind::Helical { pitch } => pitch.abs() * j.lower.abs().max(j.upper.abs()),
            _ => 0.0,
        };
        let support = self.topology.support(last);
        let links: f64 = support.iter().skip(1).map(|&k| self.placements[k].translation.norm()).sum();
        let travels: f64 = support.iter().map(|&k| travel(&self.joints[k])).sum();
        let radius = links + travels;
        if !radius.is_finite() {
            return Err(Error::invalid(
                "reach",
                "a prismatic or helical joint before this frame has no limits, so its reach is unbounded",
            ));
        }
        Ok(radius)
    }

    /// A sharper bound than [`Model::reach`] for full poses: the origin of
    /// the last joint moving `frame` sits at a fixed point of `frame`
    /// (`offset`, m, in `frame`'s axes), and that origin stays within
    /// `radius` of `centre` (the first joint's origin, base frame), the
    /// reach of the joints before it. So a pose `(R, p)` of `frame` with
    /// `|p + R offset - centre| > radius` is out of reach whatever the
    /// configuration. A frame that no joint moves gives a zero offset, its
    /// own position as the centre and radius 0.
    pub fn wrist_reach(&self, frame: FrameId) -> Result<(Vector3<f64>, Vector3<f64>, f64)> {
        let f = self.frame(frame)?;
        let Some(last) = f.parent_joint else {
            return Ok((Vector3::zeros(), f.offset.translation, 0.0));
        };
        let offset = -(f.offset.rotation.transpose() * f.offset.translation);
        Ok((offset, self.placements[self.root_of(last)].translation, self.joint_reach(last)?))
    }

    /// The first joint of `joint`'s support (the one on the base).
    fn root_of(&self, joint: usize) -> usize {
        self.topology.support(joint).first().copied().unwrap_or(joint)
    }

    /// The bound after [`Model::wrist_reach`], for full poses: when the last
    /// joint moving `frame` is revolute (or continuous) and has a joint
    /// before it, that joint's origin lies on a circle about the last
    /// joint's axis, fixed by the pose of `frame`. Returns `(axis, along,
    /// rho, radius)`: for a pose `(R, p)` the circle's axis is `R axis`
    /// (`axis` a unit vector in `frame`'s axes), its centre `p + R offset +
    /// along R axis` (`offset` of [`Model::wrist_reach`]), its radius `rho`
    /// (m); the origin stays within `radius` of the first joint's origin.
    /// `None` when the last joint slides, or is the first joint.
    pub fn elbow_reach(&self, frame: FrameId) -> Result<Option<ElbowCircle>> {
        let f = self.frame(frame)?;
        let Some(last) = f.parent_joint else { return Ok(None) };
        let Some(previous) = self.topology.parent(last) else { return Ok(None) };
        if !matches!(self.joints[last].kind, JointKind::Revolute | JointKind::Continuous) {
            return Ok(None);
        }
        let p = &self.placements[last];
        // the previous joint's origin in the last joint's frame, before the rotation about z
        let v = -(p.rotation.transpose() * p.translation);
        let axis = f.offset.rotation.transpose() * Vector3::z();
        Ok(Some((axis, v.z, v.x.hypot(v.y), self.joint_reach(previous)?)))
    }

    /// The frame to use when none is named: the tip, unless this is a
    /// branching tree whose tip no one chose (a URDF loaded whole), where
    /// the error lists its end frames.
    pub fn default_frame(&self) -> Result<FrameId> {
        if !self.implicit_tip {
            return Ok(self.tip);
        }
        let leaves: Vec<String> = self
            .frames
            .iter()
            .enumerate()
            .filter(|(i, f)| f.parent_joint.is_some_and(|j| !self.parents().contains(&Some(j))) && *i > 0)
            // a joint's own frame is its child link's place under another name:
            // list each place once, by its first name (the link's)
            .filter(|(i, f)| {
                !self.frames[..*i].iter().any(|g| g.parent_joint == f.parent_joint && g.offset == f.offset)
            })
            .map(|(_, f)| f.name.clone())
            .collect();
        Err(Error::invalid(
            "frame",
            format!(
                "'{}' is a tree with several end frames and no tip: name the frame (frame=...), e.g. one of {}; \
                 or load the chain you mean with tip=",
                self.name,
                crate::error::name_list(&leaves)
            ),
        ))
    }

    /// The links with a mass (URDF `<inertial>`, or [`ModelBuilder::inertial`]).
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Total mass of the links some joint moves, kg (0 for a model without
    /// inertials). Links fixed to the base frame (a fixed base's own link)
    /// are not counted, as in Pinocchio: they are part of the world.
    pub fn mass(&self) -> f64 {
        self.moving_bodies().map(|b| b.mass).sum()
    }

    /// The bodies some joint carries (those [`Model::mass`] and the centre of
    /// mass count).
    pub(crate) fn moving_bodies(&self) -> impl Iterator<Item = &Body> {
        self.bodies.iter().filter(|b| self.frames[b.frame.0].parent_joint.is_some())
    }

    /// The tip frame.
    pub fn tip_frame(&self) -> &Frame {
        &self.frames[self.tip.0]
    }

    /// The base frame.
    pub fn base_frame(&self) -> &Frame {
        &self.frames[0]
    }

    /// A fresh workspace for queries on this model.
    pub fn data(&self) -> Data {
        Data::new(self)
    }

    /// A copy of this model whose tip is `frame` followed by the fixed
    /// `tool` transform; the new tip frame is named `tool_name`.
    pub fn with_tool(&self, tool_name: &str, tool: SE3) -> Result<Model> {
        let tool = check_pose(&tool, "tool")?;
        if self.frames.iter().any(|f| f.name == tool_name) {
            return Err(Error::invalid(
                "tool name",
                format!("a frame named '{tool_name}' exists already; choose another name"),
            ));
        }
        let tip = &self.frames[self.tip.0];
        let frame =
            Frame { name: tool_name.to_string(), parent_joint: tip.parent_joint, offset: tip.offset.mul(&tool) };
        let mut m = self.clone();
        m.frames.push(frame);
        m.tip = FrameId(m.frames.len() - 1);
        m.implicit_tip = false;
        Ok(m)
    }

    /// A copy of this model with another frame as its tip.
    pub fn with_tip(&self, frame: &str) -> Result<Model> {
        let id = self.frame_id(frame)?;
        let mut m = self.clone();
        m.tip = id;
        m.implicit_tip = false;
        Ok(m)
    }
}
