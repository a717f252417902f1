//! A receding-horizon kinematic MPC: the joint rates of the next `N` steps
//! that best follow the reference over the horizon within every limit at
//! every step, one dense QP per control step on [`crate::qp`]; the first
//! rates are applied, the rest start the next step's plan.
//!
//! The model is the QP controller's own: joint rates `u_k` are the inputs
//! and `q_{k+1} = q_k + dt u_k`. With rates as variables the acceleration
//! limits are linear difference bounds `|u_k - u_{k-1}| <= a dt` (`u_{-1}`
//! the rates applied last), the position limits are linear rows
//! `lower <= q_0 + dt sum_{j<k} u_j <= upper`, and the problem stays a QP.
//! Condensed (the `q_k` eliminated), the variables are `u_0 .. u_{N-1}`:
//!
//! ```text
//! minimise    sum_{k=1..N} w_k sum_tasks 1/2 |A_k (q_k - qbar_k) - b_k|^2
//!             + input_cost/2 sum_k |u_k|^2 + rate_cost/2 sum_k |u_k - u_{k-1}|^2
//!             + clearance_cost/2 sum_k sum_pairs (influence - d_k - J_d,k (q_k - qbar_k))^2
//! subject to  |u_k| <= v, |u_0 - u_{-1}| <= a dt          (box)
//!             lower <= q_k <= upper, |u_k - u_{k-1}| <= a dt  (rows)
//!             d_k + J_d,k (q_k - qbar_k) >= d_s            (collision rows, pairs within influence)
//! ```
//!
//! The tasks are the QP controller's [`QpTask`]s, filled by the same code
//! at each predicted configuration `qbar_k` as position-level residuals
//! (gain 1, no feedforward): the first frame task's rows are `J_k (q_k -
//! qbar_k) ~ e_k`, the error to the reference at `t + k dt`, and a posture
//! task's `q_k - q_ref`. `w_k = 1`, and `w_N` is the terminal weight. The
//! clearance cost (off by default) is over the pairs within the collision
//! limit's influence distance at each predicted configuration: it pushes
//! the plan away from an obstacle as soon as any step of the horizon comes
//! near it, where the hard rows only bind at the safety distance.
//!
//! The nonlinear tip pose is linearised along the previous plan shifted by
//! one step (real-time iteration: one QP per control step); with
//! `iterations > 1` it is linearised again around each new plan
//! (sequential QP), and [`MpcController::refine`] adds one such iteration
//! to the last step.

mod checked;
mod condense;
mod options;
mod stages;
mod step;

pub use options::{
    MpcOptions, MpcPlan, MpcQp, MpcSolver, BANDED_FROM, DEFAULT_HORIZON, DEFAULT_MPC_DT, MAX_HORIZON,
    MAX_ITERATIONS_CAP, REAL_TIME_MAX_ITERATIONS,
};

use std::sync::Arc;

use nalgebra::{DVector, Matrix6xX, Vector3, Vector6};

use super::collision_limit::CollisionRows;
use super::limits::{Bounds, QpLimit};
use super::qp::{QpController, QpOptions, DEFAULT_QP_DAMPING};
use super::qp_tasks::{ControlledRows, QpTask, TaskScratch};
use super::result::{check_dt, ActiveConstraint, ConstraintKind, ControlResult, ControlStatus, Controller};
use super::waypoints::Timed;
use crate::dense::ipm::IpmStatus;
use crate::error::{Error, Result};
use crate::qp::{QpProblem, QpStatus, QpWorkspace, Side};
use crate::spatial::{exp_so3, SE3};
use crate::{FrameId, Model, Reference};

/// Most memory the condensed problem and its solver may take (bytes).
const MAX_BYTES: f64 = 1024.0 * 1024.0 * 1024.0;

/// Penalty of the elastic fallback's slacks (as in the QP controller).
const ELASTIC_RHO: f64 = 1e8;

/// Largest condensed problem (variables plus rows) the elastic fallback is
/// tried on: it adds a variable per row, so its cost grows with the cube of
/// that sum (about 0.1 s at 600 on this machine's cores). Beyond, an
/// infeasible step takes the clamped shifted plan at once, and a step the
/// band solver cannot solve does not go to the dense solver.
const MAX_ELASTIC_SIZE: usize = 600;

/// Where the reference comes from.
#[derive(Clone)]
enum Source {
    /// The target of [`Controller::set_target`], moved on with its twist.
    Target { pose: SE3, twist: Vector6<f64> },
    /// A trajectory sampled at `clock + k dt`.
    Timed { trajectory: Arc<dyn Timed + Send>, clock: f64 },
}

