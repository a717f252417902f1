//! The [`linalg`](crate::linalg) operations on batches of matrices stored
//! row-major, the layout numpy uses: `N` matrices `m x n` in one slice of
//! `N * m * n` values, outputs likewise (`(N, n, m)` for an inverse,
//! `(N, n, n)` for a projector, `(N, k)` singular values with
//! `k = min(m, n)`, `(N, n)` joint rates).
//!
//! One call with `N = 1` is a single matrix; the Python bindings use these
//! functions for single calls too, so a batch gives exactly the values of
//! the single calls. A call makes one workspace for its shape (a parallel
//! batch one per block of matrices), reused by its matrices: no allocation
//! per matrix. Batches of [`PARALLEL_MIN`] matrices and more are spread over
//! the cores with rayon.
//!
//! Per-item vectors (`x_dot`, `z`, weights) are given either once (`size`
//! values, shared by every matrix) or per matrix (`N * size` values).
//!
//! All inputs are checked before any work: a non-finite entry is reported
//! with its matrix index and (row, column); with `batch = true`, errors found
//! while computing (a rank-deficient matrix for a closed form) name the
//! first matrix, by index, that has the problem.
//!
//! ```
//! use diffik::linalg_batch;
//! // two 1 x 2 matrices: [1, 1] and [0, 2]
//! let js = [1.0, 1.0, 0.0, 2.0];
//! let mut out = [0.0; 4];
//! linalg_batch::pinv(&js, 1, 2, 1e-10, true, &mut out)?;
//! assert!((out[0] - 0.5).abs() < 1e-15 && (out[3] - 0.5).abs() < 1e-15);
//! # Ok::<(), diffik::Error>(())
//! ```

use nalgebra::{DMatrix, DVectorView, DVectorViewMut};
use rayon::prelude::*;

use super::{
    adaptive_damping, check_damping, check_magnitude, check_positive, check_rcond, check_weights, dls_singular, kept,
    LinalgWorkspace, DEFAULT_RCOND, NORMAL_EQUATIONS_RCOND,
};
use crate::dense::gram::GramPinvScratch;
use crate::error::{Error, Result};

/// Below this many matrices a batch stays on the calling thread.
pub const PARALLEL_MIN: usize = 64;

/// Matrices per parallel task.
const BLOCK: usize = 32;

// ---------------------------------------------------------------------------
// Per-thread kernel

/// Buffers for one `m x n` shape: the single-matrix workspace that does the
/// work, the current matrix in column-major order, and the outputs of the
/// inverses the workspace forms.
struct Kernel {
    m: usize,
    n: usize,
    ws: LinalgWorkspace,
    /// The current matrix (column-major), possibly scaled.
    j: DMatrix<f64>,
    /// An `n x m` inverse (column-major) and the scratch of the Gram route.
    inv: DMatrix<f64>,
    gram: GramPinvScratch,
    /// Row interchanges of the LU factorisation (square matrices only).
    piv: Vec<usize>,
    /// Task and joint scales of the weighted inverse.
    sx: Vec<f64>,
    sq: Vec<f64>,
}

impl Kernel {
    fn new(m: usize, n: usize) -> Self {
        let square = if m == n { n } else { 0 };
        Self {
            m,
            n,
            ws: LinalgWorkspace::new(m, n),
            j: DMatrix::zeros(m, n),
            inv: DMatrix::zeros(n, m),
            gram: GramPinvScratch::new(if m <= n { m } else { 0 }),
            piv: vec![0; square],
            sx: vec![0.0; m],
            sq: vec![0.0; n],
        }
    }

    /// Copies the row-major `item` (`m * n` values) into `self.j`.
    fn load(&mut self, item: &[f64]) {
        let (m, n) = (self.m, self.n);
        let dst = self.j.as_mut_slice();
        for (r, row) in item.chunks_exact(n).enumerate() {
            for (c, v) in row.iter().enumerate() {
                dst[c * m + r] = *v;
            }
        }
    }

    fn svd(&mut self) -> Result<()> {
        self.ws.svd(&self.j)
    }

    /// Number of singular values of the last SVD above `rcond * sigma_max`.
    fn kept(&self, rcond: f64) -> usize {
        kept(self.ws.singular_values(), rcond)
    }

