//! Inverse kinematics of several frames at once, on whole robots (trees,
//! floating bases): both hands of a humanoid to their targets with its
//! feet held where they stand, a quadruped's body moved over its four
//! feet, four fingertips of a hand.
//!
//! Each target frame has a pose in the base frame (the world frame of a
//! floating base), a mask of the six error components `[x, y, z, rx, ry,
//! rz]` and a weight. The error of one frame is the single-frame IK's
//! ([`pose_error`](super::pose_error): position difference, m, and the
//! SO(3) log of the rotation difference, rad, in base axes); the solver
//! stacks the masked, weighted errors of all targets and takes damped
//! least-squares (Levenberg-Marquardt) steps `dv` (`nv` values), moved
//! along the configuration space with [`Model::integrate`] so that a base
//! quaternion stays a unit quaternion.
//!
//! **Fixed frames** are equality constraints of every step: with `J_f` the
//! masked Jacobian of the fixed frames and `e_f` their drift from where they
//! were at `q0`, the step is `dv = J_f^+ e_f + N z`, `N` spanning the null
//! space of `J_f` and `z` the damped least-squares step of the targets
//! within it. The drift of one step (second order in its length) is taken
//! out by the next; a solve ends converged only with every fixed frame
//! within [`FIXED_TOLERANCE`] of its start (m and rad).
//!
//! **Joint limits** of every one-value joint are an active set, as in the
//! single-frame IK: a joint whose step would cross its limit is held there
//! and the step is solved again for the others; every iterate is projected
//! into the limits (continuous joints wrap). The free-flyer's and planar
//! joint's translations are clamped only when they have finite limits.
//!
//! An attempt stalls when its error stops falling; the search then restarts
//! from a random configuration ([`Model::random_configurations`]) with the
//! base joints kept at `q0`'s, within `max_restarts` and `max_time`. The
//! joints that move a fixed frame are drawn nearer `q0` in the first
//! restarts (a quarter, half, three quarters of the way to the random draw),
//! and the first steps of an attempt bring the fixed frames back.
//!
//! ```
//! use diffik::{robots, ik::targets::{Mask, MultiIkOptions, TargetSpec}};
//! let arm = robots::panda()?;
//! let mut data = arm.data();
//! let q = [0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6];
//! let tip = arm.tip();
//! let goal = arm.fk_frame(&mut data, &q, tip)?;
//! let targets = [TargetSpec::new(tip, goal).with_mask(Mask::POSITION)];
//! let r = arm.ik_targets(&targets, &[], None, &MultiIkOptions::default())?;
//! assert!(r.success && r.targets[0].met);
//! # Ok::<(), diffik::Error>(())
//! ```

mod solve;
mod solver;
mod step;

pub use solver::{MultiIkSolver, TargetFrame};

use std::time::Duration;

use super::collision::IkCollision;
use super::result::IkStatus;
use crate::error::{Error, Result};
use crate::model::FrameId;
use crate::spatial::SE3;
use crate::Model;

/// Fixed frames end within this of their pose at `q0` (m for the position,
/// rad for the rotation) in a converged solve, and in any returned best.
pub const FIXED_TOLERANCE: f64 = 1e-10;

/// Which of the six error components `[x, y, z, rx, ry, rz]` (base axes) a
/// target or fixed frame asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mask(pub [bool; 6]);

impl Mask {
    /// All six components.
    pub const POSE: Mask = Mask([true; 6]);
    /// The position only (a point contact, a fingertip).
    pub const POSITION: Mask = Mask([true, true, true, false, false, false]);
    /// The orientation only.
    pub const ORIENTATION: Mask = Mask([false, false, false, true, true, true]);

    /// Parses "pose" (or "full"), "position" or "orientation" (or "rotation").
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "pose" | "full" => Ok(Self::POSE),
            "position" => Ok(Self::POSITION),
            "orientation" | "rotation" => Ok(Self::ORIENTATION),
            _ => Err(Error::UnknownName {
                kind: "mask",
                name: name.to_string(),
                available: vec!["pose".into(), "position".into(), "orientation".into()],
            }),
        }
    }

    /// Number of selected components.
    pub fn count(&self) -> usize {
        self.0.iter().filter(|b| **b).count()
    }
}

