//! The centre-of-mass task of the QP controller: the robot's centre of mass
//! `c` (m, world) follows a target `c_d`,
//!
//! ```text
//! rows    sqrt(cost_i) J_c,i                (3 x nv, J_c = dc/dq of Model::com_jacobian)
//! values  sqrt(cost_i) (c_dot_d + gain (c_d - c))_i
//! ```
//!
//! A zero cost leaves a component free: `cost = [1, 1, 0]` keeps the ground
//! projection `(x, y)` over the feet and lets the height follow the rest.

use nalgebra::{DMatrix, DVector, Matrix3xX, Vector3};

use crate::error::{check_finite, readable, Error, Result};
use crate::{Data, Model};

/// The centre of mass following a target (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct ComTask {
    /// `c_d` (m, world); `None` holds the centre of mass where the first
    /// step finds it.
    pub target: Option<Vector3<f64>>,
    /// `c_dot_d` (m/s, world), the feedforward.
    pub target_velocity: Vector3<f64>,
    /// Weight of `x, y, z`, each >= 0 (0 leaves the component free).
    pub cost: [f64; 3],
    /// 1/s.
    pub gain: f64,
}

impl ComTask {
    /// The centre of mass held where the first step finds it, cost `cost`
    /// on all three components, gain `gain`.
    pub fn new(cost: f64, gain: f64) -> Self {
        Self { target: None, target_velocity: Vector3::zeros(), cost: [cost; 3], gain }
    }

    /// Checks the parameters against `model` (which must have link masses).
    pub fn check(&self, model: &Model) -> Result<()> {
        if model.mass() <= 0.0 {
            return Err(Error::invalid(
                "ComTask",
                "the model has no link masses that a joint moves, so it has no centre of mass; load a URDF with \
                 <inertial> masses",
            ));
        }
        for c in self.cost {
            if !(c.is_finite() && c >= 0.0) {
                return Err(Error::invalid("cost", format!("the CoM task's costs must be >= 0, got {}", readable(c))));
            }
        }
        if !(self.gain.is_finite() && self.gain >= 0.0) {
            return Err(Error::invalid(
                "gain",
                format!("the CoM task's gain must be >= 0 (1/s), got {}", readable(self.gain)),
            ));
        }
        if let Some(t) = &self.target {
            check_finite("CoM target", t.as_slice())?;
        }
        check_finite("CoM target velocity", self.target_velocity.as_slice())
    }

    /// Fills rows `first..first + 3` of `a` and `b` at the joint poses in
    /// `data` (forward kinematics done at the step's `q`); returns the centre of mass. A
    /// target still unset becomes the centre of mass here.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fill(
        &self,
        model: &Model,
        data: &mut Data,
        jc: &mut Matrix3xX<f64>,
        a: &mut DMatrix<f64>,
        b: &mut DVector<f64>,
        first: usize,
    ) -> Result<Vector3<f64>> {
        let c = model.com_jacobian_from_poses(data, jc)?;
        let target = self.target.unwrap_or(c);
        for i in 0..3 {
            let w = self.cost[i].sqrt();
            for col in 0..model.nv() {
                a[(first + i, col)] = w * jc[(i, col)];
            }
            b[first + i] = w * (self.target_velocity[i] + self.gain * (target[i] - c[i]));
        }
        Ok(c)
    }
}
