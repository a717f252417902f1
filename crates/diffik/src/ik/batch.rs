//! Many targets at once, spread over the cores with rayon.
//!
//! Item `i` restarts from the seed `options.seed + i` (wrapping), so each
//! result equals the single solve [`Model::ik`] with that seed, whatever
//! the number of threads.

use std::sync::Arc;

use rayon::prelude::*;

use super::options::IkOptions;
use super::pose_library::PoseLibraries;
use super::result::IkResult;
use super::solve::{Solver, Start, Workspace};
use super::target::check_target;
use crate::error::{Error, Result};
use crate::spatial::SE3;
use crate::Model;

/// Below this many targets the batch stays on the calling thread.
const PARALLEL_MIN: usize = 8;

impl Model {
    /// Solves each of `targets`. `q0` is `None` (each item starts as
    /// [`Model::ik`] without a `q0`), `nq` values shared by every item, or `N * nq` values
    /// row-major (one start per item). Every target and start is checked
    /// before any solve; the error names the first bad item.
    pub fn ik_batch(&self, targets: &[SE3], q0: Option<&[f64]>, options: &IkOptions) -> Result<Vec<IkResult>> {
        self.ik_batch_with(targets, q0, options, &Arc::default())
    }

    /// [`Model::ik_batch`] drawing its starts on `libraries`, this model's
    /// (see [`Model::ik_with`]); every thread shares them.
    pub fn ik_batch_with(
        &self,
        targets: &[SE3],
        q0: Option<&[f64]>,
        options: &IkOptions,
        libraries: &Arc<PoseLibraries>,
    ) -> Result<Vec<IkResult>> {
        let solver = Solver::new(self, options)?;
        let n = targets.len();
        let nq = self.nq();
        let ws = Workspace::new(self, Arc::clone(libraries));
        let checked: Vec<SE3> = targets
            .iter()
            .enumerate()
            // Each name is made only for a bad item: checked again under it.
            .map(|(i, t)| check_target(t, "targets").or_else(|_| check_target(t, &format!("targets[{i}]"))))
            .collect::<Result<_>>()?;
        let starts: Vec<Vec<f64>> = match q0 {
            None => vec![solver.start(&ws, None, "q0")?],
            Some(q) if q.len() == nq => vec![solver.start(&ws, Some(q), "q0")?],
            Some(q) if q.len() == n * nq => q
                .chunks(nq.max(1))
                .enumerate()
                .map(|(i, row)| {
                    solver.start(&ws, Some(row), "q0").or_else(|_| solver.start(&ws, Some(row), &format!("q0[{i}]")))
                })
                .collect::<Result<_>>()?,
            Some(q) => {
                return Err(Error::SizeMismatch {
                    what: format!("q0 values for {n} targets of a {nq}-joint model ({nq} shared or {n} x {nq})"),
                    expected: n * nq,
                    got: q.len(),
                })
            }
        };
        let given = q0.is_some();
        let start = |i: usize| Start { q: if starts.len() == 1 { &starts[0] } else { &starts[i] }, given };
        let seed = |i: usize| options.seed.wrapping_add(i as u64);
        if n < PARALLEL_MIN {
            let mut ws = ws;
            return Ok(checked.iter().enumerate().map(|(i, t)| solver.solve(&mut ws, t, start(i), seed(i))).collect());
        }
        Ok(checked
            .par_iter()
            .enumerate()
            // One workspace per piece of work rayon splits off, reused by its items.
            .map_init(
                || Workspace::new(self, Arc::clone(libraries)),
                |ws, (i, t)| solver.solve(ws, t, start(i), seed(i)),
            )
            .collect())
    }
}
