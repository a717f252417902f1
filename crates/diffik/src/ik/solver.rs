//! The entry points of one solve: [`Model::ik`], which makes its workspace
//! per call, and [`IkSolver`], a solver that keeps its workspace between
//! solves (a control loop's IK).

use std::borrow::Borrow;
use std::sync::Arc;

use super::limits;
use super::options::IkOptions;
use super::pose_library::PoseLibraries;
use super::result::IkResult;
use super::solve::{Chain, Solver, Start, Workspace};
use super::target::check_target;
use crate::error::Result;
use crate::spatial::SE3;
use crate::Model;

impl Model {
    /// Inverse kinematics: a configuration that puts `options.frame` (default:
    /// the tip) at `target` (a pose in the base frame).
    ///
    /// The search starts at `q0` (`nq` values within the limits) and
    /// restarts, first from the configurations of a pose library of the
    /// model whose poses are nearest the target, then from random configurations
    /// drawn from `options.seed`, until it converges or the budget
    /// (`max_iterations` per attempt, `max_restarts`, `max_time`) is spent.
    /// Without `q0`, a search for the first solution starts from the
    /// library's nearest entry (about 30 % fewer iterations than from the
    /// neutral configuration on the built-in Panda, UR5 and iiwa14); with
    /// another objective from the neutral configuration, which `"nearest"`
    /// measures from.
    /// Not converging is a status of the result, not an error: the result
    /// then holds the configuration with the smallest weighted error found.
    ///
    /// The pose library is built for the call when a start or a restart
    /// needs it (about a millisecond) and dropped after: to solve on one model
    /// again and again, keep an [`IkSolver`] or pass the model's
    /// [`PoseLibraries`] ([`Model::ik_with`]).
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
        self.ik_until(target, q0, options, &|| false)
    }

    /// [`Model::ik`] drawing its starts on `libraries`, this model's, kept
    /// by the caller between solves (each library is then built once).
    pub fn ik_with(
        &self,
        target: &SE3,
        q0: Option<&[f64]>,
        options: &IkOptions,
        libraries: &Arc<PoseLibraries>,
    ) -> Result<IkResult> {
        self.ik_until_with(target, q0, options, libraries, &|| false)
    }

    /// [`Model::ik`] that asks `interrupted` before each restart and stops
    /// with [`Error::Interrupted`](crate::Error::Interrupted) when it answers
    /// true (e.g. on Ctrl-C during a solve with a large restart budget).
    pub fn ik_until(
        &self,
        target: &SE3,
        q0: Option<&[f64]>,
        options: &IkOptions,
        interrupted: &dyn Fn() -> bool,
    ) -> Result<IkResult> {
        self.ik_until_with(target, q0, options, &Arc::default(), interrupted)
    }

    /// [`Model::ik_until`] drawing its starts on `libraries` (see [`Model::ik_with`]).
    pub fn ik_until_with(
        &self,
        target: &SE3,
        q0: Option<&[f64]>,
        options: &IkOptions,
        libraries: &Arc<PoseLibraries>,
        interrupted: &dyn Fn() -> bool,
    ) -> Result<IkResult> {
        let solver = Solver::new(self, options)?;
        let target = check_target(target, "target")?;
        let mut ws = Workspace::new(self, Arc::clone(libraries));
        let given = q0.is_some();
        let result = solver
            .start(&ws, q0, "q0")
            .map(|q| solver.solve_until(&mut ws, &target, Start { q: &q, given }, options.seed, interrupted));
        match result {
            Ok(_) if interrupted() => Err(crate::Error::Interrupted),
            other => other,
        }
    }
}

/// A solver for one model and one set of options that keeps its workspace
/// between solves: the options are validated once, when it is made, and a
/// solve allocates nothing but its result. For a control loop that solves
/// IK at every tick. `M` is anything that lends a [`Model`]: `Model`,
/// `&Model`, `Arc<Model>`.
///
/// A solve gives the same result as [`Model::ik`] with the same options.
///
/// ```
/// use diffik::{robots, ik::{IkOptions, IkSolver}};
/// let robot = robots::panda()?;
/// let mut data = robot.data();
/// let mut solver = IkSolver::new(&robot, IkOptions::default())?;
/// let mut q = robot.neutral();
/// for k in 0..3 {
///     let goal = robot.fk(&mut data, &[0.1 * k as f64, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])?;
///     let r = solver.solve(&goal, Some(&q))?; // warm start from the last answer
///     assert!(r.success);
///     q = r.q;
/// }
/// # Ok::<(), diffik::Error>(())
/// ```
pub struct IkSolver<M: Borrow<Model> = Model> {
    model: M,
    options: IkOptions,
    chain: Chain,
    ws: Workspace,
    start: Vec<f64>,
    libraries: Arc<PoseLibraries>,
}

impl<M: Borrow<Model>> IkSolver<M> {
    /// A solver of `model` with `options`, which are validated here
    /// ([`IkOptions::validate`]).
    pub fn new(model: M, options: IkOptions) -> Result<Self> {
        Self::with_libraries(model, options, Arc::default())
    }

    /// [`IkSolver::new`] drawing its starts on `libraries`, the model's pose
    /// libraries, shared with other solvers of the same model (each library
    /// is then built once for all of them).
    pub fn with_libraries(model: M, options: IkOptions, libraries: Arc<PoseLibraries>) -> Result<Self> {
        let m = model.borrow();
        let chain = Chain::new(m, &options)?;
        let ws = Workspace::new(m, Arc::clone(&libraries));
        let start = vec![0.0; m.nq()];
        Ok(Self { model, options, chain, ws, start, libraries })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        self.model.borrow()
    }

    /// The options (validated).
    pub fn options(&self) -> &IkOptions {
        &self.options
    }

    /// [`Model::ik`] with this solver's options and workspace.
    pub fn solve(&mut self, target: &SE3, q0: Option<&[f64]>) -> Result<IkResult> {
        self.solve_until(target, q0, &|| false)
    }

    /// [`Model::ik_until`] with this solver's options and workspace: asks
    /// `interrupted` before each restart and stops with
    /// [`Error::Interrupted`](crate::Error::Interrupted) when it answers true.
    pub fn solve_until(
        &mut self,
        target: &SE3,
        q0: Option<&[f64]>,
        interrupted: &dyn Fn() -> bool,
    ) -> Result<IkResult> {
        let Self { model, options, chain, ws, start, .. } = self;
        let model = (*model).borrow();
        let solver = Solver::with_chain(model, options, *chain);
        let target = check_target(target, "target")?;
        match q0 {
            Some(q) => limits::check_q0_into(model, &ws.bounds, q, "q0", start)?,
            None => {
                for ((s, v), b) in start.iter_mut().zip(model.neutral()).zip(&ws.bounds) {
                    *s = b.project(v);
                }
            }
        }
        let start = Start { q: start, given: q0.is_some() };
        let result = solver.solve_until(ws, &target, start, options.seed, interrupted);
        if interrupted() {
            return Err(crate::Error::Interrupted);
        }
        Ok(result)
    }

    /// [`Model::ik_batch`] with this solver's options (the items run on the
    /// threads' own workspaces).
    pub fn solve_batch(&self, targets: &[SE3], q0: Option<&[f64]>) -> Result<Vec<IkResult>> {
        self.model().ik_batch_with(targets, q0, &self.options, &self.libraries)
    }
}

impl<M: Borrow<Model>> std::fmt::Debug for IkSolver<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IkSolver").field("model", &self.model().name()).field("options", &self.options).finish()
    }
}
