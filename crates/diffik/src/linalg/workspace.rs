//! [`LinalgWorkspace`]: the allocation-free single-matrix layer that the
//! allocating functions of [`linalg`](super) and the batches of
//! [`linalg::batch`](super::batch) drive.

use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage, RawStorageMut, U1};

use super::{adaptive_damping, dls_singular, kept, DEFAULT_RCOND};
use super::{
    check_damping, check_matrix, check_out, check_positive, check_rcond, check_result, check_vec, check_weights,
};
use crate::dense::cholesky::{cholesky_in_place, cholesky_solve, gram_lower};
use crate::dense::gram::gram_factor;
use crate::dense::scale::{extreme_exponent, scale_by_pow2};
use crate::dense::svd::jacobi_svd;
use crate::error::{Error, Result};

mod inverses;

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
    /// `m * n` scratch: a row-major copy of `J` for the normal equations.
    rows: Vec<f64>,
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
            rows: vec![0.0; m * n],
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

    pub(super) fn decompose<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(&mut self, j: &Matrix<f64, R, C, S>) {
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

    /// The Gram route of [`crate::dense::gram`] for `m <= n`: loads `c J^T` into
    /// `jbuf` (`c` a power of two), the Cholesky factor of `c^2 J J^T` into
    /// `gram`, and returns `c` and a lower bound on `sigma_min(J)` when the
    /// route is accepted for the cutoff `rcond`; `None` sends the caller to the
    /// Jacobi SVD. Leaves the last SVD in `a`, `rot`, `sigma` untouched.
    pub(super) fn gram_route<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        rcond: f64,
    ) -> Option<(f64, f64)> {
        gram_factor(j, rcond, &mut self.jbuf, &mut self.gram, self.y.as_mut_slice())
    }

    /// `self.q = J^+ self.x` after an accepted [`gram_route`](Self::gram_route)
    /// with scale `c`: `q = c J_s^T G^-1 x` (`J_s = c J`), refined once with
    /// the residual `x - J_s q` (see [`crate::dense::gram`]). Uses `y` and `wm`.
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
    pub(super) fn uv(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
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
