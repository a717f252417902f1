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

use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage, RawStorageMut, U1};

use crate::error::{check_vector, Error, Result};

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

/// Sweep budget of the workspace's Jacobi SVD; a few sweeps suffice for
/// robot-sized matrices (convergence is quadratic).
const JACOBI_MAX_SWEEPS: usize = 40;

// ---------------------------------------------------------------------------
// Input validation

fn check_matrix<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(what: &str, j: &Matrix<f64, R, C, S>) -> Result<()> {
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
            "its largest entry {amax:e} is above {limit:.3e}, where its singular values could exceed the double range; \
             scale it down (e.g. other units)"
        ),
    ))
}

fn check_vec<D: Dim, S: RawStorage<f64, D>>(what: &str, v: &Matrix<f64, D, U1, S>, expected: usize) -> Result<()> {
    if v.nrows() != expected {
        return Err(Error::SizeMismatch { what: what.to_string(), expected, got: v.nrows() });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite { what: what.to_string(), index, value: v[index] }),
        None => Ok(()),
    }
}

fn check_out<D: Dim, S: RawStorage<f64, D>>(what: &str, v: &Matrix<f64, D, U1, S>, expected: usize) -> Result<()> {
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
            format!("expected a relative singular-value cutoff in [0, 1) (default {DEFAULT_RCOND:e}), got {rcond}"),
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

fn check_result(values: &[f64], hint: &str) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(not_finite_result(hint))
    }
}

fn to_dmatrix<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> DMatrix<f64> {
    let (m, n) = j.shape();
    DMatrix::from_iterator(m, n, j.iter().copied())
}

// ---------------------------------------------------------------------------
// Dense kernels shared by both layers

/// In-place Cholesky `G = L L^T` of a symmetric `k x k` matrix; only the lower
/// triangle is read and overwritten with `L`. Returns `false` when a pivot is
/// not above `k * eps * max(diag G)`, i.e. `G` is not positive definite to
/// working precision.
pub(crate) fn cholesky_in_place(g: &mut DMatrix<f64>) -> bool {
    let k = g.nrows();
    if k == 0 {
        return true;
    }
    let data = g.as_mut_slice();
    let mut max_diag = 0.0_f64;
    for col in data.chunks_exact(k).enumerate().map(|(c, col)| col.get(c)) {
        max_diag = max_diag.max(col.copied().unwrap_or(0.0));
    }
    let tol = k as f64 * f64::EPSILON * max_diag;
    // left-looking, by columns (column-major storage: contiguous updates);
    // each entry subtracts its terms in the same order as the textbook row form
    for c in 0..k {
        let (done, rest) = data.split_at_mut(c * k);
        let Some(col_c) = rest.get_mut(c..k) else { return false };
        for col_l in done.chunks_exact(k) {
            let Some(seg) = col_l.get(c..k) else { return false };
            let f = seg[0];
            for (a, b) in col_c.iter_mut().zip(seg) {
                *a -= f * b;
            }
        }
        let Some((d, below)) = col_c.split_first_mut() else { return false };
        // written so that NaN also fails
        if (*d).partial_cmp(&tol) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        let dc = d.sqrt();
        *d = dc;
        below.iter_mut().for_each(|v| *v /= dc);
    }
    true
}

/// Solves `L L^T y = b` in place, `L` from [`cholesky_in_place`], `b` of length k.
pub(crate) fn cholesky_solve(l: &DMatrix<f64>, b: &mut [f64]) {
    let k = l.nrows();
    if b.len() != k || k > MAX_RECIPROCALS {
        cholesky_solve_by_division(l, b);
        return;
    }
    let data = l.as_slice();
    // reciprocals of the pivots first: independent divisions, then multiplications
    // on the dependent chain of the substitutions
    let mut inv = [0.0; MAX_RECIPROCALS];
    for ((slot, col), c) in inv.iter_mut().zip(data.chunks_exact(k)).zip(0..) {
        *slot = 1.0 / col[c];
    }
    for ((c, col), &ic) in data.chunks_exact(k).enumerate().zip(&inv) {
        let (head, tail) = b.split_at_mut(c + 1);
        let v = head[c] * ic;
        head[c] = v;
        for (x, lv) in tail.iter_mut().zip(&col[c + 1..]) {
            *x -= lv * v;
        }
    }
    for ((c, col), &ic) in data.chunks_exact(k).enumerate().zip(&inv).rev() {
        let (head, tail) = b.split_at_mut(c + 1);
        let mut s = head[c];
        for (x, lv) in tail.iter().zip(&col[c + 1..]) {
            s -= lv * x;
        }
        head[c] = s * ic;
    }
}

/// Largest factor whose pivot reciprocals [`cholesky_solve`] keeps on the stack.
const MAX_RECIPROCALS: usize = 16;

fn cholesky_solve_by_division(l: &DMatrix<f64>, b: &mut [f64]) {
    let k = l.nrows();
    if b.len() != k {
        return;
    }
    let data = l.as_slice();
    for (c, col) in data.chunks_exact(k).enumerate() {
        let (head, tail) = b.split_at_mut(c + 1);
        let v = head[c] / col[c];
        head[c] = v;
        for (x, lv) in tail.iter_mut().zip(&col[c + 1..]) {
            *x -= lv * v;
        }
    }
    for (c, col) in data.chunks_exact(k).enumerate().rev() {
        let (head, tail) = b.split_at_mut(c + 1);
        let mut s = head[c];
        for (x, lv) in tail.iter().zip(&col[c + 1..]) {
            s -= lv * x;
        }
        head[c] = s / col[c];
    }
}

/// Lower triangle of `A^T A + lambda2 I` into `g` (`k x k`), `A` being `p x k`.
fn gram_lower(a: &DMatrix<f64>, lambda2: f64, g: &mut DMatrix<f64>) {
    let (p, k) = a.shape();
    if p == 0 {
        g.fill(0.0);
        g.fill_diagonal(lambda2);
        return;
    }
    let cols = a.as_slice();
    let out = g.as_mut_slice();
    for (c, (ac, gc)) in cols.chunks_exact(p).zip(out.chunks_exact_mut(k)).enumerate() {
        for (r, ar) in cols.chunks_exact(p).enumerate().skip(c) {
            if let Some(slot) = gc.get_mut(r) {
                *slot = ar.iter().zip(ac).map(|(x, y)| x * y).sum();
            }
        }
        if let Some(d) = gc.get_mut(c) {
            *d += lambda2;
        }
    }
}

