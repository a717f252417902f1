//! Normal equations of the 6-row task, solved on the stack: every system is
//! at most 6 x 6 whatever the number of joints (`J J^T` in task space, or
//! `J^T J` padded to 6 x 6 when there are fewer joints than task rows).
//!
//! The Jacobian is `6 x n` column-major, so each joint's column is six
//! contiguous values; the products below run over those fixed-size columns
//! and the 6 x 6 factorisation is written out (LDL^T, with an eigen
//! pseudo-inverse fallback for a singular system), so nothing allocates.

use nalgebra::{DVector, Matrix6xX, Vector6};

use crate::dense::cholesky::ldl6_shifted_solve;
use crate::dense::eigen::symmetric_eigen;

/// Eigenvalues below this fraction of the largest count as zero in the
/// pseudo-inverse fallback (a singular-value ratio of 1e-6).
const EIGEN_RCOND: f64 = 1e-12;

/// Pivots of the LDL^T factorisation below this fraction of the largest
/// diagonal entry send the system to the eigen fallback.
const PIVOT_RCOND: f64 = 1e-14;

/// A symmetric 6 x 6 matrix, both triangles stored (`a[r][s] = a[s][r]`),
/// so that the rank-one updates below run over whole rows (vector code).
pub(crate) type Sym6 = [[f64; 6]; 6];

/// The six values of a column chunk (always six long: `chunks_exact(6)`,
/// so the fallback is never taken and compiles away).
#[inline(always)]
pub(crate) fn col6(col: &[f64]) -> [f64; 6] {
    col.try_into().unwrap_or([0.0; 6])
}

/// `J J^T`, by three passes over the columns that each keep their sums in
/// registers: the 3 x 3 blocks position-position, rotation-rotation and
/// rotation-position (the 21 distinct entries), then mirrored.
#[inline]
pub(crate) fn gram(j: &Matrix6xX<f64>) -> Sym6 {
    let cols = j.as_slice().chunks_exact(6);
    let block = |r0: usize, s0: usize| {
        let mut m = [[0.0; 3]; 3];
        for col in cols.clone() {
            let c = col6(col);
            let (u, v) = ([c[r0], c[r0 + 1], c[r0 + 2]], [c[s0], c[s0 + 1], c[s0 + 2]]);
            for (row, &ur) in m.iter_mut().zip(&u) {
                for (x, &vs) in row.iter_mut().zip(&v) {
                    *x += ur * vs;
                }
            }
        }
        m
    };
    // The diagonal blocks are symmetric: their upper triangles (6 of 9 sums).
    let upper = |r0: usize| {
        let mut m = [0.0; 6];
        for col in cols.clone() {
            let c = col6(col);
            let (x, y, z) = (c[r0], c[r0 + 1], c[r0 + 2]);
            m[0] += x * x;
            m[1] += x * y;
            m[2] += x * z;
            m[3] += y * y;
            m[4] += y * z;
            m[5] += z * z;
        }
        [[m[0], m[1], m[2]], [m[1], m[3], m[4]], [m[2], m[4], m[5]]]
    };
    let (pp, rr, rp) = (upper(0), upper(3), block(3, 0));
    let mut a: Sym6 = [[0.0; 6]; 6];
    for r in 0..3 {
        for s in 0..3 {
            a[r][s] = pp[r][s];
            a[r + 3][s + 3] = rr[r][s];
            a[r + 3][s] = rp[r][s];
            a[s][r + 3] = rp[r][s];
        }
    }
    a
}

/// `a -= c c^T`: the Gram matrix without the joint of column `c`.
#[inline]
pub(crate) fn downdate(a: &mut Sym6, c: &[f64; 6]) {
    for (row, &cs) in a.iter_mut().zip(c) {
        for (v, &cr) in row.iter_mut().zip(c) {
            *v -= cr * cs;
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
    let shift = selected.map(|s| if s { lambda } else { 1.0 });
    let y = solve_psd(a, &shift, b);
    for (d, col) in dq.as_mut_slice().iter_mut().zip(j.as_slice().chunks_exact(6)) {
        let c = col6(col);
        *d = c[0] * y[0] + c[1] * y[1] + c[2] * y[2] + c[3] * y[3] + c[4] * y[4] + c[5] * y[5];
    }
    if let Some(z) = secondary {
        for (d, zi) in dq.as_mut_slice().iter_mut().zip(z.as_slice()) {
            *d += zi;
        }
    }
}

/// The right-hand side `e - J z` of a step with secondary motion `z`.
#[inline]
pub(crate) fn rhs(j: &Matrix6xX<f64>, e: &Vector6<f64>, secondary: Option<&DVector<f64>>) -> [f64; 6] {
    let mut b = [e[0], e[1], e[2], e[3], e[4], e[5]];
    if let Some(z) = secondary {
        for (col, &zi) in j.as_slice().chunks_exact(6).zip(z.as_slice()) {
            for (br, cr) in b.iter_mut().zip(col6(col)) {
                *br -= cr * zi;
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
            let v = dot6(cc, cr);
            a[c][r] = v;
            a[r][c] = v;
        }
    }
    let mut shift = [0.0; 6];
    for s in shift.iter_mut().skip(n) {
        *s = 1.0;
    }
    let x = solve_psd(&a, &shift, &b);
    for (d, v) in dq.iter_mut().zip(x) {
        *d = v;
    }
}

#[inline(always)]
fn dot6(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `(A + diag(shift))^-1 b` for a symmetric positive semi-definite
/// `A + diag(shift)`: LDL^T, or the eigen pseudo-inverse when it is singular.
#[inline]
fn solve_psd(a: &Sym6, shift: &[f64; 6], b: &[f64; 6]) -> [f64; 6] {
    match ldl6_shifted_solve(a, shift, b, PIVOT_RCOND) {
        Some(x) => x,
        None => eigen_solve(a, shift, b),
    }
}

/// `(A + diag(shift))^+ b` through the symmetric eigen decomposition of
/// `dense::eigen` (rare: singular systems).
#[cold]
fn eigen_solve(a: &Sym6, shift: &[f64; 6], b: &[f64; 6]) -> [f64; 6] {
    let mut m = [0.0; 36];
    for r in 0..6 {
        for c in 0..6 {
            let v = if c <= r { a[r][c] } else { a[c][r] };
            m[r * 6 + c] = if r == c { v + shift[r] } else { v };
        }
    }
    if !m.iter().all(|v| v.is_finite()) {
        return [0.0; 6];
    }
    let mut e = [0.0; 36];
    symmetric_eigen(&mut m, &mut e, 6);
    let top = (0..6).map(|k| m[k * 7].abs()).fold(0.0, f64::max);
    let mut x = [0.0; 6];
    for k in 0..6 {
        let l = m[k * 7];
        if l > EIGEN_RCOND * top && l > 0.0 {
            let vb: f64 = (0..6).map(|r| e[r * 6 + k] * b[r]).sum();
            for (r, xr) in x.iter_mut().enumerate() {
                *xr += e[r * 6 + k] * (vb / l);
            }
        }
    }
    x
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