    /// `out = V_r diag(gain(sigma_i)) U_r^T`, row-major `n x m`.
    fn write_svd_inverse(&self, r: usize, gain: impl Fn(f64) -> f64, out: &mut [f64]) {
        let m = self.m;
        let u = self.ws.left_singular_vectors();
        let v = self.ws.right_singular_vectors();
        let s = self.ws.singular_values();
        out.fill(0.0);
        for i in 0..r {
            let g = gain(s[i]);
            let ui = u.column(i);
            for (row, out_row) in v.column(i).iter().zip(out.chunks_exact_mut(m)) {
                let a = row * g;
                for (o, uc) in out_row.iter_mut().zip(ui.iter()) {
                    *o += a * uc;
                }
            }
        }
    }

    /// `self.inv` (column-major `n x m`) into the row-major `out`.
    fn write_inv(&self, out: &mut [f64]) {
        for (row, out_row) in out.chunks_exact_mut(self.m).enumerate() {
            for (col, x) in out_row.iter_mut().enumerate() {
                *x = self.inv[(row, col)];
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Validation and the driver

/// Number of matrices in `js`, after checking the shape and that every entry is finite.
fn check_batch(js: &[f64], m: usize, n: usize, batch: bool) -> Result<usize> {
    if m == 0 || n == 0 {
        return Err(Error::invalid(
            "J",
            format!("expected a matrix with at least one row and one column, got {m} x {n}"),
        ));
    }
    let size = m * n;
    if js.len() % size != 0 || (!batch && js.len() != size) {
        let expected = if batch { (js.len() / size + 1) * size } else { size };
        return Err(Error::SizeMismatch {
            what: format!("values of {m} x {n} matrices (a multiple of {size})"),
            expected,
            got: js.len(),
        });
    }
    if let Some(idx) = js.iter().position(|v| !v.is_finite()) {
        let (i, e) = (idx / size, idx % size);
        let (r, c) = (e / n, e % n);
        let what = if batch { format!("J[{i}] entry ({r}, {c})") } else { format!("J entry ({r}, {c})") };
        return Err(Error::NonFinite { what, index: e, value: js[idx] });
    }
    for (i, item) in js.chunks_exact(size).enumerate() {
        let amax = item.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let what = if batch { format!("J[{i}]") } else { "J".to_string() };
        check_magnitude(&what, amax, m, n)?;
    }
    Ok(js.len() / size)
}

/// Checks a per-item vector: `size` values (shared) or `count * size`; finite.
fn check_per_item(what: &str, values: &[f64], size: usize, count: usize) -> Result<()> {
    if values.len() != size && values.len() != count * size {
        return Err(Error::SizeMismatch {
            what: format!("values in {what} ({size} shared by every matrix, or {size} per matrix)"),
            expected: if count > 1 { count * size } else { size },
            got: values.len(),
        });
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(idx) => Err(Error::NonFinite {
            what: if values.len() == size { what.to_string() } else { format!("{what}[{}]", idx / size) },
            index: idx % size,
            value: values[idx],
        }),
        None => Ok(()),
    }
}

fn item(values: &[f64], size: usize, i: usize) -> &[f64] {
    if values.len() == size {
        values
    } else {
        values.get(i * size..(i + 1) * size).unwrap_or(&[])
    }
}

fn check_out(out: &[f64], expected: usize) -> Result<()> {
    if out.len() != expected {
        return Err(Error::SizeMismatch { what: "output values".to_string(), expected, got: out.len() });
    }
    Ok(())
}

/// Names the matrix an error belongs to.
fn in_item(i: usize, batch: bool, error: Error) -> Error {
    if !batch {
        return error;
    }
    match error {
        Error::Singular(s) => Error::Singular(format!("J[{i}]: {s}")),
        Error::InvalidParameter { name, reason } => {
            Error::InvalidParameter { name, reason: format!("J[{i}]: {reason}") }
        }
        Error::NonFinite { what, index, value } => Error::NonFinite { what: format!("{what} (J[{i}])"), index, value },
        other => other,
    }
}

fn check_result(out: &[f64], hint: &str) -> Result<()> {
    if out.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::Singular(format!("the result overflowed to a non-finite value; {hint}")))
    }
}

/// Runs `f(kernel, i, out_i, aux_i)` for each of the `count` matrices, with
/// `out_size` output values and `aux_size` auxiliary values per matrix
/// (`aux` may be empty when `aux_size` is 0). Returns the error of the
/// first failing matrix by index.
#[allow(clippy::too_many_arguments)]
fn drive<F>(
    m: usize,
    n: usize,
    count: usize,
    batch: bool,
    out: &mut [f64],
    out_size: usize,
    aux: &mut [f64],
    aux_size: usize,
    f: F,
) -> Result<()>
where
    F: Fn(&mut Kernel, usize, &mut [f64], &mut [f64]) -> Result<()> + Sync,
{
    check_out(out, count * out_size)?;
    check_out(aux, count * aux_size)?;
    if count == 0 {
        return Ok(());
    }
    let run_block = |kernel: &mut Kernel, first: usize, outs: &mut [f64], auxs: &mut [f64]| -> Result<()> {
        let items = outs.len() / out_size;
        for k in 0..items {
            let i = first + k;
            let o = &mut outs[k * out_size..(k + 1) * out_size];
            let a = match aux_size {
                0 => &mut [][..],
                s => &mut auxs[k * s..(k + 1) * s],
            };
            f(kernel, i, o, a).map_err(|e| in_item(i, batch, e))?;
        }
        Ok(())
    };
    if count < PARALLEL_MIN {
        return run_block(&mut Kernel::new(m, n), 0, out, aux);
    }
    let results: Vec<Result<()>> = if aux_size == 0 {
        out.par_chunks_mut(out_size * BLOCK)
            .enumerate()
            .map(|(b, outs)| run_block(&mut Kernel::new(m, n), b * BLOCK, outs, &mut []))
            .collect()
    } else {
        out.par_chunks_mut(out_size * BLOCK)
            .zip(aux.par_chunks_mut(aux_size * BLOCK))
            .enumerate()
            .map(|(b, (outs, auxs))| run_block(&mut Kernel::new(m, n), b * BLOCK, outs, auxs))
            .collect()
    };
    results.into_iter().collect()
}

fn jslice(js: &[f64], size: usize, i: usize) -> &[f64] {
    js.get(i * size..(i + 1) * size).unwrap_or(&[])
}

// ---------------------------------------------------------------------------
// Public operations

/// Moore–Penrose pseudo-inverses (see [`linalg::pinv`](crate::linalg::pinv)):
/// `js` holds `N` row-major `m x n` matrices, `out` receives `N` row-major
/// `n x m` inverses. `batch = false` demands exactly one matrix and leaves
/// the matrix index out of error messages.
pub fn pinv(js: &[f64], m: usize, n: usize, rcond: f64, batch: bool, out: &mut [f64]) -> Result<()> {
    check_rcond(rcond)?;
    let count = check_batch(js, m, n, batch)?;
    drive(m, n, count, batch, out, n * m, &mut [], 0, |k, i, o, _| {
        let jm = jslice(js, m * n, i);
        k.load(jm);
        // Well-conditioned wide J: the Gram route, several times faster than
        // the SVD and as accurate there.
        if k.ws.gram_pinv_into(&k.j, rcond, 0.0, &mut k.gram, &mut k.inv) {
            k.write_inv(o);
            return check_result(o, "increase rcond");
        }
        k.svd()?;
        let r = k.kept(rcond);
        k.write_svd_inverse(r, |s| 1.0 / s, o);
        check_result(o, "increase rcond")
    })
}

/// Singular values, `min(m, n)` per matrix, descending, into `out` (`N * k`).
pub fn singular_values(js: &[f64], m: usize, n: usize, batch: bool, out: &mut [f64]) -> Result<()> {
    let count = check_batch(js, m, n, batch)?;
    drive(m, n, count, batch, out, m.min(n), &mut [], 0, |k, i, o, _| {
        k.load(jslice(js, m * n, i));
        k.svd()?;
        o.copy_from_slice(k.ws.singular_values().as_slice());
        Ok(())
    })
}

/// Damped least-squares inverses `J^T (J J^T + lambda^2 I)^-1` (see
/// [`linalg::dls`](crate::linalg::dls); `damping = lambda`, the notes'
/// `gamma = lambda^2`), by Cholesky of the smaller Gram matrix; `out` is `N * n * m`.
pub fn dls(js: &[f64], m: usize, n: usize, damping: f64, batch: bool, out: &mut [f64]) -> Result<()> {
    check_damping("damping", damping)?;
    let count = check_batch(js, m, n, batch)?;
    drive(m, n, count, batch, out, n * m, &mut [], 0, |k, i, o, _| {
        if !k.ws.normal_inverse_row_major(jslice(js, m * n, i), damping * damping, o) {
            return Err(dls_singular(damping));
        }
        check_result(o, "increase the damping")
    })
}

/// DLS inverses with the adaptive damping of
/// [`linalg::adaptive_damping`](crate::linalg::adaptive_damping) (KDL's
/// weighted-DLS scheme): per matrix, `lambda^2 = (1 - (sigma_min /
/// threshold)^2) lambda_max^2` when `sigma_min < threshold`, else 0. Through
/// the SVD: `J^# = sum_i sigma_i / (sigma_i^2 + lambda^2) v_i u_i^T` (the
/// [`DEFAULT_RCOND`] cutoff when `lambda = 0`). `out` is `N * n * m`,
/// `lambdas` (`N`) receives the damping used.
#[allow(clippy::too_many_arguments)]
pub fn dls_adaptive(
    js: &[f64],
    m: usize,
    n: usize,
    threshold: f64,
    lambda_max: f64,
    batch: bool,
    out: &mut [f64],
    lambdas: &mut [f64],
) -> Result<()> {
    check_positive("threshold", threshold, "singular-value threshold (units of J)")?;
    check_damping("lambda_max", lambda_max)?;
    let count = check_batch(js, m, n, batch)?;
    drive(m, n, count, batch, out, n * m, lambdas, 1, |k, i, o, lam| {
        k.load(jslice(js, m * n, i));
        k.svd()?;
        let s = k.ws.singular_values();
        let sigma_min = s.iter().copied().fold(f64::INFINITY, f64::min);
        let lambda = adaptive_damping(sigma_min, threshold, lambda_max)?;
        if lambda > 0.0 {
            let l2 = lambda * lambda;
            k.write_svd_inverse(s.len(), |s| s / (s * s + l2), o);
        } else {
            let r = k.kept(DEFAULT_RCOND);
            k.write_svd_inverse(r, |s| 1.0 / s, o);
        }
        lam.fill(lambda);
        check_result(o, "increase lambda_max")
    })
}

/// Right inverses `J^T (J J^T)^-1` (`m <= n`), see
/// [`linalg::right_inverse`](crate::linalg::right_inverse): refused with
/// `Singular` when `sigma_min <= NORMAL_EQUATIONS_RCOND * sigma_max`.
pub fn right_inverse(js: &[f64], m: usize, n: usize, batch: bool, out: &mut [f64]) -> Result<()> {
    if m > n {
        return Err(Error::invalid(
            "J",
            format!(
                "the right inverse J^T (J J^T)^-1 needs at least as many columns as rows, got {m} x {n}; \
                 use left_inverse for a tall J, or pinv / dls for any shape"
            ),
        ));
    }
    closed_form(js, m, n, batch, out, "right inverse J^T (J J^T)^-1")
}

/// Left inverses `(J^T J)^-1 J^T` (`m >= n`), see
/// [`linalg::left_inverse`](crate::linalg::left_inverse).
pub fn left_inverse(js: &[f64], m: usize, n: usize, batch: bool, out: &mut [f64]) -> Result<()> {
    if m < n {
        return Err(Error::invalid(
            "J",
            format!(
                "the left inverse (J^T J)^-1 J^T needs at least as many rows as columns, got {m} x {n}; \
                 use right_inverse for a wide J, or pinv / dls for any shape"
            ),
        ));
    }
    closed_form(js, m, n, batch, out, "left inverse (J^T J)^-1 J^T")
}

fn closed_form(js: &[f64], m: usize, n: usize, batch: bool, out: &mut [f64], form: &str) -> Result<()> {
    let count = check_batch(js, m, n, batch)?;
    drive(m, n, count, batch, out, n * m, &mut [], 0, |k, i, o, _| {
        k.load(jslice(js, m * n, i));
        k.svd()?;
        k.ws.check_full_rank(NORMAL_EQUATIONS_RCOND, form)?;
        if !k.ws.normal_inverse_into(&k.j, 0.0, o) {
            return Err(Error::Singular(format!(
                "the Gram matrix of the {form} is not positive definite; use pinv or dls"
            )));
        }
        check_result(o, "use pinv or dls")
    })
}

/// Inverses `J^-1` of square matrices (LU with partial pivoting),
/// refused with `Singular` when `sigma_min <= DEFAULT_RCOND * sigma_max`.
pub fn inverse(js: &[f64], m: usize, n: usize, batch: bool, out: &mut [f64]) -> Result<()> {
    if m != n {
        return Err(Error::invalid(
            "J",
            format!(
                "J^-1 needs a square J, got {m} x {n}; use right_inverse / left_inverse, or pinv / dls for any shape"
            ),
        ));
    }
    let count = check_batch(js, m, n, batch)?;
    drive(m, n, count, batch, out, n * n, &mut [], 0, |k, i, o, _| {
        k.load(jslice(js, m * n, i));
        k.ws.inverse_into(&k.j, &mut k.piv, &mut k.inv)?;
        k.write_inv(o);
        Ok(())
    })
}

/// Weighted pseudo-inverses `W_q^(-1/2) (W_x^(1/2) J W_q^(-1/2))^+ W_x^(1/2)`
/// (see [`linalg::weighted_pinv`](crate::linalg::weighted_pinv)); `w_q` holds
/// `n` joint weights (each `> 0`) and `w_x` `m` task weights (each `>= 0`),
/// shared or per matrix. `out` is `N * n * m`.
#[allow(clippy::too_many_arguments)]
pub fn weighted_pinv(
    js: &[f64],
    m: usize,
    n: usize,
    w_q: &[f64],
    w_x: &[f64],
    rcond: f64,
    batch: bool,
    out: &mut [f64],
) -> Result<()> {
    check_rcond(rcond)?;
    let count = check_batch(js, m, n, batch)?;
    check_per_item("joint weights", w_q, n, count)?;
    check_per_item("task weights", w_x, m, count)?;
    for w in w_q.chunks_exact(n) {
        check_weights("joint_weights", w, n, false, "joint weights")?;
    }
    for w in w_x.chunks_exact(m) {
        check_weights("task_weights", w, m, true, "task weights")?;
    }
    drive(m, n, count, batch, out, n * m, &mut [], 0, |k, i, o, _| {
        for (s, w) in k.sx.iter_mut().zip(item(w_x, m, i)) {
            *s = w.sqrt();
        }
        for (s, w) in k.sq.iter_mut().zip(item(w_q, n, i)) {
            *s = 1.0 / w.sqrt();
        }
        let jm = jslice(js, m * n, i);
        for (r, row) in jm.chunks_exact(n).enumerate() {
            for (c, v) in row.iter().enumerate() {
                k.j[(r, c)] = k.sx[r] * v * k.sq[c];
            }
        }
        if k.j.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "joint_weights",
                "W_x^(1/2) J W_q^(-1/2) overflowed; use weights closer to 1 (or rescale J)",
            ));
        }
        k.svd()?;
        let r = k.kept(rcond);
        k.write_svd_inverse(r, |s| 1.0 / s, o);
        for (row, out_row) in o.chunks_exact_mut(m).enumerate() {
            for (col, v) in out_row.iter_mut().enumerate() {
                *v *= k.sq[row] * k.sx[col];
            }
        }
        check_result(o, "increase rcond or use less extreme weights")
    })
}