/// Hestenes one-sided Jacobi SVD in place. `a` (`p x k`, `p >= k`) is rotated
/// from the right until its columns are orthogonal: `A V = W`. On return the
/// columns of `a` are the unit left singular vectors (zero columns for zero
/// singular values), `rot` is `V` (`k x k`) and `sigma` the singular values,
/// all sorted by descending singular value, so `A = a diag(sigma) rot^T`.
///
/// Chosen for the workspace because it runs in the given buffers without
/// allocating and keeps small singular values accurate.
fn jacobi_svd(a: &mut DMatrix<f64>, rot: &mut DMatrix<f64>, sigma: &mut DVector<f64>) {
    let (p, k) = a.shape();
    rot.fill_with_identity();
    // scale to max |a_ij| = 1 so squared norms neither overflow nor underflow
    let scale = a.amax();
    if k == 0 || scale == 0.0 {
        sigma.fill(0.0);
        return;
    }
    a.scale_mut(1.0 / scale);
    let tol = p as f64 * f64::EPSILON;
    let data = a.as_mut_slice();
    let vdata = rot.as_mut_slice();
    for _ in 0..JACOBI_MAX_SWEEPS {
        // fresh squared norms each sweep; the updates below drift slowly
        for (s, col) in sigma.iter_mut().zip(data.chunks_exact(p)) {
            *s = col.iter().map(|v| v * v).sum();
        }
        // columns in descending norm order: about one sweep fewer to converge
        for i in 0..k {
            let mut best = i;
            for c in i + 1..k {
                if sigma[c] > sigma[best] {
                    best = c;
                }
            }
            if best != i {
                sigma.swap_rows(i, best);
                for r in 0..p {
                    data.swap(i * p + r, best * p + r);
                }
                for r in 0..k {
                    vdata.swap(i * k + r, best * k + r);
                }
            }
        }
        let mut rotated = false;
        for j in 1..k {
            for i in 0..j {
                let (head, tail) = data.split_at_mut(j * p);
                let ci = &mut head[i * p..(i + 1) * p];
                let cj = &mut tail[..p];
                let alpha = sigma[i];
                let beta = sigma[j];
                let gamma: f64 = ci.iter().zip(cj.iter()).map(|(x, y)| x * y).sum();
                if gamma.abs() <= tol * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                // sqrt(1 + zeta^2) without hypot (a fifth of the SVD's time); no
                // overflow below 1e150, and above it the root is |zeta| to rounding
                let za = zeta.abs();
                let root = if za < 1e150 { (1.0 + za * za).sqrt() } else { za };
                let t = zeta.signum() / (za + root);
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for (x, y) in ci.iter_mut().zip(cj.iter_mut()) {
                    let (xv, yv) = (*x, *y);
                    *x = c * xv - s * yv;
                    *y = s * xv + c * yv;
                }
                let (vhead, vtail) = vdata.split_at_mut(j * k);
                let vi = &mut vhead[i * k..(i + 1) * k];
                let vj = &mut vtail[..k];
                for (x, y) in vi.iter_mut().zip(vj.iter_mut()) {
                    let (xv, yv) = (*x, *y);
                    *x = c * xv - s * yv;
                    *y = s * xv + c * yv;
                }
                sigma[i] = alpha - t * gamma;
                sigma[j] = beta + t * gamma;
            }
        }
        if !rotated {
            break;
        }
    }
    for (s, col) in sigma.iter_mut().zip(data.chunks_exact_mut(p)) {
        let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
        *s = norm * scale;
        let inv = if norm > 0.0 { 1.0 / norm } else { 0.0 };
        col.iter_mut().for_each(|v| *v *= inv);
    }
    // selection sort: k is small and each swap moves whole columns
    for i in 0..k {
        let mut best = i;
        for c in i + 1..k {
            if sigma[c] > sigma[best] {
                best = c;
            }
        }
        if best != i {
            sigma.swap_rows(i, best);
            a.swap_columns(i, best);
            rot.swap_columns(i, best);
        }
    }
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
    ThinSvd { u: u.clone(), s: ws.sigma.clone(), v: v.clone() }
}

