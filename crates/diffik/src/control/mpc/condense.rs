//! The condensed QP of the MPC in the inputs `u = (u_0, .., u_{N-1})`, with
//! `q_k = q_0 + dt sum_{j<k} u_j`: the objective from the tasks filled at
//! each predicted configuration, the box, and the rows (positions and
//! accelerations, fixed at construction but for their right-hand sides, and
//! the collision rows of each step).

use nalgebra::{DMatrix, DVector, Vector3};

use super::super::collision_limit::CollisionRows;
use super::super::limits::Bounds;
use super::super::qp_tasks::{fill, QpTask, TaskScratch};
use super::super::result::{ActiveConstraint, ConstraintKind};
use crate::error::Result;
use crate::spatial::SE3;
use crate::{Data, Model};

/// What the objective is filled from, as the controller keeps it (both
/// formulations fill from it, through [`FillState::inputs`]).
#[derive(Debug, Clone)]
pub(super) struct FillState {
    pub data: Data,
    pub scratch: TaskScratch,
    pub tasks: Vec<QpTask>,
    /// The reference at `t + k dt`, `k = 0 ..= N`.
    pub refs: Vec<SE3>,
    pub collision: Option<CollisionRows>,
    /// Velocity of each obstacle (m/s, base frame) over the horizon, and a buffer.
    pub obstacle_velocity: Vec<Vector3<f64>>,
    pub obstacle_now: Vec<Vector3<f64>>,
}

impl FillState {
    /// The inputs of one fill; the smallest distance found goes to `min_distance`.
    pub fn inputs<'a>(&'a mut self, model: &'a Model, min_distance: &'a mut f64) -> Inputs<'a> {
        Inputs {
            model,
            data: &mut self.data,
            scratch: &mut self.scratch,
            tasks: &mut self.tasks,
            refs: &self.refs,
            collision: self.collision.as_mut(),
            min_distance,
            obstacle_velocity: &self.obstacle_velocity,
            obstacle_now: &mut self.obstacle_now,
        }
    }
}

/// What the objective is filled from, borrowed for one fill.
pub(super) struct Inputs<'a> {
    pub model: &'a Model,
    pub data: &'a mut Data,
    pub scratch: &'a mut TaskScratch,
    pub tasks: &'a mut [QpTask],
    /// The reference at `t + k dt`, `k = 0 ..= N`.
    pub refs: &'a [SE3],
    pub collision: Option<&'a mut CollisionRows>,
    pub min_distance: &'a mut f64,
    /// Obstacle velocities (m/s, base frame) and a buffer for their present positions.
    pub obstacle_velocity: &'a [Vector3<f64>],
    pub obstacle_now: &'a mut [Vector3<f64>],
}

impl Inputs<'_> {
    /// Notes where the obstacles are now if any of them moves; whether one does.
    pub fn begin(&mut self) -> bool {
        let moving = self.obstacle_velocity.iter().any(|v| v.norm_squared() > 0.0);
        if let (Some(rows), true) = (self.collision.as_deref(), moving) {
            for (now, o) in self.obstacle_now.iter_mut().zip(rows.limit.collision.obstacles()) {
                *now = o.pose.translation;
            }
        }
        moving
    }

    /// The task stack at the predicted configuration `qk` of step `k`: the
    /// first frame task aimed at the reference of that step, the rows in
    /// `a`, `b` and the linear term in `lin` (the joint poses stay in `data`).
    pub fn tasks_at(
        &mut self,
        k: usize,
        qk: &[f64],
        a: &mut DMatrix<f64>,
        b: &mut DVector<f64>,
        lin: &mut DVector<f64>,
    ) -> Result<()> {
        let (model, n) = (self.model, self.model.nv());
        model.forward_kinematics(self.data, qk)?;
        lin.fill(0.0);
        let mut row = 0;
        let mut aimed = false;
        for task in self.tasks.iter_mut() {
            if let QpTask::Frame { task: frame, .. } = task {
                if !aimed {
                    frame.target = self.refs[k];
                    aimed = true;
                }
            }
            fill(task, model, self.data, qk, self.scratch, a, b, row, lin)?;
            row += task.rows(n);
        }
        Ok(())
    }

    /// The collision rows at step `k` (after [`Inputs::tasks_at`] for it),
    /// with moving obstacles where their velocities take them by then;
    /// `None` without a collision limit.
    pub fn collision_at(&mut self, k: usize, dt: f64, moving: bool) -> Result<Option<&CollisionRows>> {
        let Some(rows) = self.collision.as_deref_mut() else { return Ok(None) };
        if moving {
            for (i, (now, v)) in self.obstacle_now.iter().zip(self.obstacle_velocity).enumerate() {
                rows.limit.collision.place_obstacle_unchecked(i, now + v * (k as f64 * dt));
            }
        }
        rows.fill_distance(self.model, self.data, k as f64 * dt)?;
        *self.min_distance = self.min_distance.min(rows.min_distance());
        Ok(Some(rows))
    }

    /// Puts moving obstacles back where they are now.
    pub fn end(self, moving: bool) {
        if let (Some(rows), true) = (self.collision, moving) {
            for (i, now) in self.obstacle_now.iter().enumerate() {
                rows.limit.collision.place_obstacle_unchecked(i, *now);
            }
        }
    }
}