impl Default for Mask {
    fn default() -> Self {
        Self::POSE
    }
}

/// One target: `frame` to `pose` (base frame, m), the components `mask`
/// asks for, weighted by `weight` (> 0) against the other targets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetSpec {
    pub frame: FrameId,
    pub pose: SE3,
    pub mask: Mask,
    pub weight: f64,
}

impl TargetSpec {
    /// The whole pose, weight 1.
    pub fn new(frame: FrameId, pose: SE3) -> Self {
        Self { frame, pose, mask: Mask::POSE, weight: 1.0 }
    }

    /// The same target with another mask.
    pub fn with_mask(mut self, mask: Mask) -> Self {
        self.mask = mask;
        self
    }

    /// The same target with another weight.
    pub fn with_weight(mut self, weight: f64) -> Self {
        self.weight = weight;
        self
    }
}

/// A frame held where it is at `q0`, in the components of `mask` (a foot
/// flat on the ground: [`Mask::POSE`]; a point foot: [`Mask::POSITION`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FixedFrame {
    pub frame: FrameId,
    pub mask: Mask,
}

impl FixedFrame {
    /// The whole pose held.
    pub fn new(frame: FrameId) -> Self {
        Self { frame, mask: Mask::POSE }
    }

    /// The same frame with another mask.
    pub fn with_mask(mut self, mask: Mask) -> Self {
        self.mask = mask;
        self
    }
}

/// Tolerances and budget of [`Model::ik_targets`].
#[derive(Debug, Clone, PartialEq)]
pub struct MultiIkOptions {
    /// A target is met when the norm of its selected position components is
    /// at most this (m). Default 1e-6.
    pub position_tolerance: f64,
    /// ... and the norm of its selected rotation components at most this
    /// (rad). Default 1e-6.
    pub rotation_tolerance: f64,
    /// Iterations (trial steps) per attempt before a restart. Default 200.
    pub max_iterations: usize,
    /// Attempts after the first. Default 20.
    pub max_restarts: usize,
    /// Initial factor `mu` of the damping `lambda = mu E + damping_bias`
    /// (`E` half the squared stacked error); grows fourfold on a rejected
    /// step. Default 0.1.
    pub damping: f64,
    /// Floor of the damping. Default 1e-9.
    pub damping_bias: f64,
    /// Longest step (Euclidean norm of `dv`, rad and m); a longer one is
    /// scaled down. Default 0.5.
    pub max_step: f64,
    /// An attempt stalls when a step is shorter than this. Default 1e-12.
    pub step_tolerance: f64,
    /// Seed of the restarts' random configurations.
    pub seed: u64,
    /// Wall-time budget; `None` (the default) for none.
    pub max_time: Option<Duration>,
    /// Collision-free solutions: a configuration meeting the targets counts
    /// as converged only with every pair of the collision model at least
    /// `min_distance` apart; one in collision stalls its attempt and the
    /// search restarts elsewhere. When none is found and the best
    /// configuration met the targets in collision, the status is
    /// [`IkStatus::Collision`]. Default none.
    pub collision: Option<IkCollision>,
    /// Hold the centre of mass where it is at `q0` in the selected world
    /// axes (`[true, true, false]`: over the same ground point, the balance
    /// of a standing robot; all three: the same point), as equality rows of
    /// every step beside the fixed frames' (its Jacobian `3 x nv`). The
    /// model needs inertials. Default none.
    pub hold_com: Option<[bool; 3]>,
}

impl Default for MultiIkOptions {
    fn default() -> Self {
        Self {
            position_tolerance: 1e-6,
            rotation_tolerance: 1e-6,
            max_iterations: 200,
            max_restarts: 20,
            damping: 0.1,
            damping_bias: 1e-9,
            max_step: 0.5,
            step_tolerance: 1e-12,
            seed: 0,
            max_time: None,
            collision: None,
            hold_com: None,
        }
    }
}

