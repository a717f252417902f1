//! The soft objectives of the QP controller. Each task fills weighted rows
//! `A` and targets `b` (the QP minimises `sum |A q_dot - b|^2`), or a linear
//! term; it knows nothing of the solver.

use nalgebra::{DMatrix, DVector, Matrix3xX, Matrix6xX};

use super::com_task::ComTask;
use super::nullspace::manipulability_gradient_into;
use super::relative_task::RelativeTask;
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
    /// `cost |q_dot - gain (q_ref - q)|^2`: drift toward a posture; on a
    /// model that is not a serial layout `q_ref - q` is
    /// `Model::difference(q, q_ref)` (`nv`; a floating base's is its body
    /// twist toward the reference pose).
    Posture {
        /// The posture (nq).
        q_ref: Vec<f64>,
        /// Weight.
        cost: f64,
        /// 1/s.
        gain: f64,
    },
    /// [`QpTask::Posture`] on some entries of `v` only (those of the joints
    /// named to [`QpTask::posture_of`]): one row per entry,
    /// `sqrt(cost) (v_i - gain difference(q, q_ref)_i)`.
    PostureOf {
        /// The entries of `v` it acts on (ascending, each once).
        dofs: Vec<usize>,
        /// The posture (nq).
        q_ref: Vec<f64>,
        /// Weight.
        cost: f64,
        /// 1/s.
        gain: f64,
    },
    /// The centre of mass following a target ([`ComTask`], 3 rows).
    Com(ComTask),
    /// A frame's pose in another frame following a target ([`RelativeTask`], 6 rows).
    Relative(RelativeTask),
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
            Self::Frame { .. } | Self::Relative(_) => 6,
            Self::Com(_) => 3,
            Self::PostureOf { dofs, .. } => dofs.len(),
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
            Self::PostureOf { dofs, q_ref, cost, gain } => {
                model.check_configuration(q_ref)?;
                if dofs.is_empty() || dofs.windows(2).any(|w| w[0] >= w[1]) || dofs.iter().any(|&i| i >= model.nv()) {
                    return Err(Error::invalid(
                        "joints",
                        "the posture task's entries of v must be ascending, each once, below nv; name the joints \
                         with QpTask::posture_of",
                    ));
                }
                nonneg("cost", *cost)?;
                nonneg("gain", *gain)
            }
            Self::Com(t) => t.check(model),
            Self::Relative(t) => t.check(model),
            Self::Damping { cost } => nonneg("cost", *cost),
            Self::Manipulability { frame, gain } => {
                model.frame(*frame)?;
                nonneg("gain", *gain)
            }
        }
    }
}

impl QpTask {
    /// A posture task on the joints `joints` (names; the entries of `v` of
    /// each, a floating base's six included) toward `q_ref` (nq).
    ///
    /// # Errors
    /// An unknown joint (the names listed), a mimic joint (it has no entry
    /// of its own: name its master), no joint.
    pub fn posture_of(model: &Model, joints: &[&str], q_ref: Vec<f64>, cost: f64, gain: f64) -> Result<Self> {
        let mut dofs = Vec::new();
        for name in joints {
            let j = model.joint_id(name)?;
            let joint = &model.joints()[j];
            if let Some(m) = joint.mimic {
                return Err(Error::invalid(
                    "joints",
                    format!(
                        "joint '{name}' mimics '{}' and has no velocity of its own; name '{}' instead",
                        model.joints()[m.master].name,
                        model.joints()[m.master].name
                    ),
                ));
            }
            let first = model.idx_v(j).unwrap_or(0);
            dofs.extend(first..first + joint.kind.nv());
        }
        if dofs.is_empty() {
            return Err(Error::invalid("joints", "name at least one joint (or pass joints=None for all)"));
        }
        dofs.sort_unstable();
        dofs.dedup();
        let task = Self::PostureOf { dofs, q_ref, cost, gain };
        task.check(model)?;
        Ok(task)
    }
}

/// Scratch shared by the tasks of one controller.
#[derive(Debug, Clone)]
pub(crate) struct TaskScratch {
    pub j6: Matrix6xX<f64>,
    jc: Matrix3xX<f64>,
    diff: Vec<f64>,
    dj: Matrix6xX<f64>,
    gram: DMatrix<f64>,
    pinv_t: DMatrix<f64>,
    /// Whether the rows of the posture and damping tasks hold zeros off
    /// their entry from an earlier fill into the same matrices (the QP
    /// controller's, after its first step), so that only that entry is
    /// written.
    pub zeroed: bool,
}

impl TaskScratch {
    pub fn new(nv: usize) -> Self {
        Self {
            j6: Matrix6xX::zeros(nv),
            jc: Matrix3xX::zeros(nv),
            diff: vec![0.0; nv],
            dj: Matrix6xX::zeros(nv),
            gram: DMatrix::zeros(6, 6),
            pinv_t: DMatrix::zeros(6, nv),
            zeroed: false,
        }
    }
}

/// Row `row` of `a` as `w e_dof^T`; with `zeroed` (the row holds zeros
/// but at `dof` from an earlier fill of the same task) only that entry.
fn unit_row(a: &mut DMatrix<f64>, row: usize, dof: usize, w: f64, zeroed: bool) {
    if !zeroed {
        for c in 0..a.ncols() {
            a[(row, c)] = 0.0;
        }
    }
    a[(row, dof)] = w;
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
            if !model.has_one_value_joints() {
                s.diff.copy_from_slice(&model.difference(q, q_ref)?);
            }
            for i in 0..n {
                unit_row(a, first + i, i, w, s.zeroed);
                let d = if model.has_one_value_joints() { q_ref[i] - q[i] } else { s.diff[i] };
                b[first + i] = w * gain * d;
            }
            Ok(None)
        }
        QpTask::PostureOf { dofs, q_ref, cost, gain } => {
            let w = cost.sqrt();
            s.diff.copy_from_slice(&model.difference(q, q_ref)?);
            for (r, &i) in dofs.iter().enumerate() {
                unit_row(a, first + r, i, w, s.zeroed);
                b[first + r] = w * gain * s.diff[i];
            }
            Ok(None)
        }
        QpTask::Com(t) => {
            t.fill(model, data, &mut s.jc, a, b, first)?;
            Ok(None)
        }
        QpTask::Relative(t) => {
            t.fill(model, data, q, &mut s.j6, a, b, first)?;
            Ok(None)
        }
        QpTask::Damping { cost } => {
            let w = cost.sqrt();
            for i in 0..n {
                unit_row(a, first + i, i, w, s.zeroed);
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