/// The clearance cost's residual at the linearisation point for collision
/// row `slot` (filled by `fill_distance`): `influence - d` (m, > 0: the
/// rows are the pairs within the influence distance).
pub(super) fn shortfall(rows: &CollisionRows, slot: usize) -> f64 {
    rows.limit.influence - rows.row_distance(slot)
}

/// The predicted configurations `qbar_0 = q0`, `qbar_{k+1} = qbar_k + dt ubar_k`, row-major.
pub(super) fn predict(q0: &[f64], ubar: &DVector<f64>, dt: f64, qbar: &mut [f64]) {
    let n = q0.len();
    qbar[..n].copy_from_slice(q0);
    for k in 0..ubar.len() / n.max(1) {
        for i in 0..n {
            qbar[(k + 1) * n + i] = qbar[k * n + i] + dt * ubar[k * n + i];
        }
    }
}

/// The weights of the objective.
#[derive(Debug, Clone, Copy)]
pub(super) struct Costs {
    pub input: f64,
    pub rate: f64,
    pub terminal: f64,
    pub clearance: f64,
}

#[derive(Debug, Clone)]
pub(super) struct Condensed {
    n: usize,
    steps: usize,
    dt: f64,
    pub h: DMatrix<f64>,
    pub g: DVector<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub c: DMatrix<f64>,
    pub d: DVector<f64>,
    /// Position rows (2 per joint and step, `k = 1..=N`), then acceleration
    /// rows (2 per joint and step, `k = 1..N`), then collision rows (`pairs`
    /// per step).
    pos_rows: usize,
    coll_start: usize,
    pairs: usize,
    /// The limit behind each fixed row (None: padding).
    row_kind: Vec<Option<ActiveConstraint>>,
    /// The pair behind each collision row of this step.
    coll_pair: Vec<Option<usize>>,
    /// One task stack at one configuration.
    a: DMatrix<f64>,
    b: DVector<f64>,
    lin: DVector<f64>,
    /// Suffix sums `sum_{k>m} w_k A_k^T A_k` and of the gradient terms.
    p: DMatrix<f64>,
    r: DVector<f64>,
    ata: DMatrix<f64>,
    tmp: DVector<f64>,
    ck: DVector<f64>,
    /// Predicted configurations `qbar_0 .. qbar_N`, row-major.
    qbar: Vec<f64>,
}

impl Condensed {
    /// Rows of `c` for these sizes.
    pub fn rows(n: usize, steps: usize, position: bool, acceleration: bool, pairs: usize) -> usize {
        let pos = if position { 2 * steps * n } else { 0 };
        let acc = if acceleration { 2 * (steps - 1) * n } else { 0 };
        pos + acc + steps * pairs
    }

