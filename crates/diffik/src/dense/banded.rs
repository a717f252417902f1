//! Cholesky factorisation `M = L L^T` of a symmetric positive definite band
//! matrix: `n x n` with half-bandwidth `b` (`M_ij = 0` for `|i - j| > b`),
//! the lower band stored by columns, `b + 1` entries a column (the diagonal
//! first). Factorisation costs `n b^2 / 2` multiply-adds and a solve `2 n b`,
//! against `n^3 / 3` and `n^2` dense: the Newton systems of a horizon of `N`
//! steps of `n` joints are such band matrices (`b = 2 n`), so their cost
//! grows linearly in `N`. The factorisation is right-looking: each column
//! updates the ones after it by contiguous `axpy`s, which the compiler
//! vectorises (a left-looking one is a chain of short dot products).
//!
//! Error bound: the textbook one of Cholesky, with the band length in place
//! of the order (Higham, *Accuracy and Stability of Numerical Algorithms*,
//! 2nd ed., theorem 10.3): `|L L^T - M|_ij <= gamma_{b+1} sqrt(m_ii m_jj)`,
//! tested below against that bound.

/// `$f::<B>(args)` with `B` the half-bandwidth `$b` where a fixed-size
/// kernel covers it (the even ones of the MPC, `2 n` for up to 9 joints),
/// else `$f::<0>(args)` (run-time lengths).
macro_rules! by_width {
    ($b:expr, $f:ident($($arg:expr),*)) => {
        match $b {
            2 => $f::<2>($($arg),*),
            4 => $f::<4>($($arg),*),
            6 => $f::<6>($($arg),*),
            8 => $f::<8>($($arg),*),
            10 => $f::<10>($($arg),*),
            12 => $f::<12>($($arg),*),
            14 => $f::<14>($($arg),*),
            16 => $f::<16>($($arg),*),
            18 => $f::<18>($($arg),*),
            _ => $f::<0>($($arg),*),
        }
    };
}

/// The lower band of a symmetric `n x n` matrix and, after
/// [`Band::factor`], its Cholesky factor in the same storage.
#[derive(Debug, Clone)]
pub(crate) struct Band {
    n: usize,
    b: usize,
    /// Column `j` holds `M_{j, j} .. M_{j+b, j}` at `j (b + 1) .. (j + 1)(b + 1)`
    /// (zeros past the last row).
    data: Vec<f64>,
    /// The diagonal before factorisation, for the pivot test; after it,
    /// `1 / l_jj` (the solves multiply by it).
    diag: Vec<f64>,
    /// The factorisation's copy of a column's multipliers, zero-padded to `2 b`.
    pad: Vec<f64>,
}

impl Band {
    /// A zero `n x n` band of half-bandwidth `b`.
    pub(crate) fn new(n: usize, b: usize) -> Self {
        Self { n, b, data: vec![0.0; n * (b + 1)], diag: vec![0.0; n], pad: vec![0.0; 2 * b] }
    }

    pub(crate) fn fill(&mut self, v: f64) {
        self.data.fill(v);
    }

    pub(crate) fn copy_from(&mut self, other: &Band) {
        self.data.copy_from_slice(&other.data);
        self.diag.copy_from_slice(&other.diag);
    }

    /// Adds `v` to `M_ij` (and so to `M_ji`); `j <= i` and `i - j <= b`,
    /// else nothing (the caller keeps to the band).
    #[inline]
    pub(crate) fn add(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(j <= i && i - j <= self.b && i < self.n);
        if let Some(slot) = self.slot(i, j) {
            self.add_at(slot, v);
        }
    }

    /// Where `M_ij` is stored, `j <= i` within the band (else `None`), for [`Band::add_at`].
    #[inline]
    pub(crate) fn slot(&self, i: usize, j: usize) -> Option<usize> {
        let slot = (j <= i && i - j <= self.b && i < self.n).then(|| j * (self.b + 1) + i - j)?;
        (slot < self.data.len()).then_some(slot)
    }

