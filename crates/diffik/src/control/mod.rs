//! Cartesian control: the paths a tool follows and the controllers of the
//! lecture notes that drive it along them, step after step.
//!
//! - [`trajectory`]: straight lines (orientation by slerp) and circles in
//!   Cartesian space, timed by a trapezoidal or quintic profile, sampled at
//!   `t` for the pose, the twist `[v; w]` and its derivative; [`waypoints`]:
//!   straight segments through via points, at rest at each.
//! - [`task`]: the frame task `v = x_dot_d + K e` every controller shares.
//! - [`inverse`]: the `J#` of `q_dot = J# v` (pinv, DLS, adaptive, selective,
//!   weighted), on [`crate::linalg::LinalgWorkspace`].
//! - [`controller`]: resolved rate, CLIK and Jacobian transpose, with
//!   velocity limits met by uniform scaling.
//! - [`nullspace`]: secondary objectives projected through `I - J^+ J`;
//!   [`priority`]: Cartesian tasks in strict priority (the recursive formula).
//! - [`qp`]: the QP controller over [`qp_tasks`] (soft: frames, posture,
//!   [`com_task`], [`relative_task`]) and [`limits`] (hard), with priority
//!   levels, [`collision_limit`] (velocity dampers), [`fixed_frame`]
//!   (contacts as equalities), [`support_polygon`] and [`base_limits`]; any
//!   model layout (whole robots on floating bases).
//! - [`mpc`]: a receding-horizon kinematic MPC over the same tasks, limits
//!   and solver, planning `N` steps of rates at once.
//! - [`result`]: [`ControlResult`] and the [`Controller`] trait.
//! - [`track`](mod@track): a whole path, logged.
//! - [`batch`]: many robots stepped at once on all cores.

pub mod base_limits;
pub mod batch;
pub mod collision_limit;
pub mod com_task;
pub mod controller;
pub mod fixed_frame;
pub mod inverse;
pub mod limits;
pub mod mpc;
pub mod nullspace;
pub mod priority;
pub mod qp;
pub mod qp_tasks;
pub mod relative_task;
pub mod result;
pub mod support_polygon;
pub mod task;
pub mod track;
pub mod trajectory;
pub mod waypoints;

pub use batch::step_batch;
pub use collision_limit::{CollisionLimit, PROMISE_TOLERANCE};
pub use com_task::ComTask;
pub use controller::{CartesianController, ControlOptions, Law, DEFAULT_GAIN};
pub use fixed_frame::FixedFrame;
pub use inverse::{Inverse, DEFAULT_DAMPING, DEFAULT_THRESHOLD};
pub use limits::QpLimit;
pub use mpc::{MpcController, MpcOptions, MpcPlan, MpcQp, MpcSolver, BANDED_FROM, DEFAULT_HORIZON, DEFAULT_MPC_DT};
pub use nullspace::NullspaceTask;
pub use priority::PriorityController;
pub use qp::{QpConstraints, QpController, QpOptions, TaskTarget, DEFAULT_QP_DAMPING};
pub use qp_tasks::QpTask;
pub use relative_task::RelativeTask;
pub use result::{ActiveConstraint, ConstraintKind, ControlResult, ControlStatus, Controller};
pub use support_polygon::SupportPolygon;
pub use task::{FrameTask, TaskMask, TaskState};
pub use track::{track, TrackLog, TrackSummary, MAX_TRACK_STEPS};
pub use trajectory::{Path, Sample, TimeScaling, Trajectory};
pub use waypoints::{Timed, Waypoints};
