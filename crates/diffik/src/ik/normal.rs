//! Normal equations of the 6-row task, solved on the stack: every system is
//! at most 6 x 6 whatever the number of joints (`J J^T` in task space, or
//! `J^T J` padded to 6 x 6 when there are fewer joints than task rows).

use nalgebra::{Cholesky, DVector, Matrix6, Matrix6xX, SymmetricEigen, Vector6};

/// Eigenvalues below this fraction of the largest count as zero in the
/// pseudo-inverse fallback (a singular-value ratio of 1e-6).
const EIGEN_RCOND: f64 = 1e-12;

/// `dq = J^T (J J^T + lambda I)^-1 e`; rows that `selected` excludes are
/// zero in `J` and `e` and get a unit diagonal so the system stays regular.
/// With `lambda = 0` this is `J^+ e` for a full-row-rank `J`; a singular
/// system falls back to the eigen pseudo-inverse.
#[inline]
pub(crate) fn row_space_step(
    j: &Matrix6xX<f64>,
    e: &Vector6<f64>,
    lambda: f64,
    selected: impl Fn(usize) -> bool,
    dq: &mut DVector<f64>,
) {
    let mut a = Matrix6::zeros();
    for col in j.column_iter() {
        for r in 0..6 {
            for s in 0..=r {
                a[(r, s)] += col[r] * col[s];
            }
        }
    }
    for r in 0..6 {
        for s in 0..r {
            a[(s, r)] = a[(r, s)];
        }
        a[(r, r)] += if selected(r) { lambda } else { 1.0 };
    }
    let y = solve_psd(a, e);
    dq.gemv_tr(1.0, j, &y, 0.0);
}

/// `dq = (J^T J)^+ J^T e` for `n < 6` joints, the least-squares step when
/// the task has more rows than the chain has joints.
#[inline]
pub(crate) fn column_space_step(j: &Matrix6xX<f64>, e: &Vector6<f64>, dq: &mut DVector<f64>) {
    let n = j.ncols();
    let mut a = Matrix6::identity();
    let mut b = Vector6::zeros();
    for c in 0..n {
        let col = j.column(c);
        b[c] = col.dot(e);
        for r in 0..=c {
            let v = col.dot(&j.column(r));
            a[(c, r)] = v;
            a[(r, c)] = v;
        }
    }
    let x = solve_psd(a, &b);
    for c in 0..n {
        dq[c] = x[c];
    }
}

/// `A^-1 b` for a symmetric positive semi-definite `A`: Cholesky, or the
/// eigen pseudo-inverse when `A` is singular.
#[inline]
fn solve_psd(a: Matrix6<f64>, b: &Vector6<f64>) -> Vector6<f64> {
    if let Some(chol) = Cholesky::new(a) {
        let x = chol.solve(b);
        if x.iter().all(|v| v.is_finite()) {
            return x;
        }
    }
    let eig = SymmetricEigen::new(a);
    let top = eig.eigenvalues.amax();
    let mut x = Vector6::zeros();
    for k in 0..6 {
        let l = eig.eigenvalues[k];
        if l > EIGEN_RCOND * top && l > 0.0 {
            let v = eig.eigenvectors.column(k);
            x += v * (v.dot(b) / l);
        }
    }
    x
}