/// The MPC controller: options, the condensed problem and the plan.
#[derive(Clone)]
pub struct MpcController {
    model: Arc<Model>,
    horizon: usize,
    dt: f64,
    frame: FrameId,
    costs: condense::Costs,
    iterations: usize,
    /// Most band-solver iterations a step may take ([`MpcOptions::max_iterations`]; `usize::MAX` for none).
    max_iterations: usize,
    /// Whether the last step stopped at `max_iterations`, and whether a QP of it was solved.
    capped: bool,
    solved: bool,
    /// The velocity and acceleration limits, for the first step's box.
    box_limits: Vec<QpLimit>,
    /// Speed limit per joint (inf for none).
    vmax: Vec<f64>,
    has_position: bool,
    source: Source,
    /// What both formulations fill from: data, tasks, references, collision rows.
    fill: condense::FillState,
    problem: condense::Condensed,
    /// The same problem in the predicted configurations (band solver), if chosen.
    stages: Option<stages::Stages>,
    /// Whether the last QP was solved by the band solver.
    banded: bool,
    bounds0: Bounds,
    min_distance: f64,
    /// The dense solver's workspace, made when the dense form is first
    /// solved (with the band solver, only when it falls back): with many
    /// collision pairs it is the largest part of the controller.
    solver: Option<Box<QpWorkspace>>,
    solver_rows: usize,
    /// The plan (N n) and the one the problem is linearised around.
    plan: DVector<f64>,
    ubar: DVector<f64>,
    /// The one-step QP with the same tasks and limits that leads out of a
    /// collision the plan cannot; made when first needed.
    escape: Option<Box<QpController>>,
    x: DVector<f64>,
    have_plan: bool,
    /// The rates applied last (`u_{-1}`).
    prev: Vec<f64>,
    /// The last step's measured `q`, its `u_{-1}` and its time, for `refine`.
    last_q: Vec<f64>,
    last_prev: Vec<f64>,
    last_t: f64,
    j0: Matrix6xX<f64>,
    controlled: ControlledRows,
    result: ControlResult,
    /// QP solves of the last step, and their total active-set iterations.
    solves: usize,
    qp_iterations: usize,
}

impl std::fmt::Debug for MpcController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MpcController")
            .field("horizon", &self.horizon)
            .field("dt", &self.dt)
            .field("tasks", &self.fill.tasks)
            .field("iterations", &self.iterations)
            .finish_non_exhaustive()
    }
}