    /// Adds `v` at a [`Band::slot`].
    #[inline]
    pub(crate) fn add_at(&mut self, slot: usize, v: f64) {
        if let Some(m) = self.data.get_mut(slot) {
            *m += v;
        }
    }

    /// `M_ij` for `j <= i` (zero outside the band).
    #[inline]
    pub(crate) fn get(&self, i: usize, j: usize) -> f64 {
        if j > i || i - j > self.b {
            return 0.0;
        }
        self.data.get(j * (self.b + 1) + i - j).copied().unwrap_or(0.0)
    }

    /// `y += M x` with `M` symmetric from its lower band.
    pub(crate) fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        by_width!(self.b, mul_add_with(self, x, y))
    }

    /// `M = L L^T` in place. Returns `false` when a pivot `l_jj^2` is not
    /// above `(b + 1) eps m_jj`: not positive definite to working precision
    /// (the test is column by column, so rows scaled far apart are fine).
    ///
    /// Column `k`'s multipliers `l_k` (below the diagonal, within the
    /// matrix) are copied into a buffer, zeros after them; column `k + 1 + t`
    /// then loses `l_tk l_k[t..t + b]` over all its `b` entries below the
    /// diagonal: past the band of column `k` the padding subtracts zeros, so
    /// every update has the same length `b`, which the half-bandwidths of
    /// the MPC (`2 n` for up to 9 joints) get as a fixed-size, unrolled
    /// kernel. Each entry sees the same operations in the same order as in
    /// the textbook loop (updates by a zero multiplier skipped), so the
    /// factor has the same values.
    pub(crate) fn factor(&mut self) -> bool {
        by_width!(self.b, factor_with(self))
    }

    /// Solves `L L^T x = r` in place, `L` from [`Band::factor`].
    pub(crate) fn solve(&self, r: &mut [f64]) {
        by_width!(self.b, solve_with(self, r))
    }
}

/// [`Band::mul_add`] with `B == b`, or `B == 0` for any `b`; out of line,
/// as the kernels below, so the compiler keeps the arguments' slices apart.
#[inline(never)]
fn mul_add_with<const B: usize>(band: &Band, x: &[f64], y: &mut [f64]) {
    let (n, w) = (band.n.min(x.len()).min(y.len()), band.b + 1);
    for (j, col) in band.data.chunks_exact(w).enumerate().take(n) {
        let len = w.min(n - j);
        let (col, xj) = (&col[1..len], x[j]);
        // column j below the diagonal: y_i += M_ij x_j, and y_j += sum_i M_ij x_i
        let d = dot::<B>(col, &x[j + 1..j + len]);
        axpy::<B>(&mut y[j + 1..j + len], col, xj);
        y[j] += band.data[j * w] * xj + d;
    }
}

/// [`Band::factor`] with `B == b`, or `B == 0` for any `b`.
fn factor_with<const B: usize>(band: &mut Band) -> bool {
    let w = band.b + 1;
    for (d, col) in band.diag.iter_mut().zip(band.data.chunks_exact(w)) {
        *d = col[0];
    }
    band.pad.clear();
    band.pad.resize(2 * band.b, 0.0);
    let ok = factor_columns::<B>(band.n, band.b, &mut band.data, &band.diag, &mut band.pad);
    if ok {
        for (d, col) in band.diag.iter_mut().zip(band.data.chunks_exact(w)) {
            *d = 1.0 / col[0];
        }
    }
    ok
}