/// Null-space projectors `I - J^+ J` (row-major `n x n` each, `N * n * n`
/// in all), with the [`pinv`] cutoff `rcond`.
pub fn nullspace_projector(js: &[f64], m: usize, n: usize, rcond: f64, batch: bool, out: &mut [f64]) -> Result<()> {
    check_rcond(rcond)?;
    let count = check_batch(js, m, n, batch)?;
    drive(m, n, count, batch, out, n * n, &mut [], 0, |k, i, o, _| {
        k.load(jslice(js, m * n, i));
        k.svd()?;
        let r = k.kept(rcond);
        let v = k.ws.right_singular_vectors();
        for (a, out_row) in o.chunks_exact_mut(n).enumerate() {
            for (b, val) in out_row.iter_mut().enumerate() {
                let mut p = if a == b { 1.0 } else { 0.0 };
                for c in 0..r {
                    p -= v[(a, c)] * v[(b, c)];
                }
                *val = p;
            }
        }
        Ok(())
    })
}

/// `q_dot = J^+ x_dot` per matrix (`N * n`) without forming the inverse
/// ([`LinalgWorkspace::solve_pinv`]); `x_dot` is `m` values (shared) or `N * m`.
#[allow(clippy::too_many_arguments)]
pub fn solve_pinv(
    js: &[f64],
    m: usize,
    n: usize,
    x_dot: &[f64],
    rcond: f64,
    batch: bool,
    out: &mut [f64],
) -> Result<()> {
    check_rcond(rcond)?;
    let count = check_batch(js, m, n, batch)?;
    check_per_item("x_dot", x_dot, m, count)?;
    drive(m, n, count, batch, out, n, &mut [], 0, |k, i, o, _| {
        k.load(jslice(js, m * n, i));
        let x = DVectorView::from_slice(item(x_dot, m, i), m);
        let mut q = DVectorViewMut::from_slice(o, n);
        k.ws.solve_pinv(&k.j, &x, rcond, &mut q)
    })
}