impl MpcController {
    /// A controller for `model` with `options` (checked here).
    pub fn new(model: Arc<Model>, options: MpcOptions) -> Result<Self> {
        let n = model.nv();
        let big = options.horizon.checked_mul(n.max(1)).filter(|_| options.horizon <= MAX_HORIZON);
        let nn = match big {
            Some(v) if options.horizon >= 1 => v,
            _ => {
                return Err(Error::invalid(
                    "horizon",
                    format!("the horizon must have 1 to {MAX_HORIZON} steps, got {}", options.horizon),
                ))
            }
        };
        let checked::Checked { tasks, frame, vmax, amax, has_position, box_limits } = checked::check(&model, &options)?;
        // the first step's box also keeps the position limits with the braking bound (limits.rs): the rates
        // applied are safe whatever the rest of the plan does, also when the elastic mode breaks its rows
        let mut box_limits = box_limits;
        if has_position {
            box_limits.push(QpLimit::Position { gain: 1.0 });
        }
        let collision = options.collision.map(|c| CollisionRows::new(&model, c)).transpose()?;
        if let Some(c) = &collision {
            c.limit.check_dt(options.dt)?;
        }
        let pairs = collision.as_ref().map_or(0, |c| c.max_rows());
        let obstacles = collision.as_ref().map_or(0, |c| c.limit.collision.obstacles().len());
        let rows: usize = tasks.iter().map(|t| t.rows(n)).sum();
        let m = condense::Condensed::rows(n, options.horizon, has_position, amax.is_some(), pairs);
        let (nf, mf) = (nn as f64, m as f64);
        let bytes = 8.0 * (2.0 * (nf + mf) * (nf + mf) + 3.0 * nf * nf + mf * nf);
        if bytes > MAX_BYTES {
            return Err(Error::invalid(
                "horizon",
                format!(
                    "a horizon of {} steps with {n} joints and {m} constraint rows needs about {:.0} MB; use a shorter \
                     horizon or fewer collision pairs",
                    options.horizon,
                    bytes / 1e6
                ),
            ));
        }
        let problem =
            condense::Condensed::new(&model, options.horizon, options.dt, has_position, amax.as_deref(), pairs, rows);
        let solver_rows = problem.c.nrows();
        let banded = match options.solver {
            MpcSolver::Auto => options.horizon >= BANDED_FROM,
            MpcSolver::Banded => true,
            MpcSolver::Dense => false,
        };
        let stages = banded.then(|| {
            let limits = stages::Limits { position: has_position, vmax: &vmax, amax: amax.as_deref() };
            stages::Stages::new(&model, options.horizon, options.dt, limits, pairs, rows)
        });
        let result = ControlResult::new(n);
        let controlled = ControlledRows::new(&tasks, n);
        Ok(Self {
            horizon: options.horizon,
            dt: options.dt,
            frame,
            costs: condense::Costs {
                input: options.input_cost,
                rate: options.rate_cost,
                terminal: options.terminal_weight,
                clearance: options.clearance_cost,
            },
            iterations: options.iterations,
            max_iterations: options.max_iterations.unwrap_or(usize::MAX),
            capped: false,
            solved: false,
            box_limits,
            vmax,
            has_position,
            source: Source::Target {
                pose: model.fk_frame(&mut model.data(), &model.neutral(), frame)?,
                twist: Vector6::zeros(),
            },
            fill: condense::FillState {
                data: model.data(),
                scratch: TaskScratch::new(n),
                tasks,
                refs: vec![SE3::identity(); options.horizon + 1],
                collision,
                obstacle_velocity: vec![Vector3::zeros(); obstacles],
                obstacle_now: vec![Vector3::zeros(); obstacles],
            },
            problem,
            stages,
            banded: false,
            bounds0: Bounds::new(n),
            min_distance: f64::INFINITY,
            solver: None,
            solver_rows,
            plan: DVector::zeros(nn),
            ubar: DVector::zeros(nn),
            escape: None,
            x: DVector::zeros(nn),
            have_plan: false,
            prev: vec![0.0; n],
            last_q: model.neutral(),
            last_prev: vec![0.0; n],
            last_t: 0.0,
            j0: Matrix6xX::zeros(n),
            controlled,
            result,
            solves: 0,
            qp_iterations: 0,
            model,
        })
    }

    /// The model's default controller ([`MpcOptions::defaults`]).
    pub fn with_defaults(model: Arc<Model>) -> Result<Self> {
        let options = MpcOptions::defaults(&model)?;
        Self::new(model, options)
    }

    /// Steps of the horizon.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Step of the horizon (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Follow `trajectory` from time `t0` (s): step `k` of the horizon is
    /// its sample at `t + k dt`, and `t` advances by the control period at
    /// each step; [`Controller::set_target`] is then ignored until
    /// [`MpcController::clear_reference`].
    pub fn set_reference(&mut self, trajectory: Arc<dyn Timed + Send>, t0: f64) -> Result<()> {
        crate::error::check_finite("t0", &[t0])?;
        self.source = Source::Timed { trajectory, clock: t0 };
        Ok(())
    }

    /// Back to the target of [`Controller::set_target`] (held where the
    /// trajectory's reference was last).
    pub fn clear_reference(&mut self) {
        if let Source::Timed { .. } = self.source {
            self.source = Source::Target { pose: self.fill.refs[0], twist: Vector6::zeros() };
        }
    }

    /// Sets the target pose of frame task `k` (in the order given). Task 0
    /// follows the reference ([`Controller::set_target`] or the trajectory
    /// of [`MpcController::set_reference`]): its target is set as
    /// `set_target` would. The others hold their target over the horizon
    /// (a twist for them is refused).
    pub fn set_task_target(&mut self, k: usize, pose: SE3, twist: Vector6<f64>) -> Result<()> {
        crate::error::check_finite("task twist", twist.as_slice())?;
        if k == 0 {
            let count = self.fill.tasks.iter().filter(|t| matches!(t, QpTask::Frame { .. })).count();
            if count == 0 {
                return Err(Error::invalid("task", "this MPC has no frame task"));
            }
            self.set_target(pose, twist);
            return Ok(());
        }
        if twist.iter().any(|v| *v != 0.0) {
            return Err(Error::invalid(
                "twist",
                format!(
                    "frame task {k} of an MPC holds its target over the horizon; give no twist (only task 0 moves)"
                ),
            ));
        }
        let frames = self.fill.tasks.iter_mut().filter_map(|t| match t {
            QpTask::Frame { task, .. } => Some(task),
            _ => None,
        });
        super::qp::set_frame_target(frames, k, pose, twist)
    }