impl MultiIkOptions {
    /// Checks every field; the error names it and says what is allowed.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f64, zero: bool| -> Result<()> {
            let ok = v.is_finite() && (v > 0.0 || (zero && v == 0.0));
            if ok {
                Ok(())
            } else {
                let what = if zero { "a finite value >= 0" } else { "a finite value > 0" };
                Err(Error::invalid(name, format!("{name} = {v}; pass {what}")))
            }
        };
        positive("position_tolerance", self.position_tolerance, false)?;
        positive("rotation_tolerance", self.rotation_tolerance, false)?;
        positive("damping", self.damping, true)?;
        positive("damping_bias", self.damping_bias, false)?;
        positive("max_step", self.max_step, false)?;
        positive("step_tolerance", self.step_tolerance, true)?;
        if self.max_iterations == 0 {
            return Err(Error::invalid("max_iterations", "max_iterations = 0; pass at least 1"));
        }
        if let Some(t) = self.max_time {
            if t.is_zero() {
                return Err(Error::invalid("max_time", "max_time = 0; pass a positive duration or none"));
            }
        }
        if let Some(c) = &self.collision {
            c.check_distances()?;
        }
        if self.hold_com.is_some_and(|m| !m.iter().any(|&b| b)) {
            return Err(Error::invalid("hold_com", "the mask selects no axis; select at least one of x, y, z"));
        }
        Ok(())
    }
}

/// How one target ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetError {
    pub frame: FrameId,
    /// Norm of the selected position components of the error at `q` (m).
    pub position_error: f64,
    /// Norm of the selected rotation components (rad).
    pub rotation_error: f64,
    /// Both within the tolerances.
    pub met: bool,
}

/// The outcome of [`Model::ik_targets`].
#[derive(Debug, Clone, PartialEq)]
pub struct MultiIkResult {
    /// The solution, or the best configuration found (smallest stacked
    /// weighted error with the fixed frames held): `nq` values, within the
    /// limits, quaternions unit.
    pub q: Vec<f64>,
    /// `status == Converged`: every target met, every fixed frame held.
    pub success: bool,
    /// "converged", or why the last attempt ended: "max_iterations",
    /// "stalled", "timeout".
    pub status: IkStatus,
    /// Per target, in the order given.
    pub targets: Vec<TargetError>,
    /// Per fixed frame, in the order given: the largest of its position (m)
    /// and rotation (rad) drift from `q0` at `q`.
    pub fixed_drift: Vec<f64>,
    /// With [`MultiIkOptions::hold_com`], the largest selected drift of the
    /// centre of mass from `q0`'s at `q` (m); else `None`.
    pub com_drift: Option<f64>,
    /// Trial steps over all attempts.
    pub iterations: usize,
    /// Attempts after the first.
    pub restarts: usize,
    /// Wall time of the solve.
    pub elapsed: Duration,
}

impl Model {
    /// Several frames to their targets at once, `fixed` frames held where
    /// they are at `q0` (see the [module](self) documentation).
    ///
    /// `q0` (`nq` values; default the neutral configuration) must be a
    /// configuration within the limits (up to
    /// [`Q0_LIMIT_SLACK`](super::Q0_LIMIT_SLACK) outside is clamped) with
    /// unit quaternions. Not converging is a status of the result.
    ///
    /// Errors: no targets; a frame of another model; a frame given twice or
    /// both as a target and fixed; a mask with nothing selected; a weight
    /// not finite and > 0; a target pose not finite or whose rotation is
    /// not orthonormal within [`TARGET_ROTATION_TOLERANCE`](super::TARGET_ROTATION_TOLERANCE);
    /// invalid options; a bad `q0`.
    pub fn ik_targets(
        &self,
        targets: &[TargetSpec],
        fixed: &[FixedFrame],
        q0: Option<&[f64]>,
        options: &MultiIkOptions,
    ) -> Result<MultiIkResult> {
        self.ik_targets_until(targets, fixed, q0, options, &|| false)
    }

    /// [`Model::ik_targets`] that asks `interrupted` every few iterations
    /// and stops with [`Error::Interrupted`] when it answers true.
    pub fn ik_targets_until(
        &self,
        targets: &[TargetSpec],
        fixed: &[FixedFrame],
        q0: Option<&[f64]>,
        options: &MultiIkOptions,
        interrupted: &dyn Fn() -> bool,
    ) -> Result<MultiIkResult> {
        let problem = solve::Problem::new(self, targets, fixed, q0, options)?;
        problem.solve(interrupted)
    }
}

#[cfg(test)]
mod tests;
