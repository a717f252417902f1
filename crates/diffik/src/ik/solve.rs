//! The search: attempts of the chosen iteration from `q0` and then from
//! random configurations, within the iteration, restart and time budget.

use std::time::Instant;

use nalgebra::{DVector, Matrix6xX};

use super::error::{Evaluation, Task};
use super::limits::{self, Bound};
use super::lm::{self, lm_step};
use super::newton::newton_step;
use super::options::{IkMethod, IkOptions};
use super::result::{IkResult, IkStatus};
use super::target::check_target;
use super::transpose::transpose_step;
use crate::error::Result;
use crate::jacobian::Reference;
use crate::model::{FrameId, Rng};
use crate::spatial::SE3;
use crate::{Data, Model};

/// Iterations between clock reads (a read costs about a tenth of an iteration).
const CLOCK_EVERY: usize = 4;

/// Everything one solve touches, allocated once and reused by the attempts
/// (and by the items of a batch on one thread).
pub(crate) struct Workspace {
    data: Data,
    /// Scaled Jacobian `sqrt(W) A J`.
    jac: Matrix6xX<f64>,
    /// `jac` with the columns of joints held at a limit zeroed.
    jac_held: Matrix6xX<f64>,
    pub bounds: Vec<Bound>,
    q: Vec<f64>,
    q_new: Vec<f64>,
    dq: DVector<f64>,
    best_q: Vec<f64>,
    best: Option<Evaluation>,
    nearest_q: Vec<f64>,
}

impl Workspace {
    pub fn new(model: &Model) -> Self {
        let n = model.nq();
        Self {
            data: model.data(),
            jac: Matrix6xX::zeros(n),
            jac_held: Matrix6xX::zeros(n),
            bounds: limits::bounds(model),
            q: vec![0.0; n],
            q_new: vec![0.0; n],
            dq: DVector::zeros(n),
            best_q: vec![0.0; n],
            best: None,
            nearest_q: vec![0.0; n],
        }
    }
}

/// How one attempt ended.
struct Attempt {
    status: IkStatus,
    iterations: usize,
    evaluation: Evaluation,
}

/// A validated solve: the model, the frame and the options.
pub(crate) struct Solver<'a> {
    pub model: &'a Model,
    pub frame: FrameId,
    pub options: &'a IkOptions,
    moving: usize,
    acc: f64,
    rej: f64,
}

impl<'a> Solver<'a> {
    pub fn new(model: &'a Model, options: &'a IkOptions) -> Result<Self> {
        options.validate(model)?;
        let frame = options.target_frame(model);
        let env = |k: &str, d: f64| std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(d);
        Ok(Self {
            model,
            frame,
            options,
            moving: model.joints_moving(frame),
            acc: env("IK_ACC", lm::ACCEPT_FACTOR),
            rej: env("IK_REJ", lm::REJECT_FACTOR),
        })
    }

    /// The checked start of the search: `q0`, or the neutral configuration.
    pub fn start(&self, ws: &Workspace, q0: Option<&[f64]>, what: &str) -> Result<Vec<f64>> {
        match q0 {
            Some(q) => limits::check_q0(self.model, &ws.bounds, q, what),
            None => Ok(self.model.neutral().iter().zip(&ws.bounds).map(|(v, b)| b.project(*v)).collect()),
        }
    }

    #[inline]
    fn evaluate(&self, ws: &mut Workspace, task: &Task, use_new: bool) -> Evaluation {
        let q = if use_new { &ws.q_new } else { &ws.q };
        self.model.fk_joints(&mut ws.data, q, self.moving);
        task.evaluate(&self.model.frame_pose_unchecked(&ws.data, self.frame))
    }

    /// Jacobian at the configuration whose poses are in `ws.data`.
    #[inline]
    fn jacobian(&self, ws: &mut Workspace, task: &Task) {
        self.model.jacobian_from_poses(&mut ws.data, self.frame, Reference::World);
        task.scale_jacobian(&ws.data.jacobian, &mut ws.jac);
    }

    fn remember_best(ws: &mut Workspace, ev: &Evaluation) {
        if ws.best.is_none_or(|b| ev.energy < b.energy) {
            ws.best = Some(*ev);
            ws.best_q.copy_from_slice(&ws.q);
        }
    }

