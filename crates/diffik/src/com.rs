//! The centre of mass of a whole robot and its Jacobian, from the links'
//! masses ([`crate::Model::bodies`]).
//!
//! `c(q) = sum_b m_b p_b(q) / M`, with `p_b` the world position of link
//! `b`'s centre of mass, over the links some joint moves (as Pinocchio's
//! `centerOfMass`: the links fixed to the base frame are the world's); `J_c = dc/dq` (`3 x nv`). The Jacobian takes one
//! backward pass: each joint moves the mass below it as one rigid body, so
//! its column is the velocity that joint gives the centre of mass of its
//! subtree, times the subtree's share of the total mass.

use nalgebra::{Matrix3xX, Vector3};

use crate::error::{Error, Result};
use crate::{Data, Model};

impl Model {
    /// The centre of mass at `q`, m, in the base (world) frame.
    ///
    /// # Errors
    /// A model without inertials (no link has a mass) says so.
    pub fn com(&self, data: &mut Data, q: &[f64]) -> Result<Vector3<f64>> {
        let total = self.check_mass()?;
        self.forward_kinematics(data, q)?;
        let mut sum = Vector3::zeros();
        for b in self.moving_bodies() {
            sum += self.frame_pose_unchecked(data, b.frame).transform_point(&b.com) * b.mass;
        }
        Ok(sum / total)
    }

    /// The centre of mass at `q` (m, world) and its Jacobian `3 x nv` into
    /// `out`: `c_dot = J_c v`.
    pub fn com_jacobian(&self, data: &mut Data, q: &[f64], out: &mut Matrix3xX<f64>) -> Result<Vector3<f64>> {
        self.forward_kinematics(data, q)?;
        self.com_jacobian_from_poses(data, out)
    }

    /// [`Model::com_jacobian`] from the joint poses in `data` (forward
    /// kinematics already done at the configuration wanted).
    pub(crate) fn com_jacobian_from_poses(&self, data: &mut Data, out: &mut Matrix3xX<f64>) -> Result<Vector3<f64>> {
        let total = self.check_mass()?;
        if out.ncols() != self.nv() {
            return Err(Error::SizeMismatch {
                what: "columns of the centre-of-mass Jacobian (nv)".into(),
                expected: self.nv(),
                got: out.ncols(),
            });
        }
        let n = self.joints.len();
        let Data { joint_poses, subtree_mass: mass, subtree_moment: moment, .. } = data;
        // mass and first moment (sum m p) of the links each joint carries, then of its subtree
        mass.fill(0.0);
        moment.fill(Vector3::zeros());
        let mut sum = Vector3::zeros();
        for b in self.moving_bodies() {
            let f = &self.frames[b.frame.0];
            let Some(j) = f.parent_joint else { continue };
            // the link's centre in its joint's frame, then in the world
            let p = joint_poses[j].transform_point(&f.offset.transform_point(&b.com));
            sum += p * b.mass;
            mass[j] += b.mass;
            moment[j] += p * b.mass;
        }
        for i in (0..n).rev() {
            if let Some(p) = self.topology.parent(i) {
                mass[p] += mass[i];
                let m = moment[i];
                moment[p] += m;
            }
        }
        out.fill(0.0);
        for i in 0..n {
            if mass[i] == 0.0 {
                continue;
            }
            let centre = moment[i] / mass[i];
            let share = mass[i] / total;
            self.for_each_axis(i, &joint_poses[i], &centre, |column, v, _, scale| {
                let mut col = out.column_mut(column);
                col += v * (scale * share);
            });
        }
        Ok(sum / total)
    }

    fn check_mass(&self) -> Result<f64> {
        let total = self.mass();
        if total > 0.0 {
            return Ok(total);
        }
        Err(Error::invalid(
            "model",
            format!(
                "'{}' has no link masses that a joint moves, so it has no centre of mass; load a URDF whose links have <inertial> \
                 masses, or give them with ModelBuilder::inertial",
                crate::error::short(&self.name)
            ),
        ))
    }
}
