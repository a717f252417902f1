//! Twists `[v; w]` and wrenches `[f; m]` (linear part first), the adjoint
//! of an [`SE3`] and the frame changes it gives.
//!
//! A twist is the velocity of a rigid body given at a reference point: `v`
//! is the velocity (m/s) of the body point at that reference point and `w`
//! the angular velocity (rad/s). A wrench is a force `f` (N) and the moment
//! `m` (N m) about the reference point. Both are expressed in some frame's
//! axes; the power `f . v + m . w` (W) does not depend on that frame.

use nalgebra::{Matrix4, Matrix6, Vector3, Vector6};

use super::se3::SE3;
use super::so3::hat;
use crate::error::{check_vector, Result};

/// A spatial velocity `[v; w]`: linear velocity (m/s) of the reference
/// point, angular velocity (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// `v`, m/s.
    pub linear: Vector3<f64>,
    /// `w`, rad/s.
    pub angular: Vector3<f64>,
}

/// A spatial force `[f; m]`: force (N) and moment (N m) about the reference
/// point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// `f`, N.
    pub force: Vector3<f64>,
    /// `m`, N m.
    pub torque: Vector3<f64>,
}

impl Twist {
    /// From `v` and `w`.
    pub fn new(linear: Vector3<f64>, angular: Vector3<f64>) -> Self {
        Self { linear, angular }
    }

    /// The zero twist.
    pub fn zero() -> Self {
        Self::default()
    }

    /// From `[v; w]`.
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Self::new(x.fixed_rows::<3>(0).into_owned(), x.fixed_rows::<3>(3).into_owned())
    }

    /// From a slice `[vx, vy, vz, wx, wy, wz]`; fails unless it has 6 finite entries.
    pub fn from_slice(x: &[f64]) -> Result<Self> {
        check_vector("twist [v; w]", x, 6)?;
        Ok(Self::new(Vector3::new(x[0], x[1], x[2]), Vector3::new(x[3], x[4], x[5])))
    }

    /// As `[v; w]`.
    pub fn to_vector(&self) -> Vector6<f64> {
        let mut x = Vector6::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.linear);
        x.fixed_rows_mut::<3>(3).copy_from(&self.angular);
        x
    }

    /// The same motion given at another reference point, `r` (m) from the
    /// current reference point to the new one in the twist's axes (the
    /// notes' `r_12`): `w2 = w1`, `v2 = v1 + w1 x r`.
    pub fn shift(&self, r: &Vector3<f64>) -> Twist {
        Self::new(self.linear + self.angular.cross(r), self.angular)
    }

    /// The 4x4 se(3) matrix `[[S(w), v], [0, 0]]`; for a body twist,
    /// `dT/dt = T * hat`.
    pub fn hat(&self) -> Matrix4<f64> {
        let mut m = Matrix4::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&hat(&self.angular));
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.linear);
        m
    }
}

impl Wrench {
    /// From `f` and `m`.
    pub fn new(force: Vector3<f64>, torque: Vector3<f64>) -> Self {
        Self { force, torque }
    }

    /// The zero wrench.
    pub fn zero() -> Self {
        Self::default()
    }

    /// From `[f; m]`.
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Self::new(x.fixed_rows::<3>(0).into_owned(), x.fixed_rows::<3>(3).into_owned())
    }

    /// From a slice `[fx, fy, fz, mx, my, mz]`; fails unless it has 6 finite entries.
    pub fn from_slice(x: &[f64]) -> Result<Self> {
        check_vector("wrench [f; m]", x, 6)?;
        Ok(Self::new(Vector3::new(x[0], x[1], x[2]), Vector3::new(x[3], x[4], x[5])))
    }

    /// As `[f; m]`.
    pub fn to_vector(&self) -> Vector6<f64> {
        let mut x = Vector6::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.force);
        x.fixed_rows_mut::<3>(3).copy_from(&self.torque);
        x
    }

    /// The same load about another reference point, `r` (m) from the current
    /// reference point to the new one in the wrench's axes: `f2 = f1`,
    /// `m2 = m1 - r x f1` (i.e. `m1 + r_21 x f1`, the notes' load-cell
    /// transfer with `r_21 = -r`).
    pub fn shift(&self, r: &Vector3<f64>) -> Wrench {
        Self::new(self.force, self.torque - r.cross(&self.force))
    }

    /// The power `f . v + m . w` (W) of this wrench on `twist`; both must
    /// share reference point and axes.
    pub fn power(&self, twist: &Twist) -> f64 {
        self.force.dot(&twist.linear) + self.torque.dot(&twist.angular)
    }
}

impl SE3 {
    /// The 6x6 adjoint for `[v; w]` twists, `[[R, S(p) R], [0, R]]`: maps a
    /// twist in this transform's child frame (child origin, child axes) to
    /// the parent frame (parent origin, parent axes).
    pub fn adjoint(&self) -> Matrix6<f64> {
        let r = self.rotation;
        let pr = hat(&self.translation) * r;
        let mut ad = Matrix6::zeros();
        ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        ad.fixed_view_mut::<3, 3>(0, 3).copy_from(&pr);
        ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
        ad
    }

    /// The dual adjoint `Ad^-T = [[R, 0], [S(p) R, R]]` for `[f; m]`
    /// wrenches: maps a wrench in the child frame to the parent frame, so
    /// that power is preserved together with [`SE3::adjoint`].
    pub fn adjoint_dual(&self) -> Matrix6<f64> {
        let r = self.rotation;
        let pr = hat(&self.translation) * r;
        let mut ad = Matrix6::zeros();
        ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        ad.fixed_view_mut::<3, 3>(3, 0).copy_from(&pr);
        ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
        ad
    }

    /// A twist in the child frame, expressed in the parent frame:
    /// `w' = R w`, `v' = R v + p x (R w)`; same as `adjoint() * [v; w]`.
    pub fn act_twist(&self, t: &Twist) -> Twist {
        let w = self.rotation * t.angular;
        Twist::new(self.rotation * t.linear + self.translation.cross(&w), w)
    }

    /// A wrench in the child frame, expressed in the parent frame:
    /// `f' = R f`, `m' = R m + p x (R f)`; same as `adjoint_dual() * [f; m]`.
    pub fn act_wrench(&self, w: &Wrench) -> Wrench {
        let f = self.rotation * w.force;
        Wrench::new(f, self.rotation * w.torque + self.translation.cross(&f))
    }
}
