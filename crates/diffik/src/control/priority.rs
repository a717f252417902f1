//! Strict priority between Cartesian tasks by the recursive task-priority
//! formula (Nakamura; Siciliano and Slotine), run in the scaled coordinates
//! `x = W^(1/2) q_dot` of the joint weights `W` (`W = I` except for
//! [`Inverse::Weighted`]). With `Jt_k = J_k W^(-1/2)`, `P_0 = I`, `x_0 = 0`:
//!
//! ```text
//! A_k = Jt_k P_{k-1}
//! x_k = x_{k-1} + P_{k-1} A_k# (v_k - Jt_k x_{k-1})
//! P_k = P_{k-1} - A_k^+ A_k
//! q_dot = W^(-1/2) x_K
//! ```
//!
//! `A_k#` is built from the SVD of `A_k` alone, over its singular values
//! above `rcond * sigma_max(Jt_k)`: the cutoff is relative to the
//! un-projected `Jt_k`, so the directions that the higher levels took
//! (singular values of `A_k` at rounding level) count as zero, and a level
//! that depends on the higher ones, wholly or in part, gets no increment
//! there. Each kept direction gets the gain of the inverse (`1/sigma`, or
//! `sigma / (sigma^2 + lambda^2)` damped), so damping acts only inside the
//! range of `A_k`. `P_k = I - Q_k Q_k^T` is kept with an orthonormal basis
//! `Q_k` of the directions taken so far (re-orthogonalised when it grows),
//! and every increment is projected by `P_{k-1}`: level `k` changes the task
//! velocity of a higher level `j` by at most about
//! `(rcond sigma_max(Jt_j) + eps |Jt_j|) |increment|`, whatever the inverse.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector6};

use super::controller::{check_has_joints, check_velocity_limits};
use super::inverse::Inverse;
use super::result::{check_dt, velocity_scale, ControlResult, ControlStatus, Controller};
use super::task::{select_rows, FrameTask};
use crate::error::{Error, Result};
use crate::linalg::{adaptive_damping, LinalgWorkspace, DEFAULT_RCOND};
use crate::spatial::SE3;
use crate::{Data, Model, Reference};

/// The smallest relative cutoff of a level's singular values, whatever the
/// inverse's `rcond`: below it the singular values of a projected Jacobian
/// `J_k P_{k-1}` are rounding errors of the product (about `n eps |J_k|`).
const PRIORITY_RCOND_FLOOR: f64 = 1e-13;

#[derive(Debug, Clone)]
struct Level {
    task: FrameTask,
    ws: LinalgWorkspace,
    /// `Jt_k` (selected rows, columns scaled by `W^(-1/2)`), `Jt_k P_{k-1}`,
    /// and `v_k - Jt_k x_{k-1}`.
    j: DMatrix<f64>,
    jp: DMatrix<f64>,
    r: DVector<f64>,
}

/// Frame tasks in strict priority, the first highest.
#[derive(Debug, Clone)]
pub struct PriorityController {
    model: Arc<Model>,
    levels: Vec<Level>,
    inverse: Inverse,
    velocity_limits: Vec<f64>,
    data: Data,
    j6: Matrix6xX<f64>,
    /// `W^(-1/2)` (n), ones unless the inverse is weighted.
    col_scale: DVector<f64>,
    null: NullSpace,
    /// Scaled rates `x` and the level's increment.
    x: DVector<f64>,
    dx: DVector<f64>,
    result: ControlResult,
}

impl PriorityController {
    /// Tasks in priority order (at least one), each task's mask selecting
    /// its rows; `inverse` is the `J#` of every level (see the module docs
    /// for how it is applied to the projected Jacobians); `velocity_limits`
    /// `None` takes the model's.
    pub fn new(
        model: Arc<Model>,
        tasks: Vec<FrameTask>,
        inverse: Inverse,
        velocity_limits: Option<Vec<f64>>,
    ) -> Result<Self> {
        let n = model.nv();
        check_has_joints(&model)?;
        if tasks.is_empty() {
            return Err(Error::invalid("tasks", "give at least one frame task, the highest priority first"));
        }
        inverse.check(n)?;
        let velocity_limits = velocity_limits.unwrap_or_else(|| model.velocity_limit());
        check_velocity_limits(&velocity_limits, n)?;
        let mut levels = Vec::with_capacity(tasks.len());
        for task in tasks {
            model.frame(task.frame)?;
            super::task::check_gain(&task.gain)?;
            let m = task.mask.rows();
            levels.push(Level {
                task,
                ws: LinalgWorkspace::new(m, n),
                j: DMatrix::zeros(m, n),
                jp: DMatrix::zeros(m, n),
                r: DVector::zeros(m),
            });
        }
        let col_scale = match &inverse {
            Inverse::Weighted { joint_weights } => {
                DVector::from_iterator(n, joint_weights.iter().map(|w| 1.0 / w.sqrt()))
            }
            _ => DVector::from_element(n, 1.0),
        };
        Ok(Self {
            levels,
            inverse,
            velocity_limits,
            data: model.data(),
            j6: Matrix6xX::zeros(n),
            col_scale,
            null: NullSpace::new(n),
            x: DVector::zeros(n),
            dx: DVector::zeros(n),
            result: ControlResult::new(n),
            model,
        })
    }

