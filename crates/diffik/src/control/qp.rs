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

use super::collision_limit::{CollisionLimit, CollisionRows, PROMISE_TOLERANCE};
use super::limits::{Bounds, QpLimit};
use super::qp_tasks::{fill, ControlledRows, QpTask, TaskScratch};
use super::result::{check_dt, ActiveConstraint, ConstraintKind, ControlResult, ControlStatus, Controller};
use super::task::FrameTask;
use crate::error::{readable, Error, Result};
use crate::qp::{QpProblem, QpStatus, QpWorkspace};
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

/// Most points tried between an unsettled answer and the rates nearest
/// zero ([`QpController::shorten`]).
const SHORTENINGS: usize = 5;

/// Most re-solves per step with the damping raised by [`DAMPING_RAISE`].
const MAX_DAMPING_RAISES: usize = 4;

/// The factor of each raise of the damping.
const DAMPING_RAISE: f64 = 10.0;

/// Most re-solves per step with collision rows tightened to the true
/// distance at the next configuration ([`CollisionRows::correct`]).
const MAX_CORRECTIONS: usize = 8;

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
    /// The bounds without the acceleration limits, for when those give way.
    relaxed: Bounds,
    relaxed_in_use: bool,
    limits_without_acceleration: Vec<QpLimit>,
    has_acceleration: bool,
    last_q: Vec<f64>,
    last_dt: f64,
    accepted_active: Vec<ActiveConstraint>,
    /// The damping of this step (raised where a step would undo the last).
    damping_now: f64,
    /// Rates tried by [`QpController::shorten`].
    q_next_rates: Vec<f64>,
    /// Whether this step's level 0 was answered by the elastic solve.
    rows_broken: bool,
    /// `q + dt q_dot` of the last step, and whether this step starts there
    /// (the caller follows the rates).
    expected_q: Vec<f64>,
    following: bool,
    controlled: ControlledRows,
    result: ControlResult,
}

impl QpController {
    /// A controller for `model` with `options` (checked here).
    pub fn new(model: Arc<Model>, options: QpOptions) -> Result<Self> {
        let n = model.nv();
        super::controller::check_has_joints(&model)?;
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
        let limits_without_acceleration: Vec<QpLimit> =
            options.limits.iter().filter(|l| !matches!(l, QpLimit::Acceleration { .. })).cloned().collect();
        let has_acceleration = limits_without_acceleration.len() < options.limits.len();
        let controlled = ControlledRows::new(levels.iter().flat_map(|l| l.tasks.iter()), n);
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
            relaxed: Bounds::new(n),
            relaxed_in_use: false,
            limits_without_acceleration,
            has_acceleration,
            last_q: vec![0.0; n],
            last_dt: 1.0,
            accepted_active: Vec::with_capacity(4 * n),
            damping_now: options.damping,
            q_next_rates: vec![0.0; n],
            rows_broken: false,
            expected_q: vec![f64::NAN; n],
            following: false,
            controlled,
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

    /// Sets the target pose and twist of frame task `k`, counting the frame
    /// tasks of every level in order (0 is the first, the one
    /// [`Controller::set_target`] sets).
    pub fn set_task_target(&mut self, k: usize, pose: SE3, twist: Vector6<f64>) -> Result<()> {
        crate::error::check_finite("task twist", twist.as_slice())?;
        let frames = self.levels.iter_mut().flat_map(|l| l.tasks.iter_mut()).filter_map(|t| match t {
            QpTask::Frame { task, .. } => Some(task),
            _ => None,
        });
        set_frame_target(frames, k, pose, twist)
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
            self.h[(i, i)] += self.damping_now;
        }
        level.a.tr_mul_to(&level.b, &mut self.g);
        self.g.neg_mut();
        self.g -= &level.lin;
    }
}