/// Number of leading singular values kept by the relative cutoff (values descend).
fn kept(s: &DVector<f64>, rcond: f64) -> usize {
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

/// `J^T (J J^T + lambda2 I)^-1` for `m <= n`, else `(J^T J + lambda2 I)^-1 J^T`
/// (equal for `lambda2 > 0`; the smaller Gram matrix is factored). `None` when
/// the Gram matrix is not positive definite.
fn normal_equations_inverse(j: &DMatrix<f64>, lambda2: f64) -> Option<DMatrix<f64>> {
    let (m, n) = j.shape();
    if m <= n {
        let jt = j.transpose();
        let mut g = DMatrix::zeros(m, m);
        gram_lower(&jt, lambda2, &mut g);
        if !cholesky_in_place(&mut g) {
            return None;
        }
        // X = G^-1 J, column by column; the inverse is X^T
        let mut x = j.clone();
        if m > 0 {
            x.as_mut_slice().chunks_exact_mut(m).for_each(|col| cholesky_solve(&g, col));
        }
        Some(x.transpose())
    } else {
        let mut g = DMatrix::zeros(n, n);
        gram_lower(j, lambda2, &mut g);
        if !cholesky_in_place(&mut g) {
            return None;
        }
        let mut x = j.transpose();
        if n > 0 {
            x.as_mut_slice().chunks_exact_mut(n).for_each(|col| cholesky_solve(&g, col));
        }
        Some(x)
    }
}

fn check_full_rank(j: &DMatrix<f64>, rcond: f64, form: &str) -> Result<()> {
    let s = thin_svd(j).s;
    let (Some(&smax), Some(&smin)) = (s.iter().next(), s.iter().next_back()) else {
        return Ok(());
    };
    if smin > rcond * smax {
        Ok(())
    } else {
        Err(Error::Singular(format!(
            "J is rank-deficient or nearly so (smallest singular value {smin:e}, largest {smax:e}, ratio at or \
             below {rcond:e}) and the {form} needs full rank; use pinv, or dls near a singularity"
        )))
    }
}

// ---------------------------------------------------------------------------
// Gram route: the pseudo-inverse of a well-conditioned wide J without an SVD

/// Largest bound `b >= cond(J)^2` (computed by [`gram_factor`]) at
/// which the pseudo-inverse paths skip the SVD: `cond(J) <= 1e3`, i.e.
/// `sigma_min >= 1e-3 sigma_max`, the criterion of the singularity analyser's
/// Gram route, but proved by a bound rather than estimated.
///
/// Criterion and accuracy. For `m <= n` and full row rank,
/// `J^+ = J^T (J J^T)^-1`. `J` is scaled by a power of two `c` (exact) so that
/// `max |c J_ij|` is near 1, `G = c^2 J J^T` is formed and factored by
/// Cholesky, `G = L L^T`, and
///
/// `cond(J)^2 <= b = trace(G) trace(G^-1) = ||c J||_F^2 ||L^-1||_F^2 <= k^2 cond(J)^2`
///
/// (`k = m`; both traces are sums of the k eigenvalues or their inverses). The
/// route is taken when `b <= GRAM_MAX_COND2` and `rcond^2 b <= 1/2`: then
/// `sigma_min / sigma_max >= 1 / sqrt(b) > rcond`, every singular value is kept,
/// the rank is `m` and `J^+` is the right inverse. Rank decisions near `rcond`
/// (and everything ill-conditioned, tall, empty, zero, with more than 16
/// rows, or with entries beyond `2^+-1000`) go to the one-sided Jacobi SVD.
///
/// Squaring the matrix squares the condition number: the Cholesky factor is
/// exact for `G + E` with `||E|| <~ k eps ||G||`, so `y = G^-1 x` and
/// `q = J^T y` carry a relative error `<~ k eps cond(J)^2` (up to `1.3e-9` at
/// `b = 1e6`, a thousand times the SVD's `eps cond(J)`). One step of iterative
/// refinement, with the residual `x - J q` computed from `J` itself (not from
/// `G`), multiplies that error by the same factor `||E G^-1|| <~ k eps cond(J)^2`:
/// what is left is `O((k eps cond^2)^2) ~ 1e-18` plus the rounding of the
/// residual, `O(eps cond(J))`, the order of the Jacobi SVD's own error. The
/// solve costs two Cholesky solves and four `m x n` products instead of the
/// SVD's sweeps.
const GRAM_MAX_COND2: f64 = 1e6;

/// A power of two `c` with `c * amax` within a factor `sqrt(2)` of 1
/// (scaling by it is exact); `None` for zero, non-finite or extreme `amax`.
fn pow2_scale(amax: f64) -> Option<f64> {
    if !(amax > 0.0 && amax.is_finite()) {
        return None;
    }
    let e = amax.log2().round();
    if !(-1000.0..=1000.0).contains(&e) {
        return None;
    }
    // biased exponent 1023 - e is in [23, 2023]: a normal number
    Some(f64::from_bits(((1023 - e as i64) as u64) << 52))
}

/// The binary exponent of `amax` when it lies outside `[2^-500, 2^500]`
/// (where the Jacobi SVD's sums of squares would underflow into subnormals
/// or overflow), else 0: matrices of ordinary scale are decomposed as given.
pub(crate) fn extreme_exponent(amax: f64) -> i32 {
    if !(amax > 0.0 && amax.is_finite()) || (2f64.powi(-500)..=2f64.powi(500)).contains(&amax) {
        return 0;
    }
    // exact for subnormals too: log2 of the value, rounded down
    let mut e = amax.log2().floor() as i32;
    if scale_by_pow2(amax, -e) >= 2.0 {
        e += 1;
    }
    e
}

/// `v * 2^e`, exact unless the result is subnormal, for `e` in
/// `[-2100, 2100]` (two factors, each a normal power of two).
pub(crate) fn scale_by_pow2(v: f64, e: i32) -> f64 {
    let pow2 = |k: i32| f64::from_bits(((1023 + k.clamp(-1022, 1023)) as u64) << 52);
    let half = e / 2;
    v * pow2(half) * pow2(e - half)
}

/// `trace((L L^T)^-1) = ||L^-1||_F^2` for `L` from [`cholesky_in_place`]
/// (`k^3 / 6` multiply-adds); `w` is k-vector scratch.
fn inverse_trace(l: &DMatrix<f64>, w: &mut [f64]) -> f64 {
    let k = l.nrows();
    if w.len() != k || k > MAX_RECIPROCALS {
        return f64::INFINITY;
    }
    let data = l.as_slice();
    let mut inv = [0.0; MAX_RECIPROCALS];
    for ((slot, col), c) in inv.iter_mut().zip(data.chunks_exact(k)).zip(0..) {
        *slot = 1.0 / col[c];
    }
    let mut sum = 0.0;
    for c in 0..k {
        // column c of L^-1: L w = e_c, zero above row c; by columns of L
        w.fill(0.0);
        if let Some(v) = w.get_mut(c) {
            *v = 1.0;
        }
        for ((i, col), &ii) in data.chunks_exact(k).enumerate().zip(&inv).skip(c) {
            let (head, tail) = w.split_at_mut(i + 1);
            let v = head[i] * ii;
            head[i] = v;
            sum += v * v;
            for (x, lv) in tail.iter_mut().zip(&col[i + 1..]) {
                *x -= lv * v;
            }
        }
    }
    sum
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
/// (`cond(J) <= 1e3`, every singular value above the cutoff) skips the SVD:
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

/// `J^+` by the Gram route (see [`GRAM_MAX_COND2`]) when `m <= n`, the route
/// accepts `J` for `rcond`, and the lower bound on `sigma_min` is at least
/// `min_sigma`; `None` otherwise.
pub(crate) fn gram_pinv_alloc<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    rcond: f64,
    min_sigma: f64,
) -> Option<DMatrix<f64>> {
    let (m, n) = j.shape();
    if m == 0 || m > n {
        return None;
    }
    let (mut jt, mut gram) = (DMatrix::zeros(n, m), DMatrix::zeros(m, m));
    let mut w = [0.0; MAX_RECIPROCALS];
    let w = w.get_mut(..m)?;
    match gram_factor(j, rcond, &mut jt, &mut gram, w) {
        Some((c, sigma_min_bound)) if sigma_min_bound >= min_sigma => Some(gram_pinv(&jt, &gram, c)),
        _ => None,
    }
}

/// The Gram route of [`GRAM_MAX_COND2`] for `m <= n`: loads `c J^T` into
/// `jt` (`n x m`, `c` a power of two), the Cholesky factor of `c^2 J J^T`
/// into `gram` (`m x m`), and returns `c` and a lower bound on
/// `sigma_min(J)` when the route is accepted for the cutoff `rcond`; `None`
/// sends the caller to the Jacobi SVD. `w` is m-vector scratch.
fn gram_factor<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    rcond: f64,
    jt: &mut DMatrix<f64>,
    gram: &mut DMatrix<f64>,
    w: &mut [f64],
) -> Option<(f64, f64)> {
    let (m, n) = j.shape();
    if m == 0 || m > n || jt.shape() != (n, m) || gram.shape() != (m, m) {
        return None;
    }
    let c = pow2_scale(j.amax())?;
    let out = jt.as_mut_slice();
    for (col, jcol) in j.column_iter().enumerate() {
        // row r of J is column r of J^T (column-major, n entries each)
        for (r, &v) in jcol.iter().enumerate() {
            if let Some(slot) = out.get_mut(r * n + col) {
                *slot = v * c;
            }
        }
    }
    gram_lower(jt, 0.0, gram);
    let trace = gram.diagonal().sum();
    if !cholesky_in_place(gram) {
        return None;
    }
    let tinv = inverse_trace(gram, w);
    let b = trace * tinv;
    // written so that NaN is refused
    if !(b <= GRAM_MAX_COND2 && rcond * rcond * b <= 0.5) {
        return None;
    }
    // sigma_min^2 >= 1 / trace(G^-1); the computed trace is off by at most
    // about k eps b <= 1.3e-9 relative, so the discount keeps the bound a bound
    Some((c, (1.0 - 1e-8) / (c * tinv.sqrt())))
}

