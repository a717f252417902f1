//! Position inverse kinematics: find `q` with `fk(q) = target`.
//!
//! Three iterations share one loop ([`IkMethod`]): Levenberg-Marquardt with
//! error-scaled, adaptive damping (the default), the notes' Newton-Raphson
//! `dq = J^+ dx`, and the Jacobian transpose. Each iteration evaluates the
//! pose error `dx = x "-" x0` ([`pose_error`]: position difference and the
//! SO(3) log of the rotation difference, never a difference of Euler
//! angles), optionally rotated to the target's axes, masked and weighted
//! ([`IkOptions::weights`]), and takes a step:
//!
//! - **Levenberg-Marquardt**: `dq = J^T (J J^T + lambda I)^-1 e` with
//!   `lambda = mu E + bias`, `E = |e|^2 / 2`. Scaling the damping by the
//!   error is Sugihara's rule (T. Sugihara, "Solvability-unconcerned inverse
//!   kinematics by the Levenberg-Marquardt method", IEEE T-RO 27(5), 2011);
//!   a step that lowers `E` is accepted (and keeps `mu`), one that does not
//!   is rejected and `mu` grows fourfold, as in Marquardt's method.
//! - **Newton-Raphson**: `dq = J^+ e`, every step taken, as in the notes.
//! - **Transpose**: `dq = alpha J^T e`, gradient descent (teaching).
//!
//! Joint limits are an active set: a joint whose step would cross its limit
//! is fixed there and the step is solved again for the others, so a
//! returned configuration never leaves the limits. Continuous joints wrap
//! to `[-pi, pi]`; joints with a full turn of range (UR5's +-2 pi) shift by
//! whole turns instead of stopping. On a redundant arm a null-space motion
//! pulls joints away from their limits ([`IkOptions::limit_avoidance`]).
//!
//! An attempt stops converged when the errors are within the tolerances
//! (then one or two undamped polishing steps take the error towards
//! rounding), stalled when `||dq|| < step_tolerance` (the notes' epsilon) or
//! when the error stops falling ([`IkOptions::stall_window`]: attempts
//! caught at a limit or in a local minimum plateau, and an early restart is
//! the cheapest way on), or after `max_iterations`. The search then restarts
//! from a random configuration within the limits, within `max_restarts` (and
//! `max_time`, when one is set: by default there is none, so that results do
//! not depend on the load); restarts are deterministic in `options.seed`.
//! Failed attempts mostly end against a joint limit, so the first restarts
//! draw the joints that can block from the middle of their ranges: the middle
//! quarter, half and three quarters for restarts 1, 2 and 3, the whole range
//! from restart 4 on (joints that wrap or span a full turn always from their
//! whole range).
//!
//! Every 6 x 6 system is solved on the stack (LDL^T of `J J^T + D`,
//! an eigen pseudo-inverse when singular), and a solve's workspace is made
//! once (by [`Model::ik`] per call, by [`IkSolver`] once for all its solves,
//! by a batch once per thread's share): nothing allocates per iteration.
//!
//! Entry points: [`Model::ik`], [`Model::ik_batch`] (rayon; per-item
//! seeds, so results do not depend on the thread count),
//! [`Model::ik_all`] (distinct solutions) and [`IkSolver`] (one model and
//! one set of options, its workspace kept between solves: a control loop's
//! IK).
//!
//! ```
//! use diffik::{robots, ik::{IkOptions, POSITION_ONLY}};
//! let arm = robots::planar2(1.0, 1.0)?;
//! let mut data = arm.data();
//! let goal = arm.fk(&mut data, &[0.4, 1.1])?;
//! let options = IkOptions { weights: POSITION_ONLY, ..IkOptions::default() };
//! let all = arm.ik_all(&goal, None, &options, diffik::ik::MERGE_TOLERANCE)?;
//! assert_eq!(all.len(), 2); // elbow up and elbow down
//! # Ok::<(), diffik::Error>(())
//! ```

// Reading order: options.rs (what the caller asks; objective.rs and
// collision.rs its parts) -> task.rs (the pose error and its Jacobian) ->
// step.rs (one iteration's joint step, limits as an active set) -> solve.rs
// (attempts; restart.rs where the restarts start) -> solver.rs (`Model::ik`, `IkSolver`); batch.rs
// and all.rs build on the solve; fk.rs, limits.rs, normal.rs, result.rs and target.rs are the
// helpers beneath. Each module imports only those before it.
mod all;
mod batch;
mod collision;
mod fk;
mod limits;
mod normal;
mod objective;
mod options;
mod pose_library;
mod restart;
mod result;
mod solve;
mod solver;
mod step;
mod target;
pub mod targets;
mod task;

pub use collision::{IkCollision, BLOCKED_BAND, COLLISION_MARGIN, DEFAULT_INFLUENCE, MIN_QP_DAMPING, TRUST_RADIUS};
pub use limits::Q0_LIMIT_SLACK;
pub use objective::{IkObjective, MERGE_TOLERANCE};
pub use options::{IkMethod, IkOptions, TaskAxes, FULL_POSE, ORIENTATION_ONLY, POSITION_ONLY, STALL_WINDOW_MAX};
pub use pose_library::PoseLibraries;
pub use result::{IkResult, IkStatus};
pub use solver::IkSolver;
pub use target::{check_target, target_from_row_major, TARGET_ROTATION_TOLERANCE};
pub use task::pose_error;
