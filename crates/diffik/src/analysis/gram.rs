//! A fast thin SVD of a well-conditioned task Jacobian through the
//! symmetric eigenproblem of its smaller Gram matrix (`J J^T` or `J^T J`,
//! at most 6 x 6), solved by cyclic Jacobi rotations. Squaring the matrix
//! loses the singular values below about `sqrt(eps) sigma_max`, so the
//! result is accepted only when `sigma_min >= GRAM_MIN_RATIO * sigma_max`;
//! otherwise (at and near singularities) the caller uses the one-sided Jacobi
//! SVD of [`crate::linalg::LinalgWorkspace`], accurate to working precision.
//! Accepted results have a relative error of about
//! `eps / GRAM_MIN_RATIO^2 = 2e-10` in `sigma_min`, far less elsewhere.

use nalgebra::{DMatrix, DVector};

/// Smallest `sigma_min / sigma_max` the Gram route accepts.
pub(crate) const GRAM_MIN_RATIO: f64 = 1e-3;

const MAX: usize = 6;
const SWEEPS: usize = 30;

/// Preallocated buffers of the Gram route for `m x n` matrices, `min(m, n) <= 6`.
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
        Self { m, n, a: [0.0; MAX * MAX], g: [0.0; MAX * MAX], rows_gram: false, e: [0.0; MAX * MAX], order: [0; MAX] }
    }

    /// Thin SVD of `j` (`m x n`) into `sigma` (k), `u` (`m x k`), `v` (`n x k`),
    /// `k = min(m, n)`; false (outputs unspecified) when `k > 6`, `k == 0` or
    /// the matrix is too ill-conditioned for this route. For a wide or
    /// square `j`, `v` is computed only when `sigma_min <= v_below * sigma_max`
    /// (and left as it was otherwise).
    pub(crate) fn svd(
        &mut self,
        j: &DMatrix<f64>,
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
        if k == MAX {
            // 6 x 6: Householder tridiagonalisation and implicit QR (nalgebra) beat Jacobi sweeps
            let g = nalgebra::Matrix6::from_fn(|r, c| self.a[r * k + c]);
            let eig = nalgebra::SymmetricEigen::new(g);
            for r in 0..k {
                for c in 0..k {
                    self.a[r * k + c] = if r == c { eig.eigenvalues[r] } else { 0.0 };
                    self.e[r * k + c] = eig.eigenvectors[(r, c)];
                }
            }
        } else {
            self.jacobi(k);
        }
        for (i, o) in self.order.iter_mut().enumerate().take(k) {
            *o = i;
        }
        let a = &self.a;
        self.order[..k].sort_by(|&x, &y| a[y * k + y].total_cmp(&a[x * k + x]));
        let lmax = a[self.order[0] * k + self.order[0]];
        let lmin = a[self.order[k - 1] * k + self.order[k - 1]];
        if lmax.is_nan() || lmax <= 0.0 || lmin < GRAM_MIN_RATIO * GRAM_MIN_RATIO * lmax {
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

    /// Cyclic Jacobi on the symmetric `k x k` matrix in `a` (row-major):
    /// eigenvalues left on its diagonal, eigenvectors as the columns of `e`.
    fn jacobi(&mut self, k: usize) {
        let (a, e) = (&mut self.a, &mut self.e);
        for r in 0..k {
            for c in 0..k {
                e[r * k + c] = if r == c { 1.0 } else { 0.0 };
            }
        }
        for _ in 0..SWEEPS {
            let mut rotated = false;
            for p in 0..k {
                for q in p + 1..k {
                    let apq = a[p * k + q];
                    // negligible next to the diagonal: rotating changes nothing in working precision
                    if apq.abs() <= f64::EPSILON * (a[p * k + p] * a[q * k + q]).abs().sqrt() || apq == 0.0 {
                        continue;
                    }
                    rotated = true;
                    let theta = (a[q * k + q] - a[p * k + p]) / (2.0 * apq);
                    let t = if theta.abs() > 1e150 {
                        0.5 / theta
                    } else {
                        theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                    };
                    let c = 1.0 / (t * t + 1.0).sqrt();
                    let s = t * c;
                    for r in 0..k {
                        let (x, y) = (a[r * k + p], a[r * k + q]);
                        a[r * k + p] = c * x - s * y;
                        a[r * k + q] = s * x + c * y;
                    }
                    for r in 0..k {
                        let (x, y) = (a[p * k + r], a[q * k + r]);
                        a[p * k + r] = c * x - s * y;
                        a[q * k + r] = s * x + c * y;
                    }
                    for r in 0..k {
                        let (x, y) = (e[r * k + p], e[r * k + q]);
                        e[r * k + p] = c * x - s * y;
                        e[r * k + q] = s * x + c * y;
                    }
                }
            }
            if !rotated {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::{robots, Reference};

    #[test]
    fn gram_route_matches_the_svd_on_the_panda() {
        let panda = robots::panda().unwrap();
        let mut data = panda.data();
        let q = [0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.7];
        let j6 = panda.jacobian(&mut data, &q, Reference::World).unwrap();
        let j = DMatrix::from_iterator(6, 7, j6.iter().copied());
        let mut g = GramSvd::new(6, 7);
        let (mut s, mut u, mut v) = (DVector::zeros(6), DMatrix::zeros(6, 6), DMatrix::zeros(7, 6));
        assert!(g.svd(&j, &mut s, &mut u, &mut v, 1.0));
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
        assert!(g.svd(&jt, &mut s, &mut u, &mut v, 1.0));
        assert!((&u * DMatrix::from_diagonal(&s) * v.transpose() - &jt).norm() < 1e-12);
        // rank-deficient: refused
        let mut bad = j.clone();
        let c0 = bad.column(0).into_owned();
        bad.column_mut(1).copy_from(&c0);
        bad.column_mut(2).copy_from(&c0);
        let mut g = GramSvd::new(6, 7);
        let (mut s, mut u, mut v) = (DVector::zeros(6), DMatrix::zeros(6, 6), DMatrix::zeros(7, 6));
        assert!(!g.svd(&bad, &mut s, &mut u, &mut v, 1.0));
    }
}
