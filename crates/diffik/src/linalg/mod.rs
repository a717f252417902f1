//! Pseudo-inverses (SVD and closed forms), damped least squares with fixed,
//! adaptive and selective damping, weighted inverses and null-space projection.
//!
//! Conventions: `J` is `m x n` (m task rows, n joints) and maps joint rates to
//! task rates, `x_dot = J q_dot`. Every inverse returned here is `n x m`; every
//! solve takes an m-vector `x_dot` and gives an n-vector `q_dot`. Units follow
//! `J` (for a geometric Jacobian: m/s and rad/s for `[v; w]`, rad/s for joints).
//! Any nalgebra matrix works as `J`: `DMatrix`, the `6 x n` `Matrix6xX` of
//! [`Data::jacobian`](crate::Data::jacobian), views.
//!
//! Two layers:
//! - allocating functions ([`pinv`], [`dls`], ...) that return the inverse as a
//!   `DMatrix`, for convenience and batched calls;
//! - [`LinalgWorkspace`], sized once for `m x n`, whose `solve_*` methods give
//!   `q_dot` without forming the inverse and without allocating.
//!
//! The singular-value cutoff `rcond` is relative: singular values
//! `sigma_i <= rcond * sigma_max` count as zero. Its default is
//! [`DEFAULT_RCOND`] = 1e-10.
//!
//! ```
//! use diffik::linalg::{self, LinalgWorkspace, DEFAULT_RCOND};
//! use nalgebra::{DMatrix, DVector};
//! let j = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 1.0, 0.0, 1.0, 1.0]);
//! let x_dot = DVector::from_vec(vec![0.1, -0.2]);
//! let j_pinv = linalg::pinv(&j, DEFAULT_RCOND)?; // 3 x 2
//! let mut ws = LinalgWorkspace::new(2, 3);
//! let mut q_dot = DVector::zeros(3);
//! ws.solve_pinv(&j, &x_dot, DEFAULT_RCOND, &mut q_dot)?;
//! assert!((&j_pinv * &x_dot - &q_dot).norm() < 1e-12);
//! assert!((&j * &q_dot - &x_dot).norm() < 1e-12);
//! # Ok::<(), diffik::Error>(())
//! ```

use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage, U1};

use crate::dense::gram::gram_pinv_alloc;
use crate::error::{check_vector, readable, Error, Result};

pub mod batch;
mod workspace;

pub use workspace::LinalgWorkspace;

/// Default relative singular-value cutoff of [`pinv`] and the SVD solves:
/// `sigma_i <= 1e-10 * sigma_max` counts as zero.
pub const DEFAULT_RCOND: f64 = 1e-10;

/// Default joint-step bound `gamma_max` of selectively damped least squares
/// (pi/4 rad, the value of Buss & Kim).
pub const DEFAULT_SDLS_GAMMA_MAX: f64 = std::f64::consts::FRAC_PI_4;

/// [`right_inverse`] and [`left_inverse`] refuse `J` when
/// `sigma_min <= NORMAL_EQUATIONS_RCOND * sigma_max` (about `sqrt(f64::EPSILON)`):
/// below it `J J^T` (or `J^T J`), whose condition number is the square of
/// `J`'s, is singular to working precision.
pub const NORMAL_EQUATIONS_RCOND: f64 = 1.5e-8;

// ---------------------------------------------------------------------------
// Input validation

pub(super) fn check_matrix<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    what: &str,
    j: &Matrix<f64, R, C, S>,
) -> Result<()> {
    let (m, n) = j.shape();
    match j.iter().position(|v| !v.is_finite()) {
        Some(idx) => {
            // iter() is column-major; report row/column and the row-major flat index
            let (r, c) = (idx % m, idx / m);
            Err(Error::NonFinite { what: format!("{what} entry ({r}, {c})"), index: r * n + c, value: j[(r, c)] })
        }
        None => check_magnitude(what, j.amax(), m, n),
    }
}

