//! Position inverse kinematics: find `q` with `fk(q) = target`.
//!
//! Three iterations share one loop ([`IkMethod`]): Levenberg-Marquardt with
//! error-scaled adaptive damping (the default), the notes' Newton-Raphson
//! `dq = J^+ dx`, and the Jacobian transpose. Each iteration evaluates the
//! pose error `dx = x "-" x0` ([`pose_error`]: position difference and the
//! SO(3) log of the rotation difference), optionally rotated to the
//! target's axes, masked and weighted ([`IkOptions::weights`]), takes a
//! step, and projects it back inside the joint limits (continuous joints
//! wrap). An attempt stops when the errors are within the tolerances, when
//! `||dq|| < step_tolerance`, or after `max_iterations`; then the search
//! restarts from a random configuration, within `max_restarts` and
//! `max_time`. Restarts are deterministic in `options.seed`.
//!
//! Entry points: [`Model::ik`], [`Model::ik_batch`] (rayon; per-item
//! seeds, so results do not depend on the thread count) and
//! [`Model::ik_all`] (distinct solutions).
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

mod all;
mod batch;
mod error;
mod limits;
mod lm;
mod newton;
mod normal;
mod options;
mod result;
mod solve;
mod target;
mod transpose;

pub use all::MERGE_TOLERANCE;
pub use error::pose_error;
pub use limits::Q0_LIMIT_SLACK;
pub use options::{IkMethod, IkOptions, TaskAxes, FULL_POSE, ORIENTATION_ONLY, POSITION_ONLY};
pub use result::{IkResult, IkStatus};
pub use target::{check_target, target_from_row_major, TARGET_ROTATION_TOLERANCE};