/// `q_dot = J^T (J J^T + lambda^2 I)^-1 x_dot` per matrix (`N * n`) by
/// Cholesky, without forming the inverse ([`LinalgWorkspace::solve_dls`]).
#[allow(clippy::too_many_arguments)]
pub fn solve_dls(
    js: &[f64],
    m: usize,
    n: usize,
    x_dot: &[f64],
    damping: f64,
    batch: bool,
    out: &mut [f64],
) -> Result<()> {
    check_damping("damping", damping)?;
    let count = check_batch(js, m, n, batch)?;
    check_per_item("x_dot", x_dot, m, count)?;
    drive(m, n, count, batch, out, n, &mut [], 0, |k, i, o, _| {
        k.load(jslice(js, m * n, i));
        let x = DVectorView::from_slice(item(x_dot, m, i), m);
        let mut q = DVectorViewMut::from_slice(o, n);
        k.ws.solve_dls(&k.j, &x, damping, &mut q)
    })
}

/// Adaptive-damping DLS solves ([`LinalgWorkspace::solve_dls_adaptive`]):
/// `q_dot` into `out` (`N * n`) and the damping used into `lambdas` (`N`).
#[allow(clippy::too_many_arguments)]
pub fn solve_dls_adaptive(
    js: &[f64],
    m: usize,
    n: usize,
    x_dot: &[f64],
    threshold: f64,
    lambda_max: f64,
    batch: bool,
    out: &mut [f64],
    lambdas: &mut [f64],
) -> Result<()> {
    check_positive("threshold", threshold, "singular-value threshold (units of J)")?;
    check_damping("lambda_max", lambda_max)?;
    let count = check_batch(js, m, n, batch)?;
    check_per_item("x_dot", x_dot, m, count)?;
    drive(m, n, count, batch, out, n, lambdas, 1, |k, i, o, lam| {
        k.load(jslice(js, m * n, i));
        let x = DVectorView::from_slice(item(x_dot, m, i), m);
        let mut q = DVectorViewMut::from_slice(o, n);
        let lambda = k.ws.solve_dls_adaptive(&k.j, &x, threshold, lambda_max, &mut q)?;
        lam.fill(lambda);
        Ok(())
    })
}

