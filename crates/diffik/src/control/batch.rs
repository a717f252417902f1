//! Many robots stepped at once (parallel environments): `N` configurations
//! and `N` targets, row `r` stepped by controller `r` of a slice of `N`, on
//! all cores. Each controller keeps its own robot's state from call to call
//! (the previous rates of an acceleration limit, an MPC's plan, a solver's
//! warm start, the QP's damping against chattering), so a batch equals `N`
//! controllers stepped one by one, bit for bit.

use nalgebra::Vector6;
use rayon::prelude::*;

use super::result::Controller;
use crate::error::{Error, Result};
use crate::spatial::SE3;

/// Rows stepped by one rayon task.
const CHUNK: usize = 16;

/// Steps `controllers[r]` once at row `r` of `qs` (`N x nq` row-major)
/// toward `target(r)` moving with row `r` of `twists` (`N x 6`, or empty:
/// zero), writing its rates to row `r` of `out` (`N x nv`). `target` is called on
/// the worker threads, so a check or conversion of the targets runs in
/// parallel too. `N` is `controllers.len()`; the controllers are usually
/// `N` clones of one, made once and stepped by every call
/// (`vec![controller; N]`).
///
/// On an error some rows may have been stepped and others not.
pub fn step_batch<C: Controller>(
    controllers: &mut [C],
    qs: &[f64],
    target: &(dyn Fn(usize) -> Result<SE3> + Sync),
    twists: &[f64],
    dt: f64,
    out: &mut [f64],
) -> Result<()> {
    let rows = controllers.len();
    let n = controllers.first().map_or(0, |c| c.model().nv());
    let nq = controllers.first().map_or(0, |c| c.model().nq());
    let size = |what: &str, expected: usize, got: usize| {
        if expected == got {
            Ok(())
        } else {
            Err(Error::SizeMismatch { what: what.into(), expected, got })
        }
    };
    if let Some(other) = controllers.iter().find(|c| c.model().nv() != n || c.model().nq() != nq) {
        return size("joints of every controller of the batch", nq, other.model().nq());
    }
    size("joint values (N x nq, one row per controller)", rows * nq, qs.len())?;
    size("output values (N x nv)", rows * n, out.len())?;
    if !twists.is_empty() {
        size("twist values (N x 6)", rows * 6, twists.len())?;
    }
    if n == 0 {
        return Ok(());
    }
    out.par_chunks_mut(CHUNK * n).zip(controllers.par_chunks_mut(CHUNK)).enumerate().try_for_each(
        |(chunk, (o, cs))| -> Result<()> {
            for (i, (row, c)) in o.chunks_mut(n).zip(cs.iter_mut()).enumerate() {
                let r = chunk * CHUNK + i;
                let twist = if twists.is_empty() {
                    Vector6::zeros()
                } else {
                    Vector6::from_column_slice(&twists[6 * r..6 * r + 6])
                };
                c.set_target(target(r)?, twist);
                row.copy_from_slice(c.step(&qs[r * nq..(r + 1) * nq], dt)?.as_slice());
            }
            Ok(())
        },
    )
}
