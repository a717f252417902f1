//! The search: attempts of the chosen iteration from `q0` (or, none given,
//! from the pose library's entry nearest the target) and then from the
//! restarts' starts, within the iteration, restart and time budget. Its
//! entry points are in `solver.rs`.

use std::sync::Arc;
use std::time::Instant;

use super::collision::{CollisionState, IkCollision, BLOCKED_BAND};
use super::fk::{self, Trig};
use super::limits::{self, Bound};
use super::objective::{self, Distinct, IkObjective, MERGE_TOLERANCE};
use super::options::{IkMethod, IkOptions, STALL_WINDOW_MAX};
use super::pose_library::PoseLibraries;
use super::restart::{Restarts, SeedQuery};
use super::result::{IkResult, IkStatus};
use super::step::{next_mu, Step, StepBuffers, StepStart};
use super::task::{Evaluation, Task};
use crate::error::{Error, Result};
use crate::jacobian::Reference;
use crate::model::{FrameId, Rng};
use crate::spatial::SE3;
use crate::{Data, Model};

/// Iterations between clock reads (a read costs about a tenth of an iteration).
const CLOCK_EVERY: usize = 4;

/// Stall detection ends only the first this many attempts of a solve; the
/// later ones run to `max_iterations`, for targets (near a singularity, say)
/// that every start reaches only slowly.
const STALL_ATTEMPTS: usize = 20;

/// Most polishing steps after convergence.
const POLISH_STEPS: usize = 2;

/// Polishing stops below this error energy (an error near 1e-9, a
/// thousandth of the default tolerances; one step from the tolerance gets
/// there nearly always).
const POLISHED_ENERGY: f64 = 1e-18;

/// With stall detection on, this many rejected Levenberg-Marquardt steps in
/// a row (the damping grown by `4^5`) end the attempt as stalled.
const MAX_REJECTIONS: usize = 5;

/// The start of a search: the caller's `q0`, or, when none was given, the
/// neutral configuration, which a search for the first solution replaces by
/// the pose library's entry nearest the target (the objectives keep it: it
/// is the configuration `"nearest"` measures from).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Start<'a> {
    pub q: &'a [f64],
    pub given: bool,
}

/// Everything one solve touches, allocated once and reused by the attempts
/// (and by the items of a batch on one thread).
pub(crate) struct Workspace {
    data: Data,
    step: StepBuffers,
    pub bounds: Vec<Bound>,
    q: Vec<f64>,
    q_new: Vec<f64>,
    /// Sines and cosines of the angular joints at `q` and `q_new`.
    trig: Trig,
    trig_new: Trig,
    /// The start of the search (the pull of `prefer_nearest`).
    anchor: Vec<f64>,
    best_q: Vec<f64>,
    best: Option<Evaluation>,
    /// Collision-free IK's queries, rows and QP (made at the first such solve).
    collision: Option<CollisionState>,
    /// Whether this attempt measures the collision pairs at every evaluation
    /// and holds its steps to their rows (from the first converged pose in
    /// collision on; see [`Solver::finished`]).
    constrained: bool,
    restarts: Restarts,
}

impl Workspace {
    /// A workspace for solves on `model`, its restarts drawing on `libraries`
    /// (the model's: see [`PoseLibraries`]).
    pub fn new(model: &Model, libraries: Arc<PoseLibraries>) -> Self {
        let n = model.nq();
        Self {
            data: model.data(),
            step: StepBuffers::new(n),
            bounds: limits::bounds(model),
            q: vec![0.0; n],
            q_new: vec![0.0; n],
            trig: Trig::new(n),
            trig_new: Trig::new(n),
            anchor: vec![0.0; n],
            best_q: vec![0.0; n],
            best: None,
            collision: None,
            constrained: false,
            restarts: Restarts::new(libraries),
        }
    }
}

/// Which configuration an evaluation poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Trial {
    /// `ws.q`, its sines and cosines computed afresh.
    Current,
    /// `ws.q_new`, its sines and cosines carried from those of `ws.q`.
    Carried,
    /// `ws.q_new`, its sines and cosines computed afresh.
    Exact,
}