    /// The method's step into `ws.dq`. Joints at a limit whose step points
    /// out of it are held (their Jacobian columns zeroed) and the step is
    /// solved again for the others, so the projected step stays a descent
    /// direction instead of stalling against the limit.
    #[inline]
    fn step(&self, ws: &mut Workspace, task: &Task, ev: &Evaluation, lambda: f64) {
        self.raw_step(&ws.jac, task, ev, lambda, &mut ws.dq);
        if !self.pushes_out(ws) {
            return;
        }
        ws.jac_held.copy_from(&ws.jac);
        for _ in 0..ws.bounds.len() {
            for (i, b) in ws.bounds.iter().enumerate() {
                let d = ws.dq[i];
                if !b.wraps && ((ws.q[i] <= b.lower && d < 0.0) || (ws.q[i] >= b.upper && d > 0.0)) {
                    ws.jac_held.column_mut(i).fill(0.0);
                }
            }
            self.raw_step(&ws.jac_held, task, ev, lambda, &mut ws.dq);
            if !self.pushes_out(ws) {
                return;
            }
        }
    }

    #[inline]
    fn pushes_out(&self, ws: &Workspace) -> bool {
        ws.bounds.iter().enumerate().any(|(i, b)| {
            let d = ws.dq[i];
            !b.wraps && ((ws.q[i] <= b.lower && d < 0.0) || (ws.q[i] >= b.upper && d > 0.0))
        })
    }

    #[inline]
    fn raw_step(&self, jac: &Matrix6xX<f64>, task: &Task, ev: &Evaluation, lambda: f64, dq: &mut DVector<f64>) {
        match self.options.method {
            IkMethod::LevenbergMarquardt => lm_step(task, jac, &ev.e, lambda, dq),
            IkMethod::Newton => newton_step(task, jac, &ev.e, dq),
            IkMethod::Transpose => transpose_step(jac, &ev.e, dq),
        }
    }

    /// One attempt from `ws.q` (within the limits).
    fn attempt(&self, ws: &mut Workspace, task: &Task, deadline: Option<Instant>) -> Attempt {
        let o = self.options;
        let mut ev = self.evaluate(ws, task, false);
        Self::remember_best(ws, &ev);
        if task.converged(&ev) {
            return Attempt { status: IkStatus::Converged, iterations: 0, evaluation: ev };
        }
        self.jacobian(ws, task);
        let mut mu = o.damping;
        for it in 1..=o.max_iterations {
            let lambda = mu * ev.energy + o.damping_bias;
            self.step(ws, task, &ev, lambda);
            let mut scale = 1.0;
            if o.max_step.is_finite() {
                let longest = ws.dq.amax();
                if longest > o.max_step {
                    scale = o.max_step / longest;
                }
            }
            // Projected step: clamp to the limits; the step length is the move actually made.
            let mut step2 = 0.0;
            let mut finite = true;
            for (i, b) in ws.bounds.iter().enumerate() {
                let d = ws.dq[i] * scale;
                finite &= d.is_finite();
                let target = ws.q[i] + d;
                let moved = if b.wraps { d } else { target.clamp(b.lower, b.upper) - ws.q[i] };
                step2 += moved * moved;
                ws.q_new[i] = b.project(target);
            }
            if !finite {
                return Attempt { status: IkStatus::Stalled, iterations: it, evaluation: ev };
            }
            let short = step2.sqrt() < o.step_tolerance;
            let ev_new = self.evaluate(ws, task, true);
            if o.method == IkMethod::LevenbergMarquardt {
                if ev_new.energy < ev.energy {
                    mu = (mu * self.acc).max(lm::MU_MIN);
                } else {
                    mu = (mu * self.rej).min(lm::MU_MAX);
                    if short {
                        return Attempt { status: IkStatus::Stalled, iterations: it, evaluation: ev };
                    }
                    continue;
                }
            }
            std::mem::swap(&mut ws.q, &mut ws.q_new);
            ev = ev_new;
            Self::remember_best(ws, &ev);
            if task.converged(&ev) {
                return Attempt { status: IkStatus::Converged, iterations: it, evaluation: ev };
            }
            if short {
                return Attempt { status: IkStatus::Stalled, iterations: it, evaluation: ev };
            }
            if let Some(d) = deadline {
                if it % CLOCK_EVERY == 0 && Instant::now() >= d {
                    return Attempt { status: IkStatus::Timeout, iterations: it, evaluation: ev };
                }
            }
            self.jacobian(ws, task);
        }
        Attempt { status: IkStatus::MaxIterations, iterations: o.max_iterations, evaluation: ev }
    }

