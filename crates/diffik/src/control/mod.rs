//! Cartesian control: the paths a tool follows and, built on them, the
//! controllers of the lecture notes.
//!
//! - [`trajectory`]: straight lines (orientation by slerp) and circles in
//!   Cartesian space, timed by a trapezoidal or quintic profile, sampled at
//!   `t` for the pose, the twist `[v; w]` and its derivative.

pub mod trajectory;

pub use trajectory::{Path, Sample, TimeScaling, Trajectory};