/// How one attempt ended.
struct Attempt {
    status: IkStatus,
    iterations: usize,
    evaluation: Evaluation,
}

/// What a solve knows of the chain, worked out once from the model and the options.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chain {
    pub frame: FrameId,
    /// Joints that move the placed frame.
    moving: usize,
    /// Joints whose poses each evaluation computes: the moving ones, or all
    /// with a collision model (its geometry may hang beyond the frame).
    posed: usize,
    /// Whether any joint has limits that a step can run into.
    blocking: bool,
    /// What restarts ask the pose library.
    seeds: Option<SeedQuery>,
}

impl Chain {
    /// Validates `options` against `model`.
    pub fn new(model: &Model, options: &IkOptions) -> Result<Self> {
        if !model.has_one_value_joints() {
            // a floating base alone reaches any pose: what a whole robot's
            // IK needs is several frames, some held (the targets solver)
            model.require_one_value_joints("the single-frame IK solver").map_err(|e| match e {
                Error::InvalidParameter { name, reason } => Error::InvalidParameter {
                    name,
                    reason: format!(
                        "{reason}; for a whole robot give several frames at once, some held where they are: \
                         ik(robot, targets={{frame: pose}}, fixed=[frames]) in Python, Model::ik_targets in Rust"
                    ),
                },
                other => other,
            })?;
        }
        options.validate(model)?;
        let frame = options.target_frame(model);
        let moving = model.joints_moving(frame);
        let posed = if options.collision.is_some() { model.nq() } else { moving };
        let blocking = model.joints().iter().any(|j| limits::bound(j).blocks());
        let seeds = SeedQuery::new(model, frame, options);
        Ok(Self { frame, moving, posed, blocking, seeds })
    }
}

/// A validated solve: the model, the chain and the options.
pub(crate) struct Solver<'a> {
    pub model: &'a Model,
    pub options: &'a IkOptions,
    pub chain: Chain,
    collision: Option<&'a IkCollision>,
}

impl<'a> Solver<'a> {
    pub fn new(model: &'a Model, options: &'a IkOptions) -> Result<Self> {
        Ok(Self::with_chain(model, options, Chain::new(model, options)?))
    }

    /// A solver from a chain validated earlier for the same model and options.
    pub fn with_chain(model: &'a Model, options: &'a IkOptions, chain: Chain) -> Self {
        Self { model, options, chain, collision: options.collision.as_ref() }
    }

    /// The checked start of the search: `q0`, or the neutral configuration
    /// (see [`Start`]).
    pub fn start(&self, ws: &Workspace, q0: Option<&[f64]>, what: &str) -> Result<Vec<f64>> {
        match q0 {
            Some(q) => limits::check_q0(self.model, &ws.bounds, q, what),
            None => Ok(self.model.neutral().iter().zip(&ws.bounds).map(|(v, b)| b.project(*v)).collect()),
        }
    }

    /// Forward kinematics of `ws.q` (sines and cosines computed afresh) or
    /// of `ws.q_new` (carried from those of `ws.q`), and the error there
    /// (with the collision query, when there is a collision model).
    #[inline]
    fn evaluate(&self, ws: &mut Workspace, task: &Task, use_new: bool) -> Evaluation {
        self.evaluate_at(ws, task, if use_new { Trial::Carried } else { Trial::Current })
    }

    /// [`evaluate`](Self::evaluate) at `ws.q` or `ws.q_new`, the sines and
    /// cosines of `ws.q_new` carried or computed afresh.
    #[inline]
    fn evaluate_at(&self, ws: &mut Workspace, task: &Task, at: Trial) -> Evaluation {
        let Workspace { data, q, q_new, trig, trig_new, .. } = ws;
        let posed = self.chain.posed;
        if at == Trial::Exact {
            trig_new.exact(self.model, q_new, posed);
            fk::joint_poses(self.model, data, q_new, trig_new, posed);
        } else if at == Trial::Carried {
            trig_new.step(self.model, trig, q, q_new, posed);
            fk::joint_poses(self.model, data, q_new, trig_new, posed);
        } else {
            trig.exact(self.model, q, posed);
            fk::joint_poses(self.model, data, q, trig, posed);
        }
        let mut ev = task.evaluate(&self.model.frame_pose_unchecked(data, self.chain.frame));
        if let (Some(c), Some(state), true) = (self.collision, ws.collision.as_mut(), ws.constrained) {
            ev.clearance = state.query(c, self.model, &ws.data, at != Trial::Current);
        }
        ev
    }