    /// Sets the rates the acceleration limits start from (zero at first).
    pub fn set_previous_rates(&mut self, q_dot: &[f64]) -> Result<()> {
        crate::error::check_vector("previous rates", q_dot, self.model.nv())?;
        self.prev.copy_from_slice(q_dot);
        Ok(())
    }

    /// Forgets the plan: the next step is linearised at rest.
    pub fn reset(&mut self) {
        self.have_plan = false;
        self.plan.fill(0.0);
    }

    /// The collision model of the collision limit, to move its obstacles
    /// between steps; `None` without one.
    pub fn collision_mut(&mut self) -> Option<&mut crate::collision::CollisionModel> {
        self.fill.collision.as_mut().map(|c| &mut c.limit.collision)
    }

    /// Predicts obstacle `name` of the collision limit moving at the
    /// constant velocity `v` (m/s, base frame) over the horizon, from the
    /// pose it has at each step (move it with [`MpcController::collision_mut`]).
    pub fn set_obstacle_velocity(&mut self, name: &str, v: Vector3<f64>) -> Result<()> {
        crate::error::check_finite("obstacle velocity", v.as_slice())?;
        let Some(rows) = &self.fill.collision else {
            return Err(Error::invalid("obstacle", "this MPC has no collision limit"));
        };
        let index = rows.limit.collision.obstacle_id(name)?;
        if let Some(slot) = self.fill.obstacle_velocity.get_mut(index) {
            *slot = v;
            Ok(())
        } else {
            Err(Error::invalid("obstacle", "obstacles added after the MPC was built are not in its collision limit"))
        }
    }

    /// The smallest distance the last step's collision queries found over
    /// the predicted configurations (m; infinity without a collision limit).
    pub fn min_distance(&self) -> f64 {
        self.min_distance
    }

    /// The solver that answered the last step: [`MpcSolver::Dense`] also when
    /// the band solver was chosen but could not solve it (the fallback).
    pub fn last_solver(&self) -> MpcSolver {
        if self.banded {
            MpcSolver::Banded
        } else {
            MpcSolver::Dense
        }
    }

    /// The last step's QP and solution ([`MpcQp`]) when the band solver
    /// answered it; `None` otherwise.
    pub fn last_qp(&self) -> Option<MpcQp> {
        self.stages.as_ref().filter(|_| self.banded).map(stages::Stages::export)
    }

    /// QP solves of the last step and their iterations (active-set or interior-point).
    pub fn solver_iterations(&self) -> (usize, usize) {
        (self.solves, self.qp_iterations)
    }

    /// Whether the last step stopped at [`MpcOptions::max_iterations`]
    /// (its status is then [`ControlStatus::IterationLimit`], or
    /// [`ControlStatus::Infeasible`] where an acceleration limit also gave way).
    pub fn capped(&self) -> bool {
        self.capped
    }

    /// The cap on a step's band-solver iterations (`None`: none).
    pub fn max_iterations(&self) -> Option<usize> {
        (self.max_iterations != usize::MAX).then_some(self.max_iterations)
    }

    /// Sets the cap on a step's band-solver iterations (1 to
    /// [`MAX_ITERATIONS_CAP`], or `None`), as [`MpcOptions::max_iterations`].
    pub fn set_max_iterations(&mut self, cap: Option<usize>) -> Result<()> {
        if let Some(cap) = cap {
            checked::check_cap(cap)?;
        }
        self.max_iterations = cap.unwrap_or(usize::MAX);
        Ok(())
    }

    /// The plan of the last step (forward kinematics at each `q_k`).
    pub fn plan(&self) -> Result<MpcPlan> {
        let (n, big_n) = (self.model.nv(), self.horizon);
        let mut q = Vec::with_capacity((big_n + 1) * n);
        q.extend_from_slice(&self.last_q);
        for k in 0..big_n {
            for i in 0..n {
                let next = q[k * n + i] + self.dt * self.plan[k * n + i];
                q.push(next);
            }
        }
        let mut data = self.model.data();
        let mut tip = Vec::with_capacity(big_n + 1);
        for k in 0..=big_n {
            tip.push(self.model.fk_frame(&mut data, &q[k * n..k * n + n], self.frame)?.translation);
        }
        Ok(MpcPlan { dt: self.dt, nv: n, q, u: self.plan.as_slice().to_vec(), tip })
    }

