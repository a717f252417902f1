//! A fixed frame, a hard constraint of the QP controller: a foot flat on the
//! ground, a hand on a handle, a point contact. Its twist is zero,
//!
//! ```text
//! J_i v = 0        for the selected rows i of the world Jacobian (6 x nv:
//!                  the origin's velocity and the angular velocity, world axes)
//! ```
//!
//! six equality rows for a flat contact, the three position rows
//! (`TaskMask` "position") for a point contact that may roll. The rows are
//! equalities of every priority level, kept in every status (see
//! [`super::QpController`]); a frame that touches nothing is a legal fixed
//! frame (it is then held in the air).
//!
//! `J v = 0` holds to first order: integrating `v` over a step moves the
//! frame by `O(dt^2 |v|^2)`. With `gain > 0` that drift is fed back: the
//! rows become `J_i v = gain e_i / dt`, `e` the error from the pose the
//! frame had at the first step (m, rad, world axes), so the drift stays at
//! the size of one step's second-order term.

use nalgebra::{DMatrix, DVector};

use super::task::{FrameTask, TaskMask};
use crate::error::{readable, Error, Result};
use crate::model::FrameId;
use crate::spatial::SE3;
use crate::{Data, Model, Reference};

/// A frame whose twist is held at zero (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct FixedFrame {
    /// The frame.
    pub frame: FrameId,
    /// The components held, `[x, y, z, rx, ry, rz]` of its twist in world
    /// axes at its origin.
    pub mask: TaskMask,
    /// The fraction of the drift from the first step's pose fed back per
    /// step, in `[0, 1]` (0: rows `J v = 0` exactly).
    pub gain: f64,
    /// The pose held (the frame's pose at the first step when `None`).
    pub anchor: Option<SE3>,
}

impl FixedFrame {
    /// `frame` held flat (all six components), no drift feedback.
    pub fn new(frame: FrameId) -> Self {
        Self { frame, mask: TaskMask::default(), gain: 0.0, anchor: None }
    }

    /// `frame`'s origin held (a point contact), no drift feedback.
    pub fn point(frame: FrameId) -> Self {
        Self { mask: TaskMask([true, true, true, false, false, false]), ..Self::new(frame) }
    }

    /// Checks the frame and the gain against `model`.
    pub fn check(&self, model: &Model) -> Result<()> {
        model.frame(self.frame)?;
        TaskMask::new(self.mask.0)?;
        if !(self.gain.is_finite() && (0.0..=1.0).contains(&self.gain)) {
            return Err(Error::invalid(
                "FixedFrame gain",
                format!("the drift feedback must be in [0, 1] (a fraction per step), got {}", readable(self.gain)),
            ));
        }
        Ok(())
    }

    /// Rows of this constraint.
    pub fn rows(&self) -> usize {
        self.mask.rows()
    }
}

/// The fixed frames of one controller and their equality rows `E v = f`.
#[derive(Debug, Clone)]
pub(crate) struct FixedRows {
    pub frames: Vec<FixedFrame>,
    pub e: DMatrix<f64>,
    pub f: DVector<f64>,
}

impl FixedRows {
    pub fn new(model: &Model, frames: Vec<FixedFrame>) -> Result<Self> {
        for f in &frames {
            f.check(model)?;
        }
        let rows = frames.iter().map(FixedFrame::rows).sum();
        Ok(Self { frames, e: DMatrix::zeros(rows, model.nv()), f: DVector::zeros(rows) })
    }

    /// Number of rows.
    pub fn count(&self) -> usize {
        self.e.nrows()
    }

    /// Fills the rows from the joint poses in `data` (forward kinematics
    /// done at `q`); a frame without an anchor takes its pose now.
    pub fn fill(&mut self, model: &Model, data: &mut Data, dt: f64) {
        let mut r = 0;
        for fixed in &mut self.frames {
            model.jacobian_from_poses(data, fixed.frame, Reference::World);
            let pose = model.frame_pose_unchecked(data, fixed.frame);
            let anchor = *fixed.anchor.get_or_insert(pose);
            let error = if fixed.gain > 0.0 {
                FrameTask::new(fixed.frame, anchor, 0.0).state(pose).error
            } else {
                nalgebra::Vector6::zeros()
            };
            for i in 0..6 {
                if !fixed.mask.0[i] {
                    continue;
                }
                self.e.row_mut(r).copy_from(&data.jacobian().row(i));
                self.f[r] = fixed.gain * error[i] / dt;
                r += 1;
            }
        }
    }

    /// The largest `|E x - f|` relative to `|E| |x| + |f| + 1e-300`.
    pub fn residual(&self, x: &DVector<f64>) -> f64 {
        let mut worst: f64 = 0.0;
        for i in 0..self.e.nrows() {
            let (mut lhs, mut scale) = (0.0, self.f[i].abs());
            for (eij, xj) in self.e.row(i).iter().zip(x.iter()) {
                lhs += eij * xj;
                scale += (eij * xj).abs();
            }
            worst = worst.max((lhs - self.f[i]).abs() / scale.max(1e-300));
        }
        worst
    }
}