    /// Whether the converged `ev` at `ws.q` is a success. Without a collision
    /// model, yes. With one, an attempt runs unconstrained until it first
    /// converges (an IK solution need not be reached without collision on
    /// the way, and most are clear): the pairs are measured there, and a
    /// clear pose is a success. A pose in collision turns the constraints on
    /// for the rest of the attempt: from then on every evaluation measures
    /// the pairs and every step keeps their linearised distances, which
    /// pushes the arm out while it holds the target.
    fn finished(&self, ws: &mut Workspace, task: &Task, ev: &mut Evaluation) -> bool {
        if !Self::done(task, ev) {
            return false;
        }
        if self.collision.is_none() || ws.constrained {
            return true;
        }
        ws.constrained = true;
        *ev = self.evaluate(ws, task, false);
        Self::remember_best(ws, ev);
        if Self::done(task, ev) {
            return true;
        }
        self.jacobian(ws, task, ev);
        false
    }

    /// `ws.q_new` becomes the current configuration.
    #[inline]
    fn accept(ws: &mut Workspace) {
        std::mem::swap(&mut ws.q, &mut ws.q_new);
        std::mem::swap(&mut ws.trig, &mut ws.trig_new);
        if let Some(state) = ws.collision.as_mut() {
            state.accept();
        }
    }

    /// A success: within the tolerances and, with a collision model, clear of `min_distance`.
    #[inline]
    fn done(task: &Task, ev: &Evaluation) -> bool {
        task.converged(ev) && ev.violation() <= 0.0
    }

    /// Whether the trial `new` improves on `old`: a smaller violation, or
    /// the same and a smaller error energy (without a collision model: a
    /// smaller energy).
    #[inline]
    fn improves(new: &Evaluation, old: &Evaluation) -> bool {
        let (n, o) = (new.violation(), old.violation());
        n < o || (n <= o && new.energy < old.energy)
    }

    /// The evaluation of a converged `ws.q` with its sines and cosines
    /// computed afresh (when they were carried), so that the reported errors
    /// and the convergence test owe nothing to the carried rounding.
    #[inline]
    fn settle(&self, ws: &mut Workspace, task: &Task, ev: Evaluation) -> Evaluation {
        if ws.trig.age == 0 {
            return ev;
        }
        let exact = self.evaluate(ws, task, false);
        Self::remember_best(ws, &exact);
        exact
    }

    /// Jacobian (and the collision rows) at the configuration whose poses
    /// are in `ws.data`.
    #[inline]
    fn jacobian(&self, ws: &mut Workspace, task: &Task, ev: &Evaluation) {
        if task.unscaled() {
            // The world Jacobian is the step's: made in place.
            self.model.jacobian_of_poses(&ws.data.joint_poses, self.chain.frame, Reference::World, &mut ws.step.jac);
        } else {
            self.model.jacobian_from_poses(&mut ws.data, self.chain.frame, Reference::World);
            task.scale_jacobian(&ws.data.jacobian, ev, &mut ws.step.jac);
        }
        self.stepper().new_jacobian(&mut ws.step, task);
        if let (Some(c), Some(state), true) = (self.collision, ws.collision.as_mut(), ws.constrained) {
            state.linearise(c, self.model, &ws.data);
        }
    }

