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
        let run = |data: &mut Data, (q, out): (&[f64], &mut [f64])| {
            self.fk_joints(data, q, self.joints_moving(frame));
            self.frame_pose_unchecked(data, frame).write_row_major(out);
        };
        self.for_each(qs, poses.chunks_mut(16), n, run);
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
        let run = |data: &mut Data, (q, out): (&[f64], &mut [f64])| {
            self.fk_joints(data, q, self.joints_moving(frame));
            self.jacobian_from_poses(data, frame, reference);
            write_jacobian(data, out);
        };
        self.for_each(qs, jacobians.chunks_mut(size), n, run);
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
        let outs = poses.chunks_mut(16).zip(jacobians.chunks_mut(size));
        let run = |data: &mut Data, (q, (pose, jac)): (&[f64], (&mut [f64], &mut [f64]))| {
            self.fk_joints(data, q, self.joints_moving(frame));
            self.frame_pose_unchecked(data, frame).write_row_major(pose);
            self.jacobian_from_poses(data, frame, reference);
            write_jacobian(data, jac);
        };
        if n < PARALLEL_MIN {
            let mut data = self.data();
            qs.chunks(self.nq()).zip(outs).for_each(|item| run(&mut data, item));
        } else {
            let outs: Vec<_> = outs.collect();
            qs.par_chunks(self.nq()).zip(outs).for_each_init(|| self.data(), |d, item| run(d, item));
        }
        Ok(())
    }

    /// Runs `f` on each (configuration, output chunk), in parallel for large batches.
    fn for_each<'a, I, F>(&self, qs: &'a [f64], outs: I, n: usize, f: F)
    where
        I: Iterator<Item = &'a mut [f64]> + Send,
        F: Fn(&mut Data, (&'a [f64], &'a mut [f64])) + Sync + Send,
    {
        if n < PARALLEL_MIN {
            let mut data = self.data();
            qs.chunks(self.nq()).zip(outs).for_each(|item| f(&mut data, item));
        } else {
            let outs: Vec<&mut [f64]> = outs.collect();
            qs.par_chunks(self.nq()).zip(outs).for_each_init(|| self.data(), |d, item| f(d, item));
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