/// Refuses a matrix whose largest singular value may exceed the double
/// range: `sigma_max <= sqrt(m n) max|J_ij|`, so entries up to
/// `f64::MAX / sqrt(m n)` (about 1e307 for a 6 x 7 Jacobian) are accepted.
pub(crate) fn check_magnitude(what: &str, amax: f64, m: usize, n: usize) -> Result<()> {
    let limit = f64::MAX / ((m * n) as f64).sqrt().max(1.0);
    if amax <= limit {
        return Ok(());
    }
    Err(Error::invalid(
        what,
        format!(
            "its largest entry {} is above {}, where its singular values could exceed the double range; \
             scale it down (e.g. other units)",
            readable(amax),
            readable(limit)
        ),
    ))
}

pub(super) fn check_vec<D: Dim, S: RawStorage<f64, D>>(
    what: &str,
    v: &Matrix<f64, D, U1, S>,
    expected: usize,
) -> Result<()> {
    check_out(what, v, expected)?;
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite { what: what.to_string(), index, value: v[index] }),
        None => Ok(()),
    }
}

pub(super) fn check_out<D: Dim, S: RawStorage<f64, D>>(
    what: &str,
    v: &Matrix<f64, D, U1, S>,
    expected: usize,
) -> Result<()> {
    if v.nrows() != expected {
        return Err(Error::SizeMismatch { what: what.to_string(), expected, got: v.nrows() });
    }
    Ok(())
}

pub(crate) fn check_rcond(rcond: f64) -> Result<()> {
    if (0.0..1.0).contains(&rcond) {
        Ok(())
    } else {
        Err(Error::invalid(
            "rcond",
            format!(
                "expected a relative singular-value cutoff in [0, 1) (default {}), got {}",
                crate::error::py_float(DEFAULT_RCOND),
                crate::error::py_float(rcond)
            ),
        ))
    }
}

pub(crate) fn check_damping(name: &str, lambda: f64) -> Result<()> {
    if lambda.is_finite() && lambda >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            format!("expected a finite damping factor >= 0 (units of J's singular values, typically 1e-3 to 1e-1), got {lambda}"),
        ))
    }
}

pub(crate) fn check_positive(name: &str, value: f64, meaning: &str) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("expected a finite {meaning} > 0, got {value}")))
    }
}

/// Checks a weight vector: `expected` finite entries, each `> 0` (or `>= 0` with `allow_zero`).
pub(crate) fn check_weights(name: &str, w: &[f64], expected: usize, allow_zero: bool, meaning: &str) -> Result<()> {
    check_vector(name, w, expected)?;
    let bad = w.iter().position(|&v| if allow_zero { v < 0.0 } else { v <= 0.0 });
    match bad {
        Some(i) => {
            let bound = if allow_zero { ">= 0" } else { "> 0" };
            Err(Error::invalid(name, format!("{meaning} must be {bound}, got {} at index {i}", w[i])))
        }
        None => Ok(()),
    }
}

fn not_finite_result(hint: &str) -> Error {
    Error::Singular(format!("the result overflowed to a non-finite value; {hint}"))
}

pub(super) fn check_result(values: &[f64], hint: &str) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(not_finite_result(hint))
    }
}

/// `J^T (J J^T + lambda2 I)^-1` for `m <= n`, else `(J^T J + lambda2 I)^-1 J^T`
/// (equal for `lambda2 > 0`; the smaller Gram matrix is factored), by the
/// workspace's normal equations; `None` when the Gram matrix is not positive
/// definite. `ws` is sized for `J`.
fn normal_equations_inverse<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    ws: &mut LinalgWorkspace,
    j: &Matrix<f64, R, C, S>,
    lambda2: f64,
) -> Option<DMatrix<f64>> {
    let (m, n) = j.shape();
    let mut out = vec![0.0; n * m];
    ws.normal_inverse_into(j, lambda2, &mut out).then(|| DMatrix::from_row_slice(n, m, &out))
}

