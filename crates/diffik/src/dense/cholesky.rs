//! Cholesky factorisation `G = L L^T` of small symmetric positive definite
//! matrices, in two forms: column-major `k x k` (any `k`, in place, left-looking
//! by columns) and a straight-line `6 x 6` with a diagonal shift `A + diag(d)`
//! on the stack for the IK step, in the square-root-free form `L D L^T`. Also the Gram matrix `A^T A + lambda^2 I`
//! and `trace(G^-1)` from the factor, which the Gram route's acceptance test
//! uses.
//!
//! Error bound (tested below): the computed factor satisfies
//! `|L L^T - G|_ij <= gamma_{k+1} sqrt(g_ii g_jj)` with
//! `gamma_j = j eps / (1 - j eps)`, and a solve `x` of `G x = b` has the
//! backward error `|G x - b| <= c k eps |G| |x|` (Higham, *Accuracy and
//! Stability of Numerical Algorithms*, 2nd ed., theorems 10.3 and 10.4).

use nalgebra::DMatrix;

/// Largest factor whose pivot reciprocals [`cholesky_solve`] and
/// [`inverse_trace`] keep on the stack.
pub(crate) const MAX_RECIPROCALS: usize = 16;

/// In-place Cholesky `G = L L^T` of a symmetric `k x k` matrix; only the lower
/// triangle is read and overwritten with `L`. Returns `false` when a pivot is
/// not above `k * eps * max(diag G)`, i.e. `G` is not positive definite to
/// working precision.
pub(crate) fn cholesky_in_place(g: &mut DMatrix<f64>) -> bool {
    let k = g.nrows();
    cholesky_in_place_slice(g.as_mut_slice(), k)
}

/// [`cholesky_in_place`] on a column-major `k x k` slice.
pub(crate) fn cholesky_in_place_slice(data: &mut [f64], k: usize) -> bool {
    if k == 0 {
        return true;
    }
    if data.len() != k * k {
        return false;
    }
    let mut max_diag = 0.0_f64;
    for col in data.chunks_exact(k).enumerate().map(|(c, col)| col.get(c)) {
        max_diag = max_diag.max(col.copied().unwrap_or(0.0));
    }
    let tol = k as f64 * f64::EPSILON * max_diag;
    // left-looking, by columns (column-major storage: contiguous updates);
    // each entry subtracts its terms in the same order as the textbook row form
    for c in 0..k {
        let (done, rest) = data.split_at_mut(c * k);
        let Some(col_c) = rest.get_mut(c..k) else { return false };
        for col_l in done.chunks_exact(k) {
            let Some(seg) = col_l.get(c..k) else { return false };
            let f = seg[0];
            for (a, b) in col_c.iter_mut().zip(seg) {
                *a -= f * b;
            }
        }
        let Some((d, below)) = col_c.split_first_mut() else { return false };
        // written so that NaN also fails
        if (*d).partial_cmp(&tol) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        let dc = d.sqrt();
        *d = dc;
        below.iter_mut().for_each(|v| *v /= dc);
    }
    true
}

/// Solves `L L^T y = b` in place, `L` from [`cholesky_in_place`], `b` of length k.
pub(crate) fn cholesky_solve(l: &DMatrix<f64>, b: &mut [f64]) {
    let k = l.nrows();
    if b.len() != k || k > MAX_RECIPROCALS {
        cholesky_solve_by_division(l, b);
        return;
    }
    let data = l.as_slice();
    // reciprocals of the pivots first: independent divisions, then multiplications
    // on the dependent chain of the substitutions
    let mut inv = [0.0; MAX_RECIPROCALS];
    for ((slot, col), c) in inv.iter_mut().zip(data.chunks_exact(k)).zip(0..) {
        *slot = 1.0 / col[c];
    }
    for ((c, col), &ic) in data.chunks_exact(k).enumerate().zip(&inv) {
        let (head, tail) = b.split_at_mut(c + 1);
        let v = head[c] * ic;
        head[c] = v;
        for (x, lv) in tail.iter_mut().zip(&col[c + 1..]) {
            *x -= lv * v;
        }
    }
    for ((c, col), &ic) in data.chunks_exact(k).enumerate().zip(&inv).rev() {
        let (head, tail) = b.split_at_mut(c + 1);
        let mut s = head[c];
        for (x, lv) in tail.iter().zip(&col[c + 1..]) {
            s -= lv * x;
        }
        head[c] = s * ic;
    }
}

