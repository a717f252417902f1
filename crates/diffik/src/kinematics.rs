//! Forward kinematics: the pose of any frame in the base frame.

use crate::error::{check_vector, Error, Result};
use crate::model::{free_flyer_pose, planar_pose, unit_quaternion, FrameId, JointKind};
use crate::spatial::SE3;
use crate::{Data, Model};

impl Model {
    /// Checks that `q` has `nq` finite values and unit quaternions.
    pub fn check_configuration(&self, q: &[f64]) -> Result<()> {
        check_vector("joint values", q, self.nq()).map_err(|e| match e {
            Error::NonFinite { index, value, .. } => {
                Error::NonFinite { what: format!("q (joint '{}')", self.joint_of_q(index)), index, value }
            }
            other => other,
        })?;
        self.check_quaternions(q)
    }

    /// The name of the joint that entry `index` of `q` belongs to.
    fn joint_of_q(&self, index: usize) -> &str {
        let owner = self
            .joints
            .iter()
            .zip(&self.layout.idx_q)
            .filter(|(j, &a)| j.mimic.is_none() && a <= index && index < a + j.kind.nq())
            .map(|(j, _)| j.name.as_str())
            .next();
        owner.unwrap_or("?")
    }

    /// Checks that `data` was made by a model of this size.
    pub(crate) fn check_data(&self, data: &Data) -> Result<()> {
        if data.joint_poses.len() != self.joints.len() || data.jacobian.ncols() != self.nv() {
            return Err(Error::invalid(
                "data",
                format!(
                    "this Data was made for a model with {} joints, not this one with {}; use model.data()",
                    data.joint_poses.len(),
                    self.joints.len()
                ),
            ));
        }
        Ok(())
    }

    /// True when the serial-arm fast paths apply: a chain of one-value joints.
    #[inline(always)]
    pub(crate) fn is_plain_chain(&self) -> bool {
        self.topology.is_chain() && self.layout.simple
    }

    pub(crate) fn check_frame(&self, frame: FrameId) -> Result<()> {
        self.frame(frame).map(|_| ())
    }

    /// Poses of the first `count` joints into `data`; no checks.
    ///
    /// Along a chain of one-value joints the sines and cosines are taken
    /// first, in one pass, so that the chain of pose products runs without
    /// calls in between.
    #[inline]
    pub(crate) fn fk_joints(&self, data: &mut Data, q: &[f64], count: usize) {
        if !self.is_plain_chain() {
            for i in 0..count.min(self.joints.len()) {
                self.place_joint(&mut data.joint_poses, q, i);
            }
            return;
        }
        let Data { joint_poses, trig, .. } = data;
        for ((sc, joint), &qi) in trig.iter_mut().zip(&self.joints).zip(q).take(count) {
            if joint.kind.is_angular() {
                *sc = qi.sin_cos();
            }
        }
        chain_poses(self, joint_poses, q, trig, count);
    }

    /// Poses of the joints that move `frame` into `data`; no checks. Along
    /// a chain, the joints up to its parent; on a tree, its support only.
    #[inline]
    pub(crate) fn fk_frame_joints(&self, data: &mut Data, q: &[f64], frame: FrameId) {
        if self.topology.is_chain() {
            return self.fk_joints(data, q, self.joints_moving(frame));
        }
        for &i in self.frame_support(frame) {
            self.place_joint(&mut data.joint_poses, q, i);
        }
    }