/// `J^+` (`n x m`) from an accepted [`gram_factor`] (`jt = c J^T`, `gram`
/// its factor `L`, scale `c`): `X = G^-1 = L^-T L^-1`, refined once by the
/// Newton–Schulz step `X + X (I - J_s J_s^T X)` (the residual from `J_s`,
/// not from `G`; the error `X - G^-1` becomes `-(X - G^-1) G (X - G^-1)`,
/// second order, like the refinement of [`LinalgWorkspace::solve_pinv`]),
/// then `c J_s^T X`.
fn gram_pinv(jt: &DMatrix<f64>, gram: &DMatrix<f64>, c: f64) -> DMatrix<f64> {
    let (n, m) = jt.shape();
    if m == 0 || gram.shape() != (m, m) {
        return DMatrix::zeros(n, m);
    }
    // L^-1 by columns: L w = e_c
    let l = gram.as_slice();
    let recip: Vec<f64> = l.chunks_exact(m).enumerate().map(|(i, col)| 1.0 / col[i]).collect();
    let mut linv = DMatrix::zeros(m, m);
    for (c, w) in linv.as_mut_slice().chunks_exact_mut(m).enumerate() {
        w[c] = 1.0;
        for ((i, col), ri) in l.chunks_exact(m).enumerate().zip(&recip).skip(c) {
            let (head, tail) = w.split_at_mut(i + 1);
            let v = head[i] * ri;
            head[i] = v;
            for (x, lv) in tail.iter_mut().zip(&col[i + 1..]) {
                *x -= lv * v;
            }
        }
    }
    let x0 = linv.tr_mul(&linv);
    let mut p = jt * &x0;
    // r = I - J_s (J_s^T X), then X + X r
    let mut r = DMatrix::identity(m, m);
    r.gemm_tr(-1.0, jt, &p, 1.0);
    let mut x = x0.clone();
    x.gemm(1.0, &x0, &r, 1.0);
    p.gemm(c, jt, &x, 0.0);
    p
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
    let jm = to_dmatrix(j);
    check_full_rank(&jm, rcond, form)?;
    let inv = normal_equations_inverse(&jm, 0.0).ok_or_else(|| {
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
    let jm = to_dmatrix(j);
    check_full_rank(&jm, DEFAULT_RCOND, "inverse J^-1")?;
    let inv = jm.lu().try_inverse().ok_or_else(|| Error::Singular("J is singular; use pinv or dls".to_string()))?;
    check_result(inv.as_slice(), "use pinv or dls")?;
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
    let inv = normal_equations_inverse(&to_dmatrix(j), damping * damping).ok_or_else(|| dls_singular(damping))?;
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

// ---------------------------------------------------------------------------
// Workspace

/// Preallocated buffers for `m x n` matrices; its `solve_*` methods compute
/// `q_dot` (n) from `x_dot` (m) without forming an inverse and without
/// allocating. Make one per thread and per shape (e.g. `LinalgWorkspace::new(6, 7)`
/// for the Panda) and reuse it; a `J` of another shape is a `SizeMismatch`.
///
/// The SVD-based methods use an in-place one-sided Jacobi SVD. For `m <= n`
/// (a task Jacobian with at least as many joints as rows),
/// [`solve_pinv`](LinalgWorkspace::solve_pinv),
/// [`solve_dls_adaptive`](LinalgWorkspace::solve_dls_adaptive) (when no damping
/// is needed), [`solve_nullspace`](LinalgWorkspace::solve_nullspace) and
/// [`project_nullspace`](LinalgWorkspace::project_nullspace) skip the SVD when
/// a bound proves `cond(J) <= 1e3` and every singular value above the cutoff:
/// they then use `J^+ = J^T (J J^T)^-1` by Cholesky with one step of iterative
/// refinement, as accurate as the SVD there and several times faster;
/// ill-conditioned and rank-deficient matrices, and rank
/// decisions near `rcond`, take the SVD. [`solve_dls`]
/// uses a Cholesky factorization of the smaller of `J J^T + lambda^2 I` and
/// `J^T J + lambda^2 I` (`6 x 6` for a `6 x n` Jacobian).
///
/// [`solve_dls`]: LinalgWorkspace::solve_dls
#[derive(Debug, Clone)]
pub struct LinalgWorkspace {
    m: usize,
    n: usize,
    /// `J` when `m >= n`, else `J^T`: `p x k`, `p = max(m, n)`, `k = min(m, n)`;
    /// after the SVD, the singular vectors of that side.
    a: DMatrix<f64>,
    /// `k x k` Jacobi rotations: the singular vectors of the other side.
    rot: DMatrix<f64>,
    sigma: DVector<f64>,
    /// Copy of `J` / `J^T` (like `a`) for the Cholesky path, so that it leaves
    /// the last SVD intact.
    jbuf: DMatrix<f64>,
    /// `k x k` Gram matrix and its Cholesky factor.
    gram: DMatrix<f64>,
    x: DVector<f64>,
    y: DVector<f64>,
    q: DVector<f64>,
    /// n-vector scratch (joint scales, column norms, z).
    wn: DVector<f64>,
    /// m-vector scratch (task scales).
    wm: DVector<f64>,
}

impl LinalgWorkspace {
    /// A workspace for `m x n` matrices (m task rows, n joints).
    pub fn new(m: usize, n: usize) -> Self {
        let (p, k) = (m.max(n), m.min(n));
        Self {
            m,
            n,
            a: DMatrix::zeros(p, k),
            rot: DMatrix::identity(k, k),
            sigma: DVector::zeros(k),
            jbuf: DMatrix::zeros(p, k),
            gram: DMatrix::zeros(k, k),
            x: DVector::zeros(m),
            y: DVector::zeros(k),
            q: DVector::zeros(n),
            wn: DVector::zeros(n),
            wm: DVector::zeros(m),
        }
    }

    /// Number of rows `m` of the matrices this workspace takes.
    pub fn nrows(&self) -> usize {
        self.m
    }

    /// Number of columns `n` of the matrices this workspace takes.
    pub fn ncols(&self) -> usize {
        self.n
    }

    fn wide(&self) -> bool {
        self.m < self.n
    }

    fn check_j<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(&self, j: &Matrix<f64, R, C, S>) -> Result<()> {
        let (m, n) = j.shape();
        for (what, expected, got) in [("rows", self.m, m), ("columns", self.n, n)] {
            if expected != got {
                return Err(Error::SizeMismatch {
                    what: format!("{what} of J (this workspace is sized for {} x {})", self.m, self.n),
                    expected,
                    got,
                });
            }
        }
        check_matrix("J", j)
    }

    fn check_io<D1: Dim, S1: RawStorage<f64, D1>, D2: Dim, S2: RawStorage<f64, D2>>(
        &self,
        x_dot: &Matrix<f64, D1, U1, S1>,
        q_dot: &Matrix<f64, D2, U1, S2>,
    ) -> Result<()> {
        check_vec("entries in x_dot (rows of J)", x_dot, self.m)?;
        check_out("entries in q_dot (columns of J)", q_dot, self.n)
    }

    /// Loads `J` (or `J^T` when wide) into `dst`, scaled as `diag(rows) J diag(cols)` when given.
    fn load<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        dst: &mut DMatrix<f64>,
        j: &Matrix<f64, R, C, S>,
        wide: bool,
        scales: Option<(&DVector<f64>, &DVector<f64>)>,
    ) {
        let n = j.ncols();
        let out = dst.as_mut_slice();
        for (c, col) in j.column_iter().enumerate() {
            for (r, &v) in col.iter().enumerate() {
                let v = match scales {
                    Some((rows, cols)) => rows[r] * v * cols[c],
                    None => v,
                };
                // column-major destination: (r, c) of J, or (c, r) of J^T
                let idx = if wide { r * n + c } else { c * col.nrows() + r };
                out[idx] = v;
            }
        }
    }

    fn decompose<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(&mut self, j: &Matrix<f64, R, C, S>) {
        let wide = self.wide();
        Self::load(&mut self.a, j, wide, None);
        // Entries far from 1 (subnormal, or so large that squares overflow)
        // are scaled by an exact power of two first, the singular values
        // scaled back after; the singular vectors do not change.
        let e = extreme_exponent(self.a.amax());
        if e != 0 {
            self.a.iter_mut().for_each(|v| *v = scale_by_pow2(*v, -e));
        }
        jacobi_svd(&mut self.a, &mut self.rot, &mut self.sigma);
        if e != 0 {
            self.sigma.iter_mut().for_each(|v| *v = scale_by_pow2(*v, e));
        }
    }

    /// The Gram route of [`GRAM_MAX_COND2`] for `m <= n`: loads `c J^T` into
    /// `jbuf` (`c` a power of two), the Cholesky factor of `c^2 J J^T` into
    /// `gram`, and returns `c` and a lower bound on `sigma_min(J)` when the
    /// route is accepted for the cutoff `rcond`; `None` sends the caller to the
    /// Jacobi SVD. Leaves the last SVD in `a`, `rot`, `sigma` untouched.
    fn gram_route<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        rcond: f64,
    ) -> Option<(f64, f64)> {
        gram_factor(j, rcond, &mut self.jbuf, &mut self.gram, self.y.as_mut_slice())
    }

    /// `self.q = J^+ self.x` after an accepted [`gram_route`](Self::gram_route)
    /// with scale `c`: `q = c J_s^T G^-1 x` (`J_s = c J`), refined once with
    /// the residual `x - J_s q` (see [`GRAM_MAX_COND2`]). Uses `y` and `wm`.
    fn gram_solve(&mut self, c: f64) {
        self.y.copy_from(&self.x);
        cholesky_solve(&self.gram, self.y.as_mut_slice());
        self.jbuf.mul_to(&self.y, &mut self.q);
        self.jbuf.tr_mul_to(&self.q, &mut self.wm);
        for (r, x) in self.wm.iter_mut().zip(self.x.iter()) {
            *r = x - *r;
        }
        self.y.copy_from(&self.wm);
        cholesky_solve(&self.gram, self.y.as_mut_slice());
        self.q.gemv(1.0, &self.jbuf, &self.y, 1.0);
        self.q.scale_mut(c);
    }

    /// Left singular vectors (`m x k`) and right singular vectors (`n x k`).
    fn uv(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
        if self.wide() {
            (&self.rot, &self.a)
        } else {
            (&self.a, &self.rot)
        }
    }

    /// Computes the thin SVD `J = U diag(sigma) V^T` (`J` is `m x n`,
    /// `k = min(m, n)`) into the workspace; read it with
    /// [`singular_values`](Self::singular_values),
    /// [`left_singular_vectors`](Self::left_singular_vectors) and
    /// [`right_singular_vectors`](Self::right_singular_vectors). Read them
    /// after this call: a solve that takes the Gram route (see below) computes
    /// no SVD and leaves the previous one there.
    pub fn svd<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(&mut self, j: &Matrix<f64, R, C, S>) -> Result<()> {
        self.check_j(j)?;
        self.decompose(j);
        Ok(())
    }

    /// The k singular values of the last decomposed matrix, descending
    /// (for [`solve_weighted`](Self::solve_weighted), of the scaled matrix).
    pub fn singular_values(&self) -> &DVector<f64> {
        &self.sigma
    }

    /// `U` (`m x k`) of the last SVD; columns of zero singular values are zero.
    pub fn left_singular_vectors(&self) -> &DMatrix<f64> {
        self.uv().0
    }

    /// `V` (`n x k`) of the last SVD; columns of zero singular values are zero.
    pub fn right_singular_vectors(&self) -> &DMatrix<f64> {
        self.uv().1
    }

    /// Number of leading singular values of the last SVD above `rcond * sigma_max`.
    fn rank(&self, rcond: f64) -> usize {
        kept(&self.sigma, rcond)
    }

    /// `q = V_r diag(gain_i) U_r^T x` into `self.q` over the first r triplets.
    fn apply_svd(&mut self, r: usize, gain: impl Fn(usize, f64) -> f64) {
        let (u, v) = if self.wide() { (&self.rot, &self.a) } else { (&self.a, &self.rot) };
        self.q.fill(0.0);
        for i in 0..r {
            let coef = gain(i, self.sigma[i]) * u.column(i).dot(&self.x);
            self.q.axpy(coef, &v.column(i), 1.0);
        }
    }

    fn finish<D: Dim, S: RawStorageMut<f64, D>>(&self, q_dot: &mut Matrix<f64, D, U1, S>, hint: &str) -> Result<()> {
        check_result(self.q.as_slice(), hint)?;
        for (o, v) in q_dot.iter_mut().zip(self.q.iter()) {
            *o = *v;
        }
        Ok(())
    }

    /// `q_dot = J^+ x_dot` (the minimum-norm least-squares solution) through
    /// the SVD, with the relative cutoff `rcond` of [`pinv`] (default
    /// [`DEFAULT_RCOND`]). `J` is `m x n`, `x_dot` an m-vector, `q_dot` an
    /// n-vector (overwritten).
    pub fn solve_pinv<R, C, S, D1, S1, D2, S2>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        x_dot: &Matrix<f64, D1, U1, S1>,
        rcond: f64,
        q_dot: &mut Matrix<f64, D2, U1, S2>,
    ) -> Result<()>
    where
        R: Dim,
        C: Dim,
        S: RawStorage<f64, R, C>,
        D1: Dim,
        S1: RawStorage<f64, D1>,
        D2: Dim,
        S2: RawStorageMut<f64, D2>,
    {
        check_rcond(rcond)?;
        self.check_j(j)?;
        self.check_io(x_dot, q_dot)?;
        copy_in(&mut self.x, x_dot);
        if let Some((c, _)) = self.gram_route(j, rcond) {
            self.gram_solve(c);
            return self.finish(q_dot, "increase rcond");
        }
        self.decompose(j);
        let r = self.rank(rcond);
        self.apply_svd(r, |_, s| 1.0 / s);
        self.finish(q_dot, "increase rcond")
    }

    /// `q_dot = J^T (J J^T + lambda^2 I)^-1 x_dot` (damped least squares,
    /// `damping = lambda >= 0`, see [`dls`]) by a Cholesky factorization of
    /// the smaller Gram matrix; the inverse is never formed.
    /// `||q_dot|| <= ||x_dot|| / (2 lambda)` for `lambda > 0`.
    ///
    /// Errors: `Singular` when `lambda` is zero or negligible and `J` is
    /// rank-deficient.
    pub fn solve_dls<R, C, S, D1, S1, D2, S2>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        x_dot: &Matrix<f64, D1, U1, S1>,
        damping: f64,
        q_dot: &mut Matrix<f64, D2, U1, S2>,
    ) -> Result<()>
    where
        R: Dim,
        C: Dim,
        S: RawStorage<f64, R, C>,
        D1: Dim,
        S1: RawStorage<f64, D1>,
        D2: Dim,
        S2: RawStorageMut<f64, D2>,
    {
        check_damping("damping", damping)?;
        self.check_j(j)?;
        self.check_io(x_dot, q_dot)?;
        copy_in(&mut self.x, x_dot);
        let wide = self.wide();
        Self::load(&mut self.jbuf, j, wide, None);
        gram_lower(&self.jbuf, damping * damping, &mut self.gram);
        if !cholesky_in_place(&mut self.gram) {
            return Err(dls_singular(damping));
        }
        if wide {
            // (J J^T + l^2 I) y = x, q = J^T y; jbuf holds J^T
            self.y.copy_from(&self.x);
            cholesky_solve(&self.gram, self.y.as_mut_slice());
            self.jbuf.mul_to(&self.y, &mut self.q);
        } else {
            // (J^T J + l^2 I) q = J^T x; jbuf holds J
            self.jbuf.tr_mul_to(&self.x, &mut self.q);
            cholesky_solve(&self.gram, self.q.as_mut_slice());
        }
        self.finish(q_dot, "increase the damping")
    }

    /// Damped least squares with [`adaptive_damping`]: `lambda` is zero while
    /// the smallest singular value `sigma_min >= threshold` and grows to
    /// `lambda_max` at a singularity,
    /// `lambda^2 = (1 - (sigma_min / threshold)^2) lambda_max^2`. Through the
    /// SVD: `q_dot = sum_i sigma_i / (sigma_i^2 + lambda^2) v_i u_i^T x_dot`
    /// (with the [`DEFAULT_RCOND`] cutoff when `lambda = 0`). Returns `lambda`.
    pub fn solve_dls_adaptive<R, C, S, D1, S1, D2, S2>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        x_dot: &Matrix<f64, D1, U1, S1>,
        threshold: f64,
        lambda_max: f64,
        q_dot: &mut Matrix<f64, D2, U1, S2>,
    ) -> Result<f64>
    where
        R: Dim,
        C: Dim,
        S: RawStorage<f64, R, C>,
        D1: Dim,
        S1: RawStorage<f64, D1>,
        D2: Dim,
        S2: RawStorageMut<f64, D2>,
    {
        check_positive("threshold", threshold, "singular-value threshold (units of J)")?;
        check_damping("lambda_max", lambda_max)?;
        self.check_j(j)?;
        self.check_io(x_dot, q_dot)?;
        copy_in(&mut self.x, x_dot);
        if let Some((c, sigma_min_bound)) = self.gram_route(j, DEFAULT_RCOND) {
            if sigma_min_bound >= threshold {
                // sigma_min >= threshold: no damping, the pseudo-inverse solution
                self.gram_solve(c);
                self.finish(q_dot, "increase lambda_max")?;
                return Ok(0.0);
            }
        }
        self.decompose(j);
        let k = self.sigma.len();
        let lambda = match k {
            0 => 0.0,
            _ => adaptive_damping(self.sigma[k - 1], threshold, lambda_max)?,
        };
        if lambda > 0.0 {
            let l2 = lambda * lambda;
            self.apply_svd(k, |_, s| s / (s * s + l2));
        } else {
            let r = self.rank(DEFAULT_RCOND);
            self.apply_svd(r, |_, s| 1.0 / s);
        }
        self.finish(q_dot, "increase lambda_max")?;
        Ok(lambda)
    }

    /// Selectively damped least squares (Buss & Kim, 2005, "Selectively
    /// damped least squares for inverse kinematics"): each singular direction
    /// gets its own bound on the joint step it may cause.
    ///
    /// `x_dot` (m) is the task step (the paper's `e`) and the result (n) the
    /// joint step; `gamma_max > 0` bounds every joint's step (rad for revolute
    /// joints; the paper and [`DEFAULT_SDLS_GAMMA_MAX`] use pi/4). With
    /// `J = sum_i sigma_i u_i v_i^T` and the column norms `rho_j = ||J e_j||`
    /// (all m rows are one end effector, so the paper's `N_i = ||u_i|| = 1`):
    ///
    /// - `M_i = (1 / sigma_i) sum_j |v_ji| rho_j`: how far the joints move per
    ///   unit of end-effector motion along `u_i`;
    /// - `gamma_i = min(1, 1 / M_i) gamma_max`;
    /// - `phi_i = ClampMaxAbs((u_i^T x_dot / sigma_i) v_i, gamma_i)`;
    /// - `q_dot = ClampMaxAbs(sum_i phi_i, gamma_max)`,
    ///
    /// where `ClampMaxAbs(w, d)` scales `w` down so that `max_j |w_j| <= d`.
    /// Hence `max_j |q_dot_j| <= gamma_max` always, and far from a singularity
    /// with small steps the result is `J^+ x_dot`. Singular values
    /// `<= DEFAULT_RCOND * sigma_max` are skipped.
    pub fn solve_sdls<R, C, S, D1, S1, D2, S2>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        x_dot: &Matrix<f64, D1, U1, S1>,
        gamma_max: f64,
        q_dot: &mut Matrix<f64, D2, U1, S2>,
    ) -> Result<()>
    where
        R: Dim,
        C: Dim,
        S: RawStorage<f64, R, C>,
        D1: Dim,
        S1: RawStorage<f64, D1>,
        D2: Dim,
        S2: RawStorageMut<f64, D2>,
    {
        check_positive("gamma_max", gamma_max, "joint step bound (rad, default pi/4)")?;
        self.check_j(j)?;
        self.check_io(x_dot, q_dot)?;
        copy_in(&mut self.x, x_dot);
        for (rho, col) in self.wn.iter_mut().zip(j.column_iter()) {
            *rho = col.norm();
        }
        self.decompose(j);
        let r = self.rank(DEFAULT_RCOND);
        let (u, v) = if self.wide() { (&self.rot, &self.a) } else { (&self.a, &self.rot) };
        self.q.fill(0.0);
        for i in 0..r {
            let s = self.sigma[i];
            let vi = v.column(i);
            let m_i = vi.iter().zip(self.wn.iter()).map(|(vj, rho)| vj.abs() * rho).sum::<f64>() / s;
            let gamma_i = if m_i > 1.0 { gamma_max / m_i } else { gamma_max };
            let mut coef = u.column(i).dot(&self.x) / s;
            let max_abs = coef.abs() * vi.amax();
            if max_abs > gamma_i {
                coef *= gamma_i / max_abs;
            }
            self.q.axpy(coef, &vi, 1.0);
        }
        let max_abs = self.q.amax();
        if max_abs > gamma_max {
            self.q *= gamma_max / max_abs;
        }
        self.finish(q_dot, "check the scale of J and x_dot")
    }

    /// `q_dot = J_W^+ x_dot` with the weighted pseudo-inverse of
    /// [`weighted_pinv`]: joint weights `w_q` (n, each `> 0`), task weights
    /// `w_x` (m, each `>= 0`), cutoff `rcond` on the scaled matrix
    /// `W_x^(1/2) J W_q^(-1/2)`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve_weighted<R, C, S, D1, S1, D2, S2>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        x_dot: &Matrix<f64, D1, U1, S1>,
        w_q: &[f64],
        w_x: &[f64],
        rcond: f64,
        q_dot: &mut Matrix<f64, D2, U1, S2>,
    ) -> Result<()>
    where
        R: Dim,
        C: Dim,
        S: RawStorage<f64, R, C>,
        D1: Dim,
        S1: RawStorage<f64, D1>,
        D2: Dim,
        S2: RawStorageMut<f64, D2>,
    {
        check_rcond(rcond)?;
        self.check_j(j)?;
        self.check_io(x_dot, q_dot)?;
        check_weights("w_q", w_q, self.n, false, "joint weights")?;
        check_weights("w_x", w_x, self.m, true, "task weights")?;
        for (s, w) in self.wm.iter_mut().zip(w_x) {
            *s = w.sqrt();
        }
        for (s, w) in self.wn.iter_mut().zip(w_q) {
            *s = 1.0 / w.sqrt();
        }
        // x' = W_x^(1/2) x, q = W_q^(-1/2) (scaled J)^+ x'
        for ((x, xi), s) in self.x.iter_mut().zip(x_dot.iter()).zip(self.wm.iter()) {
            *x = xi * s;
        }
        let wide = self.wide();
        Self::load(&mut self.a, j, wide, Some((&self.wm, &self.wn)));
        jacobi_svd(&mut self.a, &mut self.rot, &mut self.sigma);
        let r = self.rank(rcond);
        self.apply_svd(r, |_, s| 1.0 / s);
        self.q.component_mul_assign(&self.wn);
        self.finish(q_dot, "increase rcond or use less extreme weights")
    }

    /// `q_dot = J^+ x_dot + (I - J^+ J) z`: the minimum-norm solution plus the
    /// secondary joint velocity `z` (n-vector) projected onto the null space
    /// of `J`, so that `J q_dot` is unchanged by `z`. `rcond` as in [`pinv`].
    pub fn solve_nullspace<R, C, S, D1, S1, D2, S2, D3, S3>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        x_dot: &Matrix<f64, D1, U1, S1>,
        z: &Matrix<f64, D3, U1, S3>,
        rcond: f64,
        q_dot: &mut Matrix<f64, D2, U1, S2>,
    ) -> Result<()>
    where
        R: Dim,
        C: Dim,
        S: RawStorage<f64, R, C>,
        D1: Dim,
        S1: RawStorage<f64, D1>,
        D2: Dim,
        S2: RawStorageMut<f64, D2>,
        D3: Dim,
        S3: RawStorage<f64, D3>,
    {
        check_rcond(rcond)?;
        self.check_j(j)?;
        self.check_io(x_dot, q_dot)?;
        check_vec("entries in z (columns of J)", z, self.n)?;
        copy_in(&mut self.x, x_dot);
        copy_in(&mut self.wn, z);
        if let Some((c, _)) = self.gram_route(j, rcond) {
            self.gram_nullspace_step(c, true);
            return self.finish(q_dot, "increase rcond");
        }
        self.decompose(j);
        let r = self.rank(rcond);
        self.nullspace_step(r, true);
        self.finish(q_dot, "increase rcond")
    }

    /// `out = (I - J^+ J) z` (n-vector): the part of the joint velocity `z`
    /// that does not move the task. `rcond` as in [`pinv`].
    pub fn project_nullspace<R, C, S, D1, S1, D2, S2>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        z: &Matrix<f64, D1, U1, S1>,
        rcond: f64,
        out: &mut Matrix<f64, D2, U1, S2>,
    ) -> Result<()>
    where
        R: Dim,
        C: Dim,
        S: RawStorage<f64, R, C>,
        D1: Dim,
        S1: RawStorage<f64, D1>,
        D2: Dim,
        S2: RawStorageMut<f64, D2>,
    {
        check_rcond(rcond)?;
        self.check_j(j)?;
        check_vec("entries in z (columns of J)", z, self.n)?;
        check_out("entries in the output (columns of J)", out, self.n)?;
        copy_in(&mut self.wn, z);
        if let Some((c, _)) = self.gram_route(j, rcond) {
            self.gram_nullspace_step(c, false);
            return self.finish(out, "increase rcond");
        }
        self.decompose(j);
        let r = self.rank(rcond);
        self.nullspace_step(r, false);
        self.finish(out, "increase rcond")
    }

    /// `q = z + J^+ ([x] - J z)` (`= [J^+ x] + (I - J^+ J) z`) with `z` in
    /// `self.wn`, after an accepted [`gram_route`](Self::gram_route) with scale `c`.
    fn gram_nullspace_step(&mut self, c: f64, with_task: bool) {
        self.jbuf.tr_mul_to(&self.wn, &mut self.wm);
        if !with_task {
            self.x.fill(0.0);
        }
        // J z = (J_s z) / c
        for (x, jz) in self.x.iter_mut().zip(self.wm.iter()) {
            *x -= jz / c;
        }
        self.gram_solve(c);
        self.q += &self.wn;
    }

    /// `q = [J^+ x] + z - V_r V_r^T z` with `z` in `self.wn`.
    fn nullspace_step(&mut self, r: usize, with_task: bool) {
        let (u, v) = if self.wide() { (&self.rot, &self.a) } else { (&self.a, &self.rot) };
        self.q.copy_from(&self.wn);
        for i in 0..r {
            let vi = v.column(i);
            let mut coef = -vi.dot(&self.wn);
            if with_task {
                coef += u.column(i).dot(&self.x) / self.sigma[i];
            }
            self.q.axpy(coef, &vi, 1.0);
        }
    }
}