    pub fn new(
        model: &Model,
        steps: usize,
        dt: f64,
        position: bool,
        amax: Option<&[f64]>,
        pairs: usize,
        task_rows: usize,
    ) -> Self {
        let n = model.nv();
        let nn = steps * n;
        let pos_rows = if position { 2 * steps * n } else { 0 };
        let acc_rows = if amax.is_some() { 2 * (steps - 1) * n } else { 0 };
        let coll_start = pos_rows + acc_rows;
        let rows = coll_start + steps * pairs;
        let mut c = DMatrix::zeros(rows, nn);
        let mut d = DVector::from_element(rows, 1.0);
        let mut row_kind = vec![None; coll_start];
        if position {
            let (lo, hi) = (model.lower(), model.upper());
            for k in 1..=steps {
                for i in 0..n {
                    let row = 2 * ((k - 1) * n + i);
                    if hi[i].is_finite() {
                        for j in 0..k {
                            c[(row, j * n + i)] = dt;
                        }
                        row_kind[row] = Some(ActiveConstraint { kind: ConstraintKind::PositionUpper, index: i });
                    }
                    if lo[i].is_finite() {
                        for j in 0..k {
                            c[(row + 1, j * n + i)] = -dt;
                        }
                        row_kind[row + 1] = Some(ActiveConstraint { kind: ConstraintKind::PositionLower, index: i });
                    }
                }
            }
        }
        if let Some(a) = amax {
            for k in 1..steps {
                for i in 0..n {
                    let row = pos_rows + 2 * ((k - 1) * n + i);
                    if a[i].is_finite() {
                        c[(row, k * n + i)] = 1.0;
                        c[(row, (k - 1) * n + i)] = -1.0;
                        c[(row + 1, k * n + i)] = -1.0;
                        c[(row + 1, (k - 1) * n + i)] = 1.0;
                        d[row] = a[i] * dt;
                        d[row + 1] = a[i] * dt;
                        let kind = Some(ActiveConstraint { kind: ConstraintKind::Acceleration, index: i });
                        row_kind[row] = kind;
                        row_kind[row + 1] = kind;
                    }
                }
            }
        }
        Self {
            n,
            steps,
            dt,
            h: DMatrix::zeros(nn, nn),
            g: DVector::zeros(nn),
            lower: vec![f64::NEG_INFINITY; nn],
            upper: vec![f64::INFINITY; nn],
            c,
            d,
            pos_rows,
            coll_start,
            pairs,
            row_kind,
            coll_pair: vec![None; steps * pairs],
            a: DMatrix::zeros(task_rows, n),
            b: DVector::zeros(task_rows),
            lin: DVector::zeros(n),
            p: DMatrix::zeros(n, n),
            r: DVector::zeros(n),
            ata: DMatrix::zeros(n, n),
            tmp: DVector::zeros(n),
            ck: DVector::zeros(n),
            qbar: vec![0.0; (steps + 1) * n],
        }
    }

    /// The box: the first step's from `bounds0` (speed and acceleration
    /// from the rates applied last), the others the speed limits.
    pub fn set_box(&mut self, bounds0: &Bounds, vmax: &[f64]) {
        let n = self.n;
        self.lower[..n].copy_from_slice(&bounds0.lower);
        self.upper[..n].copy_from_slice(&bounds0.upper);
        for k in 1..self.steps {
            for (i, v) in vmax.iter().enumerate().take(n) {
                self.lower[k * n + i] = -v;
                self.upper[k * n + i] = *v;
            }
        }
    }

    /// Right-hand sides of the position rows at `q0`; a joint outside a
    /// limit may come back at its speed limit.
    pub fn set_position_rhs(&mut self, model: &Model, q0: &[f64], vmax: &[f64]) {
        if self.pos_rows == 0 {
            return;
        }
        let joints = model.joints();
        for k in 1..=self.steps {
            let reach = k as f64 * self.dt;
            for (i, j) in joints.iter().enumerate().take(self.n) {
                let row = 2 * ((k - 1) * self.n + i);
                if j.upper.is_finite() {
                    self.d[row] = (j.upper - q0[i]).max(-reach * vmax[i]);
                }
                if j.lower.is_finite() {
                    self.d[row + 1] = (q0[i] - j.lower).max(-reach * vmax[i]);
                }
            }
        }
    }

    /// The limit behind row `row` of `c`.
    pub fn row_constraint(&self, row: usize) -> Option<ActiveConstraint> {
        if row < self.coll_start {
            self.row_kind.get(row).copied().flatten()
        } else {
            let pair = self.coll_pair.get(row - self.coll_start).copied().flatten()?;
            Some(ActiveConstraint { kind: ConstraintKind::Collision, index: pair })
        }
    }