impl QpController {
    /// For a step whose collision rows the corrections did not settle (a
    /// distance whose linearisation misleads, at an edge or a vertex of a
    /// box or a mesh): tries `x` and points toward the rates nearest zero
    /// within the bounds (a half, three quarters, ... of the way; all of it
    /// last), stops at the first whose true distances keep the damper's
    /// promise and else takes the one that falls least short. Returns
    /// whether the promise holds; the bounds hold all along the way (the
    /// box is convex).
    fn shorten(&mut self, q: &[f64], dt: f64) -> Result<bool> {
        let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
        brake(&mut self.x_try, b);
        let Some(c) = self.collision.as_mut() else { return Ok(true) };
        // the answer itself, then points toward the rates nearest zero; the one that falls least short wins
        let mut best = (c.shortfall(&self.model, q, self.x.as_slice(), dt)?, 0.0);
        let mut s = 0.5;
        for k in 0..=SHORTENINGS {
            if best.0 <= PROMISE_TOLERANCE {
                break;
            }
            if k == SHORTENINGS {
                s = 1.0;
            }
            for j in 0..self.x.len() {
                self.q_next_rates[j] = self.x[j] + s * (self.x_try[j] - self.x[j]);
            }
            let short = c.shortfall(&self.model, q, &self.q_next_rates, dt)?;
            if short < best.0 {
                best = (short, s);
            }
            s = 0.5 * (1.0 + s);
        }
        let s = best.1;
        for j in 0..self.x.len() {
            self.x[j] += s * (self.x_try[j] - self.x[j]);
        }
        Ok(best.0 <= PROMISE_TOLERANCE)
    }

    /// Whether `x` undoes the last step: it points against the previous
    /// rates (cosine below -1/2) and differs from them by more than 0.5 rad/s
    /// (or m/s). A near-singular self-motion of the linearised problem does
    /// that, step after step, at the speed limits. Only when the caller
    /// follows the rates (this `q` is the last one moved on by them), so that
    /// calls at unrelated configurations are answered alike.
    fn reverses(&self) -> bool {
        let (mut dot, mut xx, mut pp, mut diff) = (0.0, 0.0, 0.0, 0.0);
        for (x, p) in self.x.iter().zip(&self.prev) {
            dot += x * p;
            xx += x * x;
            pp += p * p;
            diff += (x - p) * (x - p);
        }
        self.following && dot < -0.5 * (xx * pp).sqrt() && diff > 0.25
    }

    /// The bounds the levels are solved within: the limits' own, or without
    /// the acceleration limits once those had to give way.
    fn active_bounds(&self) -> &Bounds {
        if self.relaxed_in_use {
            &self.relaxed
        } else {
            &self.bounds
        }
    }