/// Thin SVD for the allocating functions: `u` is `m x k`, `s` has k
/// descending entries, `v` is `n x k`, `k = min(m, n)`.
///
/// Computed by the workspace's Jacobi SVD rather than nalgebra's `SVD`, whose
/// 0.35 release occasionally returns factors with `U S V^T != J` (errors of
/// 1e-9 and worse on matrices with close singular values).
struct ThinSvd {
    u: DMatrix<f64>,
    s: DVector<f64>,
    v: DMatrix<f64>,
}

fn thin_svd<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> ThinSvd {
    let mut ws = LinalgWorkspace::new(j.nrows(), j.ncols());
    ws.decompose(j);
    let (u, v) = ws.uv();
    ThinSvd { u: u.clone(), s: ws.singular_values().clone(), v: v.clone() }
}

/// Number of leading singular values kept by the relative cutoff (values descend).
pub(super) fn kept(s: &DVector<f64>, rcond: f64) -> usize {
    let cut = rcond * s.iter().copied().fold(0.0, f64::max);
    s.iter().take_while(|&&v| v > cut).count()
}

/// `V_r diag(g) U_r^T` (`n x m`) over the first `r` singular triplets.
fn svd_inverse(svd: &ThinSvd, r: usize, gain: impl Fn(f64) -> f64) -> DMatrix<f64> {
    let mut vs = svd.v.columns(0, r).into_owned();
    for (i, mut col) in vs.column_iter_mut().enumerate() {
        col *= gain(svd.s[i]);
    }
    vs * svd.u.columns(0, r).transpose()
}

// ---------------------------------------------------------------------------
// Allocating functions

/// Moore–Penrose pseudo-inverse `J^+` (`n x m`) of an `m x n` matrix of any
/// shape and rank, through the SVD (one-sided Jacobi): `J^+ = V diag(1/sigma_i) U^T` over
/// the singular values `sigma_i > rcond * sigma_max` (the others count as
/// zero). Pass [`DEFAULT_RCOND`] (1e-10) unless you have a reason; `rcond` must
/// be in `[0, 1)`. A zero matrix gives a zero inverse.
///
/// A wide or square `J` that a bound proves well-conditioned
/// (`cond(J) <= 1e3`, every singular value above the cutoff; see
/// [`crate::dense::gram`]) skips the SVD:
/// its `J^+` is the right inverse `J^T (J J^T)^-1`, by Cholesky with one step
/// of iterative refinement, as accurate as the SVD there (see
/// [`LinalgWorkspace`]).
///
/// `J^+ x_dot` is the minimum-norm least-squares solution of `x_dot = J q_dot`.
pub fn pinv<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>, rcond: f64) -> Result<DMatrix<f64>> {
    check_rcond(rcond)?;
    check_matrix("J", j)?;
    if let Some(p) = gram_pinv_alloc(j, rcond, 0.0) {
        check_result(p.as_slice(), "increase rcond")?;
        return Ok(p);
    }
    let svd = thin_svd(j);
    let r = kept(&svd.s, rcond);
    let p = svd_inverse(&svd, r, |s| 1.0 / s);
    check_result(p.as_slice(), "increase rcond")?;
    Ok(p)
}

/// Singular values of `J` (`m x n`), `min(m, n)` of them, descending.
pub fn singular_values<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> Result<DVector<f64>> {
    check_matrix("J", j)?;
    Ok(thin_svd(j).s)
}

/// Right inverse `J^T (J J^T)^-1` (`n x m`), the closed form for `m <= n`
/// (more columns than rows: redundant arm). Equals [`pinv`] when `J` has full
/// row rank.
///
/// Errors: `InvalidParameter` for `m > n`; `Singular` when `J` is
/// rank-deficient or nearly so (`sigma_min <= NORMAL_EQUATIONS_RCOND * sigma_max`).
pub fn right_inverse<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> Result<DMatrix<f64>> {
    check_matrix("J", j)?;
    let (m, n) = j.shape();
    if m > n {
        return Err(Error::invalid(
            "J",
            format!(
                "the right inverse J^T (J J^T)^-1 needs at least as many columns as rows, got {m} x {n}; \
                 use left_inverse for a tall J, or pinv / dls for any shape"
            ),
        ));
    }
    closed_form(j, NORMAL_EQUATIONS_RCOND, "right inverse J^T (J J^T)^-1")
}

