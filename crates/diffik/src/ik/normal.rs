//! Normal equations of the 6-row task, solved on the stack: every system is
//! at most 6 x 6 whatever the number of joints (`J J^T` in task space, or
//! `J^T J` padded to 6 x 6 when there are fewer joints than task rows).
//!
//! The Jacobian is `6 x n` column-major, so each joint's column is six
//! contiguous values; the products below run over those fixed-size columns
//! and the 6 x 6 factorisation is written out (Cholesky, with an eigen
//! pseudo-inverse fallback for a singular system), so nothing allocates.

use nalgebra::{Cholesky, DVector, Matrix6, Matrix6xX, SymmetricEigen, Vector6};

/// Eigenvalues below this fraction of the largest count as zero in the
/// pseudo-inverse fallback (a singular-value ratio of 1e-6).
const EIGEN_RCOND: f64 = 1e-12;

/// Pivots of the Cholesky factorisation below this fraction of the largest
/// diagonal entry send the system to the eigen fallback.
const PIVOT_RCOND: f64 = 1e-14;

/// A symmetric 6 x 6 matrix by its lower triangle (`a[r][s]`, `s <= r`).
pub(crate) type Sym6 = [[f64; 6]; 6];

/// The lower triangle of `J J^T`.
#[inline]
pub(crate) fn gram(j: &Matrix6xX<f64>) -> Sym6 {
    let mut a: Sym6 = [[0.0; 6]; 6];
    for col in j.as_slice().chunks_exact(6) {
        for r in 0..6 {
            let cr = col[r];
            for s in 0..=r {
                a[r][s] += cr * col[s];
            }
        }
    }
    a
}

/// `a -= c c^T`: the Gram matrix without the joint of column `c`.
#[inline]
pub(crate) fn downdate(a: &mut Sym6, c: &[f64; 6]) {
    for r in 0..6 {
        for s in 0..=r {
            a[r][s] -= c[r] * c[s];
        }
    }
}

/// `dq = J^T (A + D)^-1 b`, plus `z` when given, where `A` is (a part of)
/// `J J^T` and `D` puts `lambda` on the selected rows and 1 on the others.
#[inline]
pub(crate) fn solve_row_space(
    a: &Sym6,
    lambda: f64,
    selected: &[bool; 6],
    j: &Matrix6xX<f64>,
    b: &[f64; 6],
    secondary: Option<&DVector<f64>>,
    dq: &mut DVector<f64>,
) {
    let mut m = *a;
    for (r, row) in m.iter_mut().enumerate() {
        row[r] += if selected[r] { lambda } else { 1.0 };
    }
    let y = solve_psd(&m, b);
    for (d, col) in dq.iter_mut().zip(j.as_slice().chunks_exact(6)) {
        *d = col[0] * y[0] + col[1] * y[1] + col[2] * y[2] + col[3] * y[3] + col[4] * y[4] + col[5] * y[5];
    }
    if let Some(z) = secondary {
        for (d, zi) in dq.iter_mut().zip(z.iter()) {
            *d += zi;
        }
    }
}

/// The right-hand side `e - J z` of a step with secondary motion `z`.
#[inline]
pub(crate) fn rhs(j: &Matrix6xX<f64>, e: &Vector6<f64>, secondary: Option<&DVector<f64>>) -> [f64; 6] {
    let mut b = [e[0], e[1], e[2], e[3], e[4], e[5]];
    if let Some(z) = secondary {
        for (col, zi) in j.as_slice().chunks_exact(6).zip(z.iter()) {
            for r in 0..6 {
                b[r] -= col[r] * zi;
            }
        }
    }
    b
}

/// `dq = J^T (J J^T + lambda I)^-1 e`; rows that `selected` excludes are
/// zero in `J` and `e` and get a unit diagonal so the system stays regular.
/// With `lambda = 0` this is `J^+ e` for a full-row-rank `J`; a singular
/// system falls back to the eigen pseudo-inverse.
///
/// With a secondary joint motion `z`, its projection on the (damped) null
/// space is added: `dq = J^T A^-1 (e - J z) + z`, which leaves the task
/// motion `J dq` unchanged when `lambda = 0`.
#[inline]
pub(crate) fn row_space_step(
    j: &Matrix6xX<f64>,
    e: &Vector6<f64>,
    lambda: f64,
    selected: &[bool; 6],
    secondary: Option<&DVector<f64>>,
    dq: &mut DVector<f64>,
) {
    let a = gram(j);
    let b = rhs(j, e, secondary);
    solve_row_space(&a, lambda, selected, j, &b, secondary, dq);
}

/// `dq = (J^T J)^+ J^T e` for `n < 6` joints, the least-squares step when
/// the task has more rows than the chain has joints.
#[inline]
pub(crate) fn column_space_step(j: &Matrix6xX<f64>, e: &Vector6<f64>, dq: &mut DVector<f64>) {
    let n = j.ncols().min(6);
    let mut a: Sym6 = [[0.0; 6]; 6];
    let mut b = [0.0; 6];
    for (c, cc) in j.as_slice().chunks_exact(6).take(6).enumerate() {
        b[c] = dot6(cc, e.as_slice());
        for (r, cr) in j.as_slice().chunks_exact(6).take(c + 1).enumerate() {
            a[c][r] = dot6(cc, cr);
        }
    }
    for (r, row) in a.iter_mut().enumerate().skip(n) {
        row[r] = 1.0;
    }
    let x = solve_psd(&a, &b);
    for (d, v) in dq.iter_mut().zip(x) {
        *d = v;
    }
}