    /// Sets the target of task `k` (0 is the highest).
    pub fn set_task_target(&mut self, k: usize, pose: SE3, twist: Vector6<f64>) -> Result<()> {
        let count = self.levels.len();
        let level = self.levels.get_mut(k).ok_or_else(|| {
            Error::invalid("task", format!("task {k} does not exist; there are {count} (0 is the highest)"))
        })?;
        level.task.target = pose;
        level.task.target_twist = twist;
        Ok(())
    }

    /// The tasks, highest first.
    pub fn tasks(&self) -> impl Iterator<Item = &FrameTask> {
        self.levels.iter().map(|l| &l.task)
    }
}

impl Controller for PriorityController {
    fn model(&self) -> &Model {
        &self.model
    }

    fn set_target(&mut self, pose: SE3, twist: Vector6<f64>) {
        if let Some(level) = self.levels.first_mut() {
            level.task.target = pose;
            level.task.target_twist = twist;
        }
    }

    fn compute(&mut self, q: &[f64], dt: f64, analyse: bool) -> Result<&ControlResult> {
        check_dt(dt)?;
        self.model.forward_kinematics(&mut self.data, q)?;
        self.null.reset();
        self.x.fill(0.0);
        let result = &mut self.result;
        let mut damping = 0.0;
        for (k, level) in self.levels.iter_mut().enumerate() {
            self.model.jacobian_from_poses(&mut self.data, level.task.frame, Reference::World);
            self.j6.copy_from(self.data.jacobian());
            let state = level.task.state(self.model.frame_pose_unchecked(&self.data, level.task.frame));
            select_rows(&level.task.mask, &self.j6, &state.velocity, &mut level.j, &mut level.r);
            if k == 0 {
                result.pose = state.pose;
                result.error = state.error;
                if analyse {
                    level.ws.svd(&level.j)?;
                    result.set_singular_values(level.ws.singular_values(), level.j.nrows());
                }
            }
            for (mut col, s) in level.j.column_iter_mut().zip(self.col_scale.iter()) {
                col *= *s;
            }
            // r = v_k - Jt_k x, A = Jt_k P
            level.r.gemv(-1.0, &level.j, &self.x, 1.0);
            level.j.mul_to(&self.null.p, &mut level.jp);
            let d = level_increment(level, &self.inverse, &mut self.null, dt, &mut self.dx)?;
            if k == 0 {
                damping = d;
            }
            self.x += &self.dx;
        }
        let r = &mut self.result;
        r.q_dot.copy_from(&self.x);
        r.q_dot.component_mul_assign(&self.col_scale);
        if !r.q_dot.iter().all(|v| v.is_finite()) {
            return Err(Error::Singular(
                "the rates overflowed to a non-finite value; use a damped inverse (dls) or a larger rcond".into(),
            ));
        }
        // One factor for every level: each task's velocity keeps its direction
        // and the priority between them; all slow down together.
        r.scale = velocity_scale(&r.q_dot, &self.velocity_limits);
        if r.scale < 1.0 {
            r.q_dot *= r.scale;
            for (v, l) in r.q_dot.iter_mut().zip(&self.velocity_limits) {
                *v = v.clamp(-l, *l);
            }
        }
        r.status = if r.scale < 1.0 { ControlStatus::Scaled } else { ControlStatus::Ok };
        r.damping = damping;
        r.active.clear();
        Ok(&self.result)
    }
}

/// The directions the levels so far have taken, as an orthonormal basis `Q`
/// (its first `rank` columns), and the projector `P = I - Q Q^T` on the rest.
#[derive(Debug, Clone)]
struct NullSpace {
    q: DMatrix<f64>,
    rank: usize,
    p: DMatrix<f64>,
    /// Scratch: `Q^T y` and a new basis vector.
    coef: DVector<f64>,
    w: DVector<f64>,
}

impl NullSpace {
    fn new(n: usize) -> Self {
        Self {
            q: DMatrix::zeros(n, n),
            rank: 0,
            p: DMatrix::identity(n, n),
            coef: DVector::zeros(n),
            w: DVector::zeros(n),
        }
    }

    fn reset(&mut self) {
        self.rank = 0;
        self.p.fill_with_identity();
    }