    /// The objective and the collision rows, linearised along `ubar` from
    /// `q0`; `prev` is `u_{-1}`.
    pub fn fill(
        &mut self,
        inputs: Inputs<'_>,
        q0: &[f64],
        prev: &[f64],
        ubar: &DVector<f64>,
        costs: Costs,
    ) -> Result<()> {
        let mut inputs = inputs;
        let moving = inputs.begin();
        let (n, steps, dt) = (self.n, self.steps, self.dt);
        predict(q0, ubar, dt, &mut self.qbar);
        self.p.fill(0.0);
        self.r.fill(0.0);
        for k in (1..=steps).rev() {
            let w = if k == steps { costs.terminal } else { 1.0 };
            let qk = &self.qbar[k * n..(k + 1) * n];
            inputs.tasks_at(k, qk, &mut self.a, &mut self.b, &mut self.lin)?;
            // c_k = qbar_k - q0; residual A (dt L_k u - c_k) - b
            for i in 0..n {
                self.ck[i] = qk[i] - q0[i];
            }
            self.a.tr_mul_to(&self.a, &mut self.ata);
            self.p.zip_apply(&self.ata, |p, a| *p += w * a);
            // r += -w (A^T A c_k + A^T b + lin)
            self.ata.mul_to(&self.ck, &mut self.tmp);
            self.r.axpy(-w, &self.tmp, 1.0);
            self.a.tr_mul_to(&self.b, &mut self.tmp);
            self.r.axpy(-w, &self.tmp, 1.0);
            self.r.axpy(-w, &self.lin, 1.0);
            let collision = inputs.collision_at(k, dt, moving)?;
            if let (Some(rows), true) = (collision, costs.clearance > 0.0) {
                // clearance/2 (cr (q_k - q0) - (cr c_k - shortfall))^2 for each pair
                let (cr, _) = rows.rows();
                for slot in 0..rows.count().min(self.pairs) {
                    let c0 = (0..n).map(|i| cr[(slot, i)] * self.ck[i]).sum::<f64>() - shortfall(rows, slot);
                    for a in 0..n {
                        self.r[a] -= costs.clearance * cr[(slot, a)] * c0;
                        for b in 0..n {
                            self.p[(a, b)] += costs.clearance * cr[(slot, a)] * cr[(slot, b)];
                        }
                    }
                }
            }
            let m = k - 1;
            let dt2 = dt * dt;
            for col in 0..=m {
                for a in 0..n {
                    for b in 0..n {
                        let v = dt2 * self.p[(a, b)];
                        self.h[(m * n + a, col * n + b)] = v;
                        self.h[(col * n + b, m * n + a)] = v;
                    }
                }
            }
            for a in 0..n {
                self.g[m * n + a] = dt * self.r[a];
            }
            if let Some(rows) = collision {
                let (cr, dr) = rows.rows();
                let count = rows.count().min(self.pairs);
                for slot in 0..self.pairs {
                    let row = self.coll_start + (k - 1) * self.pairs + slot;
                    if slot < count {
                        let mut shift = 0.0;
                        for i in 0..n {
                            shift += cr[(slot, i)] * self.ck[i];
                        }
                        for j in 0..steps {
                            for i in 0..n {
                                self.c[(row, j * n + i)] = if j < k { dt * cr[(slot, i)] } else { 0.0 };
                            }
                        }
                        self.d[row] = dr[slot] + shift;
                        self.coll_pair[(k - 1) * self.pairs + slot] = Some(rows.pair(slot));
                    } else {
                        self.c.row_mut(row).fill(0.0);
                        self.d[row] = 1.0;
                        self.coll_pair[(k - 1) * self.pairs + slot] = None;
                    }
                }
            }
        }
        inputs.end(moving);
        for i in 0..steps * n {
            self.h[(i, i)] += costs.input;
        }
        if costs.rate > 0.0 {
            for k in 0..steps {
                for (i, p) in prev.iter().enumerate().take(n) {
                    let v = k * n + i;
                    self.h[(v, v)] += costs.rate;
                    if k == 0 {
                        self.g[v] -= costs.rate * p;
                    } else {
                        let u = (k - 1) * n + i;
                        self.h[(u, u)] += costs.rate;
                        self.h[(v, u)] -= costs.rate;
                        self.h[(u, v)] -= costs.rate;
                    }
                }
            }
        }
        Ok(())
    }

    /// The fallback: `u` made finite and clamped into the box; the first
    /// step also into the position limits when the box leaves room.
    pub fn clamp(&self, u: &mut DVector<f64>, model: &Model, q0: &[f64], position: bool) {
        for (v, (lo, hi)) in u.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
            if !v.is_finite() {
                *v = 0.0;
            }
            *v = v.max(*lo).min(*hi);
        }
        if position {
            for (i, j) in model.joints().iter().enumerate().take(self.n) {
                let lo = self.lower[i].max((j.lower - q0[i]) / self.dt);
                let hi = self.upper[i].min((j.upper - q0[i]) / self.dt);
                if lo <= hi {
                    u[i] = u[i].max(lo).min(hi);
                }
            }
        }
    }
}