    #[inline]
    fn stepper(&self) -> Step<'a> {
        Step { options: self.options, moving: self.chain.moving, blocking: self.chain.blocking }
    }

    /// The method's step from `ws.q` into `ws.step.dq` ([`Step::compute`]),
    /// held to the collision rows when there are any.
    #[inline]
    fn step(&self, ws: &mut Workspace, task: &Task, ev: &Evaluation, lambda: f64) {
        let at = StepStart { bounds: &ws.bounds, q: &ws.q, anchor: &ws.anchor };
        self.stepper().compute(&mut ws.step, at, task, ev, lambda);
        if let (Some(_), Some(state), true) = (self.collision, ws.collision.as_mut(), ws.constrained) {
            state.constrain(&ws.step.jac, &ev.e, lambda, &ws.bounds, &ws.q, self.options.max_step, &mut ws.step.dq);
        }
    }

    #[inline]
    fn remember_best(ws: &mut Workspace, ev: &Evaluation) {
        // The pose nearest the target, in collision or not: when no attempt
        // succeeds, its clearance tells whether collisions are what stood in the way.
        if ws.best.is_none_or(|b| ev.energy < b.energy) {
            ws.best = Some(*ev);
            ws.best_q.copy_from_slice(&ws.q);
        }
    }

    /// `ws.q_new` = `ws.q + scale dq` projected into the limits. Returns the
    /// length of the move actually made (the wrap of a continuous joint
    /// counts as its step), or `None` when the step is not finite.
    #[inline]
    fn take_step(ws: &mut Workspace, max_step: f64) -> Option<f64> {
        let mut scale = 1.0;
        if max_step.is_finite() {
            let longest = ws.step.dq.as_slice().iter().fold(0.0, |m: f64, d| m.max(d.abs()));
            if longest > max_step {
                scale = max_step / longest;
            }
        }
        let mut step2 = 0.0;
        let mut finite = true;
        for ((b, (&q, q_new)), &d) in
            ws.bounds.iter().zip(ws.q.iter().zip(ws.q_new.iter_mut())).zip(ws.step.dq.as_slice())
        {
            let d = d * scale;
            finite &= d.is_finite();
            let target = q + d;
            let moved = if b.blocks() {
                // `project` of a joint that blocks is this clamp.
                let clamped = target.clamp(b.lower, b.upper);
                *q_new = clamped;
                clamped - q
            } else {
                *q_new = b.project(target);
                d
            };
            step2 += moved * moved;
        }
        finite.then(|| step2.sqrt())
    }

    /// One attempt from `ws.q` (within the limits).
    fn attempt(&self, ws: &mut Workspace, task: &Task, deadline: Option<Instant>, detect_stalls: bool) -> Attempt {
        let o = self.options;
        ws.constrained = false;
        if let Some(state) = ws.collision.as_mut() {
            state.restart();
        }
        let lm = o.method == IkMethod::LevenbergMarquardt;
        let mut ev = self.evaluate(ws, task, false);
        Self::remember_best(ws, &ev);
        if Self::done(task, &ev) {
            if o.polish {
                self.polish(ws, task, &mut ev);
            }
            ev = self.settle(ws, task, ev);
            if self.finished(ws, task, &mut ev) {
                return Attempt { status: IkStatus::Converged, iterations: 0, evaluation: ev };
            }
        }
        self.jacobian(ws, task, &ev);
        let mut mu = o.damping;
        // Energies and violations after the last `stall_window` iterations, a ring.
        let window = if detect_stalls { o.stall_window.min(STALL_WINDOW_MAX) } else { 0 };
        let mut history = [(ev.energy, ev.violation()); STALL_WINDOW_MAX];
        let (mut accepts, mut rejections) = (0usize, 0usize);
        let mut was_constrained = ws.constrained;
        for it in 1..=o.max_iterations {
            // Newton-Raphson and the transpose are undamped.
            let lambda = if lm { mu * ev.energy + o.damping_bias } else { 0.0 };
            self.step(ws, task, &ev, lambda);
            let Some(moved) = Self::take_step(ws, o.max_step) else {
                return Attempt { status: IkStatus::Stalled, iterations: it, evaluation: ev };
            };
            let short = moved < o.step_tolerance;
            let ev_new = self.evaluate(ws, task, true);
            let accepted = !lm || Self::improves(&ev_new, &ev);
            if lm {
                mu = next_mu(mu, accepted);
            }
            if let (Some(state), true) = (ws.collision.as_mut(), ws.constrained) {
                state.adapt(accepted);
            }
            if accepted {
                Self::accept(ws);
                ev = ev_new;
                Self::remember_best(ws, &ev);
                if Self::done(task, &ev) {
                    if o.polish {
                        self.polish(ws, task, &mut ev);
                    }
                    ev = self.settle(ws, task, ev);
                    if self.finished(ws, task, &mut ev) {
                        return Attempt { status: IkStatus::Converged, iterations: it, evaluation: ev };
                    }
                    if ws.constrained && !was_constrained {
                        // Converged in collision: the constrained part of the attempt
                        // starts afresh (its Jacobian and rows are computed).
                        was_constrained = true;
                        history = [(ev.energy, ev.violation()); STALL_WINDOW_MAX];
                        (accepts, rejections, mu) = (0, 0, o.damping);
                        continue;
                    }
                }
            }
            if short {
                return Attempt { status: IkStatus::Stalled, iterations: it, evaluation: ev };
            }
            if accepted {
                rejections = 0;
                accepts += 1;
                if window > 0 {
                    let slot = &mut history[accepts % window];
                    // No progress: the energy did not fall by the ratio (or is near
                    // the target while still in collision), nor the violation.
                    let violation = ev.violation();
                    let energy_stuck = ev.energy > o.stall_ratio * slot.0 && (!task.near(&ev) || violation > 0.0);
                    let violation_stuck = violation >= o.stall_ratio * slot.1;
                    if accepts >= window && energy_stuck && violation_stuck {
                        return Attempt { status: IkStatus::Stalled, iterations: it, evaluation: ev };
                    }
                    *slot = (ev.energy, violation);
                }
            } else {
                rejections += 1;
                if window > 0 && rejections > MAX_REJECTIONS {
                    return Attempt { status: IkStatus::Stalled, iterations: it, evaluation: ev };
                }
            }
            if let Some(d) = deadline {
                if it % CLOCK_EVERY == 0 && Instant::now() >= d {
                    return Attempt { status: IkStatus::Timeout, iterations: it, evaluation: ev };
                }
            }
            if accepted {
                self.jacobian(ws, task, &ev);
            }
        }
        Attempt { status: IkStatus::MaxIterations, iterations: o.max_iterations, evaluation: ev }
    }

    /// Up to [`POLISH_STEPS`] undamped steps from a converged `ws.q`, each
    /// kept when it lowers the error: near the solution the iteration
    /// converges quadratically, so this takes an error at the tolerance
    /// down towards rounding for an evaluation or two.
    fn polish(&self, ws: &mut Workspace, task: &Task, ev: &mut Evaluation) {
        if ev.energy < POLISHED_ENERGY {
            // The converging step went there already (quadratic convergence
            // overshoots the tolerance by orders of magnitude).
            return;
        }
        for _ in 0..POLISH_STEPS {
            self.jacobian(ws, task, ev);
            self.step(ws, task, ev, 0.0);
            if Self::take_step(ws, self.options.max_step).is_none() {
                return;
            }
            // Sines and cosines afresh: a kept step is then the answer as
            // it is reported, and `settle` has nothing left to do.
            let ev_new = self.evaluate_at(ws, task, Trial::Exact);
            if !(ev_new.energy < 0.5 * ev.energy && Self::done(task, &ev_new)) {
                return;
            }
            Self::accept(ws);
            *ev = ev_new;
            Self::remember_best(ws, ev);
            if ev.energy < POLISHED_ENERGY {
                return;
            }
        }
    }

    /// The whole search for one target from a checked `start`, restarts
    /// drawn from `seed`.
    pub fn solve(&self, ws: &mut Workspace, target: &SE3, start: Start<'_>, seed: u64) -> IkResult {
        self.solve_until(ws, target, start, seed, &|| false)
    }

    /// [`solve`](Self::solve) that asks `interrupted` before each restart and
    /// ends the search (with the best result so far) when it answers true.
    pub fn solve_until(
        &self,
        ws: &mut Workspace,
        target: &SE3,
        start: Start<'_>,
        seed: u64,
        interrupted: &dyn Fn() -> bool,
    ) -> IkResult {
        let Start { q: start, given } = start;
        let t0 = Instant::now();
        let o = self.options;
        let deadline = o.max_time.map(|t| t0 + t);
        let task = Task::new(*target, o);
        let mut rng = Rng::new(seed);
        ws.best = None;
        ws.restarts.reset();
        ws.anchor.copy_from_slice(start);
        if let Some(c) = self.collision {
            if ws.collision.as_ref().is_none_or(|state| !state.fits(self.model, c)) {
                ws.collision = Some(CollisionState::new(self.model, c));
            }
        }
        let objective = o.effective_objective();
        let from_library = !given && objective == IkObjective::First;
        let mut solutions: Distinct<Evaluation> = Distinct::new(MERGE_TOLERANCE);
        let mut iterations = 0;
        let mut status = IkStatus::MaxIterations;
        let mut attempts = 0;
        for attempt in 0..=o.max_restarts {
            if attempt > 0 && interrupted() {
                break;
            }
            let query = self.chain.seeds.as_ref();
            if attempt > 0 {
                ws.restarts.start(self.model, query, target, &ws.bounds, &mut rng, &mut ws.q);
            } else if !(from_library && ws.restarts.library_entry(self.model, query, target, &ws.bounds, &mut ws.q)) {
                ws.q.copy_from_slice(start);
            }
            attempts = attempt + 1;
            let a = self.attempt(ws, &task, deadline, attempt < STALL_ATTEMPTS);
            iterations += a.iterations;
            status = a.status;
            if a.status == IkStatus::Converged {
                if objective == IkObjective::First {
                    return self.result(&ws.q, a.evaluation, status, iterations, attempt, t0);
                }
                let cost = self.cost(ws, &task, objective, start);
                solutions.offer(&ws.bounds, &ws.q, cost, a.evaluation);
            }
            if status == IkStatus::Timeout || deadline.is_some_and(|d| Instant::now() >= d) {
                status = IkStatus::Timeout;
                break;
            }
        }
        let mut sorted = solutions.into_sorted().into_iter();
        if let Some(best) = sorted.next() {
            let mut r = self.result(&best.q, best.item, IkStatus::Converged, iterations, attempts - 1, t0);
            r.alternatives = sorted.map(|c| c.q).collect();
            return r;
        }
        let ev = match ws.best {
            Some(ev) => ev,
            // Not reachable: the first attempt always evaluates its start.
            None => {
                let ev = self.evaluate(ws, &task, false);
                ws.best_q.copy_from_slice(&ws.q);
                ev
            }
        };
        if self.collision.is_some() && self.clearance_at(ws, &task) < BLOCKED_BAND {
            status = IkStatus::Collision;
        }
        self.result(&ws.best_q, ev, status, iterations, attempts - 1, t0)
    }

    /// The clearance at `ws.best_q` (the pose nearest the target found),
    /// measured afresh: most evaluations do not measure it.
    fn clearance_at(&self, ws: &mut Workspace, task: &Task) -> f64 {
        ws.q.copy_from_slice(&ws.best_q);
        ws.constrained = true;
        self.evaluate(ws, task, false).clearance
    }

    /// The cost of the converged `ws.q` by `objective` (lower is better).
    /// Clobbers the poses in `ws.data`; the next attempt evaluates afresh.
    fn cost(&self, ws: &mut Workspace, task: &Task, objective: IkObjective, start: &[f64]) -> f64 {
        match objective {
            IkObjective::First => 0.0,
            IkObjective::Nearest => limits::distance_squared(&ws.bounds, start, &ws.q),
            IkObjective::LimitMargin => -objective::limit_margin(&ws.bounds, &ws.q),
            IkObjective::Manipulability => {
                self.evaluate(ws, task, false);
                self.model.jacobian_from_poses(&mut ws.data, self.chain.frame, Reference::World);
                -objective::manipulability(&ws.data.jacobian, &task.selected)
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
            alternatives: Vec::new(),
        }
    }
}