    /// `poses[i]` <- the base-frame pose of joint `i`'s moving frame at `q`,
    /// given its parent's in `poses`: any joint kind, any tree. A one-value
    /// joint turns or slides the placed frame about its z column in place
    /// (a few products, no 3 x 3 product by its motion).
    #[inline(always)]
    pub(crate) fn place_joint(&self, poses: &mut [SE3], q: &[f64], i: usize) {
        let joint = &self.joints[i];
        let placement = &self.placements[i];
        let mut t = match self.topology.parent(i) {
            None => *placement,
            Some(p) => poses[p].mul(placement),
        };
        let a = self.layout.idx_q[i];
        let value = || joint.mimic.map_or(q[a], |m| m.multiplier * q[a] + m.offset);
        match joint.kind {
            JointKind::Revolute | JointKind::Continuous => {
                let (s, c) = value().sin_cos();
                rotate_z(&mut t, s, c);
            }
            JointKind::Prismatic => translate_z(&mut t, value()),
            JointKind::Helical { pitch } => {
                let v = value();
                translate_z(&mut t, pitch * v);
                let (s, c) = v.sin_cos();
                rotate_z(&mut t, s, c);
            }
            JointKind::FreeFlyer | JointKind::Planar | JointKind::Spherical => t = t.mul(&self.joint_motion(q, i)),
        }
        poses[i] = t;
    }

    /// The motion of joint `i` at `q` alone: its moving frame in its frame
    /// before the motion (its internal frame, z along the axis).
    pub(crate) fn joint_motion(&self, q: &[f64], i: usize) -> SE3 {
        let joint = &self.joints[i];
        let a = self.layout.idx_q[i];
        match joint.kind {
            JointKind::FreeFlyer => return free_flyer_pose(&q[a..a + 7]),
            JointKind::Planar => return planar_pose(&q[a..a + 3]),
            JointKind::Spherical => {
                return SE3::new(unit_quaternion(&q[a..a + 4]).to_matrix(), nalgebra::Vector3::zeros())
            }
            _ => {}
        }
        let value = joint.mimic.map_or(q[a], |m| m.multiplier * q[a] + m.offset);
        let mut t = SE3::identity();
        match joint.kind {
            JointKind::Prismatic => translate_z(&mut t, value),
            JointKind::Helical { pitch } => {
                translate_z(&mut t, pitch * value);
                let (s, c) = value.sin_cos();
                rotate_z(&mut t, s, c);
            }
            _ => {
                let (s, c) = value.sin_cos();
                rotate_z(&mut t, s, c);
            }
        }
        t
    }

    /// Number of joints, from the first, whose poses `frame` needs: every
    /// joint up to its parent joint (a superset of its support on a tree).
    #[inline]
    pub(crate) fn joints_moving(&self, frame: FrameId) -> usize {
        self.frames[frame.0].parent_joint.map_or(0, |j| j + 1)
    }

    /// Pose of `frame` from the joint poses in `data`; no checks.
    #[inline(always)]
    pub(crate) fn frame_pose_unchecked(&self, data: &Data, frame: FrameId) -> SE3 {
        let f = &self.frames[frame.0];
        match f.parent_joint {
            Some(j) => data.joint_poses[j].mul(&f.offset),
            None => f.offset,
        }
    }

    /// Forward kinematics of every joint; then [`Model::frame_pose`] reads
    /// any frame without recomputing.
    pub fn forward_kinematics(&self, data: &mut Data, q: &[f64]) -> Result<()> {
        self.check_configuration(q)?;
        self.check_data(data)?;
        self.fk_joints(data, q, self.joints.len());
        Ok(())
    }

    /// Pose of `frame` in the base frame after [`Model::forward_kinematics`].
    pub fn frame_pose(&self, data: &Data, frame: FrameId) -> Result<SE3> {
        self.check_frame(frame)?;
        self.check_data(data)?;
        Ok(self.frame_pose_unchecked(data, frame))
    }

    /// Pose of the tip frame in the base frame at configuration `q`.
    pub fn fk(&self, data: &mut Data, q: &[f64]) -> Result<SE3> {
        self.fk_frame(data, q, self.tip)
    }

    /// Pose of `frame` in the base frame at configuration `q`.
    pub fn fk_frame(&self, data: &mut Data, q: &[f64], frame: FrameId) -> Result<SE3> {
        self.check_configuration(q)?;
        self.check_data(data)?;
        self.check_frame(frame)?;
        self.fk_frame_joints(data, q, frame);
        Ok(self.frame_pose_unchecked(data, frame))
    }

