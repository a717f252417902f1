//! The QP controller: the joint rates that best meet weighted tasks within
//! hard limits, one small dense QP per step on [`crate::qp`],
//!
//! ```text
//! minimise    sum_tasks |A_t q_dot - b_t|^2 + damping |q_dot|^2 + lin . q_dot
//! subject to  bounds from the joint position, speed and acceleration limits
//!             velocity dampers of the collision pairs (see [`super::collision_limit`])
//! ```
//!
//! with the tasks in priority levels solved one after another: level `k`
//! keeps every earlier level's task velocities `A q_dot` as equalities, so
//! it cannot disturb them.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Vector6};

use super::collision_limit::{CollisionLimit, CollisionRows};
use super::limits::{Bounds, QpLimit};
use super::qp_tasks::{fill, QpTask, TaskScratch};
use super::result::{check_dt, ActiveConstraint, ConstraintKind, ControlResult, ControlStatus, Controller};
use super::task::FrameTask;
use crate::error::{readable, Error, Result};
use crate::linalg::LinalgWorkspace;
use crate::qp::{QpProblem, QpStatus, QpWorkspace, Side};
use crate::spatial::SE3;
use crate::{Data, Model};

/// Default weight of the regularising `|q_dot|^2` term.
pub const DEFAULT_QP_DAMPING: f64 = 1e-6;

/// Everything a [`QpController`] is built with.
#[derive(Debug, Clone)]
pub struct QpOptions {
    /// Priority levels, highest first; each a list of soft tasks.
    pub levels: Vec<Vec<QpTask>>,
    /// Hard limits.
    pub limits: Vec<QpLimit>,
    /// Weight of `|q_dot|^2` in every level (> 0: keeps each QP strictly convex).
    pub damping: f64,
    /// Collision avoidance (hard rows), if any.
    pub collision: Option<CollisionLimit>,
}

/// Penalty of the elastic fallback's slacks: rows are broken by at most
/// about `|multiplier| / rho` where they conflict with the bounds.
const ELASTIC_RHO: f64 = 1e8;

impl QpOptions {
    /// The safe default: the tip follows a target (cost 1 on every
    /// component, gain 10/s), a light posture task toward the neutral pose
    /// (cost 1e-3), and the model's position and velocity limits.
    pub fn defaults(model: &Model) -> Result<Self> {
        let neutral = model.neutral();
        let target = model.fk(&mut model.data(), &neutral)?;
        Ok(Self {
            levels: vec![vec![
                QpTask::Frame { task: FrameTask::new(model.tip(), target, super::DEFAULT_GAIN), cost: [1.0; 6] },
                QpTask::Posture { q_ref: neutral, cost: 1e-3, gain: 1.0 },
            ]],
            limits: QpLimit::defaults(model),
            damping: DEFAULT_QP_DAMPING,
            collision: None,
        })
    }
}

#[derive(Debug, Clone)]
struct Level {
    tasks: Vec<QpTask>,
    a: DMatrix<f64>,
    b: DVector<f64>,
    lin: DVector<f64>,
}

/// A QP controller: tasks, limits, and the buffers of one step.
#[derive(Debug, Clone)]
pub struct QpController {
    model: Arc<Model>,
    levels: Vec<Level>,
    limits: Vec<QpLimit>,
    damping: f64,
    data: Data,
    scratch: TaskScratch,
    bounds: Bounds,
    h: DMatrix<f64>,
    g: DVector<f64>,
    /// Per level `k`: the rows of levels `0..k` (its equalities) and their values.
    e: Vec<DMatrix<f64>>,
    f: Vec<DVector<f64>>,
    /// The first frame task's world Jacobian at the last `q`.
    first_j: nalgebra::Matrix6xX<f64>,
    x_try: DVector<f64>,
    no_rows: DMatrix<f64>,
    collision: Option<CollisionRows>,
    solver: QpWorkspace,
    x: DVector<f64>,
    prev: Vec<f64>,
    ws: LinalgWorkspace,
    result: ControlResult,
}

