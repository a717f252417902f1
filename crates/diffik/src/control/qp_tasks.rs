//! The soft objectives of the QP controller. Each task fills weighted rows
//! `A` and targets `b` (the QP minimises `sum |A q_dot - b|^2`), or a linear
//! term; it knows nothing of the solver.

use nalgebra::{DMatrix, DVector, Matrix6xX};

use super::nullspace::manipulability_gradient_into;
use super::result::ControlResult;
use super::task::{check_gain, FrameTask, TaskState};
use crate::error::{readable, Error, Result};
use crate::linalg::LinalgWorkspace;
use crate::model::FrameId;
use crate::{Data, Model, Reference};

/// One soft objective of a [`QpController`](super::QpController).
// Inline rather than boxed: a task list is built once and read every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum QpTask {
    /// A frame following a target: rows `sqrt(cost_i) J_i`, targets
    /// `sqrt(cost_i) (x_dot_d + K e)_i`. `cost` is a weight per component
    /// `[position x3; orientation x3]`, each >= 0 (0 leaves it free).
    Frame {
        /// The target, gains and error measure (its mask is ignored: a zero
        /// cost leaves a component free).
        task: FrameTask,
        /// Weight per component.
        cost: [f64; 6],
    },
    /// `cost |q_dot - gain (q_ref - q)|^2`: drift toward a posture.
    Posture {
        /// The posture (n).
        q_ref: Vec<f64>,
        /// Weight.
        cost: f64,
        /// 1/s.
        gain: f64,
    },
    /// `cost |q_dot|^2`: smaller rates (on top of the controller's damping).
    Damping {
        /// Weight.
        cost: f64,
    },
    /// `-gain dw/dq . q_dot`: a linear term that raises the manipulability
    /// `w` of `frame`'s world Jacobian (Haviland and Corke's NEO term).
    Manipulability {
        /// Whose manipulability.
        frame: FrameId,
        /// Weight of the linear term.
        gain: f64,
    },
}

fn nonneg(name: &str, x: f64) -> Result<()> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("must be finite and >= 0, got {}", readable(x))))
    }
}

impl QpTask {
    /// Rows this task adds to its level.
    pub fn rows(&self, nv: usize) -> usize {
        match self {
            Self::Frame { .. } => 6,
            Self::Posture { .. } | Self::Damping { .. } => nv,
            Self::Manipulability { .. } => 0,
        }
    }

    /// Checks the parameters against `model`.
    pub fn check(&self, model: &Model) -> Result<()> {
        match self {
            Self::Frame { task, cost } => {
                model.frame(task.frame)?;
                check_gain(&task.gain)?;
                for c in cost {
                    nonneg("cost", *c)?;
                }
                Ok(())
            }
            Self::Posture { q_ref, cost, gain } => {
                model.check_configuration(q_ref)?;
                nonneg("cost", *cost)?;
                nonneg("gain", *gain)
            }
            Self::Damping { cost } => nonneg("cost", *cost),
            Self::Manipulability { frame, gain } => {
                model.frame(*frame)?;
                nonneg("gain", *gain)
            }
        }
    }
}

/// Scratch shared by the tasks of one controller.
#[derive(Debug, Clone)]
pub(crate) struct TaskScratch {
    pub j6: Matrix6xX<f64>,
    dj: Matrix6xX<f64>,
    gram: DMatrix<f64>,
    pinv_t: DMatrix<f64>,
}

impl TaskScratch {
    pub fn new(nv: usize) -> Self {
        Self {
            j6: Matrix6xX::zeros(nv),
            dj: Matrix6xX::zeros(nv),
            gram: DMatrix::zeros(6, 6),
            pinv_t: DMatrix::zeros(6, nv),
        }
    }
}

/// Fills rows `first..first + task.rows()` of `a` and `b`, and adds the
/// linear term to `lin`. `data` holds the joint poses at `q`. Returns the
/// frame task's state, for the result.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fill(
    task: &QpTask,
    model: &Model,
    data: &mut Data,
    q: &[f64],
    s: &mut TaskScratch,
    a: &mut DMatrix<f64>,
    b: &mut DVector<f64>,
    first: usize,
    lin: &mut DVector<f64>,
) -> Result<Option<TaskState>> {
    let n = model.nv();
    match task {
        QpTask::Frame { task, cost } => {
            model.jacobian_from_poses(data, task.frame, Reference::World);
            s.j6.copy_from(data.jacobian());
            let state = task.state(model.frame_pose_unchecked(data, task.frame));
            for i in 0..6 {
                let w = cost[i].sqrt();
                for c in 0..n {
                    a[(first + i, c)] = w * s.j6[(i, c)];
                }
                b[first + i] = w * state.velocity[i];
            }
            Ok(Some(state))
        }
        QpTask::Posture { q_ref, cost, gain } => {
            let w = cost.sqrt();
            for i in 0..n {
                for c in 0..n {
                    a[(first + i, c)] = if i == c { w } else { 0.0 };
                }
                b[first + i] = w * gain * (q_ref[i] - q[i]);
            }
            Ok(None)
        }
        QpTask::Damping { cost } => {
            let w = cost.sqrt();
            for i in 0..n {
                for c in 0..n {
                    a[(first + i, c)] = if i == c { w } else { 0.0 };
                }
                b[first + i] = 0.0;
            }
            Ok(None)
        }
        QpTask::Manipulability { frame, gain } => {
            model.jacobian_from_poses(data, *frame, Reference::World);
            s.j6.copy_from(data.jacobian());
            // g = -gain dw/dq: the QP's linear term lowers g . q_dot
            manipulability_gradient_into(&s.j6, &[true; 6], &mut s.gram, &mut s.pinv_t, &mut s.dj, lin, *gain)?;
            Ok(None)
        }
    }
}

/// The singular values of the rows a frame task controls (those of
/// non-zero cost), for a result's `sigma_min` and `manipulability`: a
/// position-only task of a 3-joint arm has a full-rank `3 x 3`, where the
/// `6 x 3` of every component has none.
#[derive(Debug, Clone)]
pub(crate) struct ControlledRows {
    rows: Vec<usize>,
    j: DMatrix<f64>,
    ws: LinalgWorkspace,
}

impl ControlledRows {
    /// For the first frame task of `tasks` (every row without one).
    pub fn new<'a>(tasks: impl IntoIterator<Item = &'a QpTask>, nv: usize) -> Self {
        let cost = tasks.into_iter().find_map(|t| match t {
            QpTask::Frame { cost, .. } => Some(*cost),
            _ => None,
        });
        let rows: Vec<usize> = (0..6).filter(|&i| cost.is_none_or(|c| c[i] > 0.0)).collect();
        Self { j: DMatrix::zeros(rows.len(), nv), ws: LinalgWorkspace::new(rows.len().max(1), nv), rows }
    }

    /// Fills `result`'s `sigma_min` and `manipulability` from those rows of
    /// the world Jacobian `j6`.
    pub fn analyse(&mut self, j6: &Matrix6xX<f64>, result: &mut ControlResult) -> Result<()> {
        if self.rows.is_empty() {
            result.sigma_min = 0.0;
            result.manipulability = 0.0;
            return Ok(());
        }
        for (r, &i) in self.rows.iter().enumerate() {
            self.j.row_mut(r).copy_from(&j6.row(i));
        }
        self.ws.svd(&self.j)?;
        result.set_singular_values(self.ws.singular_values(), self.rows.len());
        Ok(())
    }
}