    /// Every level in turn within the bounds and rows of this step; the
    /// answer in `x`, its active constraints in `accepted_active`.
    ///
    /// Level 0 falls back in this order when its rows conflict with the
    /// bounds: without the acceleration limits (position, speed and
    /// collision limits kept), then the elastic solve (position and speed
    /// limits kept, the collision rows broken least). An iteration limit
    /// keeps the last iterate when it meets every bound and row, else the
    /// elastic solve's, else the rates nearest zero within the bounds.
    fn solve_levels(&mut self) -> Result<ControlStatus> {
        let mut status = ControlStatus::Ok;
        self.relaxed_in_use = false;
        self.rows_broken = false;
        for k in 0..self.levels.len() {
            self.objective(k);
            let e = (k > 0).then(|| (&self.e[k], self.f[k].as_slice()));
            let (c, d) = match &self.collision {
                Some(rows) => rows.rows(),
                None => (&self.no_rows, &[][..]),
            };
            let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
            let problem = QpProblem { h: &self.h, g: &self.g, lower: &b.lower, upper: &b.upper, c, d, e };
            let mut solution = self.solver.solve(&problem, &mut self.x_try)?;
            if k > 0 {
                if solution.status != QpStatus::Solved {
                    // a lower level that cannot be solved keeps the higher levels' answer
                    break;
                }
            } else if solution.status == QpStatus::Infeasible && !d.is_empty() {
                // the dampers conflict with the bounds: first without the acceleration limits
                status = ControlStatus::Infeasible;
                if self.has_acceleration {
                    self.relaxed.compute(
                        &self.model,
                        &self.limits_without_acceleration,
                        &self.last_q,
                        &self.prev,
                        self.last_dt,
                    );
                    self.relaxed_in_use = true;
                    let b = &self.relaxed;
                    let problem = QpProblem { h: &self.h, g: &self.g, lower: &b.lower, upper: &b.upper, c, d, e };
                    solution = self.solver.solve(&problem, &mut self.x_try)?;
                }
                if solution.status != QpStatus::Solved {
                    // then position and speed limits kept, the rows broken least
                    let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
                    let problem = QpProblem { h: &self.h, g: &self.g, lower: &b.lower, upper: &b.upper, c, d, e };
                    solution = self.solver.solve_elastic(&problem, ELASTIC_RHO, &mut self.x_try)?;
                    self.rows_broken = true;
                }
                if solution.status != QpStatus::Solved {
                    let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
                    brake(&mut self.x_try, b);
                }
            } else if solution.status != QpStatus::Solved {
                status = ControlStatus::IterationLimit;
                if !self.feasible(&self.x_try) {
                    let b = &self.bounds;
                    let problem = QpProblem { h: &self.h, g: &self.g, lower: &b.lower, upper: &b.upper, c, d, e };
                    let elastic = self.solver.solve_elastic(&problem, ELASTIC_RHO, &mut self.x_try)?;
                    self.rows_broken = true;
                    if elastic.status != QpStatus::Solved || !self.feasible(&self.x_try) {
                        brake(&mut self.x_try, &self.bounds);
                    }
                }
            }
            self.x.copy_from(&self.x_try);
            self.record_active();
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
        if self.relaxed_in_use {
            // the joints whose acceleration limit gave way
            let b = &self.bounds;
            for j in 0..self.x.len() {
                if self.x[j] < b.lower[j] || self.x[j] > b.upper[j] {
                    let a = ActiveConstraint { kind: ConstraintKind::Acceleration, index: j };
                    if !self.accepted_active.contains(&a) {
                        self.accepted_active.push(a);
                    }
                }
            }
        }
        Ok(status)
    }

    /// Whether `x` meets this step's bounds and collision rows.
    fn feasible(&self, x: &DVector<f64>) -> bool {
        let b = self.active_bounds();
        let in_box = x.iter().enumerate().all(|(j, v)| *v >= b.lower[j] && *v <= b.upper[j]);
        let rows = match &self.collision {
            Some(rows) => {
                let (c, d) = rows.rows();
                (0..c.nrows()).all(|i| {
                    let (excess, scale) = row_excess(c, d, x, i);
                    excess <= crate::qp::FEASIBILITY_TOLERANCE * scale
                })
            }
            None => true,
        };
        in_box && rows
    }

    /// The constraints active at the accepted answer of the last level solved.
    fn record_active(&mut self) {
        self.accepted_active.clear();
        let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
        for j in 0..self.x.len() {
            let at_upper = self.x[j] >= b.upper[j];
            let at_lower = self.x[j] <= b.lower[j];
            let found = if at_upper {
                b.active(j, true)
            } else if at_lower {
                b.active(j, false)
            } else {
                None
            };
            if let Some(a) = found {
                self.accepted_active.push(a);
            }
        }
        if let Some(rows) = &self.collision {
            let (c, d) = rows.rows();
            for i in 0..rows.count() {
                let (excess, scale) = row_excess(c, d, &self.x, i);
                if excess >= -1e-9 * scale.max(1e-300) {
                    self.accepted_active
                        .push(ActiveConstraint { kind: ConstraintKind::Collision, index: rows.pair(i) });
                }
            }
        }
    }
}

/// Points the `k`-th of `frames` at `pose` moving with `twist`; an error
/// naming how many there are when there is no `k`-th.
pub(crate) fn set_frame_target<'a>(
    frames: impl Iterator<Item = &'a mut FrameTask>,
    k: usize,
    pose: SE3,
    twist: Vector6<f64>,
) -> Result<()> {
    let mut count = 0;
    for (i, task) in frames.enumerate() {
        if i == k {
            task.target = pose;
            task.target_twist = twist;
            return Ok(());
        }
        count += 1;
    }
    Err(Error::invalid(
        "task",
        format!("frame task {k} does not exist; this controller has {count} (0 is the first, in the order given)"),
    ))
}