fn cholesky_solve_by_division(l: &DMatrix<f64>, b: &mut [f64]) {
    let k = l.nrows();
    if b.len() != k {
        return;
    }
    let data = l.as_slice();
    for (c, col) in data.chunks_exact(k).enumerate() {
        let (head, tail) = b.split_at_mut(c + 1);
        let v = head[c] / col[c];
        head[c] = v;
        for (x, lv) in tail.iter_mut().zip(&col[c + 1..]) {
            *x -= lv * v;
        }
    }
    for (c, col) in data.chunks_exact(k).enumerate().rev() {
        let (head, tail) = b.split_at_mut(c + 1);
        let mut s = head[c];
        for (x, lv) in tail.iter().zip(&col[c + 1..]) {
            s -= lv * x;
        }
        head[c] = s / col[c];
    }
}

/// Lower triangle of `A^T A + lambda2 I` into `g` (`k x k`), `A` being `p x k`.
pub(crate) fn gram_lower(a: &DMatrix<f64>, lambda2: f64, g: &mut DMatrix<f64>) {
    let (p, k) = a.shape();
    if p == 0 {
        g.fill(0.0);
        g.fill_diagonal(lambda2);
        return;
    }
    let cols = a.as_slice();
    let out = g.as_mut_slice();
    for (c, (ac, gc)) in cols.chunks_exact(p).zip(out.chunks_exact_mut(k)).enumerate() {
        for (r, ar) in cols.chunks_exact(p).enumerate().skip(c) {
            if let Some(slot) = gc.get_mut(r) {
                *slot = ar.iter().zip(ac).map(|(x, y)| x * y).sum();
            }
        }
        if let Some(d) = gc.get_mut(c) {
            *d += lambda2;
        }
    }
}

/// `trace((L L^T)^-1) = ||L^-1||_F^2` for the column-major `k x k` factor `l`
/// of [`cholesky_in_place_slice`] (`k^3 / 6` multiply-adds); `w` is k-vector
/// scratch. Infinite when `k > MAX_RECIPROCALS` or the sizes disagree.
pub(crate) fn inverse_trace(l: &[f64], k: usize, w: &mut [f64]) -> f64 {
    if w.len() != k || k > MAX_RECIPROCALS || l.len() != k * k {
        return f64::INFINITY;
    }
    let mut inv = [0.0; MAX_RECIPROCALS];
    for ((slot, col), c) in inv.iter_mut().zip(l.chunks_exact(k)).zip(0..) {
        *slot = 1.0 / col[c];
    }
    let mut sum = 0.0;
    for c in 0..k {
        // column c of L^-1: L w = e_c, zero above row c; by columns of L
        w.fill(0.0);
        if let Some(v) = w.get_mut(c) {
            *v = 1.0;
        }
        for ((i, col), &ii) in l.chunks_exact(k).enumerate().zip(&inv).skip(c) {
            let (head, tail) = w.split_at_mut(i + 1);
            let v = head[i] * ii;
            head[i] = v;
            sum += v * v;
            for (x, lv) in tail.iter_mut().zip(&col[i + 1..]) {
                *x -= lv * v;
            }
        }
    }
    sum
}

