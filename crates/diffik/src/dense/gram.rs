//! The Gram route: a well-conditioned matrix is inverted or decomposed
//! through its smaller Gram matrix `G` (`J J^T` or `J^T J`) instead of an
//! SVD, and one acceptance test decides when that is safe.
//!
//! # The acceptance test
//!
//! With `G = L L^T` factored by Cholesky (`k x k`),
//!
//! `cond(J)^2 <= b = trace(G) trace(G^-1) = ||J||_F^2 ||L^-1||_F^2 <= k^2 cond(J)^2`
//!
//! (both traces are sums of the k eigenvalues or their inverses). `trace(G^-1)`
//! comes from the factorisation the route computes anyway: `||L^-1||_F^2` from
//! the Cholesky factor (pseudo-inverses), or `sum 1 / lambda_i` from the
//! eigenvalues (the thin SVD); each is off by a relative `O(k eps b)`, at most
//! about `1e-9` near the limit, which the bound on `sigma_min` discounts. The route
//! is taken when `b <= GRAM_MAX_COND2` (so `cond(J) <= 1e3`, proved rather
//! than estimated) and `rcond^2 b <= 1/2`: then
//! `sigma_min / sigma_max >= 1 / sqrt(b) > rcond`, every singular value is
//! above the cutoff and the rank is `k`. Everything else (ill-conditioned,
//! rank-deficient, rank decisions near `rcond`, more than 16 rows, entries
//! beyond `2^+-1000`) goes to the one-sided Jacobi SVD. A submatrix of rows
//! of an accepted matrix is accepted too: by interlacing its condition
//! number is at most that of the whole.
//!
//! # Accuracy
//!
//! Squaring the matrix squares the condition number: the Cholesky factor is
//! exact for `G + E` with `||E|| <~ k eps ||G||`, so `y = G^-1 x` and
//! `q = J^T y` carry a relative error `<~ k eps cond(J)^2` (up to `1.3e-9` at
//! `b = 1e6`, a thousand times the SVD's `eps cond(J)`). One step of iterative
//! refinement, with the residual `x - J q` computed from `J` itself (not from
//! `G`), multiplies that error by the same factor `||E G^-1|| <~ k eps cond(J)^2`:
//! what is left is `O((k eps cond^2)^2) ~ 1e-18` plus the rounding of the
//! residual, `O(eps cond(J))`, the order of the Jacobi SVD's own error. The
//! solve costs two Cholesky solves and four `m x n` products instead of the
//! SVD's sweeps. Eigenvalues of an accepted `G` give the singular values with
//! a relative error of about `eps b`, at most `2e-10` in `sigma_min`.

use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage};

use super::cholesky::{cholesky_in_place_slice, gram_lower, inverse_trace, MAX_RECIPROCALS};
use super::eigen::{symmetric_eigen, MAX};
use super::scale::pow2_scale;

/// Largest bound `b >= cond(J)^2` (see the module docs) at which the Gram
/// route is taken: `cond(J) <= 1e3`, i.e. `sigma_min >= 1e-3 sigma_max`.
pub(crate) const GRAM_MAX_COND2: f64 = 1e6;

/// The acceptance test of the Gram route for the traces of `G` and `G^-1`
/// and the relative cutoff `rcond`; written so that NaN is refused.
pub(crate) fn accepts(trace: f64, inv_trace: f64, rcond: f64) -> bool {
    let b = trace * inv_trace;
    b <= GRAM_MAX_COND2 && rcond * rcond * b <= 0.5
}

/// Factors the Gram matrix in `g` (column-major `k x k`, lower triangle read)
/// in place and returns `(trace(G), trace(G^-1))`, or `None` when it is not
/// positive definite to working precision; `w` is k-vector scratch.
pub(crate) fn condition_traces(g: &mut [f64], k: usize, w: &mut [f64]) -> Option<(f64, f64)> {
    if g.len() != k * k {
        return None;
    }
    let trace: f64 = (0..k).map(|i| g[i * k + i]).sum();
    if !cholesky_in_place_slice(g, k) {
        return None;
    }
    Some((trace, inverse_trace(g, k, w)))
}

