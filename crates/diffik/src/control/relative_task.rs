//! The relative frame task of the QP controller: the pose of `frame` in
//! `root`'s frame, `T_rf = T_root^-1 T_frame`, follows a target (the object
//! held between two hands, a foot placed under the pelvis, a fingertip in
//! the palm), whatever the base does:
//!
//! ```text
//! rows    sqrt(cost_i) J_rel,i             (6 x nv, Model::relative_jacobian: [d/dt p; w] in root's axes)
//! values  sqrt(cost_i) (x_dot_d + K e)_i   (e = [p_d - p; e_o(R, R_d)] in root's axes)
//! ```

use nalgebra::{DMatrix, DVector, Matrix6xX};

use super::task::{check_gain, FrameTask, TaskState};
use crate::error::{readable, Error, Result};
use crate::model::FrameId;
use crate::{Data, Model};

/// `frame`'s pose in `root`'s frame following a target (see the module
/// docs). `task.frame` is the moving frame; its target and twist are
/// expressed in `root`'s frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RelativeTask {
    /// The frame, its target pose in `root` (m, rad), twist (root's axes),
    /// gains and error measure (the mask is ignored: a zero cost frees a
    /// component).
    pub task: FrameTask,
    /// The frame the pose is measured in.
    pub root: FrameId,
    /// Weight per component `[x, y, z, rx, ry, rz]` (root's axes), each >= 0.
    pub cost: [f64; 6],
}

impl RelativeTask {
    /// Checks the frames and parameters against `model`.
    pub fn check(&self, model: &Model) -> Result<()> {
        model.frame(self.task.frame)?;
        model.frame(self.root)?;
        if self.task.frame == self.root {
            return Err(Error::invalid(
                "RelativeFrameTask",
                "frame and root are the same frame, whose pose in itself never changes; name two frames",
            ));
        }
        check_gain(&self.task.gain)?;
        for c in self.cost {
            if !(c.is_finite() && c >= 0.0) {
                return Err(Error::invalid("cost", format!("each cost must be finite and >= 0, got {}", readable(c))));
            }
        }
        Ok(())
    }

    /// Fills rows `first..first + 6` of `a` and `b` at `q`; returns the
    /// relative pose's state (error in root's axes).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fill(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        j6: &mut Matrix6xX<f64>,
        a: &mut DMatrix<f64>,
        b: &mut DVector<f64>,
        first: usize,
    ) -> Result<TaskState> {
        let pose = model.relative_jacobian(data, q, self.task.frame, self.root, j6)?;
        let state = self.task.state(pose);
        for i in 0..6 {
            let w = self.cost[i].sqrt();
            for c in 0..model.nv() {
                a[(first + i, c)] = w * j6[(i, c)];
            }
            b[first + i] = w * state.velocity[i];
        }
        Ok(state)
    }
}