#[inline(always)]
fn dot6(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `A^-1 b` for a symmetric positive semi-definite `A` given by its lower
/// triangle: Cholesky, or the eigen pseudo-inverse when `A` is singular.
#[inline]
fn solve_psd(a: &Sym6, b: &[f64; 6]) -> [f64; 6] {
    match cholesky_solve(a, b) {
        Some(x) => x,
        None => eigen_solve(a, b),
    }
}

/// Cholesky `A = L L^T` (nalgebra's, on the stack) and the two triangular
/// solves; `None` when a pivot is not clearly positive.
#[inline(always)]
fn cholesky_solve(a: &Sym6, b: &[f64; 6]) -> Option<[f64; 6]> {
    let scale = (0..6).map(|i| a[i][i]).fold(0.0, f64::max);
    let m = Matrix6::from_fn(|r, c| if c <= r { a[r][c] } else { a[c][r] });
    let chol = Cholesky::new(m)?;
    let floor = PIVOT_RCOND * scale;
    // A NaN pivot fails the test too.
    if !(0..6).all(|i| chol.l_dirty()[(i, i)] * chol.l_dirty()[(i, i)] > floor) {
        return None;
    }
    let x = chol.solve(&Vector6::from_column_slice(b));
    x.iter().all(|v| v.is_finite()).then(|| [x[0], x[1], x[2], x[3], x[4], x[5]])
}

/// `A^+ b` through the symmetric eigen decomposition (rare: singular systems).
#[cold]
fn eigen_solve(a: &Sym6, b: &[f64; 6]) -> [f64; 6] {
    let m = Matrix6::from_fn(|r, c| if c <= r { a[r][c] } else { a[c][r] });
    if !m.iter().all(|v| v.is_finite()) {
        return [0.0; 6];
    }
    let b = Vector6::from_column_slice(b);
    let eig = SymmetricEigen::new(m);
    let top = eig.eigenvalues.amax();
    let mut x = Vector6::zeros();
    for k in 0..6 {
        let l = eig.eigenvalues[k];
        if l > EIGEN_RCOND * top && l > 0.0 {
            let v = eig.eigenvectors.column(k);
            x += v * (v.dot(&b) / l);
        }
    }
    [x[0], x[1], x[2], x[3], x[4], x[5]]
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;
    use nalgebra::DMatrix;

    fn pinv_step(j: &Matrix6xX<f64>, e: &Vector6<f64>) -> DVector<f64> {
        let jd = DMatrix::from_column_slice(6, j.ncols(), j.as_slice());
        let p = jd.pseudo_inverse(1e-12).unwrap();
        p * DVector::from_column_slice(e.as_slice())
    }

    fn matrix(n: usize, seed: u64) -> Matrix6xX<f64> {
        let mut s = seed;
        Matrix6xX::from_fn(n, |_, _| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
    }

    #[test]
    fn row_space_step_is_the_pseudo_inverse_at_full_rank() {
        let e = Vector6::new(0.3, -0.2, 0.1, 0.5, -0.4, 0.25);
        for n in [6, 7, 9] {
            let j = matrix(n, n as u64);
            let mut dq = DVector::zeros(n);
            row_space_step(&j, &e, 0.0, &[true; 6], None, &mut dq);
            assert!((dq - pinv_step(&j, &e)).amax() < 1e-9, "n = {n}");
        }
    }

    #[test]
    fn row_space_step_damped_equals_the_normal_equations() {
        let e = Vector6::new(0.3, -0.2, 0.1, 0.5, -0.4, 0.25);
        let j = matrix(7, 3);
        let lambda = 0.37;
        let mut dq = DVector::zeros(7);
        row_space_step(&j, &e, lambda, &[true; 6], None, &mut dq);
        let jd = DMatrix::from_column_slice(6, 7, j.as_slice());
        let lhs = jd.transpose() * &jd + DMatrix::identity(7, 7) * lambda;
        let rhs = jd.transpose() * DVector::from_column_slice(e.as_slice());
        let direct = lhs.lu().solve(&rhs).unwrap();
        assert!((dq - direct).amax() < 1e-10);
    }

    #[test]
    fn singular_systems_fall_back_to_the_pseudo_inverse() {
        // Rank 3: the last three rows repeat the first three.
        let mut j = matrix(7, 5);
        for c in 0..7 {
            for r in 0..3 {
                j[(r + 3, c)] = j[(r, c)];
            }
        }
        let e = Vector6::new(0.3, -0.2, 0.1, 0.3, -0.2, 0.1);
        let mut dq = DVector::zeros(7);
        row_space_step(&j, &e, 0.0, &[true; 6], None, &mut dq);
        assert!(dq.iter().all(|v| v.is_finite()));
        assert!((dq - pinv_step(&j, &e)).amax() < 1e-6);
    }

    #[test]
    fn column_space_step_is_least_squares_for_few_joints() {
        let e = Vector6::new(0.3, -0.2, 0.1, 0.5, -0.4, 0.25);
        for n in [1, 2, 3, 5] {
            let j = matrix(n, 11 + n as u64);
            let mut dq = DVector::zeros(n);
            column_space_step(&j, &e, &mut dq);
            assert!((dq - pinv_step(&j, &e)).amax() < 1e-9, "n = {n}");
        }
    }
}
