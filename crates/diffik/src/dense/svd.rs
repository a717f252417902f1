//! The one-sided (Hestenes) Jacobi SVD, in place and without allocating, and
//! the completion of singular vectors to an orthonormal set.
//!
//! Error bound (tested below): the factors reproduce the matrix to
//! `||A - U S V^T||_F <= c k eps ||A||_F` with orthonormal `V` to
//! `||V^T V - I|| <= c k eps`, and each singular value carries an error of
//! order `eps sigma_max` (Demmel and Veselić, "Jacobi's method is more
//! accurate than QR", SIAM J. Matrix Anal. Appl. 13(4), 1992).

use nalgebra::{DMatrix, DVector};

/// Sweep budget of the Jacobi SVD; a few sweeps suffice for robot-sized
/// matrices (convergence is quadratic).
const JACOBI_MAX_SWEEPS: usize = 40;

/// Hestenes one-sided Jacobi SVD in place. `a` (`p x k`, `p >= k`) is rotated
/// from the right until its columns are orthogonal: `A V = W`. On return the
/// columns of `a` are the unit left singular vectors (zero columns for zero
/// singular values), `rot` is `V` (`k x k`) and `sigma` the singular values,
/// all sorted by descending singular value, so `A = a diag(sigma) rot^T`.
///
/// Runs in the given buffers without allocating and keeps small singular
/// values accurate. Entries should be of ordinary magnitude (see
/// [`extreme_exponent`](super::extreme_exponent)); the matrix is scaled to
/// `max |a_ij| = 1` first.
pub(crate) fn jacobi_svd(a: &mut DMatrix<f64>, rot: &mut DMatrix<f64>, sigma: &mut DVector<f64>) {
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

/// Fills the zero columns of `u` (`m x k`, the others orthonormal) with unit
/// vectors orthogonal to every other column, and re-orthogonalises columns
/// that are not unit: the singular vectors of zero singular values, which a
/// one-sided SVD leaves at zero. Needs `k <= m`.
pub fn complete_orthonormal(u: &mut DMatrix<f64>) {
    let (m, k) = u.shape();
    if (0..k).all(|c| (u.column(c).norm() - 1.0).abs() < 1e-6) {
        return;
    }
    let good: Vec<bool> = (0..k).map(|c| (u.column(c).norm() - 1.0).abs() < 1e-6).collect();
    for c in 0..k {
        if good.get(c).copied().unwrap_or(false) {
            continue;
        }
        // Gram-Schmidt of the canonical vector that keeps the most after
        // projection on the columns accepted so far.
        let mut best: Option<DVector<f64>> = None;
        let mut best_norm = 0.0;
        for e in 0..m {
            let mut x = DVector::zeros(m);
            x[e] = 1.0;
            for _ in 0..2 {
                for o in 0..k {
                    if o != c && (good.get(o).copied().unwrap_or(false) || o < c) {
                        let d = u.column(o).dot(&x);
                        x.axpy(-d, &u.column(o), 1.0);
                    }
                }
            }
            let nx = x.norm();
            if nx > best_norm {
                best_norm = nx;
                best = Some(x);
            }
        }
        if let Some(x) = best {
            if best_norm > 1e-12 {
                u.column_mut(c).copy_from(&(x / best_norm));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::test_util::Rng;

    #[test]
    fn factors_meet_their_error_bounds() {
        let mut rng = Rng(0x91);
        for (p, k) in [(1, 1), (3, 2), (6, 6), (7, 6), (12, 5), (16, 16)] {
            for cond in [1.0_f64, 1e6, 1e14] {
                let s: Vec<f64> =
                    (0..k).map(|i| if k == 1 { 1.0 } else { cond.powf(-(i as f64) / (k - 1) as f64) }).collect();
                let a0 = rng.with_singular_values(p, k, &s);
                let (mut a, mut rot, mut sigma) = (a0.clone(), DMatrix::zeros(k, k), DVector::zeros(k));
                jacobi_svd(&mut a, &mut rot, &mut sigma);
                let tol = 10.0 * k as f64 * f64::EPSILON;
                let rebuilt = &a * DMatrix::from_diagonal(&sigma) * rot.transpose();
                assert!((&rebuilt - &a0).norm() <= tol * a0.norm(), "{p} x {k} cond {cond}");
                assert!((rot.transpose() * &rot - DMatrix::identity(k, k)).norm() <= tol);
                assert!((a.transpose() * &a - DMatrix::identity(k, k)).norm() <= tol * cond.min(1e3));
                assert!(sigma.iter().zip(sigma.iter().skip(1)).all(|(x, y)| x >= y));
                for (got, want) in sigma.iter().zip(&s) {
                    assert!((got - want).abs() <= tol * s[0], "{got} vs {want}");
                }
            }
        }
        // zero and rank-deficient: zero columns, which the completion fills
        let (mut a, mut rot, mut sigma) = (DMatrix::zeros(4, 3), DMatrix::zeros(3, 3), DVector::zeros(3));
        a[(0, 0)] = 2.0;
        jacobi_svd(&mut a, &mut rot, &mut sigma);
        assert_eq!(sigma.as_slice(), &[2.0, 0.0, 0.0]);
        assert_eq!(a.column(1).norm(), 0.0);
        complete_orthonormal(&mut a);
        assert!((a.transpose() * &a - DMatrix::identity(3, 3)).norm() <= 1e-15);
    }
}
