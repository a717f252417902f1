//! Many robots stepped at once (parallel environments): `N` configurations
//! and `N` targets, each stepped by its own copy of one controller, on all
//! cores. Results equal `N` single steps.

use nalgebra::Vector6;
use rayon::prelude::*;

use super::result::Controller;
use crate::error::{Error, Result};
use crate::spatial::SE3;

/// Steps `controller` once per row: `qs` is `N x n` row-major, `target(r)`
/// the target pose of row `r` (called on the worker threads, so a check or
/// conversion of the targets runs in parallel too), `twists` `N x 6` (or
/// empty: zero), `out` `N x n`. Rows are split over rayon's threads in
/// chunks; each chunk works on its own clone, reset to `controller`'s state
/// before each row, so `controller` itself is not changed and the rates
/// equal `N` single steps.
pub fn step_batch<C: Controller + Clone + Sync>(
    controller: &C,
    qs: &[f64],
    target: &(dyn Fn(usize) -> Result<SE3> + Sync),
    twists: &[f64],
    dt: f64,
    out: &mut [f64],
) -> Result<()> {
    let n = controller.model().nv();
    let rows = qs.len().checked_div(n).unwrap_or(0);
    let size = |what: &str, expected: usize, got: usize| {
        if expected == got {
            Ok(())
        } else {
            Err(Error::SizeMismatch { what: what.into(), expected, got })
        }
    };
    size("joint values (N x n)", rows * n, qs.len())?;
    size("output values (N x n)", rows * n, out.len())?;
    if !twists.is_empty() {
        size("twist values (N x 6)", rows * 6, twists.len())?;
    }
    const CHUNK: usize = 64;
    out.par_chunks_mut(CHUNK * n.max(1)).enumerate().try_for_each_init(
        || controller.clone(),
        |c, (chunk, o)| -> Result<()> {
            for (i, row) in o.chunks_mut(n.max(1)).enumerate() {
                let r = chunk * CHUNK + i;
                let target = target(r)?;
                let twist = if twists.is_empty() {
                    Vector6::zeros()
                } else {
                    Vector6::from_column_slice(&twists[6 * r..6 * r + 6])
                };
                c.reset_from(controller);
                c.set_target(target, twist);
                row.copy_from_slice(c.step(&qs[r * n..r * n + n], dt)?.as_slice());
            }
            Ok(())
        },
    )
}
