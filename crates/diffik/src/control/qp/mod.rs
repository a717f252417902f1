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
//!
//! Any model layout is taken: `q_dot` is the velocity `v` (`nv`; a
//! free-flyer's body twist `[v; w]`, as Pinocchio's), the position limits
//! bound the one-value joints' entries, a floating base's translations are
//! bounded by rows of their own when it has limits
//! ([`super::base_limits`]), and [`QpConstraints`] add the fixed frames
//! (equalities of every level, [`super::fixed_frame`]) and the support
//! polygon ([`super::support_polygon`]).

mod fast;
mod hard;
mod reduced;
mod solve;
mod targets;

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Vector6};

use super::collision_limit::{CollisionLimit, CollisionRows};
use super::limits::{Bounds, QpLimit};
use super::qp_tasks::{fill, ControlledRows, QpTask, TaskScratch};
use super::result::{check_dt, ActiveConstraint, ConstraintKind, ControlResult, ControlStatus, Controller};
use super::task::FrameTask;
use crate::error::{readable, Error, Result};
use crate::qp::QpWorkspace;
use crate::spatial::SE3;
use crate::{Data, Model};

use hard::HardRows;
pub use hard::QpConstraints;
pub(crate) use targets::set_frame_target;
pub use targets::TaskTarget;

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
pub(super) const ELASTIC_RHO: f64 = 1e8;

/// Most points tried between an unsettled answer and the rates nearest
/// zero ([`QpController::shorten`]).
pub(super) const SHORTENINGS: usize = 5;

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
    kinds: fast::RowKinds,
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
    /// The direct solve of a level whose equality-constrained minimiser meets every bound and row.
    direct: fast::DirectSolve,
    /// Whether every level of the last solve was answered by the direct
    /// or reduced solve (which check the equalities themselves).
    verified: bool,
    /// Per level: its QP over the free entries, the equalities eliminated.
    reduced: Vec<reduced::ReducedQp>,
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
    /// The fixed frames' equalities and the support polygon's and base
    /// limits' rows.
    hard: HardRows,
    /// The speed limits alone, and their bounds (for [`QpController::hold_fixed`]).
    speed_limits: Vec<QpLimit>,
    speed_only: Bounds,
    result: ControlResult,
}

impl QpController {
    /// A controller for `model` with `options` (checked here).
    pub fn new(model: Arc<Model>, options: QpOptions) -> Result<Self> {
        Self::with_constraints(model, options, QpConstraints::default())
    }

