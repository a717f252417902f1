//! Strict priority between Cartesian tasks by the recursive task-priority
//! formula (Nakamura; Siciliano and Slotine): with `P_0 = I`,
//!
//! ```text
//! q_dot_k = q_dot_{k-1} + (J_k P_{k-1})# (v_k - J_k q_dot_{k-1})
//! P_k     = P_{k-1} - (J_k P_{k-1})^+ (J_k P_{k-1})
//! ```
//!
//! so task `k` acts only in the null space of tasks `1..k`, and cannot
//! change their velocities (when the higher tasks are solved exactly, i.e.
//! with the pseudo-inverse; a damped `J#` trades exactness for bounded rates
//! near the algorithmic singularities where `J_k P_{k-1}` loses rank).

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector6};

use super::controller::check_velocity_limits;
use super::inverse::Inverse;
use super::result::{check_dt, velocity_scale, ControlResult, ControlStatus, Controller};
use super::task::{select_rows, FrameTask};
use crate::error::{Error, Result};
use crate::linalg::{LinalgWorkspace, DEFAULT_RCOND};
use crate::spatial::SE3;
use crate::{Data, Model, Reference};

#[derive(Debug, Clone)]
struct Level {
    task: FrameTask,
    ws: LinalgWorkspace,
    /// `J_k` (selected rows), `J_k P_{k-1}`, and `v_k - J_k q_dot_{k-1}`.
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
    p: DMatrix<f64>,
    dq: DVector<f64>,
    ones: Vec<f64>,
    result: ControlResult,
}

impl PriorityController {
    /// Tasks in priority order (at least one), each task's mask selecting
    /// its rows; `inverse` is the `J#` of every level; `velocity_limits`
    /// `None` takes the model's.
    pub fn new(
        model: Arc<Model>,
        tasks: Vec<FrameTask>,
        inverse: Inverse,
        velocity_limits: Option<Vec<f64>>,
    ) -> Result<Self> {
        let n = model.nv();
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
        Ok(Self {
            levels,
            inverse,
            velocity_limits,
            data: model.data(),
            j6: Matrix6xX::zeros(n),
            p: DMatrix::identity(n, n),
            dq: DVector::zeros(n),
            ones: vec![1.0; 6],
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
        self.p.fill_with_identity();
        let result = &mut self.result;
        result.q_dot.fill(0.0);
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
            // r = v_k - J_k q_dot, Jp = J_k P
            level.r.gemv(-1.0, &level.j, &result.q_dot, 1.0);
            level.j.mul_to(&self.p, &mut level.jp);
            let d = self.inverse.apply(&mut level.ws, &level.jp, &mut level.r, dt, &self.ones, &mut self.dq)?;
            if k == 0 {
                damping = d;
            }
            result.q_dot += &self.dq;
            // P -= (J_k P)^+ (J_k P) = V_r V_r^T of J_k P
            level.ws.svd(&level.jp)?;
            let sigma = level.ws.singular_values();
            let cut = sigma.iter().copied().fold(0.0, f64::max) * DEFAULT_RCOND;
            let v = level.ws.right_singular_vectors();
            for (i, s) in sigma.iter().enumerate() {
                if *s > cut {
                    let vi = v.column(i);
                    self.p.ger(-1.0, &vi, &vi, 1.0);
                }
            }
        }
        let r = &mut self.result;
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