/// The columns of [`factor_with`], over separate slices and out of line:
/// so the compiler knows the band and the padded column do not overlap and
/// vectorises the updates (inlined, it reloads after every store).
#[inline(never)]
fn factor_columns<const B: usize>(n: usize, b: usize, data: &mut [f64], diag: &[f64], pad: &mut [f64]) -> bool {
    let w = b + 1;
    let rel = w as f64 * f64::EPSILON;
    for k in 0..n {
        let (head, rest) = data.split_at_mut((k + 1) * w);
        let col = &mut head[k * w..];
        let pivot = col[0];
        if pivot.partial_cmp(&(rel * diag[k])) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        let len = w.min(n - k);
        let l = pivot.sqrt();
        col[0] = l;
        let inv = 1.0 / l;
        col[1..len].iter_mut().for_each(|v| *v *= inv);
        // the multipliers of the rows that exist, zeros after
        pad[..len - 1].copy_from_slice(&col[1..len]);
        pad[len - 1..b].fill(0.0);
        for (t, later) in rest.chunks_exact_mut(w).take(len - 1).enumerate() {
            let jk = pad[t];
            if jk != 0.0 {
                axpy::<B>(&mut later[..b], &pad[t..t + b], -jk);
            }
        }
    }
    true
}

/// [`Band::solve`] with `B == b`, or `B == 0` for any `b` (out of line).
#[inline(never)]
fn solve_with<const B: usize>(band: &Band, r: &mut [f64]) {
    let (n, w) = (band.n.min(r.len()), band.b + 1);
    // L y = r, by columns: y_j, then r_i -= l_ij y_j below (times 1 / l_jj: no division on the chain)
    for ((j, col), inv) in band.data.chunks_exact(w).enumerate().take(n).zip(&band.diag) {
        let len = w.min(n - j);
        let yj = r[j] * inv;
        r[j] = yj;
        axpy::<B>(&mut r[j + 1..j + len], &col[1..len], -yj);
    }
    // L^T x = y, by columns from the last: x_j = (y_j - sum_i l_ij x_i) / l_jj, the sum in four parts
    for ((j, col), inv) in band.data.chunks_exact(w).enumerate().take(n).zip(&band.diag).rev() {
        let len = w.min(n - j);
        let d = dot4::<B>(&col[1..len], &r[j + 1..j + len]);
        r[j] = (r[j] - d) * inv;
    }
}

/// `y += a x` over `y.len() == x.len()`, unrolled at the length `B` when `B > 0`.
#[inline(always)]
fn axpy<const B: usize>(y: &mut [f64], x: &[f64], a: f64) {
    if B > 0 {
        if let (Ok(y), Ok(x)) = (<&mut [f64; B]>::try_from(&mut *y), <&[f64; B]>::try_from(x)) {
            for (yi, xi) in y.iter_mut().zip(x) {
                *yi += xi * a;
            }
            return;
        }
    }
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += xi * a;
    }
}

/// `x^T y` in four interleaved partial sums (a quarter of the chain of
/// additions of [`dot`]), unrolled at the length `B` when `B > 0`.
#[inline(always)]
fn dot4<const B: usize>(x: &[f64], y: &[f64]) -> f64 {
    fn parts(x: &[f64], y: &[f64]) -> f64 {
        let mut s = [0.0; 4];
        let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
        let tail: f64 = xc.remainder().iter().zip(yc.remainder()).map(|(a, b)| a * b).sum();
        for (a, b) in xc.zip(yc) {
            for k in 0..4 {
                s[k] += a[k] * b[k];
            }
        }
        (s[0] + s[1]) + (s[2] + s[3]) + tail
    }
    if B > 0 {
        if let (Ok(x), Ok(y)) = (<&[f64; B]>::try_from(x), <&[f64; B]>::try_from(y)) {
            return parts(x, y);
        }
    }
    parts(x, y)
}