    /// A controller for `model` with `options` and the hard `constraints`
    /// (fixed frames, support polygon), all checked here.
    ///
    /// # Errors
    /// As [`QpController::new`]; a fixed frame or contact frame that does
    /// not exist; a collision limit together with a support polygon or a
    /// limited floating base (not supported yet).
    pub fn with_constraints(model: Arc<Model>, options: QpOptions, constraints: QpConstraints) -> Result<Self> {
        let n = model.nv();
        super::controller::check_has_velocities(&model)?;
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
        let hard = HardRows::new(&model, constraints, &options.limits)?;
        if options.collision.is_some() && hard.inequalities() > 0 {
            return Err(Error::invalid(
                "CollisionLimit",
                "a collision limit together with a support polygon or a floating base's position limits is not \
                 supported yet; keep one of them",
            ));
        }
        let levels: Vec<Level> = options
            .levels
            .into_iter()
            .map(|tasks| {
                let rows = tasks.iter().map(|t| t.rows(n)).sum();
                let kinds = fast::RowKinds::new(&tasks, n);
                Level { tasks, kinds, a: DMatrix::zeros(rows, n), b: DVector::zeros(rows), lin: DVector::zeros(n) }
            })
            .collect();
        // level k's equalities: the fixed frames', then those of levels 0..k
        let mut eq_rows = Vec::with_capacity(levels.len());
        let mut acc = hard.fixed.count();
        for l in &levels {
            eq_rows.push(acc);
            acc += l.a.nrows();
        }
        let max_eq = eq_rows.last().copied().unwrap_or(0);
        let max_dense = levels.iter().map(|l| l.kinds.dense_rows()).max().unwrap_or(0);
        let collision = options.collision.map(|c| CollisionRows::new(&model, c)).transpose()?;
        let rows = collision.as_ref().map_or(0, |c| c.max_rows()) + hard.inequalities();
        let limits_without_acceleration: Vec<QpLimit> =
            options.limits.iter().filter(|l| !matches!(l, QpLimit::Acceleration { .. })).cloned().collect();
        let has_acceleration = limits_without_acceleration.len() < options.limits.len();
        let options_speed: Vec<QpLimit> =
            options.limits.iter().filter(|l| matches!(l, QpLimit::Velocity { .. })).cloned().collect();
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
            direct: fast::DirectSolve::new(n, max_eq, max_dense),
            verified: false,
            // a level without equalities has no reduced QP (it is the full one)
            reduced: eq_rows
                .iter()
                .map(|&p| {
                    let (r, p, m) = if p == 0 { (0, 0, 0) } else { (n.saturating_sub(p), p.min(n), rows) };
                    reduced::ReducedQp::new(r, p, m)
                })
                .collect(),
            x: DVector::zeros(n),
            prev: vec![0.0; n],
            relaxed: Bounds::new(n),
            relaxed_in_use: false,
            limits_without_acceleration,
            has_acceleration,
            last_q: vec![0.0; model.nq()],
            last_dt: 1.0,
            accepted_active: Vec::with_capacity(4 * n),
            damping_now: options.damping,
            q_next_rates: vec![0.0; n],
            rows_broken: false,
            expected_q: vec![f64::NAN; model.nq()],
            following: false,
            controlled,
            speed_limits: options_speed,
            speed_only: Bounds::new(n),
            hard,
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
                row += task.rows(self.model.nv());
            }
        }
        // the levels' matrices are written by these fills alone: a posture row's zeros stay
        self.scratch.zeroed = true;
        Ok(first)
    }

    /// Sets the targets left unset (a centre-of-mass task's `None`) to
    /// where the robot is at `q`, the first step's configuration.
    fn hold_unset_targets(&mut self, q: &[f64]) -> Result<()> {
        for task in self.levels.iter_mut().flat_map(|l| l.tasks.iter_mut()) {
            if let QpTask::Com(t) = task {
                if t.target.is_none() {
                    t.target = Some(self.model.com(&mut self.data, q)?);
                }
            }
        }
        Ok(())
    }

    /// `H = A^T A + damping I`, `g = -A^T b - lin` of level `k`.
    fn objective(&mut self, k: usize) {
        objective_into(&self.levels[k], self.damping_now, &mut self.h, &mut self.g);
    }
}

/// `H = A^T A + damping I`, `g = -A^T b - lin` of `level`.
fn objective_into(level: &Level, damping: f64, h: &mut DMatrix<f64>, g: &mut DVector<f64>) {
    level.a.tr_mul_to(&level.a, h);
    for i in 0..h.nrows() {
        h[(i, i)] += damping;
    }
    level.a.tr_mul_to(&level.b, g);
    g.neg_mut();
    *g -= &level.lin;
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
        self.hold_unset_targets(q)?;
        let state = self.evaluate(q)?;
        self.bounds.compute(&self.model, &self.limits, q, &self.prev, dt);
        self.last_q.copy_from_slice(q);
        self.last_dt = dt;
        self.following = q.iter().zip(&self.expected_q).all(|(a, b)| (a - b).abs() <= 1e-9 * (1.0 + a.abs()));
        if let Some(c) = &mut self.collision {
            c.fill(&self.model, &self.data, dt)?;
        }
        self.hard.fill(&self.model, &mut self.data, q, dt)?;
        let fixed = self.hard.fixed.count();
        if fixed > 0 {
            self.e[0].rows_mut(0, fixed).copy_from(&self.hard.fixed.e);
            self.f[0].rows_mut(0, fixed).copy_from(&self.hard.fixed.f);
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
        if fixed > 0 && !(self.verified && settled) && self.hard.fixed.residual(&self.x) > solve::FIXED_TOLERANCE {
            // the fixed frames are kept in every status: here the joint limits give way to them
            self.hold_fixed()?;
            status = ControlStatus::Infeasible;
        }
        let r = &mut self.result;
        r.q_dot.copy_from(&self.x);
        self.prev.copy_from_slice(self.x.as_slice());
        if self.model.has_one_value_joints() {
            for ((e, q), x) in self.expected_q.iter_mut().zip(q).zip(self.x.iter()) {
                *e = q + dt * x;
            }
        } else {
            for (v, x) in self.q_next_rates.iter_mut().zip(self.x.iter()) {
                *v = dt * x;
            }
            // rates too large to integrate: the next step is not taken as following this one
            if self.model.integrate_into(q, &self.q_next_rates, &mut self.expected_q).is_err() {
                self.expected_q.fill(f64::NAN);
            }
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
