//! The Cartesian task every controller shares: a frame, its target pose and
//! twist, and what the notes call the direct error correction,
//! `v = x_dot_d + K e` with `e = [p_d - p; e_o(R, R_d)]` in base axes.
//!
//! The simple controllers map `v` through an inverse of the frame's world
//! Jacobian; the QP controller puts `|| W (J q_dot - v) ||^2` in its
//! objective. Both read the same [`TaskState`], filled by
//! [`FrameTask::evaluate`].

use nalgebra::{Matrix6xX, Vector6};

use crate::error::{check_finite, readable, Error, Result};
use crate::model::FrameId;
use crate::spatial::{orientation_error_unchecked, ErrorAxes, OrientationErrorKind, SE3};
use crate::{Data, Model, Reference};

/// Which of the six error components `[x, y, z, rx, ry, rz]` (base axes) a
/// task controls, as the `task=` of IK: `"pose"` (all six), `"position"`
/// (the first three), or a mask of six booleans.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskMask(pub [bool; 6]);

impl Default for TaskMask {
    fn default() -> Self {
        Self([true; 6])
    }
}

impl TaskMask {
    /// The names [`TaskMask::parse`] takes.
    pub const NAMES: [&'static str; 3] = ["pose", "position", "orientation"];

    /// Parses "pose", "position" or "orientation".
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "pose" | "full" => Ok(Self([true; 6])),
            "position" => Ok(Self([true, true, true, false, false, false])),
            "orientation" | "rotation" => Ok(Self([false, false, false, true, true, true])),
            _ => Err(Error::UnknownName {
                kind: "task",
                name: name.to_string(),
                available: Self::NAMES.iter().map(|s| s.to_string()).collect(),
            }),
        }
    }

    /// A mask with at least one component selected.
    pub fn new(mask: [bool; 6]) -> Result<Self> {
        if !mask.iter().any(|&m| m) {
            return Err(Error::invalid(
                "task",
                "the mask selects no component; select at least one of [x, y, z, rx, ry, rz]",
            ));
        }
        Ok(Self(mask))
    }

    /// Number of selected components: the rows of the task Jacobian.
    pub fn rows(&self) -> usize {
        self.0.iter().filter(|&&m| m).count()
    }
}

/// The gain `K` (1/s) of the error correction: one value for all six
/// components, or one per component; each `>= 0` and finite.
pub fn check_gain(gain: &[f64; 6]) -> Result<()> {
    check_finite("gain", gain)?;
    if let Some(g) = gain.iter().find(|g| **g < 0.0) {
        return Err(Error::invalid("gain", format!("each gain must be >= 0 (1/s), got {}", readable(*g))));
    }
    Ok(())
}

/// A frame that should follow a target: `v = x_dot_d + K e`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTask {
    /// The controlled frame.
    pub frame: FrameId,
    /// `x_d`: the target pose in the base frame.
    pub target: SE3,
    /// `x_dot_d = [v; w]`: the target twist (m/s, rad/s, base axes, `v` of
    /// the frame's origin); the feedforward term.
    pub target_twist: Vector6<f64>,
    /// `K` per component (1/s); zero is open loop (resolved rate).
    pub gain: [f64; 6],
    /// How the orientation error `e_o` is measured (axis-angle by default).
    pub error: OrientationErrorKind,
    /// The controlled components.
    pub mask: TaskMask,
}

/// What [`FrameTask::evaluate`] found at one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskState {
    /// The frame's pose.
    pub pose: SE3,
    /// `e = [p_d - p; e_o]` (m, and rad for axis-angle), base axes, all six.
    pub error: Vector6<f64>,
    /// `v = x_dot_d + K e`, all six components.
    pub velocity: Vector6<f64>,
}

impl TaskState {
    /// `|p_d - p|` (m).
    pub fn position_error(&self) -> f64 {
        self.error.fixed_rows::<3>(0).norm()
    }

    /// `|e_o|`: the rotation angle for axis-angle errors (rad).
    pub fn orientation_error(&self) -> f64 {
        self.error.fixed_rows::<3>(3).norm()
    }
}

impl FrameTask {
    /// A task on `frame` with target `target` (checked by the caller), no
    /// feedforward, gain `gain` on every component, all six selected.
    pub fn new(frame: FrameId, target: SE3, gain: f64) -> Self {
        Self {
            frame,
            target,
            target_twist: Vector6::zeros(),
            gain: [gain; 6],
            error: OrientationErrorKind::AxisAngle,
            mask: TaskMask::default(),
        }
    }

    /// Evaluates the task at `q`: forward kinematics of the joints that move
    /// the frame, its world Jacobian (`6 x nv`) into `jacobian`, and the
    /// error and commanded velocity. `q` is checked.
    pub fn evaluate(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<TaskState> {
        let j = model.frame_jacobian(data, q, self.frame, Reference::World)?;
        jacobian.copy_from(j);
        Ok(self.state(model.frame_pose_unchecked(data, self.frame)))
    }

    /// The error and commanded velocity at the frame pose `pose`.
    #[inline]
    pub fn state(&self, pose: SE3) -> TaskState {
        let p = self.target.translation - pose.translation;
        let o = orientation_error_unchecked(&pose.rotation, &self.target.rotation, self.error, ErrorAxes::Base);
        let error = Vector6::new(p.x, p.y, p.z, o.x, o.y, o.z);
        let mut velocity = self.target_twist;
        for i in 0..6 {
            velocity[i] += self.gain[i] * error[i];
        }
        TaskState { pose, error, velocity }
    }
}

/// Copies the selected rows of `j` (`6 x n`) and `v` (6) into `rows`
/// (`m x n`) and `out` (m), `m` = [`TaskMask::rows`].
pub(crate) fn select_rows(
    mask: &TaskMask,
    j: &Matrix6xX<f64>,
    v: &Vector6<f64>,
    rows: &mut nalgebra::DMatrix<f64>,
    out: &mut nalgebra::DVector<f64>,
) {
    let mut r = 0;
    for i in 0..6 {
        if mask.0[i] {
            rows.row_mut(r).copy_from(&j.row(i));
            out[r] = v[i];
            r += 1;
        }
    }
}
