//! [`MultiIkSolver`]: the frames, masks, weights and fixed frames of a
//! multi-target solve checked once, new poses per solve, and batches of
//! solves spread over the cores.

use std::borrow::Borrow;

use rayon::prelude::*;

use super::{FixedFrame, Mask, MultiIkOptions, MultiIkResult, TargetSpec};
use crate::error::{Error, Result};
use crate::model::FrameId;
use crate::spatial::SE3;
use crate::Model;

/// One target frame of a [`MultiIkSolver`]: its mask and weight; the pose
/// comes with each solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetFrame {
    pub frame: FrameId,
    pub mask: Mask,
    pub weight: f64,
}

impl TargetFrame {
    /// The whole pose, weight 1.
    pub fn new(frame: FrameId) -> Self {
        Self { frame, mask: Mask::POSE, weight: 1.0 }
    }
}

/// Several frames to targets at once (see the [module](super)
/// documentation), the frames and options checked when it is made. Each
/// [`MultiIkSolver::solve`] takes one pose per target frame, in the order
/// given; [`MultiIkSolver::solve_batch`] takes N such sets.
/// `M` is the model or what holds it (`&Model`, `Arc<Model>`).
#[derive(Debug, Clone)]
pub struct MultiIkSolver<M: Borrow<Model> = Model> {
    model: M,
    frames: Vec<TargetFrame>,
    fixed: Vec<FixedFrame>,
    options: MultiIkOptions,
}

impl<M: Borrow<Model> + Sync> MultiIkSolver<M> {
    /// Checks the frames (each once, a target or fixed, a mask selecting
    /// something, a weight finite and > 0) and the options.
    pub fn new(model: M, frames: &[TargetFrame], fixed: &[FixedFrame], options: MultiIkOptions) -> Result<Self> {
        let solver = Self { model, frames: frames.to_vec(), fixed: fixed.to_vec(), options };
        // a dry check with every target at the base frame's pose, from the neutral configuration
        let poses = vec![SE3::identity(); frames.len()];
        super::solve::Problem::new(solver.model(), &solver.specs(&poses)?, fixed, None, &solver.options)?;
        Ok(solver)
    }

    /// The model.
    pub fn model(&self) -> &Model {
        self.model.borrow()
    }

    /// The target frames, in order.
    pub fn frames(&self) -> &[TargetFrame] {
        &self.frames
    }

    /// The fixed frames, in order.
    pub fn fixed(&self) -> &[FixedFrame] {
        &self.fixed
    }

    /// The options.
    pub fn options(&self) -> &MultiIkOptions {
        &self.options
    }

    fn specs(&self, poses: &[SE3]) -> Result<Vec<TargetSpec>> {
        if poses.len() != self.frames.len() {
            return Err(Error::SizeMismatch {
                what: "target poses (one per target frame)".into(),
                expected: self.frames.len(),
                got: poses.len(),
            });
        }
        Ok(self
            .frames
            .iter()
            .zip(poses)
            .map(|(f, p)| TargetSpec { frame: f.frame, pose: *p, mask: f.mask, weight: f.weight })
            .collect())
    }

    /// One solve: `poses` (one per target frame), from `q0` (`nq` values;
    /// default the neutral configuration), the fixed frames held where they
    /// are at `q0`. Not converging is a status of the result.
    pub fn solve(&self, poses: &[SE3], q0: Option<&[f64]>) -> Result<MultiIkResult> {
        self.solve_until(poses, q0, &|| false)
    }

    /// [`MultiIkSolver::solve`] that asks `interrupted` every few iterations.
    pub fn solve_until(
        &self,
        poses: &[SE3],
        q0: Option<&[f64]>,
        interrupted: &dyn Fn() -> bool,
    ) -> Result<MultiIkResult> {
        let specs = self.specs(poses)?;
        super::solve::Problem::new(self.model(), &specs, &self.fixed, q0, &self.options)?.solve(interrupted)
    }

    /// N solves spread over the cores: `poses` holds N sets of one pose per
    /// target frame (`N * frames` poses, set after set), `q0s` one start
    /// for all (`nq` values), one per solve (`N * nq`) or none. Results in
    /// order; the first error stops the batch. `interrupted` is asked
    /// between solves and every few iterations.
    pub fn solve_batch(
        &self,
        poses: &[SE3],
        q0s: Option<&[f64]>,
        interrupted: &(dyn Fn() -> bool + Sync),
    ) -> Result<Vec<MultiIkResult>> {
        let k = self.frames.len().max(1);
        if poses.len() % k != 0 {
            return Err(Error::invalid(
                "targets",
                format!("{} poses are not whole sets of {k} (one per target frame)", poses.len()),
            ));
        }
        let count = poses.len() / k;
        let nq = self.model().nq();
        let start = |i: usize| -> Result<Option<&[f64]>> {
            match q0s {
                None => Ok(None),
                Some(q) if q.len() == nq => Ok(Some(q)),
                Some(q) if q.len() == count * nq => Ok(Some(&q[i * nq..(i + 1) * nq])),
                Some(q) => Err(Error::invalid(
                    "q0",
                    format!("{} values are neither one start ({nq}) nor one per solve ({count} x {nq})", q.len()),
                )),
            }
        };
        start(0)?;
        (0..count)
            .into_par_iter()
            .map(|i| {
                if interrupted() {
                    return Err(Error::Interrupted);
                }
                self.solve_until(&poses[i * k..(i + 1) * k], start(i)?, interrupted)
            })
            .collect()
    }
}