    /// `y -= Q (Q^T y)`: `y` projected onto the directions not yet taken.
    fn project(&mut self, y: &mut DVector<f64>) {
        for _ in 0..2 {
            let basis = self.q.columns(0, self.rank);
            let mut coef = self.coef.rows_mut(0, self.rank);
            coef.gemv_tr(1.0, &basis, &*y, 0.0);
            y.gemv(-1.0, &basis, &coef, 1.0);
        }
    }

    /// Takes the direction `v` (unit, in the range of `P` up to rounding):
    /// re-orthogonalised against `Q`, appended to it, and removed from `P`.
    fn take(&mut self, v: nalgebra::DVectorView<'_, f64>) {
        let n = self.q.nrows();
        if self.rank >= n {
            return;
        }
        let mut w = std::mem::replace(&mut self.w, DVector::zeros(0));
        w.copy_from(&v);
        self.project(&mut w);
        let norm = w.norm();
        // a direction mostly inside Q is rounding noise: nothing new to take
        if norm > 0.5 {
            w /= norm;
            self.p.ger(-1.0, &w, &w, 1.0);
            self.q.column_mut(self.rank).copy_from(&w);
            self.rank += 1;
        }
        self.w = w;
    }
}

/// The increment `dx = P A# r` of one level (its `jp = A`, `r`, and `j` for
/// the cutoff) into `dx`, then its directions taken from `null`; returns
/// the damping used.
fn level_increment(
    level: &mut Level,
    inverse: &Inverse,
    null: &mut NullSpace,
    dt: f64,
    dx: &mut DVector<f64>,
) -> Result<f64> {
    dx.fill(0.0);
    let rcond = match inverse {
        Inverse::Pinv { rcond } => rcond.max(PRIORITY_RCOND_FLOOR),
        _ => DEFAULT_RCOND,
    };
    // the cutoff is relative to the un-projected Jacobian
    let scale = if null.rank == 0 {
        None
    } else {
        level.ws.svd(&level.j)?;
        Some(level.ws.singular_values().iter().copied().fold(0.0, f64::max))
    };
    level.ws.svd(&level.jp)?;
    let sigma = level.ws.singular_values();
    let sigma_max = scale.unwrap_or_else(|| sigma.iter().copied().fold(0.0, f64::max));
    let cut = rcond * sigma_max;
    let kept = sigma.iter().take_while(|&&s| s > cut).count();
    if kept == 0 {
        return Ok(0.0);
    }
    let (u, v) = (level.ws.left_singular_vectors(), level.ws.right_singular_vectors());
    let mut lambda = 0.0;
    match inverse {
        Inverse::Pinv { .. } | Inverse::Weighted { .. } => {
            for i in 0..kept {
                dx.axpy(u.column(i).dot(&level.r) / sigma[i], &v.column(i), 1.0);
            }
        }
        Inverse::Dls { .. } | Inverse::Adaptive { .. } => {
            lambda = match inverse {
                Inverse::Adaptive { threshold, lambda_max } => {
                    // the distance to the level's singularity: for the top level its
                    // smallest singular value, as the single-task controller; below it
                    // the smallest kept one (the others are the higher levels' directions)
                    let sigma_min = if null.rank == 0 { sigma[sigma.len() - 1] } else { sigma[kept - 1] };
                    adaptive_damping(sigma_min, *threshold, *lambda_max)?
                }
                Inverse::Dls { damping } => *damping,
                _ => 0.0,
            };
            let l2 = lambda * lambda;
            for i in 0..kept {
                let s = sigma[i];
                dx.axpy(s / (s * s + l2) * u.column(i).dot(&level.r), &v.column(i), 1.0);
            }
        }
        Inverse::Selective { gamma_max } => {
            // Buss and Kim on the step r dt, with the column norms of J_k
            for i in 0..kept {
                let s = sigma[i];
                let vi = v.column(i);
                let m_i = vi.iter().zip(level.j.column_iter()).map(|(vj, c)| vj.abs() * c.norm()).sum::<f64>() / s;
                let gamma_i = if m_i > 1.0 { gamma_max / m_i } else { *gamma_max };
                let mut coef = u.column(i).dot(&level.r) * dt / s;
                let max_abs = coef.abs() * vi.amax();
                if max_abs > gamma_i {
                    coef *= gamma_i / max_abs;
                }
                dx.axpy(coef, &vi, 1.0);
            }
            let max_abs = dx.amax();
            if max_abs > *gamma_max {
                *dx *= gamma_max / max_abs;
            }
            *dx /= dt;
        }
    }
    // the increment stays out of the higher levels' directions
    null.project(dx);
    for i in 0..kept {
        null.take(level.ws.right_singular_vectors().column(i));
    }
    Ok(lambda)
}
