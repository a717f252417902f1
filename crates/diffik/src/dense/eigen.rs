//! Eigen decomposition of a small symmetric matrix (`k <= 6`, row-major on
//! the stack): cyclic two-sided Jacobi rotations for `k < 6`, and for
//! `6 x 6` Householder tridiagonalisation with implicit QR (nalgebra's
//! `SymmetricEigen`), which beats Jacobi sweeps there.
//!
//! Error bound (tested below): `||A E - E Lambda|| <= c k eps ||A||` with
//! `E` orthonormal to `c k eps`; each eigenvalue is off by `O(eps ||A||)`.

/// Largest order handled.
pub(crate) const MAX: usize = 6;

const SWEEPS: usize = 30;

/// Eigen decomposition of the symmetric `k x k` matrix in `a` (row-major,
/// `k <= MAX`, both triangles stored): the eigenvalues are left on its
/// diagonal (unsorted, its off-diagonal entries negligible or zero) and the
/// eigenvectors are the columns of `e` (row-major `k x k`).
pub(crate) fn symmetric_eigen(a: &mut [f64; MAX * MAX], e: &mut [f64; MAX * MAX], k: usize) {
    if k == MAX {
        let g = nalgebra::Matrix6::from_fn(|r, c| a[r * k + c]);
        let eig = nalgebra::SymmetricEigen::new(g);
        for r in 0..k {
            for c in 0..k {
                a[r * k + c] = if r == c { eig.eigenvalues[r] } else { 0.0 };
                e[r * k + c] = eig.eigenvectors[(r, c)];
            }
        }
    } else {
        jacobi(a, e, k.min(MAX));
    }
}

/// Cyclic Jacobi on the symmetric `k x k` matrix in `a` (row-major):
/// eigenvalues left on its diagonal, eigenvectors as the columns of `e`.
fn jacobi(a: &mut [f64; MAX * MAX], e: &mut [f64; MAX * MAX], k: usize) {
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

/// Eigenvalues of the symmetric 3x3 matrix `[a00, a11, a22, a01, a02, a12]`,
/// descending, by the closed form of O. K. Smith ("Eigenvalues of a
/// symmetric 3 x 3 matrix", Comm. ACM 4(4), 1961), at a fraction of the cost
/// of the iterations: `O(eps ||A||)` absolute error for well-separated
/// eigenvalues, up to `O(sqrt(eps) ||A||)` for a close pair (the `acos` near
/// the ends of its range).
pub(crate) fn sym3_eigenvalues(a: [f64; 6]) -> [f64; 3] {
    let [a00, a11, a22, a01, a02, a12] = a;
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let mut e = if p1 == 0.0 {
        [a00, a11, a22]
    } else {
        let q = (a00 + a11 + a22) / 3.0;
        let p2 = (a00 - q).powi(2) + (a11 - q).powi(2) + (a22 - q).powi(2) + 2.0 * p1;
        let p = (p2 / 6.0).sqrt();
        if p == 0.0 {
            [q, q, q]
        } else {
            let (b00, b11, b22) = ((a00 - q) / p, (a11 - q) / p, (a22 - q) / p);
            let (b01, b02, b12) = (a01 / p, a02 / p, a12 / p);
            let det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02);
            let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
            let e1 = q + 2.0 * p * phi.cos();
            let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
            [e1, 3.0 * q - e1 - e3, e3]
        }
    };
    e.sort_by(|a, b| b.total_cmp(a));
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::test_util::Rng;
    use nalgebra::DMatrix;

    #[test]
    fn decomposition_meets_its_error_bound() {
        let mut rng = Rng(0xA1);
        for k in 1..=MAX {
            for cond in [1.0_f64, 1e3, 1e12] {
                let s: Vec<f64> =
                    (0..k).map(|i| if k == 1 { 1.0 } else { cond.powf(-(i as f64) / (k - 1) as f64) }).collect();
                let b = rng.with_singular_values(k, k, &s);
                let g = &b * b.transpose();
                let mut a = [0.0; MAX * MAX];
                for r in 0..k {
                    for c in 0..k {
                        a[r * k + c] = g[(r, c)];
                    }
                }
                let mut e = [0.0; MAX * MAX];
                symmetric_eigen(&mut a, &mut e, k);
                let ev = DMatrix::from_fn(k, k, |r, c| e[r * k + c]);
                let lambda = DMatrix::from_fn(k, k, |r, c| if r == c { a[r * k + r] } else { 0.0 });
                let tol = 10.0 * k as f64 * f64::EPSILON;
                assert!((&g * &ev - &ev * lambda).norm() <= tol * g.norm(), "k {k} cond {cond}");
                assert!((ev.transpose() * &ev - DMatrix::identity(k, k)).norm() <= tol);
            }
        }
    }

    #[test]
    fn the_3x3_closed_form_matches_jacobi() {
        let mut rng = Rng(0xA2);
        for cond in [1.0_f64, 1e2, 1e6] {
            for _ in 0..20 {
                let b = rng.with_singular_values(3, 3, &[1.0, 0.3, 1.0 / cond]);
                let g = &b * b.transpose();
                let closed = sym3_eigenvalues([g[(0, 0)], g[(1, 1)], g[(2, 2)], g[(0, 1)], g[(0, 2)], g[(1, 2)]]);
                let mut a = [0.0; MAX * MAX];
                for r in 0..3 {
                    for c in 0..3 {
                        a[r * 3 + c] = g[(r, c)];
                    }
                }
                let mut e = [0.0; MAX * MAX];
                symmetric_eigen(&mut a, &mut e, 3);
                let mut want = [a[0], a[4], a[8]];
                want.sort_by(|x, y| y.total_cmp(x));
                // a close pair (here the first two when cond = 1) loses half the digits
                let gap = (want[0] - want[1]).min(want[1] - want[2]);
                let tol = if gap > 1e-2 * g.norm() { 1e3 * f64::EPSILON } else { 4.0 * f64::EPSILON.sqrt() };
                for (x, y) in closed.iter().zip(&want) {
                    assert!((x - y).abs() <= tol * g.norm(), "{closed:?} vs {want:?}");
                }
            }
        }
        assert_eq!(sym3_eigenvalues([2.0, 3.0, 1.0, 0.0, 0.0, 0.0]), [3.0, 2.0, 1.0]);
    }
}