/// `x^T y` summed in order, unrolled at the length `B` when `B > 0`.
#[inline(always)]
fn dot<const B: usize>(x: &[f64], y: &[f64]) -> f64 {
    if B > 0 {
        if let (Ok(x), Ok(y)) = (<&[f64; B]>::try_from(x), <&[f64; B]>::try_from(y)) {
            return x.iter().zip(y).map(|(a, b)| a * b).sum();
        }
    }
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::test_util::Rng;
    use nalgebra::{DMatrix, DVector};

    /// A random symmetric positive definite band matrix (dense) of condition up to ~1e6.
    fn random_band(rng: &mut Rng, n: usize, b: usize) -> DMatrix<f64> {
        let mut a: DMatrix<f64> = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(b)..=i {
                let v = rng.normal();
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
        }
        // shift the spectrum above zero, some rows scaled apart
        let min = a.clone().symmetric_eigenvalues().min();
        for i in 0..n {
            a[(i, i)] += -min + 1e-5 * (1.0 + rng.normal().abs());
        }
        a
    }

    fn to_band(a: &DMatrix<f64>, b: usize) -> Band {
        let n = a.nrows();
        let mut band = Band::new(n, b);
        for i in 0..n {
            for j in i.saturating_sub(b)..=i {
                band.add(i, j, a[(i, j)]);
            }
        }
        band
    }

    #[test]
    fn the_factor_meets_the_cholesky_bound_and_solves() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for case in 0..200 {
            let n = 1 + case % 37;
            let b = (case / 3) % (n + 2);
            let a = random_band(&mut rng, n, b);
            let mut band = to_band(&a, b);
            let x = DVector::from_fn(n, |_, _| rng.normal());
            let mut y = vec![0.0; n];
            band.mul_add(x.as_slice(), &mut y);
            let dense_y = &a * &x;
            for i in 0..n {
                assert!((y[i] - dense_y[i]).abs() <= 1e-12 * (1.0 + dense_y[i].abs()), "band product, case {case}");
            }
            assert!(band.factor(), "positive definite, case {case}");
            let mut l = DMatrix::zeros(n, n);
            for i in 0..n {
                for j in i.saturating_sub(b)..=i {
                    l[(i, j)] = band.get(i, j);
                }
            }
            let llt = &l * l.transpose();
            let gamma = |k: f64| k * f64::EPSILON / (1.0 - k * f64::EPSILON);
            for i in 0..n {
                for j in 0..n {
                    let bound = gamma((b + 1) as f64) * (a[(i, i)] * a[(j, j)]).sqrt();
                    assert!((llt[(i, j)] - a[(i, j)]).abs() <= bound, "case {case} ({i}, {j})");
                }
            }
            let mut r = dense_y.as_slice().to_vec();
            band.solve(&mut r);
            // backward error of the solve, relative to |A| |x|
            let xs = DVector::from_column_slice(&r);
            let resid = &a * &xs - &dense_y;
            let scale = a.abs() * xs.abs();
            for i in 0..n {
                assert!(resid[i].abs() <= 8.0 * (b + 2) as f64 * f64::EPSILON * (scale[i] + dense_y[i].abs()));
            }
        }
    }

    #[test]
    fn the_fixed_width_kernels_match_the_general_ones_exactly() {
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        for (n, b) in [(40, 14), (9, 14), (15, 14), (30, 6), (3, 2)] {
            let a = random_band(&mut rng, n, b);
            let (mut fixed, mut general) = (to_band(&a, b), to_band(&a, b));
            let x: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
            let (mut y1, mut y2) = (vec![0.5; n], vec![0.5; n]);
            fixed.mul_add(&x, &mut y1);
            mul_add_with::<0>(&general, &x, &mut y2);
            assert_eq!(y1, y2, "product, n {n} b {b}");
            assert!(fixed.factor() && factor_with::<0>(&mut general));
            assert_eq!(fixed.data, general.data, "factor, n {n} b {b}");
            let (mut r1, mut r2) = (x.clone(), x.clone());
            fixed.solve(&mut r1);
            solve_with::<0>(&general, &mut r2);
            assert_eq!(r1, r2, "solve, n {n} b {b}");
        }
    }

    #[test]
    fn an_indefinite_band_is_refused() {
        let mut band = Band::new(3, 1);
        band.add(0, 0, 1.0);
        band.add(1, 0, 2.0);
        band.add(1, 1, 1.0);
        band.add(2, 2, 1.0);
        assert!(!band.factor());
        let mut nan = Band::new(2, 1);
        nan.add(0, 0, f64::NAN);
        assert!(!nan.factor());
    }
}
