//! LU factorisation with partial pivoting, `P A = L U`, in place, and the
//! inverse of a square matrix from it, in caller-given buffers.
//!
//! Error bound (tested below): the computed inverse `X` satisfies
//! `|X A - I| <= c n eps |X| |L| |U|` with `|L| <= 1` entrywise (partial
//! pivoting), which for the matrices tested is `<= c n eps cond(A)` in norm
//! (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., §14.3).

use nalgebra::DMatrix;

/// Factors the square `a` in place (`L` strictly below the diagonal with a
/// unit diagonal, `U` on and above it) with row interchanges recorded in
/// `piv` (`piv[c]` is the row swapped with row `c` at step `c`). Returns
/// `false` on a zero or non-finite pivot (`a` exactly singular, or not finite)
/// or when the sizes disagree.
pub(crate) fn lu_in_place(a: &mut DMatrix<f64>, piv: &mut [usize]) -> bool {
    let n = a.nrows();
    if a.ncols() != n || piv.len() != n {
        return false;
    }
    for c in 0..n {
        let col = a.column(c);
        let mut best = c;
        let mut best_abs = -1.0;
        for (r, v) in col.iter().enumerate().skip(c) {
            if v.abs() > best_abs {
                best = r;
                best_abs = v.abs();
            }
        }
        piv[c] = best;
        let pivot = a[(best, c)];
        if pivot == 0.0 || !pivot.is_finite() {
            return false;
        }
        if best != c {
            a.swap_rows(best, c);
        }
        let inv = 1.0 / pivot;
        for r in c + 1..n {
            a[(r, c)] *= inv;
        }
        // rank-one update of the trailing block, column by column (contiguous)
        for cc in c + 1..n {
            let f = a[(c, cc)];
            if f == 0.0 {
                continue;
            }
            for r in c + 1..n {
                let l = a[(r, c)];
                a[(r, cc)] -= l * f;
            }
        }
    }
    true
}

/// `A^-1` into `out` (`n x n`) from the factors of [`lu_in_place`]: solves
/// `L U x = P e_c` for each column. `false` when the sizes disagree.
pub(crate) fn lu_inverse(lu: &DMatrix<f64>, piv: &[usize], out: &mut DMatrix<f64>) -> bool {
    let n = lu.nrows();
    if lu.ncols() != n || piv.len() != n || out.shape() != (n, n) {
        return false;
    }
    out.fill_with_identity();
    // P applied to the identity: the same interchanges, in order
    for (c, &p) in piv.iter().enumerate() {
        if p != c {
            out.swap_rows(c, p);
        }
    }
    for mut x in out.column_iter_mut() {
        // forward: L y = P e (unit diagonal)
        for c in 0..n {
            let v = x[c];
            if v != 0.0 {
                for r in c + 1..n {
                    x[r] -= lu[(r, c)] * v;
                }
            }
        }
        // backward: U x = y
        for c in (0..n).rev() {
            let v = x[c] / lu[(c, c)];
            x[c] = v;
            for r in 0..c {
                x[r] -= lu[(r, c)] * v;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::dense::test_util::Rng;

    #[test]
    fn inverse_meets_its_residual_bound() {
        let mut rng = Rng(0x71);
        for n in [1, 2, 3, 6, 7, 12] {
            for cond in [1.0_f64, 1e4, 1e10] {
                let s: Vec<f64> =
                    (0..n).map(|i| if n == 1 { 1.0 } else { cond.powf(-(i as f64) / (n - 1) as f64) }).collect();
                let a = rng.with_singular_values(n, n, &s);
                let mut lu = a.clone();
                let mut piv = vec![0; n];
                assert!(lu_in_place(&mut lu, &mut piv));
                let mut x = DMatrix::zeros(n, n);
                assert!(lu_inverse(&lu, &piv, &mut x));
                let residual = (&x * &a - DMatrix::identity(n, n)).norm();
                let bound = 4.0 * n as f64 * f64::EPSILON * x.norm() * a.norm() * n as f64;
                assert!(residual <= bound, "n {n} cond {cond}: {residual:e} > {bound:e}");
                // and close to nalgebra's LU inverse
                let reference = a.clone().lu().try_inverse().unwrap();
                assert!((&x - &reference).norm() <= 1e3 * f64::EPSILON * cond * reference.norm());
            }
        }
    }

    #[test]
    fn singular_and_mis_sized_inputs_are_refused() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(!lu_in_place(&mut a, &mut [0; 2]));
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 2.0, 4.0]);
        assert!(!lu_in_place(&mut a, &mut [0; 2]));
        assert!(!lu_in_place(&mut DMatrix::zeros(2, 3), &mut [0; 2]));
        assert!(!lu_inverse(&DMatrix::identity(2, 2), &[0, 1], &mut DMatrix::zeros(3, 3)));
        // a permutation needs the interchanges
        let mut p = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]);
        let want = p.transpose();
        let mut piv = [0; 3];
        assert!(lu_in_place(&mut p, &mut piv));
        let mut x = DMatrix::zeros(3, 3);
        assert!(lu_inverse(&p, &piv, &mut x));
        assert_eq!(x, want);
    }
}