    /// One more QP on the last step's problem (same `q`, time and previous
    /// rates), linearised around the current plan: repeated, the real-time
    /// iteration converges to the SQP solution of that problem.
    pub fn refine(&mut self) -> Result<&ControlResult> {
        self.ubar.copy_from(&self.plan);
        self.run(1, true, false)?;
        Ok(&self.result)
    }

    /// The reference at `t + k dt` for `k = 0 ..= N`.
    fn references(&mut self, t: f64) -> Result<()> {
        match &self.source {
            Source::Target { pose, twist } => {
                let (v, w) = (twist.fixed_rows::<3>(0).into_owned(), twist.fixed_rows::<3>(3).into_owned());
                for (k, r) in self.fill.refs.iter_mut().enumerate() {
                    let s = k as f64 * self.dt;
                    *r = SE3::new(exp_so3(&(w * s)) * pose.rotation, pose.translation + v * s);
                }
            }
            Source::Timed { trajectory, .. } => {
                for (k, r) in self.fill.refs.iter_mut().enumerate() {
                    *r = trajectory.sample(t + k as f64 * self.dt)?.pose;
                }
            }
        }
        Ok(())
    }

    /// Points the first frame task at `pose`.
    fn aim(&mut self, pose: SE3) {
        for t in &mut self.fill.tasks {
            if let QpTask::Frame { task, .. } = t {
                task.target = pose;
                return;
            }
        }
    }
}

impl MpcController {
    /// Takes `original`'s plan, previous rates and clock (not its solver's
    /// warm start nor its chatter state), so that the next step is
    /// linearised where `original`'s is: two controllers of the same
    /// problem with different solvers then solve the same QP. A batch
    /// ([`step_batch`](super::step_batch)) needs no such reset: each row
    /// keeps its own controller.
    pub fn reset_from(&mut self, original: &Self) {
        self.plan.copy_from(&original.plan);
        self.have_plan = original.have_plan;
        self.prev.copy_from_slice(&original.prev);
        if let (Source::Timed { clock, .. }, Source::Timed { clock: from, .. }) = (&mut self.source, &original.source) {
            *clock = *from;
        }
    }
}

impl Controller for MpcController {
    fn model(&self) -> &Model {
        &self.model
    }

    /// The target pose and twist: the reference at `t + k dt` is the pose
    /// moved on with the twist (constant), unless a trajectory is set.
    fn set_target(&mut self, pose: SE3, twist: Vector6<f64>) {
        if let Source::Target { .. } = self.source {
            self.source = Source::Target { pose, twist };
        }
    }

    fn compute(&mut self, q: &[f64], dt: f64, analyse: bool) -> Result<&ControlResult> {
        check_dt(dt)?;
        // the plan's limits hold at its own steps: stepped at another period, the applied rates would
        // change (accelerate) up to `self.dt / dt` times faster than the acceleration limit allows
        if (dt - self.dt).abs() > 1e-9 * self.dt {
            return Err(Error::invalid(
                "dt",
                format!(
                    "this MPC was built with dt={} s (the step of its horizon) and is stepped with dt={} s; build \
                     it with the control period (MPC(..., dt={}) in Python, MpcOptions::dt in Rust) and step it \
                     at that period",
                    crate::error::readable(self.dt),
                    crate::error::readable(dt),
                    crate::error::readable(dt)
                ),
            ));
        }
        self.model.check_configuration(q)?;
        let n = self.model.nv();
        // linearise along the previous plan shifted by one step (at rest, or the last rates, at first)
        if self.have_plan {
            let len = self.plan.len();
            self.ubar.rows_mut(0, len - n).copy_from(&self.plan.rows(n, len - n));
            let last = self.plan.rows(len - n, n).into_owned();
            self.ubar.rows_mut(len - n, n).copy_from(&last);
        } else {
            for k in 0..self.horizon {
                self.ubar.rows_mut(k * n, n).copy_from_slice(&self.prev);
            }
        }
        self.last_q.copy_from_slice(q);
        self.last_prev.copy_from_slice(&self.prev);
        self.last_t = match &self.source {
            Source::Timed { clock, .. } => *clock,
            Source::Target { .. } => 0.0,
        };
        self.run(self.iterations, analyse, true)?;
        if let Source::Timed { clock, .. } = &mut self.source {
            *clock += dt;
        }
        Ok(&self.result)
    }
}
