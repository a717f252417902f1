use nalgebra::{Matrix6xX, Vector3};

use crate::spatial::SE3;
use crate::Model;

/// Per-query workspace of a [`Model`]: joint poses and the Jacobian buffer.
///
/// Made once by [`Model::data`] and reused; no query allocates. A `Data`
/// belongs to the model that made it; give each thread its own.
#[derive(Debug, Clone)]
pub struct Data {
    /// World pose of each joint's internal (axis-aligned) frame after the
    /// last forward-kinematics call.
    pub(crate) joint_poses: Vec<SE3>,
    /// The last Jacobian computed, `6 x nv`.
    pub(crate) jacobian: Matrix6xX<f64>,
    /// `(sin q_i, cos q_i)` of the angular joints, computed ahead of the
    /// pose products.
    pub(crate) trig: Vec<(f64, f64)>,
    /// Per joint, the mass (kg) and first moment (kg m) of the links it
    /// carries: the centre-of-mass Jacobian's scratch.
    pub(crate) subtree_mass: Vec<f64>,
    pub(crate) subtree_moment: Vec<Vector3<f64>>,
    /// A second `6 x nv` Jacobian, the relative Jacobian's scratch.
    pub(crate) jacobian_b: Matrix6xX<f64>,
}

impl Data {
    pub(crate) fn new(model: &Model) -> Self {
        Self {
            joint_poses: vec![SE3::identity(); model.joints().len()],
            jacobian: Matrix6xX::zeros(model.nv()),
            trig: vec![(0.0, 1.0); model.joints().len()],
            subtree_mass: vec![0.0; model.joints().len()],
            subtree_moment: vec![Vector3::zeros(); model.joints().len()],
            jacobian_b: Matrix6xX::zeros(model.nv()),
        }
    }

    /// The last Jacobian computed (`6 x nv`, rows `[v; w]`).
    pub fn jacobian(&self) -> &Matrix6xX<f64> {
        &self.jacobian
    }
}