/// `c_i^T x - d_i` and its rounding scale `|c_i|^T |x| + |d_i|`.
fn row_excess(c: &DMatrix<f64>, d: &[f64], x: &DVector<f64>, i: usize) -> (f64, f64) {
    let (mut lhs, mut scale) = (0.0, d[i].abs());
    for (cij, xj) in c.row(i).iter().zip(x.iter()) {
        lhs += cij * xj;
        scale += (cij * xj).abs();
    }
    (lhs - d[i], scale)
}

/// The rates nearest zero within `b`.
fn brake(x: &mut DVector<f64>, b: &Bounds) {
    for j in 0..x.len() {
        x[j] = 0.0f64.max(b.lower[j]).min(b.upper[j]);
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

    fn compute(&mut self, q: &[f64], dt: f64, analyse: bool) -> Result<&ControlResult> {
        check_dt(dt)?;
        self.model.forward_kinematics(&mut self.data, q)?;
        let state = self.evaluate(q)?;
        self.bounds.compute(&self.model, &self.limits, q, &self.prev, dt);
        self.last_q.copy_from_slice(q);
        self.last_dt = dt;
        self.following = q.iter().zip(&self.expected_q).all(|(a, b)| (a - b).abs() <= 1e-9 * (1.0 + a.abs()));
        if let Some(c) = &mut self.collision {
            c.fill(&self.model, &self.data, dt)?;
        }
        // the damping raised against chattering decays by a tenth a step while the caller follows the rates
        self.damping_now = if self.following { (0.9 * self.damping_now).max(self.damping) } else { self.damping };
        let mut status = self.solve_levels()?;
        // a step that undoes the last one is taken again with more damping: it stops the chattering of a
        // near-singular self-motion, which the tiny default damping leaves free
        for _ in 0..MAX_DAMPING_RAISES {
            if !self.reverses() {
                break;
            }
            self.damping_now *= DAMPING_RAISE;
            status = self.solve_levels()?;
        }
        // the dampers are first order: where the true distance at q + dt q_dot falls short of their promise,
        // tighten those rows and solve again
        let mut settled = true;
        for k in 0..=MAX_CORRECTIONS {
            let Some(c) = &mut self.collision else { break };
            if self.rows_broken {
                // the rows conflict with the bounds and were broken least (reported): there is no promise
                // to settle, and the elastic answer is the way out
                break;
            }
            if !c.correct(&self.model, q, self.x.as_slice(), dt)? {
                break;
            }
            if k == MAX_CORRECTIONS {
                settled = false;
                break;
            }
            status = self.solve_levels()?;
        }
        if !settled {
            if !self.shorten(q, dt)? {
                // the promise holds nowhere between the answer and the rates nearest zero: said so
                status = ControlStatus::Infeasible;
            }
            self.record_active();
        }
        if !self.bounds.conflicts.is_empty() {
            // an acceleration limit gave way: that is what the status reports, also at an iteration limit
            status = ControlStatus::Infeasible;
        }
        let r = &mut self.result;
        r.q_dot.copy_from(&self.x);
        self.prev.copy_from_slice(self.x.as_slice());
        for ((e, q), x) in self.expected_q.iter_mut().zip(q).zip(self.x.iter()) {
            *e = q + dt * x;
        }
        r.status = status;
        r.scale = 1.0;
        // lambda, as the inverses report it: the weight of |q_dot|^2 is lambda^2
        r.damping = self.damping_now.sqrt();
        r.active.clear();
        r.active.extend_from_slice(&self.accepted_active);
        for &joint in &self.bounds.conflicts {
            let a = ActiveConstraint { kind: ConstraintKind::Acceleration, index: joint };
            if !r.active.contains(&a) {
                r.active.push(a);
            }
        }
        if let Some(s) = state {
            r.error = s.error;
            if analyse {
                self.controlled.analyse(&self.first_j, r)?;
            }
        }
        Ok(&self.result)
    }
}