impl QpController {
    /// A controller for `model` with `options` (checked here).
    pub fn new(model: Arc<Model>, options: QpOptions) -> Result<Self> {
        let n = model.nv();
        if options.levels.is_empty() || options.levels.iter().any(|l| l.is_empty()) {
            return Err(Error::invalid("tasks", "give at least one task, and no empty priority level"));
        }
        if !(options.damping.is_finite() && options.damping > 0.0) {
            return Err(Error::invalid(
                "damping",
                format!(
                    "the QP damping must be > 0 (it keeps the QP strictly convex), got {}",
                    readable(options.damping)
                ),
            ));
        }
        for t in options.levels.iter().flatten() {
            t.check(&model)?;
        }
        for l in &options.limits {
            l.check(&model)?;
        }
        let levels: Vec<Level> = options
            .levels
            .into_iter()
            .map(|tasks| {
                let rows = tasks.iter().map(|t| t.rows(n)).sum();
                Level { tasks, a: DMatrix::zeros(rows, n), b: DVector::zeros(rows), lin: DVector::zeros(n) }
            })
            .collect();
        let mut eq_rows = Vec::with_capacity(levels.len());
        let mut acc = 0;
        for l in &levels {
            eq_rows.push(acc);
            acc += l.a.nrows();
        }
        let max_eq = eq_rows.last().copied().unwrap_or(0);
        let collision = options.collision.map(|c| CollisionRows::new(&model, c)).transpose()?;
        let rows = collision.as_ref().map_or(0, |c| c.max_rows());
        Ok(Self {
            levels,
            limits: options.limits,
            damping: options.damping,
            data: model.data(),
            scratch: TaskScratch::new(n),
            bounds: Bounds::new(n),
            h: DMatrix::zeros(n, n),
            g: DVector::zeros(n),
            e: eq_rows.iter().map(|&r| DMatrix::zeros(r, n)).collect(),
            f: eq_rows.iter().map(|&r| DVector::zeros(r)).collect(),
            first_j: nalgebra::Matrix6xX::zeros(n),
            x_try: DVector::zeros(n),
            no_rows: DMatrix::zeros(0, n),
            collision,
            solver: QpWorkspace::new(n, rows, max_eq),
            x: DVector::zeros(n),
            prev: vec![0.0; n],
            ws: LinalgWorkspace::new(6, n),
            result: ControlResult::new(n),
            model,
        })
    }

    /// The model's default controller ([`QpOptions::defaults`]).
    pub fn with_defaults(model: Arc<Model>) -> Result<Self> {
        let options = QpOptions::defaults(&model)?;
        Self::new(model, options)
    }

    /// Sets the rates the acceleration limits start from (zero at first).
    pub fn set_previous_rates(&mut self, q_dot: &[f64]) -> Result<()> {
        crate::error::check_vector("previous rates", q_dot, self.model.nv())?;
        self.prev.copy_from_slice(q_dot);
        Ok(())
    }

    /// The collision model of the collision limit, to move its obstacles
    /// between steps; `None` without one.
    pub fn collision_mut(&mut self) -> Option<&mut crate::collision::CollisionModel> {
        self.collision.as_mut().map(|c| &mut c.limit.collision)
    }

    /// The smallest distance of the last step's collision query (m;
    /// infinity without a collision limit).
    pub fn min_distance(&self) -> f64 {
        self.collision.as_ref().map_or(f64::INFINITY, |c| c.min_distance())
    }

    /// The tasks of each level.
    pub fn levels(&self) -> impl Iterator<Item = &[QpTask]> {
        self.levels.iter().map(|l| l.tasks.as_slice())
    }

    /// Fills every level's rows at `q`; returns the first frame task's state.
    fn evaluate(&mut self, q: &[f64]) -> Result<Option<super::task::TaskState>> {
        let mut first = None;
        for level in &mut self.levels {
            level.lin.fill(0.0);
            let mut row = 0;
            for task in &level.tasks {
                let state = fill(
                    task,
                    &self.model,
                    &mut self.data,
                    q,
                    &mut self.scratch,
                    &mut level.a,
                    &mut level.b,
                    row,
                    &mut level.lin,
                )?;
                if first.is_none() {
                    if let Some(s) = state {
                        first = Some(s);
                        self.result.pose = s.pose;
                        self.first_j.copy_from(&self.scratch.j6);
                    }
                }
                row += task.rows(q.len());
            }
        }
        Ok(first)
    }

    /// `H = A^T A + damping I`, `g = -A^T b - lin` of level `k`.
    fn objective(&mut self, k: usize) {
        let level = &self.levels[k];
        level.a.tr_mul_to(&level.a, &mut self.h);
        for i in 0..self.h.nrows() {
            self.h[(i, i)] += self.damping;
        }
        level.a.tr_mul_to(&level.b, &mut self.g);
        self.g.neg_mut();
        self.g -= &level.lin;
    }
}