    /// Poses of all frames, in [`Model::frames`] order, into `out`.
    pub fn fk_all(&self, data: &mut Data, q: &[f64], out: &mut Vec<SE3>) -> Result<()> {
        self.forward_kinematics(data, q)?;
        out.clear();
        out.extend((0..self.frames.len()).map(|i| self.frame_pose_unchecked(data, FrameId(i))));
        Ok(())
    }

    /// Poses of all frames into `out` as row-major 4 x 4 matrices, 16
    /// values per frame in [`Model::frames`] order (numpy's `(n_frames, 4,
    /// 4)`; translations in m), without an intermediate list.
    pub fn fk_all_row_major(&self, data: &mut Data, q: &[f64], out: &mut [f64]) -> Result<()> {
        if out.len() != 16 * self.frames.len() {
            return Err(Error::SizeMismatch {
                what: "values of the frame poses (16 per frame)".into(),
                expected: 16 * self.frames.len(),
                got: out.len(),
            });
        }
        self.forward_kinematics(data, q)?;
        for (i, chunk) in out.chunks_exact_mut(16).enumerate() {
            self.frame_pose_unchecked(data, FrameId(i)).write_row_major(chunk);
        }
        Ok(())
    }
}

/// The base-frame poses of the first `count` joints at `q` into `poses`,
/// given each angular joint's `(sin q_i, cos q_i)` in `trig`: the one joint
/// loop of forward kinematics, shared by [`Model::fk`] and the IK search
/// (which carries its sines and cosines from iterate to iterate). Joints
/// are in topological order, so each parent's pose is there before its
/// children's; along a chain the running product is the parent's pose.
#[inline(always)]
pub(crate) fn chain_poses(model: &Model, poses: &mut [SE3], q: &[f64], trig: &[(f64, f64)], count: usize) {
    // Every slice cut to the same length first, so that the loop indexes
    // them without a bounds check each.
    let n = count.min(poses.len()).min(q.len()).min(trig.len()).min(model.joints.len()).min(model.placements.len());
    let (poses, q, trig) = (&mut poses[..n], &q[..n], &trig[..n]);
    let (joints, placements) = (&model.joints[..n], &model.placements[..n]);
    if model.topology.is_chain() {
        let mut t = SE3::identity();
        for i in 0..n {
            t = if i == 0 { placements[0] } else { t.mul(&placements[i]) };
            move_one_value(&mut t, &joints[i].kind, q[i], trig[i]);
            poses[i] = t;
        }
        return;
    }
    let topology = &model.topology;
    for i in 0..n {
        let mut t = match topology.parent(i) {
            None => placements[i],
            Some(p) => poses[p].mul(&placements[i]),
        };
        move_one_value(&mut t, &joints[i].kind, q[i], trig[i]);
        poses[i] = t;
    }
}

/// `t` <- `t` times the motion of a one-value joint of kind `kind` at
/// value `qi`, `(s, c)` its sine and cosine when angular.
#[inline(always)]
fn move_one_value(t: &mut SE3, kind: &JointKind, qi: f64, (s, c): (f64, f64)) {
    match *kind {
        JointKind::Revolute | JointKind::Continuous => rotate_z(t, s, c),
        JointKind::Prismatic => translate_z(t, qi),
        JointKind::Helical { pitch } => {
            translate_z(t, pitch * qi);
            rotate_z(t, s, c);
        }
        // Only one-value joints come here (a plain chain or tree).
        JointKind::FreeFlyer | JointKind::Planar | JointKind::Spherical => {}
    }
}

/// t <- t * Rz(q), given s = sin q and c = cos q.
#[inline(always)]
pub(crate) fn rotate_z(t: &mut SE3, s: f64, c: f64) {
    let r = &mut t.rotation;
    for row in 0..3 {
        let a = r[(row, 0)];
        let b = r[(row, 1)];
        r[(row, 0)] = c * a + s * b;
        r[(row, 1)] = c * b - s * a;
    }
}

/// t <- t * Tz(d)
#[inline(always)]
pub(crate) fn translate_z(t: &mut SE3, d: f64) {
    let z = t.rotation.column(2).into_owned();
    t.translation += z * d;
}