/// Selectively damped least squares (Buss & Kim, 2005; see
/// [`LinalgWorkspace::solve_sdls`]): joint steps (`N * n`) for the task
/// steps `x_dot` (`m` shared, or `N * m`), each joint's step bounded by
/// `gamma_max` (rad).
pub fn sdls(js: &[f64], m: usize, n: usize, x_dot: &[f64], gamma_max: f64, batch: bool, out: &mut [f64]) -> Result<()> {
    check_positive("gamma_max", gamma_max, "joint step bound (rad, default pi/4)")?;
    let count = check_batch(js, m, n, batch)?;
    check_per_item("x_dot", x_dot, m, count)?;
    drive(m, n, count, batch, out, n, &mut [], 0, |k, i, o, _| {
        k.load(jslice(js, m * n, i));
        let x = DVectorView::from_slice(item(x_dot, m, i), m);
        let mut q = DVectorViewMut::from_slice(o, n);
        k.ws.solve_sdls(&k.j, &x, gamma_max, &mut q)
    })
}

/// `q_dot = J^+ x_dot + (I - J^+ J) z` per matrix (`N * n`), `x_dot` (`m`
/// or `N * m`) and `z` (`n` or `N * n`) shared or per matrix; see
/// [`LinalgWorkspace::solve_nullspace`].
#[allow(clippy::too_many_arguments)]
pub fn solve_with_nullspace(
    js: &[f64],
    m: usize,
    n: usize,
    x_dot: &[f64],
    z: &[f64],
    rcond: f64,
    batch: bool,
    out: &mut [f64],
) -> Result<()> {
    check_rcond(rcond)?;
    let count = check_batch(js, m, n, batch)?;
    check_per_item("x_dot", x_dot, m, count)?;
    check_per_item("q_dot0", z, n, count)?;
    drive(m, n, count, batch, out, n, &mut [], 0, |k, i, o, _| {
        k.load(jslice(js, m * n, i));
        let x = DVectorView::from_slice(item(x_dot, m, i), m);
        let zv = DVectorView::from_slice(item(z, n, i), n);
        let mut q = DVectorViewMut::from_slice(o, n);
        k.ws.solve_nullspace(&k.j, &x, &zv, rcond, &mut q)
    })
}

#[cfg(test)]
mod tests;