    /// The whole search for one target from a checked `start`, restarts
    /// drawn from `seed`.
    pub fn solve(&self, ws: &mut Workspace, target: &SE3, start: &[f64], seed: u64) -> IkResult {
        let t0 = Instant::now();
        let o = self.options;
        let deadline = o.max_time.map(|t| t0 + t);
        let task = Task::new(*target, o);
        let mut rng = Rng::new(seed);
        ws.best = None;
        let mut iterations = 0;
        let mut status = IkStatus::MaxIterations;
        let mut nearest: Option<(f64, Evaluation)> = None;
        let mut attempts = 0;
        for attempt in 0..=o.max_restarts {
            if attempt == 0 {
                ws.q.copy_from_slice(start);
            } else {
                limits::sample(&ws.bounds, &mut rng, &mut ws.q);
            }
            attempts = attempt + 1;
            let a = self.attempt(ws, &task, deadline);
            iterations += a.iterations;
            status = a.status;
            if a.status == IkStatus::Converged {
                if !o.prefer_nearest {
                    return self.result(&ws.q, a.evaluation, status, iterations, attempt, t0);
                }
                let d = limits::distance_squared(&ws.bounds, start, &ws.q);
                if nearest.is_none_or(|(best, _)| d < best) {
                    nearest = Some((d, a.evaluation));
                    ws.nearest_q.copy_from_slice(&ws.q);
                }
            }
            if status == IkStatus::Timeout || deadline.is_some_and(|d| Instant::now() >= d) {
                status = IkStatus::Timeout;
                break;
            }
        }
        if let Some((_, ev)) = nearest {
            return self.result(&ws.nearest_q, ev, IkStatus::Converged, iterations, attempts - 1, t0);
        }
        match ws.best {
            Some(ev) => self.result(&ws.best_q, ev, status, iterations, attempts - 1, t0),
            // Not reachable: the first attempt always evaluates its start.
            None => {
                let ev = self.evaluate(ws, &task, false);
                self.result(&ws.q, ev, status, iterations, attempts - 1, t0)
            }
        }
    }

    fn result(
        &self,
        q: &[f64],
        ev: Evaluation,
        status: IkStatus,
        iterations: usize,
        restarts: usize,
        t0: Instant,
    ) -> IkResult {
        IkResult {
            q: q.to_vec(),
            success: status.is_success(),
            status,
            position_error: ev.position_error,
            rotation_error: ev.rotation_error,
            iterations,
            restarts,
            elapsed: t0.elapsed(),
        }
    }
}

impl Model {
    /// Inverse kinematics: a configuration that puts `options.frame` (default:
    /// the tip) at `target` (a pose in the base frame).
    ///
    /// The search starts at `q0` (`nq` values within the limits; default the
    /// neutral configuration) and restarts from random configurations drawn
    /// from `options.seed` until it converges or the budget
    /// (`max_iterations` per attempt, `max_restarts`, `max_time`) is spent.
    /// Not converging is a status of the result, not an error: the result
    /// then holds the configuration with the smallest weighted error found.
    ///
    /// Errors: invalid options, a non-finite target or one whose rotation is
    /// not orthonormal within [`super::TARGET_ROTATION_TOLERANCE`], a `q0` of
    /// the wrong size, non-finite, or outside the limits by more than
    /// [`super::Q0_LIMIT_SLACK`].
    ///
    /// ```
    /// use diffik::{robots, ik::IkOptions};
    /// let robot = robots::panda()?;
    /// let mut data = robot.data();
    /// let goal = robot.fk(&mut data, &[0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])?;
    /// let r = robot.ik(&goal, None, &IkOptions::default())?;
    /// assert!(r.success && r.position_error <= 1e-6 && r.rotation_error <= 1e-6);
    /// assert!(robot.within_limits(&r.q));
    /// # Ok::<(), diffik::Error>(())
    /// ```
    pub fn ik(&self, target: &SE3, q0: Option<&[f64]>, options: &IkOptions) -> Result<IkResult> {
        let solver = Solver::new(self, options)?;
        let target = check_target(target, "target")?;
        let mut ws = Workspace::new(self);
        let start = solver.start(&ws, q0, "q0")?;
        Ok(solver.solve(&mut ws, &target, &start, options.seed))
    }
}