fn copy_in<D: Dim, S: RawStorage<f64, D>>(dst: &mut DVector<f64>, src: &Matrix<f64, D, U1, S>) {
    for (d, s) in dst.iter_mut().zip(src.iter()) {
        *d = *s;
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// xorshift64*: deterministic test input.
    struct Rng(u64);

    impl Rng {
        fn normal(&mut self) -> f64 {
            let mut u = || {
                self.0 ^= self.0 >> 12;
                self.0 ^= self.0 << 25;
                self.0 ^= self.0 >> 27;
                ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (u1, u2) = (u(), u());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }

        /// `m x n` with the given singular values (`len <= min(m, n)`).
        fn with_singular_values(&mut self, m: usize, n: usize, s: &[f64]) -> DMatrix<f64> {
            let k = s.len();
            let u = DMatrix::from_fn(m, k, |_, _| self.normal()).qr().q().columns(0, k).into_owned();
            let v = DMatrix::from_fn(n, k, |_, _| self.normal()).qr().q().columns(0, k).into_owned();
            u * DMatrix::from_diagonal(&DVector::from_column_slice(s)) * v.transpose()
        }
    }

    /// `J^+` through the one-sided Jacobi SVD, the route the Gram route replaces.
    fn jacobi_pinv(j: &DMatrix<f64>, rcond: f64) -> DMatrix<f64> {
        let svd = thin_svd(j);
        svd_inverse(&svd, kept(&svd.s, rcond), |s| 1.0 / s)
    }

    fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).norm() / b.norm()
    }

    fn accepted(j: &DMatrix<f64>, rcond: f64) -> bool {
        LinalgWorkspace::new(j.nrows(), j.ncols()).gram_route(j, rcond).is_some()
    }

    #[test]
    fn gram_route_agrees_with_the_jacobi_svd_on_well_conditioned_matrices() {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        for (m, n) in [(1, 1), (1, 4), (2, 3), (3, 3), (4, 7), (6, 6), (6, 7), (5, 8)] {
            for cond in [1.0_f64, 10.0, 100.0] {
                for _ in 0..20 {
                    // singular values spread log-uniformly over [1 / cond, 1], ends included
                    let s: Vec<f64> =
                        (0..m).map(|i| if m == 1 { 1.0 } else { cond.powf(-(i as f64) / (m - 1) as f64) }).collect();
                    let j = rng.with_singular_values(m, n, &s) * 3.7;
                    assert!(accepted(&j, DEFAULT_RCOND), "{m} x {n}, cond {cond}");
                    // both routes are accurate to O(eps cond): they agree to a small multiple of it
                    let tol = 20.0 * f64::EPSILON * cond;
                    let reference = jacobi_pinv(&j, DEFAULT_RCOND);
                    let p = pinv(&j, DEFAULT_RCOND).unwrap();
                    assert!(rel(&p, &reference) <= tol, "{m} x {n} cond {cond}: {:e}", rel(&p, &reference));
                    let mut ws = LinalgWorkspace::new(m, n);
                    let x = DVector::from_fn(m, |_, _| rng.normal());
                    let mut q = DVector::zeros(n);
                    ws.solve_pinv(&j, &x, DEFAULT_RCOND, &mut q).unwrap();
                    let want = &reference * &x;
                    assert!((&q - &want).norm() <= tol * want.norm(), "{m} x {n} solve");
                    let z = DVector::from_fn(n, |_, _| rng.normal());
                    ws.solve_nullspace(&j, &x, &z, DEFAULT_RCOND, &mut q).unwrap();
                    let want = &reference * &x + &z - &reference * (&j * &z);
                    assert!((&q - &want).norm() <= tol * (want.norm() + z.norm()), "{m} x {n} null space");
                }
            }
        }
    }

    #[test]
    fn refinement_keeps_the_error_of_order_eps_cond_near_the_cutoff() {
        // cond 500 passes the bound (b = (1 + 4e-6)(1 + 2.5e5) < 1e6); unrefined, the
        // normal equations would be off by about eps cond^2 = 5e-11, refined by O(eps cond)
        let mut rng = Rng(7);
        let cond = 500.0;
        for (m, n) in [(2, 3), (2, 7)] {
            for _ in 0..50 {
                let j = rng.with_singular_values(m, n, &[1.0, 1.0 / cond]);
                assert!(accepted(&j, DEFAULT_RCOND));
                let e = rel(&pinv(&j, DEFAULT_RCOND).unwrap(), &jacobi_pinv(&j, DEFAULT_RCOND));
                assert!(e <= 20.0 * f64::EPSILON * cond, "relative difference {e:e}");
            }
        }
    }

    #[test]
    fn condition_bound_brackets_cond_and_sigma_min() {
        let mut rng = Rng(3);
        for (m, n) in [(2, 5), (6, 7), (4, 4)] {
            for _ in 0..20 {
                let s: Vec<f64> = (0..m).map(|_| 10f64.powf(rng.normal().clamp(-1.0, 1.0))).collect();
                let j = rng.with_singular_values(m, n, &s);
                let smin = s.iter().copied().fold(f64::INFINITY, f64::min);
                let mut ws = LinalgWorkspace::new(m, n);
                let (_, bound) = ws.gram_route(&j, DEFAULT_RCOND).unwrap();
                // trace(G^-1) lies between 1 / sigma_min^2 and k / sigma_min^2
                // (less the documented 1e-8 discount for rounding)
                assert!(bound <= smin * (1.0 - 0.5e-8) && bound >= smin / (m as f64).sqrt() * (1.0 - 2e-8));
            }
        }
    }

    #[test]
    fn extreme_scales_give_scaled_singular_values() {
        let mut rng = Rng(5);
        let j = rng.with_singular_values(6, 7, &[3.0, 2.0, 1.0, 0.5, 0.25, 1e-3]);
        let s = singular_values(&j).unwrap();
        // large: the power-of-two scaling is exact, so are the values
        for e in [600, 1000] {
            let big = singular_values(&(&j * scale_by_pow2(1.0, e))).unwrap();
            assert_eq!(big, s.map(|v| scale_by_pow2(v, e)));
        }
        // subnormal: entries keep about 52 - (1074 - 1040) = 18 bits, sigma
        // is off by about that rounding of the entries relative to sigma_max
        let tiny = singular_values(&(&j * scale_by_pow2(1.0, -1040))).unwrap();
        for (t, v) in tiny.iter().zip(s.iter()) {
            let back = scale_by_pow2(*t, 1040);
            assert!((back - v).abs() <= 1e-4 * s[0], "{back} vs {v}");
        }
        // the smallest subnormal: a rank-one matrix of 5e-324 entries
        let sub = singular_values(&DMatrix::from_element(6, 7, 5e-324)).unwrap();
        assert!(sub.iter().all(|v| v.is_finite()) && sub[0] > 0.0 && sub[1] == 0.0, "{sub}");
    }

    #[test]
    fn ill_conditioned_rank_deficient_and_cutoff_cases_take_the_svd() {
        let mut rng = Rng(11);
        let ill = rng.with_singular_values(3, 5, &[1.0, 0.5, 1e-4]);
        let deficient = rng.with_singular_values(3, 5, &[1.0, 0.5]);
        let singular = rng.with_singular_values(6, 7, &[2.0, 1.0, 1.0, 1.0, 0.5, 1e-9]);
        let tall = rng.with_singular_values(7, 4, &[1.0, 1.0, 1.0, 1.0]);
        let tiny = DMatrix::from_element(2, 3, 1e-310);
        assert!(!accepted(&tiny, DEFAULT_RCOND));
        // rank 1 with sigma = sqrt(6) 1e-310: 1 / sigma is beyond the double range
        assert!(matches!(pinv(&tiny, DEFAULT_RCOND), Err(Error::Singular(_))));
        for j in [&ill, &deficient, &singular, &tall, &DMatrix::zeros(3, 5)] {
            assert!(!accepted(j, DEFAULT_RCOND), "{j}");
            // the SVD route, bit for bit
            assert_eq!(pinv(j, DEFAULT_RCOND).unwrap(), jacobi_pinv(j, DEFAULT_RCOND));
            let (m, n) = j.shape();
            let mut ws = LinalgWorkspace::new(m, n);
            let x = DVector::from_fn(m, |_, _| rng.normal());
            let mut q = DVector::zeros(n);
            ws.solve_pinv(j, &x, DEFAULT_RCOND, &mut q).unwrap();
            assert!((&q - jacobi_pinv(j, DEFAULT_RCOND) * &x).norm() <= 1e-12 * q.norm().max(1e-300));
        }
        // a cutoff near a singular value: the SVD decides the rank
        let j = rng.with_singular_values(2, 4, &[1.0, 0.1]);
        assert!(accepted(&j, 1e-3));
        for (rcond, rank) in [(0.09, 2.0), (0.2, 1.0)] {
            assert!(!accepted(&j, rcond));
            assert_eq!((pinv(&j, rcond).unwrap() * &j).trace().round(), rank);
        }
    }

    #[test]
    fn gram_route_is_exact_under_power_of_two_scaling() {
        let mut rng = Rng(5);
        let j = rng.with_singular_values(6, 7, &[3.0, 2.0, 1.0, 1.0, 0.5, 0.2]);
        let p = pinv(&j, DEFAULT_RCOND).unwrap();
        for e in [-900, -40, 40, 900] {
            let c = 2f64.powi(e);
            assert!(accepted(&(&j * c), DEFAULT_RCOND));
            assert_eq!(pinv(&(&j * c), DEFAULT_RCOND).unwrap() * c, p, "2^{e}");
        }
    }

    #[test]
    fn adaptive_damping_takes_the_gram_route_only_without_damping() {
        let mut rng = Rng(13);
        let (threshold, lambda_max) = (0.05, 0.2);
        let far = rng.with_singular_values(6, 7, &[2.0, 1.5, 1.0, 1.0, 0.8, 0.6]);
        let near = rng.with_singular_values(6, 7, &[2.0, 1.5, 1.0, 1.0, 0.8, 0.03]);
        let x = DVector::from_fn(6, |_, _| rng.normal());
        let mut ws = LinalgWorkspace::new(6, 7);
        let mut q = DVector::zeros(7);
        assert!(ws.gram_route(&far, DEFAULT_RCOND).is_some_and(|(_, s)| s >= threshold));
        assert_eq!(ws.solve_dls_adaptive(&far, &x, threshold, lambda_max, &mut q).unwrap(), 0.0);
        let want = jacobi_pinv(&far, DEFAULT_RCOND) * &x;
        assert!((&q - &want).norm() <= 1e-13 * want.norm());
        // near: sigma_min = 0.03 < threshold, damped through the SVD
        let l = ws.solve_dls_adaptive(&near, &x, threshold, lambda_max, &mut q).unwrap();
        let expected = adaptive_damping(0.03, threshold, lambda_max).unwrap();
        assert!((l - expected).abs() <= 1e-12, "{l} vs {expected}");
        let (d, l2) = dls_adaptive(&near, threshold, lambda_max).unwrap();
        assert_eq!(l, l2);
        assert!((&q - &d * &x).norm() <= 1e-10 * q.norm());
    }
}
