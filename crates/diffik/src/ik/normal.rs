//! Normal equations of the 6-row task, solved on the stack: every system is
//! at most 6 x 6 whatever the number of joints (`J J^T` in task space, or
//! `J^T J` padded to 6 x 6 when there are fewer joints than task rows).
//!
//! The Jacobian is `6 x n` column-major, so each joint's column is six
//! contiguous values; the products below run over those fixed-size columns
//! and the 6 x 6 factorisation is written out (Cholesky, with an eigen
//! pseudo-inverse fallback for a singular system), so nothing allocates.

use nalgebra::{DVector, Matrix6, Matrix6xX, SymmetricEigen, Vector6};

/// Eigenvalues below this fraction of the largest count as zero in the
/// pseudo-inverse fallback (a singular-value ratio of 1e-6).
const EIGEN_RCOND: f64 = 1e-12;

/// Pivots of the Cholesky factorisation below this fraction of the largest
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
    let (pp, rr, rp) = (block(0, 0), block(3, 3), block(3, 0));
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
/// `A + diag(shift)`: Cholesky, or the eigen pseudo-inverse when it is singular.
#[inline]
fn solve_psd(a: &Sym6, shift: &[f64; 6], b: &[f64; 6]) -> [f64; 6] {
    match cholesky_solve(a, shift, b) {
        Some(x) => x,
        None => eigen_solve(a, shift, b),
    }
}

/// Cholesky `A + diag(shift) = L L^T`, written out for 6 x 6 on the stack,
/// and the two triangular solves; `None` when a pivot `L_ii^2` is not above
/// [`PIVOT_RCOND`] times the largest diagonal entry (or is NaN).
#[inline(always)]
fn cholesky_solve(a: &Sym6, shift: &[f64; 6], b: &[f64; 6]) -> Option<[f64; 6]> {
    let mut diag = *shift;
    for (i, d) in diag.iter_mut().enumerate() {
        *d += a[i][i];
    }
    let floor = PIVOT_RCOND * diag.iter().fold(0.0, |m: f64, v| m.max(*v));
    // Straight-line code: `l_rc` is `L[r][c]`, `i_c` the reciprocal of `L[c][c]`.
    let d0 = diag[0];
    if !above(d0, floor) {
        return None;
    }
    let i0 = 1.0 / d0.sqrt();
    let l10 = a[1][0] * i0;
    let l20 = a[2][0] * i0;
    let l30 = a[3][0] * i0;
    let l40 = a[4][0] * i0;
    let l50 = a[5][0] * i0;
    let d1 = diag[1] - l10 * l10;
    if !above(d1, floor) {
        return None;
    }
    let i1 = 1.0 / d1.sqrt();
    let l21 = (a[2][1] - l20 * l10) * i1;
    let l31 = (a[3][1] - l30 * l10) * i1;
    let l41 = (a[4][1] - l40 * l10) * i1;
    let l51 = (a[5][1] - l50 * l10) * i1;
    let d2 = diag[2] - l20 * l20 - l21 * l21;
    if !above(d2, floor) {
        return None;
    }
    let i2 = 1.0 / d2.sqrt();
    let l32 = (a[3][2] - l30 * l20 - l31 * l21) * i2;
    let l42 = (a[4][2] - l40 * l20 - l41 * l21) * i2;
    let l52 = (a[5][2] - l50 * l20 - l51 * l21) * i2;
    let d3 = diag[3] - l30 * l30 - l31 * l31 - l32 * l32;
    if !above(d3, floor) {
        return None;
    }
    let i3 = 1.0 / d3.sqrt();
    let l43 = (a[4][3] - l40 * l30 - l41 * l31 - l42 * l32) * i3;
    let l53 = (a[5][3] - l50 * l30 - l51 * l31 - l52 * l32) * i3;
    let d4 = diag[4] - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43;
    if !above(d4, floor) {
        return None;
    }
    let i4 = 1.0 / d4.sqrt();
    let l54 = (a[5][4] - l50 * l40 - l51 * l41 - l52 * l42 - l53 * l43) * i4;
    let d5 = diag[5] - l50 * l50 - l51 * l51 - l52 * l52 - l53 * l53 - l54 * l54;
    if !above(d5, floor) {
        return None;
    }
    let i5 = 1.0 / d5.sqrt();
    let y0 = b[0] * i0;
    let y1 = (b[1] - l10 * y0) * i1;
    let y2 = (b[2] - l20 * y0 - l21 * y1) * i2;
    let y3 = (b[3] - l30 * y0 - l31 * y1 - l32 * y2) * i3;
    let y4 = (b[4] - l40 * y0 - l41 * y1 - l42 * y2 - l43 * y3) * i4;
    let y5 = (b[5] - l50 * y0 - l51 * y1 - l52 * y2 - l53 * y3 - l54 * y4) * i5;
    let x5 = y5 * i5;
    let x4 = (y4 - l54 * x5) * i4;
    let x3 = (y3 - l43 * x4 - l53 * x5) * i3;
    let x2 = (y2 - l32 * x3 - l42 * x4 - l52 * x5) * i2;
    let x1 = (y1 - l21 * x2 - l31 * x3 - l41 * x4 - l51 * x5) * i1;
    let x0 = (y0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4 - l50 * x5) * i0;
    let x = [x0, x1, x2, x3, x4, x5];
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// `d > floor`, false for a NaN `d`.
#[inline(always)]
fn above(d: f64, floor: f64) -> bool {
    d > floor
}

/// `(A + diag(shift))^+ b` through the symmetric eigen decomposition (rare: singular systems).
#[cold]
fn eigen_solve(a: &Sym6, shift: &[f64; 6], b: &[f64; 6]) -> [f64; 6] {
    let m = Matrix6::from_fn(|r, c| {
        let v = if c <= r { a[r][c] } else { a[c][r] };
        if r == c {
            v + shift[r]
        } else {
            v
        }
    });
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