/// `(A + diag(shift))^-1 b` for a symmetric `6 x 6` `A` (both triangles
/// stored, `a[r][s] = a[s][r]`; only the lower one is read): the
/// factorisation `A + diag(shift) = L D L^T` (unit lower `L`, the pivots in
/// `D`: Cholesky's `L D^(1/2)` without its square roots, which the chain of
/// pivots would wait on) written out on the stack, and the two triangular
/// solves. `None` when a pivot is not above `pivot_rcond` times the largest
/// diagonal entry of `A + diag(shift)` (or is NaN), or the solution is not
/// finite.
#[inline(always)]
pub(crate) fn ldl6_shifted_solve(
    a: &[[f64; 6]; 6],
    shift: &[f64; 6],
    b: &[f64; 6],
    pivot_rcond: f64,
) -> Option<[f64; 6]> {
    let mut diag = *shift;
    for (i, d) in diag.iter_mut().enumerate() {
        *d += a[i][i];
    }
    let floor = pivot_rcond * diag.iter().fold(0.0, |m: f64, v| m.max(*v));
    // Straight-line code: `w_rc` is `L[r][c] D[c]`, `l_rc` is `L[r][c]`,
    // `d_c` the pivot `D[c]` and `i_c` its reciprocal.
    let d0 = diag[0];
    if !above(d0, floor) {
        return None;
    }
    let i0 = 1.0 / d0;
    let (w10, w20, w30, w40, w50) = (a[1][0], a[2][0], a[3][0], a[4][0], a[5][0]);
    let (l10, l20, l30, l40, l50) = (w10 * i0, w20 * i0, w30 * i0, w40 * i0, w50 * i0);
    let d1 = diag[1] - l10 * w10;
    if !above(d1, floor) {
        return None;
    }
    let i1 = 1.0 / d1;
    let w21 = a[2][1] - l20 * w10;
    let w31 = a[3][1] - l30 * w10;
    let w41 = a[4][1] - l40 * w10;
    let w51 = a[5][1] - l50 * w10;
    let (l21, l31, l41, l51) = (w21 * i1, w31 * i1, w41 * i1, w51 * i1);
    let d2 = diag[2] - l20 * w20 - l21 * w21;
    if !above(d2, floor) {
        return None;
    }
    let i2 = 1.0 / d2;
    let w32 = a[3][2] - l30 * w20 - l31 * w21;
    let w42 = a[4][2] - l40 * w20 - l41 * w21;
    let w52 = a[5][2] - l50 * w20 - l51 * w21;
    let (l32, l42, l52) = (w32 * i2, w42 * i2, w52 * i2);
    let d3 = diag[3] - l30 * w30 - l31 * w31 - l32 * w32;
    if !above(d3, floor) {
        return None;
    }
    let i3 = 1.0 / d3;
    let w43 = a[4][3] - l40 * w30 - l41 * w31 - l42 * w32;
    let w53 = a[5][3] - l50 * w30 - l51 * w31 - l52 * w32;
    let (l43, l53) = (w43 * i3, w53 * i3);
    let d4 = diag[4] - l40 * w40 - l41 * w41 - l42 * w42 - l43 * w43;
    if !above(d4, floor) {
        return None;
    }
    let i4 = 1.0 / d4;
    let w54 = a[5][4] - l50 * w40 - l51 * w41 - l52 * w42 - l53 * w43;
    let l54 = w54 * i4;
    let d5 = diag[5] - l50 * w50 - l51 * w51 - l52 * w52 - l53 * w53 - l54 * w54;
    if !above(d5, floor) {
        return None;
    }
    let i5 = 1.0 / d5;
    // L y = b, then L^T x = D^-1 y.
    let y0 = b[0];
    let y1 = b[1] - l10 * y0;
    let y2 = b[2] - l20 * y0 - l21 * y1;
    let y3 = b[3] - l30 * y0 - l31 * y1 - l32 * y2;
    let y4 = b[4] - l40 * y0 - l41 * y1 - l42 * y2 - l43 * y3;
    let y5 = b[5] - l50 * y0 - l51 * y1 - l52 * y2 - l53 * y3 - l54 * y4;
    let x5 = y5 * i5;
    let x4 = y4 * i4 - l54 * x5;
    let x3 = y3 * i3 - l43 * x4 - l53 * x5;
    let x2 = y2 * i2 - l32 * x3 - l42 * x4 - l52 * x5;
    let x1 = y1 * i1 - l21 * x2 - l31 * x3 - l41 * x4 - l51 * x5;
    let x0 = y0 * i0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4 - l50 * x5;
    let x = [x0, x1, x2, x3, x4, x5];
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// `d > floor`, false for a NaN `d`.
#[inline(always)]
fn above(d: f64, floor: f64) -> bool {
    d > floor
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::dense::test_util::Rng;
    use nalgebra::DVector;

    fn gamma(j: usize) -> f64 {
        let u = j as f64 * f64::EPSILON;
        u / (1.0 - u)
    }

    #[test]
    fn factor_and_solve_meet_their_backward_error_bounds() {
        let mut rng = Rng(0x51);
        for k in [1, 2, 3, 6, 7, 12, 16, 20] {
            for cond in [1.0_f64, 1e3, 1e8] {
                // G = A^T A + shift: symmetric positive definite, condition up to about cond^2
                let a = rng.with_singular_values(k + 2, k, &rng_spread(k, cond));
                let mut g = DMatrix::zeros(k, k);
                gram_lower(&a, 1e-3, &mut g);
                let full = DMatrix::from_fn(k, k, |r, c| if r >= c { g[(r, c)] } else { g[(c, r)] });
                let mut l = g.clone();
                assert!(cholesky_in_place(&mut l), "k {k} cond {cond}");
                let lower = DMatrix::from_fn(k, k, |r, c| if r >= c { l[(r, c)] } else { 0.0 });
                let e = &lower * lower.transpose() - &full;
                for r in 0..k {
                    for c in 0..k {
                        let bound = gamma(k + 1) * (full[(r, r)] * full[(c, c)]).sqrt();
                        assert!(e[(r, c)].abs() <= bound, "k {k}: |LL^T - G| {:e} > {bound:e}", e[(r, c)]);
                    }
                }
                let b = DVector::from_fn(k, |_, _| rng.normal());
                let mut x = b.clone();
                cholesky_solve(&l, x.as_mut_slice());
                // |G x - b| <= gamma_{3k+1} |L| |L^T| |x|, and (|L| |L^T|)_ij <= sqrt(g_ii g_jj)
                let r = &full * &x - &b;
                for i in 0..k {
                    let s: f64 = (0..k).map(|j| (full[(i, i)] * full[(j, j)]).sqrt() * x[j].abs()).sum();
                    let bound = 1.01 * gamma(3 * k + 1) * s;
                    assert!(r[i].abs() <= bound, "k {k}: residual {:e} > {bound:e}", r[i]);
                }
            }
        }
    }

    fn rng_spread(k: usize, cond: f64) -> Vec<f64> {
        (0..k).map(|i| if k == 1 { 1.0 } else { cond.powf(-(i as f64) / (k - 1) as f64) }).collect()
    }

    #[test]
    fn the_shifted_6x6_form_is_the_general_one() {
        let mut rng = Rng(0x52);
        for _ in 0..50 {
            let a = rng.with_singular_values(7, 6, &[3.0, 2.0, 1.0, 0.5, 0.1, 0.01]);
            let mut g = DMatrix::zeros(6, 6);
            gram_lower(&a, 0.0, &mut g);
            let sym: [[f64; 6]; 6] =
                std::array::from_fn(|r| std::array::from_fn(|c| if r >= c { g[(r, c)] } else { g[(c, r)] }));
            let shift: [f64; 6] = std::array::from_fn(|i| 0.01 * i as f64);
            let b: [f64; 6] = std::array::from_fn(|_| rng.normal());
            let x = ldl6_shifted_solve(&sym, &shift, &b, 1e-14).unwrap();
            let mut gs = g.clone();
            for (i, s) in shift.iter().enumerate() {
                gs[(i, i)] += s;
            }
            let mut y = b;
            assert!(cholesky_in_place(&mut gs));
            cholesky_solve(&gs, &mut y);
            let scale = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            for (u, v) in x.iter().zip(&y) {
                assert!((u - v).abs() <= 1e-12 * scale, "{x:?} vs {y:?}");
            }
        }
        // singular and NaN systems are refused
        let zero = [[0.0; 6]; 6];
        assert!(ldl6_shifted_solve(&zero, &[0.0; 6], &[1.0; 6], 1e-14).is_none());
        let mut nan = [[0.0; 6]; 6];
        nan[2][2] = f64::NAN;
        assert!(ldl6_shifted_solve(&nan, &[1.0; 6], &[1.0; 6], 1e-14).is_none());
        let mut g = DMatrix::from_element(3, 3, 1.0);
        assert!(!cholesky_in_place(&mut g));
    }

    #[test]
    fn inverse_trace_is_the_trace_of_the_inverse() {
        let mut rng = Rng(0x53);
        for k in [1, 4, 6, 16] {
            let a = rng.with_singular_values(k, k, &rng_spread(k, 100.0));
            let mut g = DMatrix::zeros(k, k);
            gram_lower(&a, 0.0, &mut g);
            let full = DMatrix::from_fn(k, k, |r, c| if r >= c { g[(r, c)] } else { g[(c, r)] });
            let want = full.clone().try_inverse().unwrap().trace();
            assert!(cholesky_in_place(&mut g));
            let mut w = vec![0.0; k];
            let got = inverse_trace(g.as_slice(), k, &mut w);
            assert!((got - want).abs() <= 1e-9 * want, "{got} vs {want}");
        }
        assert_eq!(inverse_trace(&[1.0; 17 * 17], 17, &mut [0.0; 17]), f64::INFINITY);
    }
}
