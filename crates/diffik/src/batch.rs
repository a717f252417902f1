//! Batched forward kinematics and Jacobians, spread over the cores.
//!
//! Configurations are row-major `(N, nq)`; poses come out row-major
//! `(N, 4, 4)` and Jacobians `(N, 6, nv)`, the layouts numpy uses.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::jacobian::Reference;
use crate::model::FrameId;
use crate::{Data, Model};

/// Below this many items the work stays on the calling thread.
const PARALLEL_MIN: usize = 256;

/// Items per parallel task: large enough that the task overhead and the
/// workspace per task vanish next to the work, small enough to balance.
const BLOCK: usize = 256;

impl Model {
    /// Number of configurations in a row-major `(N, nq)` buffer, after
    /// checking its size and that every value is finite.
    pub fn check_batch(&self, qs: &[f64]) -> Result<usize> {
        let nq = self.nq();
        if nq == 0 {
            return Err(Error::invalid("model", "it has no joints, so there is nothing to batch"));
        }
        if qs.len() % nq != 0 {
            return Err(Error::SizeMismatch {
                what: format!("values in a batch of {nq}-joint configurations (a multiple of {nq})"),
                expected: (qs.len() / nq + 1) * nq,
                got: qs.len(),
            });
        }
        if let Some(i) = qs.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: format!("q[{}] (joint '{}')", i / nq, self.joints[i % nq].name),
                index: i % nq,
                value: qs[i],
            });
        }
        Ok(qs.len() / nq)
    }

    fn check_out(what: &str, out: &[f64], expected: usize) -> Result<()> {
        if out.len() != expected {
            return Err(Error::SizeMismatch { what: what.to_string(), expected, got: out.len() });
        }
        Ok(())
    }

    /// Poses of `frame` for each configuration, into `poses` (`N * 16`).
    pub fn fk_batch(&self, qs: &[f64], frame: FrameId, poses: &mut [f64]) -> Result<()> {
        let n = self.check_batch(qs)?;
        self.check_frame(frame)?;
        Self::check_out("pose output values", poses, n * 16)?;
        let run = |data: &mut Data, q: &[f64], out: &mut [f64]| {
            self.fk_frame_joints(data, q, frame);
            self.frame_pose_unchecked(data, frame).write_row_major(out);
        };
        self.for_each(qs, poses, 16, n, run);
        Ok(())
    }

    /// Jacobians of `frame` for each configuration, into `jacobians` (`N * 6 * nv`).
    pub fn jacobian_batch(
        &self,
        qs: &[f64],
        frame: FrameId,
        reference: Reference,
        jacobians: &mut [f64],
    ) -> Result<()> {
        let n = self.check_batch(qs)?;
        self.check_frame(frame)?;
        let size = 6 * self.nv();
        Self::check_out("Jacobian output values", jacobians, n * size)?;
        let run = |data: &mut Data, q: &[f64], out: &mut [f64]| {
            self.fk_frame_joints(data, q, frame);
            self.jacobian_from_poses(data, frame, reference);
            write_jacobian(data, out);
        };
        self.for_each(qs, jacobians, size, n, run);
        Ok(())
    }

    /// Poses and Jacobians of `frame` for each configuration, in one pass.
    pub fn fk_jacobian_batch(
        &self,
        qs: &[f64],
        frame: FrameId,
        reference: Reference,
        poses: &mut [f64],
        jacobians: &mut [f64],
    ) -> Result<()> {
        let n = self.check_batch(qs)?;
        self.check_frame(frame)?;
        let size = 6 * self.nv();
        Self::check_out("pose output values", poses, n * 16)?;
        Self::check_out("Jacobian output values", jacobians, n * size)?;
        let nq = self.nq();
        let run = |data: &mut Data, q: &[f64], pose: &mut [f64], jac: &mut [f64]| {
            self.fk_frame_joints(data, q, frame);
            self.frame_pose_unchecked(data, frame).write_row_major(pose);
            self.jacobian_from_poses(data, frame, reference);
            write_jacobian(data, jac);
        };
        let block = |(qs, (poses, jacs)): (&[f64], (&mut [f64], &mut [f64]))| {
            let mut data = self.data();
            for ((q, pose), jac) in qs.chunks(nq).zip(poses.chunks_mut(16)).zip(jacs.chunks_mut(size)) {
                run(&mut data, q, pose, jac);
            }
        };
        if n < PARALLEL_MIN {
            block((qs, (poses, jacobians)));
        } else {
            qs.par_chunks(nq * BLOCK)
                .zip(poses.par_chunks_mut(16 * BLOCK).zip(jacobians.par_chunks_mut(size * BLOCK)))
                .for_each(block);
        }
        Ok(())
    }

    /// Runs `f` on each (configuration, output chunk of `width` values),
    /// in blocks of [`BLOCK`] items spread over the cores for large batches.
    fn for_each<F>(&self, qs: &[f64], outs: &mut [f64], width: usize, n: usize, f: F)
    where
        F: Fn(&mut Data, &[f64], &mut [f64]) + Sync + Send,
    {
        let nq = self.nq();
        let block = |(qs, outs): (&[f64], &mut [f64])| {
            let mut data = self.data();
            for (q, out) in qs.chunks(nq).zip(outs.chunks_mut(width)) {
                f(&mut data, q, out);
            }
        };
        if n < PARALLEL_MIN {
            block((qs, outs));
        } else {
            qs.par_chunks(nq * BLOCK).zip(outs.par_chunks_mut(width * BLOCK)).for_each(block);
        }
    }
}

/// Row-major copy of the `6 x nv` Jacobian in `data`.
#[inline]
pub(crate) fn write_jacobian(data: &Data, out: &mut [f64]) {
    let j = &data.jacobian;
    let nv = j.ncols();
    for c in 0..nv {
        for r in 0..6 {
            out[r * nv + c] = j[(r, c)];
        }
    }
}
