//! One frame seen from another: the pose of frame `b` in frame `a` and its
//! Jacobian (the object between two hands, a fingertip in the palm, a foot
//! in the pelvis).
//!
//! With `(R_a, p_a)`, `(R_b, p_b)` the world poses and `J_a`, `J_b` their
//! world Jacobians (origin velocity and angular velocity, world axes), the
//! relative pose is `T_ab = T_a^-1 T_b` and its rates, in `a`'s axes, are
//!
//! - `d/dt p_ab = R_a^T (v_b - v_a - w_a x (p_b - p_a))`,
//! - `w_ab = R_a^T (w_b - w_a)` (so `d/dt R_ab = [w_ab]x R_ab`),
//!
//! so `J_ab = [R_a^T (J_vb - J_va + [p_b - p_a]x J_wa); R_a^T (J_wb - J_wa)]`.
//! Joints that move both frames alike (those above their common ancestor)
//! give zero columns.

use nalgebra::{Matrix6xX, Vector3};

use crate::error::Result;
use crate::model::FrameId;
use crate::spatial::SE3;
use crate::{Data, Model, Reference};

impl Model {
    /// The pose of `frame` in `relative_to` at `q` and its Jacobian `6 x nv`
    /// into `out`: rows `[d/dt p; w]` of `frame`'s origin and orientation
    /// relative to `relative_to`, both in `relative_to`'s axes.
    pub fn relative_jacobian(
        &self,
        data: &mut Data,
        q: &[f64],
        frame: FrameId,
        relative_to: FrameId,
        out: &mut Matrix6xX<f64>,
    ) -> Result<SE3> {
        self.check_frame(relative_to)?;
        self.check_frame(frame)?;
        if out.ncols() != self.nv() {
            return Err(crate::Error::SizeMismatch {
                what: "columns of the relative Jacobian (nv)".into(),
                expected: self.nv(),
                got: out.ncols(),
            });
        }
        self.check_configuration(q)?;
        self.check_data(data)?;
        // the joints that move either frame: along a chain those up to the
        // farther one's parent, on a tree both supports
        if self.topology.is_chain() {
            self.fk_joints(data, q, self.joints_moving(frame).max(self.joints_moving(relative_to)));
        } else {
            self.fk_frame_joints(data, q, frame);
            self.fk_frame_joints(data, q, relative_to);
        }
        let a = self.frame_pose_unchecked(data, relative_to);
        let b = self.frame_pose_unchecked(data, frame);
        let Data { joint_poses, jacobian_b: ja, .. } = data;
        self.jacobian_of_poses(joint_poses, relative_to, Reference::World, ja);
        self.jacobian_of_poses(joint_poses, frame, Reference::World, out);
        let d = b.translation - a.translation;
        let rt = a.rotation.transpose();
        for c in 0..self.nv() {
            let va = Vector3::new(ja[(0, c)], ja[(1, c)], ja[(2, c)]);
            let wa = Vector3::new(ja[(3, c)], ja[(4, c)], ja[(5, c)]);
            let vb = Vector3::new(out[(0, c)], out[(1, c)], out[(2, c)]);
            let wb = Vector3::new(out[(3, c)], out[(4, c)], out[(5, c)]);
            let v = rt * (vb - va + d.cross(&wa));
            let w = rt * (wb - wa);
            out.column_mut(c).copy_from_slice(&[v.x, v.y, v.z, w.x, w.y, w.z]);
        }
        Ok(a.inverse().mul(&b))
    }

    /// The Jacobian of `frame` (`6 x nv`) from the joint poses of the last
    /// [`Model::forward_kinematics`] in `data`, without recomputing them: one
    /// forward pass, then any number of frames' Jacobians (Pinocchio's
    /// `computeJointJacobians` + `getFrameJacobian`).
    pub fn frame_jacobian_after_fk<'d>(
        &self,
        data: &'d mut Data,
        frame: FrameId,
        reference: Reference,
    ) -> Result<&'d Matrix6xX<f64>> {
        self.check_data(data)?;
        self.check_frame(frame)?;
        self.jacobian_from_poses(data, frame, reference);
        Ok(&data.jacobian)
    }
}