/// Left inverse `(J^T J)^-1 J^T` (`n x m`), the closed form for `m >= n`
/// (more rows than columns: over-constrained). Equals [`pinv`] when `J` has
/// full column rank; `J_left x_dot` is then the least-squares solution.
///
/// Errors: `InvalidParameter` for `m < n`; `Singular` when `J` is
/// rank-deficient or nearly so (`sigma_min <= NORMAL_EQUATIONS_RCOND * sigma_max`).
pub fn left_inverse<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> Result<DMatrix<f64>> {
    check_matrix("J", j)?;
    let (m, n) = j.shape();
    if m < n {
        return Err(Error::invalid(
            "J",
            format!(
                "the left inverse (J^T J)^-1 J^T needs at least as many rows as columns, got {m} x {n}; \
                 use right_inverse for a wide J, or pinv / dls for any shape"
            ),
        ));
    }
    closed_form(j, NORMAL_EQUATIONS_RCOND, "left inverse (J^T J)^-1 J^T")
}

fn closed_form<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    rcond: f64,
    form: &str,
) -> Result<DMatrix<f64>> {
    let mut ws = LinalgWorkspace::new(j.nrows(), j.ncols());
    ws.svd(j)?;
    ws.check_full_rank(rcond, form)?;
    let inv = normal_equations_inverse(&mut ws, j, 0.0).ok_or_else(|| {
        Error::Singular(format!("the Gram matrix of the {form} is not positive definite; use pinv or dls"))
    })?;
    check_result(inv.as_slice(), "use pinv or dls")?;
    Ok(inv)
}

/// Inverse `J^-1` of a square `n x n` matrix (LU with partial pivoting).
///
/// Errors: `InvalidParameter` when `J` is not square; `Singular` when
/// `sigma_min <= DEFAULT_RCOND * sigma_max` (at or near a singularity).
pub fn inverse<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> Result<DMatrix<f64>> {
    check_matrix("J", j)?;
    let (m, n) = j.shape();
    if m != n {
        return Err(Error::invalid(
            "J",
            format!(
                "J^-1 needs a square J, got {m} x {n}; use right_inverse / left_inverse, or pinv / dls for any shape"
            ),
        ));
    }
    let mut ws = LinalgWorkspace::new(m, n);
    let (mut piv, mut inv) = (vec![0; n], DMatrix::zeros(n, n));
    ws.inverse_into(j, &mut piv, &mut inv)?;
    Ok(inv)
}

/// Damped least-squares inverse `J^T (J J^T + lambda^2 I)^-1` (`n x m`).
///
/// The lecture notes write the damping term `gamma I`; here `gamma = lambda^2`
/// and `damping` is `lambda` (units of J's singular values, `>= 0`). For
/// `lambda > 0` the result exists for every `J` and
/// `||J^# x_dot|| <= ||x_dot|| / (2 lambda)`: each singular direction gets the
/// gain `sigma / (sigma^2 + lambda^2)` instead of `1 / sigma`. The smaller of
/// `J J^T` and `J^T J` is factored (Cholesky); both give the same matrix.
///
/// Errors: `InvalidParameter` for negative or non-finite damping; `Singular`
/// when `lambda = 0` (or negligible) and `J` is rank-deficient.
pub fn dls<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>, damping: f64) -> Result<DMatrix<f64>> {
    check_damping("damping", damping)?;
    check_matrix("J", j)?;
    let mut ws = LinalgWorkspace::new(j.nrows(), j.ncols());
    let inv = normal_equations_inverse(&mut ws, j, damping * damping).ok_or_else(|| dls_singular(damping))?;
    check_result(inv.as_slice(), "increase the damping")?;
    Ok(inv)
}