impl Controller for QpController {
    fn model(&self) -> &Model {
        &self.model
    }

    fn set_target(&mut self, pose: SE3, twist: Vector6<f64>) {
        for task in self.levels.iter_mut().flat_map(|l| l.tasks.iter_mut()) {
            if let QpTask::Frame { task, .. } = task {
                task.target = pose;
                task.target_twist = twist;
                return;
            }
        }
    }

    fn reset_from(&mut self, original: &Self) {
        self.prev.copy_from_slice(&original.prev);
    }

    fn compute(&mut self, q: &[f64], dt: f64, analyse: bool) -> Result<&ControlResult> {
        check_dt(dt)?;
        self.model.forward_kinematics(&mut self.data, q)?;
        let state = self.evaluate(q)?;
        self.bounds.compute(&self.model, &self.limits, q, &self.prev, dt);
        if let Some(c) = &mut self.collision {
            c.fill(&self.model, &self.data, dt)?;
        }
        let mut status = if self.bounds.conflicts.is_empty() { ControlStatus::Ok } else { ControlStatus::Infeasible };
        for k in 0..self.levels.len() {
            self.objective(k);
            let e = (k > 0).then(|| (&self.e[k], self.f[k].as_slice()));
            let (c, d) = match &self.collision {
                Some(rows) => rows.rows(),
                None => (&self.no_rows, &[][..]),
            };
            let problem =
                QpProblem { h: &self.h, g: &self.g, lower: &self.bounds.lower, upper: &self.bounds.upper, c, d, e };
            let mut solution = self.solver.solve(&problem, &mut self.x_try)?;
            if solution.status == QpStatus::Infeasible && k == 0 && !d.is_empty() {
                // the dampers conflict with the bounds: keep the bounds, break the rows least
                solution = self.solver.solve_elastic(&problem, ELASTIC_RHO, &mut self.x_try)?;
                if solution.status == QpStatus::Solved {
                    status = ControlStatus::Infeasible;
                }
            }
            match solution.status {
                QpStatus::Solved => self.x.copy_from(&self.x_try),
                // a lower level that cannot be solved keeps the higher levels' answer
                _ if k > 0 => break,
                QpStatus::Infeasible => {
                    status = ControlStatus::Infeasible;
                    self.x.copy_from(&self.x_try);
                }
                QpStatus::IterationLimit => {
                    status = ControlStatus::IterationLimit;
                    self.x.copy_from(&self.x_try);
                }
            }
            if k + 1 < self.levels.len() {
                // level k+1 keeps levels 0..=k: their rows and the values A q_dot they reached
                let (head, tail) = self.e.split_at_mut(k + 1);
                let (fh, ft) = self.f.split_at_mut(k + 1);
                let (prev_rows, next) = (head[k].nrows(), &mut tail[0]);
                next.rows_mut(0, prev_rows).copy_from(&head[k]);
                ft[0].rows_mut(0, prev_rows).copy_from(&fh[k]);
                let a = &self.levels[k].a;
                for r in 0..a.nrows() {
                    next.row_mut(prev_rows + r).copy_from(&a.row(r));
                    ft[0][prev_rows + r] = a.row(r).dot(&self.x.transpose());
                }
            }
        }
        let r = &mut self.result;
        r.q_dot.copy_from(&self.x);
        self.prev.copy_from_slice(self.x.as_slice());
        r.status = status;
        r.scale = 1.0;
        r.damping = self.damping;
        r.active.clear();
        for (joint, side, _) in self.solver.active_bounds() {
            if let Some(a) = self.bounds.active(joint, side == Side::Upper) {
                r.active.push(a);
            }
        }
        if let Some(rows) = &self.collision {
            for (row, _) in self.solver.active_rows() {
                r.active.push(ActiveConstraint { kind: ConstraintKind::Collision, index: rows.pair(row) });
            }
        }
        for &joint in &self.bounds.conflicts {
            r.active.push(ActiveConstraint { kind: ConstraintKind::Acceleration, index: joint });
        }
        if let Some(s) = state {
            r.error = s.error;
            if analyse {
                self.ws.svd(&self.first_j)?;
                r.set_singular_values(self.ws.singular_values(), 6);
            }
        }
        Ok(&self.result)
    }
}