/// The Gram route for `m <= n`: loads `c J^T` into `jt` (`n x m`, `c` a
/// power of two bringing `max |J_ij|` near 1), the Cholesky factor of
/// `c^2 J J^T` into `gram` (`m x m`), and returns `c` and a lower bound on
/// `sigma_min(J)` when the route is accepted for the cutoff `rcond`; `None`
/// sends the caller to the Jacobi SVD. `w` is m-vector scratch.
pub(crate) fn gram_factor<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    rcond: f64,
    jt: &mut DMatrix<f64>,
    gram: &mut DMatrix<f64>,
    w: &mut [f64],
) -> Option<(f64, f64)> {
    let (m, n) = j.shape();
    if m == 0 || m > n || m > MAX_RECIPROCALS || jt.shape() != (n, m) || gram.shape() != (m, m) {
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
    let (trace, tinv) = condition_traces(gram.as_mut_slice(), m, w)?;
    if !accepts(trace, tinv, rcond) {
        return None;
    }
    // sigma_min^2 >= 1 / trace(G^-1); the computed trace is off by at most
    // about k eps b <= 1.3e-9 relative, so the discount keeps the bound a bound
    Some((c, (1.0 - 1e-8) / (c * tinv.sqrt())))
}

/// `m x m` scratch of [`gram_pinv`].
#[derive(Debug, Clone)]
pub(crate) struct GramPinvScratch {
    linv: DMatrix<f64>,
    x0: DMatrix<f64>,
    r: DMatrix<f64>,
    x: DMatrix<f64>,
}

impl GramPinvScratch {
    pub(crate) fn new(m: usize) -> Self {
        let z = DMatrix::zeros(m, m);
        Self { linv: z.clone(), x0: z.clone(), r: z.clone(), x: z }
    }
}

/// `J^+` (`n x m`) into `out` from an accepted [`gram_factor`] (`jt = c J^T`,
/// `gram` its factor `L`, scale `c`): `X = G^-1 = L^-T L^-1`, refined once by
/// the Newton–Schulz step `X + X (I - J_s J_s^T X)` (the residual from `J_s`,
/// not from `G`; the error `X - G^-1` becomes `-(X - G^-1) G (X - G^-1)`,
/// second order, like the refinement of a solve), then `c J_s^T X`.
pub(crate) fn gram_pinv(
    jt: &DMatrix<f64>,
    gram: &DMatrix<f64>,
    c: f64,
    s: &mut GramPinvScratch,
    out: &mut DMatrix<f64>,
) {
    let (n, m) = jt.shape();
    if m == 0 || m > MAX_RECIPROCALS || gram.shape() != (m, m) || s.linv.shape() != (m, m) || out.shape() != (n, m) {
        out.fill(0.0);
        return;
    }
    // L^-1 by columns: L w = e_c
    let l = gram.as_slice();
    let mut recip = [0.0; MAX_RECIPROCALS];
    for ((slot, col), i) in recip.iter_mut().zip(l.chunks_exact(m)).zip(0..) {
        *slot = 1.0 / col[i];
    }
    s.linv.fill(0.0);
    for (c, w) in s.linv.as_mut_slice().chunks_exact_mut(m).enumerate() {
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
    s.linv.tr_mul_to(&s.linv, &mut s.x0);
    jt.mul_to(&s.x0, out);
    // r = I - J_s (J_s^T X), then X + X r
    s.r.fill_with_identity();
    s.r.gemm_tr(-1.0, jt, out, 1.0);
    s.x.copy_from(&s.x0);
    s.x.gemm(1.0, &s.x0, &s.r, 1.0);
    out.gemm(c, jt, &s.x, 0.0);
}

/// A thin SVD of a well-conditioned `m x n` matrix, `min(m, n) <= 6`,
/// through the eigen decomposition of its smaller Gram matrix, in
/// preallocated buffers; the singularity analysis' fast path.
#[derive(Debug, Clone)]
pub(crate) struct GramSvd {
    m: usize,
    n: usize,
    a: [f64; MAX * MAX],
    /// The Gram matrix of the last accepted call (row-major k x k).
    g: [f64; MAX * MAX],
    /// Whether `g` is `J J^T` (rows) of the last call.
    rows_gram: bool,
    e: [f64; MAX * MAX],
    order: [usize; MAX],
}

impl GramSvd {
    pub(crate) fn new(m: usize, n: usize) -> Self {
        let z = [0.0; MAX * MAX];
        Self { m, n, a: z, g: z, rows_gram: false, e: z, order: [0; MAX] }
    }

    /// Thin SVD of `j` (`m x n`) into `sigma` (k), `u` (`m x k`), `v` (`n x k`),
    /// `k = min(m, n)`, when the Gram route accepts `j` for the cutoff
    /// `rcond`; false (outputs unspecified) when it does not, or `k > 6` or
    /// `k == 0`. For a wide or square `j`, `v` is computed only when
    /// `sigma_min <= v_below * sigma_max` (and left as it was otherwise).
    pub(crate) fn svd(
        &mut self,
        j: &DMatrix<f64>,
        rcond: f64,
        sigma: &mut DVector<f64>,
        u: &mut DMatrix<f64>,
        v: &mut DMatrix<f64>,
        v_below: f64,
    ) -> bool {
        let (m, n) = (self.m, self.n);
        let k = m.min(n);
        self.rows_gram = false;
        if k == 0 || k > MAX || j.shape() != (m, n) {
            return false;
        }
        let wide = m <= n;
        // Gram of the smaller side, k x k, row-major in a
        if wide {
            // J J^T as a sum over J's (contiguous) columns
            self.a[..k * k].fill(0.0);
            for col in j.column_iter() {
                for p in 0..k {
                    let cp = col[p];
                    for q in p..k {
                        self.a[p * k + q] += cp * col[q];
                    }
                }
            }
            for p in 0..k {
                for q in 0..p {
                    self.a[p * k + q] = self.a[q * k + p];
                }
            }
        } else {
            for p in 0..k {
                for q in p..k {
                    let g = j.column(p).dot(&j.column(q));
                    self.a[p * k + q] = g;
                    self.a[q * k + p] = g;
                }
            }
        }
        self.g = self.a;
        let scale = (0..k).map(|p| self.a[p * k + p]).fold(0.0, f64::max);
        if !(scale > 0.0 && scale.is_finite()) {
            return false;
        }
        symmetric_eigen(&mut self.a, &mut self.e, k);
        for (i, o) in self.order.iter_mut().enumerate().take(k) {
            *o = i;
        }
        let a = &self.a;
        self.order[..k].sort_by(|&x, &y| a[y * k + y].total_cmp(&a[x * k + x]));
        let lmax = a[self.order[0] * k + self.order[0]];
        let lmin = a[self.order[k - 1] * k + self.order[k - 1]];
        // the one acceptance test, with trace(G^-1) = sum 1 / lambda_i from the
        // eigenvalues the route computes anyway (see the module docs)
        if lmax.is_nan() || lmax <= 0.0 || lmin.is_nan() || lmin <= 0.0 {
            return false;
        }
        let trace: f64 = (0..k).map(|p| self.g[p * k + p]).sum();
        let tinv: f64 = (0..k).map(|p| 1.0 / a[p * k + p]).sum();
        if !accepts(trace, tinv, rcond) {
            return false;
        }
        self.rows_gram = wide;
        let big_side = !wide || lmin <= v_below * v_below * lmax;
        for c in 0..k {
            let src = self.order[c];
            let s = self.a[src * k + src].sqrt();
            sigma[c] = s;
            // eigenvector (column src of e) is the singular vector of the small side
            let (small, big) = if wide { (&mut *u, &mut *v) } else { (&mut *v, &mut *u) };
            for r in 0..k {
                small[(r, c)] = self.e[r * k + src];
            }
            // other side: J^T u / sigma (wide) or J v / sigma (tall)
            let inv = 1.0 / s;
            if !big_side {
                continue;
            }
            if wide {
                for r in 0..n {
                    let mut acc = 0.0;
                    for i in 0..m {
                        acc += j[(i, r)] * small[(i, c)];
                    }
                    big[(r, c)] = acc * inv;
                }
            } else {
                for r in 0..m {
                    let mut acc = 0.0;
                    for i in 0..n {
                        acc += j[(r, i)] * small[(i, c)];
                    }
                    big[(r, c)] = acc * inv;
                }
            }
        }
        true
    }

    /// Entry `(r, c)` of `J J^T` from the last accepted call on a wide or
    /// square matrix (None otherwise).
    pub(crate) fn row_gram(&self, r: usize, c: usize) -> Option<f64> {
        let k = self.m.min(self.n);
        if self.rows_gram && r < k && c < k {
            self.g.get(r * k + c).copied()
        } else {
            None
        }
    }
}

/// `J^+` by the Gram route, allocating, when `m <= n`, the route accepts `J`
/// for `rcond`, and the lower bound on `sigma_min` is at least `min_sigma`;
/// `None` otherwise.
pub(crate) fn gram_pinv_alloc<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    rcond: f64,
    min_sigma: f64,
) -> Option<DMatrix<f64>> {
    let (m, n) = j.shape();
    if m == 0 || m > n || m > MAX_RECIPROCALS {
        return None;
    }
    let (mut jt, mut gram) = (DMatrix::zeros(n, m), DMatrix::zeros(m, m));
    let mut w = [0.0; MAX_RECIPROCALS];
    match gram_factor(j, rcond, &mut jt, &mut gram, &mut w[..m]) {
        Some((c, sigma_min_bound)) if sigma_min_bound >= min_sigma => {
            let mut out = DMatrix::zeros(n, m);
            gram_pinv(&jt, &gram, c, &mut GramPinvScratch::new(m), &mut out);
            Some(out)
        }
        _ => None,
    }
}

/// Whether the 3x3 Gram matrix `[g00, g11, g22, g01, g02, g12]` passes the
/// acceptance test (for the cutoff `rcond`).
pub(crate) fn accepts_sym3(g: [f64; 6], rcond: f64) -> bool {
    let [g00, g11, g22, g01, g02, g12] = g;
    let mut l = [g00, g01, g02, g01, g11, g12, g02, g12, g22];
    let mut w = [0.0; 3];
    matches!(condition_traces(&mut l, 3, &mut w), Some((t, ti)) if accepts(t, ti, rcond))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::dense::test_util::Rng;

    #[test]
    fn condition_bound_brackets_cond_and_sigma_min() {
        let mut rng = Rng(3);
        for (m, n) in [(2, 5), (6, 7), (4, 4)] {
            for _ in 0..20 {
                let s: Vec<f64> = (0..m).map(|_| 10f64.powf(rng.normal().clamp(-1.0, 1.0))).collect();
                let j = rng.with_singular_values(m, n, &s);
                let smin = s.iter().copied().fold(f64::INFINITY, f64::min);
                let (mut jt, mut g, mut w) = (DMatrix::zeros(n, m), DMatrix::zeros(m, m), vec![0.0; m]);
                let (_, bound) = gram_factor(&j, 1e-10, &mut jt, &mut g, &mut w).unwrap();
                // trace(G^-1) lies between 1 / sigma_min^2 and k / sigma_min^2
                // (less the documented 1e-8 discount for rounding)
                assert!(bound <= smin * (1.0 - 0.5e-8) && bound >= smin / (m as f64).sqrt() * (1.0 - 2e-8));
            }
        }
    }

    #[test]
    fn accepted_matrices_are_inverted_and_decomposed_within_the_bound() {
        let mut rng = Rng(0xB1);
        for (m, n) in [(1, 3), (3, 3), (3, 7), (6, 7), (5, 6)] {
            for cond in [1.0_f64, 30.0, 900.0] {
                let s: Vec<f64> =
                    (0..m).map(|i| if m == 1 { 1.0 } else { cond.powf(-(i as f64) / (m - 1) as f64) }).collect();
                let j = rng.with_singular_values(m, n, &s) * 5.0;
                let (mut jt, mut g, mut w) = (DMatrix::zeros(n, m), DMatrix::zeros(m, m), vec![0.0; m]);
                let Some((c, _)) = gram_factor(&j, 1e-10, &mut jt, &mut g, &mut w) else {
                    // only a bound near the limit may refuse: b <= k^2 cond^2
                    assert!((m * m) as f64 * cond * cond > GRAM_MAX_COND2, "{m} x {n} cond {cond}");
                    continue;
                };
                let mut p = DMatrix::zeros(n, m);
                gram_pinv(&jt, &g, c, &mut GramPinvScratch::new(m), &mut p);
                // after the refinement, as accurate as the Jacobi SVD: O(eps cond)
                let (mut a, mut rot, mut sv) = (j.transpose(), DMatrix::zeros(m, m), DVector::zeros(m));
                crate::dense::svd::jacobi_svd(&mut a, &mut rot, &mut sv);
                let reference = &a * DMatrix::from_diagonal(&sv.map(|x| 1.0 / x)) * rot.transpose();
                let e = (&p - &reference).norm() / reference.norm();
                assert!(e <= 20.0 * f64::EPSILON * cond, "{m} x {n} cond {cond}: {e:e}");
                let mut svd = GramSvd::new(m, n);
                let (mut sg, mut u, mut v) = (DVector::zeros(m), DMatrix::zeros(m, m), DMatrix::zeros(n, m));
                assert!(svd.svd(&j, 1e-10, &mut sg, &mut u, &mut v, 1.0));
                for (got, want) in sg.iter().zip(&s) {
                    let want = want * 5.0;
                    assert!((got - want).abs() <= 10.0 * m as f64 * f64::EPSILON * cond * cond * want);
                }
                assert!((&u * DMatrix::from_diagonal(&sg) * v.transpose() - &j).norm() <= 1e-13 * cond * j.norm());
            }
        }
        // rank-deficient, ill-conditioned and tall: refused
        let bad = rng.with_singular_values(3, 5, &[1.0, 0.5, 1e-4]);
        let (mut jt, mut g, mut w) = (DMatrix::zeros(5, 3), DMatrix::zeros(3, 3), vec![0.0; 3]);
        assert!(gram_factor(&bad, 1e-10, &mut jt, &mut g, &mut w).is_none());
        let mut svd = GramSvd::new(3, 5);
        let (mut sg, mut u, mut v) = (DVector::zeros(3), DMatrix::zeros(3, 3), DMatrix::zeros(5, 3));
        assert!(!svd.svd(&bad, 1e-10, &mut sg, &mut u, &mut v, 1.0));
        assert!(gram_pinv_alloc(&bad.transpose(), 1e-10, 0.0).is_none());
        // a cutoff near the spread: refused, the SVD decides the rank
        let j = rng.with_singular_values(2, 4, &[1.0, 0.1]);
        assert!(gram_pinv_alloc(&j, 1e-3, 0.0).is_some() && gram_pinv_alloc(&j, 0.09, 0.0).is_none());
        assert!(!accepts_sym3([1.0, 1.0, 0.0, 1.0, 0.0, 0.0], 1e-10));
        assert!(accepts_sym3([1.0, 2.0, 3.0, 0.1, 0.0, 0.2], 1e-10));
    }

    #[test]
    fn gram_route_matches_the_svd_on_the_panda() {
        use crate::{robots, Reference};
        let panda = robots::panda().unwrap();
        let mut data = panda.data();
        let q = [0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.7];
        let j6 = panda.jacobian(&mut data, &q, Reference::World).unwrap();
        let j = DMatrix::from_iterator(6, 7, j6.iter().copied());
        let mut g = GramSvd::new(6, 7);
        let (mut s, mut u, mut v) = (DVector::zeros(6), DMatrix::zeros(6, 6), DMatrix::zeros(7, 6));
        assert!(g.svd(&j, 1e-10, &mut s, &mut u, &mut v, 1.0));
        let reference = j.clone().svd(false, false).singular_values;
        for (a, b) in s.iter().zip(reference.iter()) {
            assert!((a - b).abs() < 1e-12, "{s} vs {reference}");
        }
        let rebuilt = &u * DMatrix::from_diagonal(&s) * v.transpose();
        assert!((rebuilt - &j).norm() < 1e-12);
        assert!((u.transpose() * &u - DMatrix::identity(6, 6)).norm() < 1e-12);
        assert!((v.transpose() * &v - DMatrix::identity(6, 6)).norm() < 1e-12);
        // tall: 6 x 3 (the spherical wrist's full J has its position rows zero; use a tall slice)
        let jt = j.columns(0, 3).into_owned();
        let mut g = GramSvd::new(6, 3);
        let (mut s, mut u, mut v) = (DVector::zeros(3), DMatrix::zeros(6, 3), DMatrix::zeros(3, 3));
        assert!(g.svd(&jt, 1e-10, &mut s, &mut u, &mut v, 1.0));
        assert!((&u * DMatrix::from_diagonal(&s) * v.transpose() - &jt).norm() < 1e-12);
        // rank-deficient: refused
        let mut bad = j.clone();
        let c0 = bad.column(0).into_owned();
        bad.column_mut(1).copy_from(&c0);
        bad.column_mut(2).copy_from(&c0);
        let mut g = GramSvd::new(6, 7);
        let (mut s, mut u, mut v) = (DVector::zeros(6), DMatrix::zeros(6, 6), DMatrix::zeros(7, 6));
        assert!(!g.svd(&bad, 1e-10, &mut s, &mut u, &mut v, 1.0));
    }
}