pub(crate) fn dls_singular(damping: f64) -> Error {
    Error::Singular(format!(
        "J J^T + lambda^2 I is not positive definite at lambda = {damping} (J is rank-deficient and the damping \
         too small); use a damping > 0, e.g. 0.01, or pinv"
    ))
}

/// Adaptive damping factor `lambda` that is zero away from singularities and
/// grows to `lambda_max` at one (the scheme of KDL's weighted DLS solver):
///
/// `lambda^2 = (1 - (sigma_min / threshold)^2) lambda_max^2` when
/// `sigma_min < threshold`, else `lambda = 0`.
///
/// `sigma_min` is the smallest of the `min(m, n)` singular values of `J`,
/// `threshold` (`> 0`) the distance to the singularity at which damping starts,
/// both in J's units. Errors: `InvalidParameter` for a negative or non-finite
/// argument or a non-positive threshold.
pub fn adaptive_damping(sigma_min: f64, threshold: f64, lambda_max: f64) -> Result<f64> {
    if !(sigma_min.is_finite() && sigma_min >= 0.0) {
        return Err(Error::invalid("sigma_min", format!("expected a finite singular value >= 0, got {sigma_min}")));
    }
    check_positive("threshold", threshold, "singular-value threshold (units of J)")?;
    check_damping("lambda_max", lambda_max)?;
    if sigma_min < threshold {
        let r = sigma_min / threshold;
        Ok(lambda_max * (1.0 - r * r).sqrt())
    } else {
        Ok(0.0)
    }
}

/// DLS inverse (`n x m`) with the [`adaptive_damping`] of `J`'s smallest
/// singular value; returns the inverse and the `lambda` used. With `lambda = 0`
/// (far from a singularity) this is [`pinv`] with [`DEFAULT_RCOND`].
///
/// KDL takes `sigma_min = 0` when J has fewer than 6 columns; here it is always
/// the smallest of the `min(m, n)` singular values.
pub fn dls_adaptive<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    threshold: f64,
    lambda_max: f64,
) -> Result<(DMatrix<f64>, f64)> {
    check_positive("threshold", threshold, "singular-value threshold (units of J)")?;
    check_damping("lambda_max", lambda_max)?;
    check_matrix("J", j)?;
    if let Some(p) = gram_pinv_alloc(j, DEFAULT_RCOND, threshold) {
        // sigma_min >= threshold: no damping, the pseudo-inverse
        check_result(p.as_slice(), "increase lambda_max")?;
        return Ok((p, 0.0));
    }
    let s = thin_svd(j).s;
    let sigma_min = s.iter().copied().fold(f64::INFINITY, f64::min);
    if !sigma_min.is_finite() {
        // no singular values: m or n is zero
        return Ok((DMatrix::zeros(j.ncols(), j.nrows()), 0.0));
    }
    let lambda = adaptive_damping(sigma_min, threshold, lambda_max)?;
    let inv = if lambda > 0.0 { dls(j, lambda)? } else { pinv(j, DEFAULT_RCOND)? };
    Ok((inv, lambda))
}

/// Selectively damped least squares (Buss & Kim, 2005): the joint step
/// (n-vector) for the task step `x_dot` (m-vector). See
/// [`LinalgWorkspace::solve_sdls`] for the algorithm; this allocates a
/// workspace per call.
pub fn sdls<R: Dim, C: Dim, S: RawStorage<f64, R, C>, D: Dim, SX: RawStorage<f64, D>>(
    j: &Matrix<f64, R, C, S>,
    x_dot: &Matrix<f64, D, U1, SX>,
    gamma_max: f64,
) -> Result<DVector<f64>> {
    let mut ws = LinalgWorkspace::new(j.nrows(), j.ncols());
    let mut q = DVector::zeros(j.ncols());
    ws.solve_sdls(j, x_dot, gamma_max, &mut q)?;
    Ok(q)
}

/// Weighted pseudo-inverse (`n x m`) with diagonal joint weights `w_q` (n,
/// each `> 0`) and task weights `w_x` (m, each `>= 0`):
///
/// `J_W^+ = W_q^(-1/2) (W_x^(1/2) J W_q^(-1/2))^+ W_x^(1/2)`, `W = diag(w)`.
///
/// `J_W^+ x_dot` minimizes `q_dot^T W_q q_dot` among the minimizers of
/// `(J q_dot - x_dot)^T W_x (J q_dot - x_dot)`: a heavier joint moves less, a
/// heavier task row is tracked first, a zero task weight ignores its row. At
/// full row rank it is `W_q^-1 J^T (J W_q^-1 J^T)^-1` (no `W_x`); unit weights
/// give [`pinv`]. `rcond` applies to the scaled matrix.
pub fn weighted_pinv<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    w_q: &[f64],
    w_x: &[f64],
    rcond: f64,
) -> Result<DMatrix<f64>> {
    check_rcond(rcond)?;
    check_matrix("J", j)?;
    let (m, n) = j.shape();
    check_weights("w_q", w_q, n, false, "joint weights")?;
    check_weights("w_x", w_x, m, true, "task weights")?;
    let sx: Vec<f64> = w_x.iter().map(|w| w.sqrt()).collect();
    let sq: Vec<f64> = w_q.iter().map(|w| 1.0 / w.sqrt()).collect();
    let js = DMatrix::from_fn(m, n, |r, c| sx[r] * j[(r, c)] * sq[c]);
    let svd = thin_svd(&js);
    let r = kept(&svd.s, rcond);
    let p = svd_inverse(&svd, r, |s| 1.0 / s);
    let out = DMatrix::from_fn(n, m, |c, r| sq[c] * p[(c, r)] * sx[r]);
    check_result(out.as_slice(), "increase rcond or use less extreme weights")?;
    Ok(out)
}

/// Null-space projector `N = I - J^+ J` (`n x n`, symmetric, idempotent,
/// `J N = 0`), with the [`pinv`] cutoff `rcond`. `N z` is the part of a joint
/// velocity `z` that does not move the task.
pub fn nullspace_projector<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    rcond: f64,
) -> Result<DMatrix<f64>> {
    check_rcond(rcond)?;
    check_matrix("J", j)?;
    let n = j.ncols();
    let svd = thin_svd(j);
    let r = kept(&svd.s, rcond);
    let vr = svd.v.columns(0, r);
    Ok(DMatrix::identity(n, n) - vr * vr.transpose())
}

/// `q_dot = J^+ x_dot + (I - J^+ J) z` (n-vector): the minimum-norm solution
/// plus a secondary joint velocity `z` (n-vector, e.g. a gradient that moves
/// an elbow away from an obstacle) projected so that it leaves `x_dot`
/// unchanged. `rcond` as in [`pinv`].
pub fn solve_with_nullspace<R, C, S, D1, S1, D2, S2>(
    j: &Matrix<f64, R, C, S>,
    x_dot: &Matrix<f64, D1, U1, S1>,
    z: &Matrix<f64, D2, U1, S2>,
    rcond: f64,
) -> Result<DVector<f64>>
where
    R: Dim,
    C: Dim,
    S: RawStorage<f64, R, C>,
    D1: Dim,
    S1: RawStorage<f64, D1>,
    D2: Dim,
    S2: RawStorage<f64, D2>,
{
    check_rcond(rcond)?;
    check_matrix("J", j)?;
    let (m, n) = j.shape();
    check_vec("entries in x_dot (rows of J)", x_dot, m)?;
    check_vec("entries in z (columns of J)", z, n)?;
    let svd = thin_svd(j);
    let r = kept(&svd.s, rcond);
    let x = DVector::from_iterator(m, x_dot.iter().copied());
    let zv = DVector::from_iterator(n, z.iter().copied());
    let mut q = zv.clone();
    for i in 0..r {
        let v = svd.v.column(i);
        let coef = svd.u.column(i).dot(&x) / svd.s[i] - v.dot(&zv);
        q.axpy(coef, &v, 1.0);
    }
    check_result(q.as_slice(), "increase rcond")?;
    Ok(q)
}

#[cfg(test)]
mod tests;
