//! The QP controller's direct solve of a level: the minimiser of its
//! objective under its equalities alone, taken when it meets every bound
//! and row (then it is the QP's unique answer, the QP being strictly
//! convex), else left to the active-set solver.
//!
//! The equalities `E v = f` (`p x n`: the fixed frames', then the levels
//! above) are eliminated once: Gauss-Jordan elimination, each row pivoted
//! on its largest entry, picks `p` basic entries `B` of `v` and writes
//! `v_B = f' - W v_N` over the `r = n - p` free ones `N`, so that
//! `v = S y + s` (`y = v_N`, `s_B = f'`, `s_N = 0`). With the level's
//! objective `1/2 |A_d v - b_d|^2 + 1/2 v^T D v + g^T v` (`A_d` its dense
//! rows, frame, centre-of-mass and relative tasks; `D` diagonal, the
//! damping and the unit rows of posture and damping tasks) the reduced
//! problem is
//!
//! ```text
//! H_r = Z^T Z + D_N,   Z = [A_d S; D_B^(1/2) (-W)]     ((rd + p) x r)
//! g_r = (A_d S)^T (A_d s - b_d) + g_N - W^T (g_B + D_B f')
//! ```
//!
//! one `r x r` Cholesky factorisation and a refinement step. A rank
//! deficient `E` (a pivot below `1e-12` of its largest entry) or a
//! residual `|E v - f|` above `1e-12` relative goes to the active-set
//! solver, as does any bound or row the minimiser does not meet.

use nalgebra::{DMatrix, DVector};

use super::super::limits::Bounds;
use super::super::qp_tasks::QpTask;
use crate::dense::cholesky::cholesky_in_place_slice;

/// Relative size of the smallest pivot of `E` taken as independent.
const PIVOT_TOLERANCE: f64 = 1e-12;
/// The equalities' residual accepted, as the active-set solver's promise.
const EQUALITY_TOLERANCE: f64 = 1e-12;

/// How a direct solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Direct {
    /// The minimiser under the equalities meets every bound and row: the answer.
    Solved,
    /// It breaks a bound or a row: the reduced QP ([`super::reduced`]) is ready.
    Constrained,
    /// No elimination (rank deficient equalities, a factorisation that failed).
    Failed,
}

/// Which rows of a level are dense and which have one entry (a posture or
/// damping task's row on one entry of `v`).
#[derive(Debug, Clone, Default)]
pub(super) struct RowKinds {
    dense: Vec<usize>,
    unit: Vec<(usize, usize)>,
}

impl RowKinds {
    pub fn new(tasks: &[QpTask], n: usize) -> Self {
        let mut kinds = Self::default();
        let mut first = 0;
        for t in tasks {
            let rows = t.rows(n);
            match t {
                QpTask::Posture { .. } | QpTask::Damping { .. } => kinds.unit.extend((0..n).map(|i| (first + i, i))),
                QpTask::PostureOf { dofs, .. } => {
                    kinds.unit.extend(dofs.iter().enumerate().map(|(r, &i)| (first + r, i)))
                }
                _ => kinds.dense.extend(first..first + rows),
            }
            first += rows;
        }
        kinds
    }

    /// The number of dense rows.
    pub fn dense_rows(&self) -> usize {
        self.dense.len()
    }
}

/// Buffers of the direct solve, sized once for `n` entries, `max_eq`
/// equalities and `max_dense` dense rows.
#[derive(Debug, Clone)]
pub(super) struct DirectSolve {
    n: usize,
    /// `[E | f]`, row-major `p x (n + 1)`, reduced in place.
    ge: Vec<f64>,
    basis: Vec<usize>,
    free: Vec<usize>,
    is_basic: Vec<bool>,
    /// The columns `lo..hi` from `E`'s first to its last non-zero column
    /// (outside them `W_ij = 0` for every `i`), and per free entry whether
    /// its column is within them.
    span: (usize, usize),
    coupled: Vec<bool>,
    /// `A_d`, column-major `rd x n`.
    ad: Vec<f64>,
    /// `A_d s - b_d`.
    offset: Vec<f64>,
    /// `Z`, column-major `(rd + p) x r`.
    z: Vec<f64>,
    diag: Vec<f64>,
    lin: Vec<f64>,
    h: Vec<f64>,
    l: Vec<f64>,
    gr: Vec<f64>,
    y: Vec<f64>,
    res: Vec<f64>,
    /// The answer, when [`DirectSolve::solve`] returns `true`.
    pub x: DVector<f64>,
}

impl DirectSolve {
    pub fn new(n: usize, max_eq: usize, max_dense: usize) -> Self {
        let p = max_eq.min(n);
        Self {
            n,
            ge: vec![0.0; p * (n + 1)],
            basis: Vec::with_capacity(p),
            free: Vec::with_capacity(n),
            is_basic: vec![false; n],
            span: (0, 0),
            coupled: vec![false; n],
            ad: vec![0.0; max_dense * n],
            offset: vec![0.0; max_dense],
            z: vec![0.0; (max_dense + p) * n],
            diag: vec![0.0; n],
            lin: vec![0.0; n],
            h: vec![0.0; n * n],
            l: vec![0.0; n * n],
            gr: vec![0.0; n],
            y: vec![0.0; n],
            res: vec![0.0; n],
            x: DVector::zeros(n),
        }
    }

    /// Solves level `(a, b, lin)` with rows `kinds` and damping `damping`
    /// under `e` alone; returns whether the answer (in `self.x`) meets the
    /// box `bounds` and the rows `c x <= d` ([`Direct::Solved`]); when it does
    /// not, [`DirectSolve::elimination`] holds the reduced problem.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        lin: &DVector<f64>,
        kinds: &RowKinds,
        damping: f64,
        e: Option<(&DMatrix<f64>, &[f64])>,
        bounds: &Bounds,
        c: &DMatrix<f64>,
        d: &[f64],
    ) -> Direct {
        let n = self.n;
        let p = e.map_or(0, |(e, _)| e.nrows());
        if p > n || a.ncols() != n {
            return Direct::Failed;
        }
        // the diagonal part and the linear term, in the full space
        self.diag.fill(damping);
        for (l, v) in self.lin.iter_mut().zip(lin.iter()) {
            *l = -v;
        }
        for &(row, dof) in &kinds.unit {
            let w = a[(row, dof)];
            self.diag[dof] += w * w;
            self.lin[dof] -= w * b[row];
        }
        if !self.eliminate(e) {
            return Direct::Failed;
        }
        let r = n - p;
        let rd = kinds.dense.len();
        // A_d, column-major, and its offset A_d s - b_d
        for j in 0..n {
            let col = a.column(j);
            for (t, &row) in kinds.dense.iter().enumerate() {
                self.ad[t + j * rd] = col[row];
            }
        }
        for (t, &row) in kinds.dense.iter().enumerate() {
            let mut o = -b[row];
            for (i, &bi) in self.basis.iter().enumerate() {
                o += a[(row, bi)] * self.ge[i * (n + 1) + n];
            }
            self.offset[t] = o;
        }
        // Z: (A_d S) over the sqrt(D_B) (-W) rows, column k for free entry free[k]
        let zr = rd + p;
        for (k, &j) in self.free.iter().enumerate() {
            let (col, _) = self.z[k * zr..].split_at_mut(zr);
            col[..rd].copy_from_slice(&self.ad[j * rd..(j + 1) * rd]);
            self.coupled[k] = self.span.0 <= j && j < self.span.1;
            if !self.coupled[k] {
                col[rd..].fill(0.0);
                continue;
            }
            for (i, &bi) in self.basis.iter().enumerate() {
                let w = self.ge[i * (n + 1) + j];
                if w != 0.0 {
                    for (zt, at) in col[..rd].iter_mut().zip(&self.ad[bi * rd..(bi + 1) * rd]) {
                        *zt -= w * at;
                    }
                }
                col[rd + i] = -self.diag[bi].sqrt() * w;
            }
        }
        // H_r = Z^T Z + D_N (lower triangle), g_r
        for k in 0..r {
            let zk = &self.z[k * zr..(k + 1) * zr];
            for m in k..r {
                let zm = &self.z[m * zr..(m + 1) * zr];
                // the W rows of a column outside E's span are zero
                let len = if self.coupled[k] && self.coupled[m] { zr } else { rd };
                self.h[m + k * r] = dot(&zk[..len], &zm[..len]);
            }
            self.h[k + k * r] += self.diag[self.free[k]];
            let mut g = dot(&zk[..rd], &self.offset[..rd]) + self.lin[self.free[k]];
            if self.coupled[k] {
                for (i, &bi) in self.basis.iter().enumerate() {
                    g -=
                        self.ge[i * (n + 1) + self.free[k]] * (self.lin[bi] + self.diag[bi] * self.ge[i * (n + 1) + n]);
                }
            }
            self.gr[k] = g;
        }
        self.l[..r * r].copy_from_slice(&self.h[..r * r]);
        if !cholesky_in_place_slice(&mut self.l[..r * r], r) {
            return Direct::Failed;
        }
        for (y, g) in self.y[..r].iter_mut().zip(&self.gr[..r]) {
            *y = -g;
        }
        solve_lower(&self.l[..r * r], r, &mut self.y[..r]);
        // one step of refinement: y += H^-1 (-g - H y)
        for (res, g) in self.res[..r].iter_mut().zip(&self.gr[..r]) {
            *res = -g;
        }
        for k in 0..r {
            // column k of the lower triangle: H_kk y_k, H_mk y_k below, and H_km = H_mk y_m into row k
            let col = &self.h[k * r..(k + 1) * r];
            let yk = self.y[k];
            let (head, tail) = self.res[..r].split_at_mut(k + 1);
            let mut across = col[k] * yk;
            for ((rm, hm), ym) in tail.iter_mut().zip(&col[k + 1..]).zip(&self.y[k + 1..r]) {
                *rm -= hm * yk;
                across += hm * ym;
            }
            head[k] -= across;
        }
        solve_lower(&self.l[..r * r], r, &mut self.res[..r]);
        for (y, dy) in self.y[..r].iter_mut().zip(&self.res[..r]) {
            *y += dy;
        }
        // v = S y + s
        for (k, &j) in self.free.iter().enumerate() {
            self.x[j] = self.y[k];
        }
        for (i, &bi) in self.basis.iter().enumerate() {
            let row = &self.ge[i * (n + 1)..(i + 1) * (n + 1)];
            let mut v = row[n];
            for (k, &j) in self.free.iter().enumerate() {
                if self.coupled[k] {
                    v -= row[j] * self.y[k];
                }
            }
            self.x[bi] = v;
        }
        if !self.x.iter().all(|v| v.is_finite()) {
            return Direct::Failed;
        }
        if let Some((e, f)) = e {
            for (i, fi) in f.iter().enumerate().take(p) {
                let (mut lhs, mut scale) = (0.0, fi.abs());
                for (eij, xj) in e.row(i).iter().zip(self.x.iter()) {
                    lhs += eij * xj;
                    scale += (eij * xj).abs();
                }
                if (lhs - fi).abs() > EQUALITY_TOLERANCE * scale {
                    return Direct::Failed;
                }
            }
        }
        let in_box = self.x.iter().enumerate().all(|(j, v)| *v >= bounds.lower[j] && *v <= bounds.upper[j]);
        let meets = |i: usize| c.row(i).iter().zip(self.x.iter()).map(|(ci, xi)| ci * xi).sum::<f64>() <= d[i];
        if in_box && (0..c.nrows()).all(meets) {
            Direct::Solved
        } else {
            Direct::Constrained
        }
    }

    /// The elimination and the reduced objective of the last solve.
    pub fn elimination(&self) -> super::reduced::Elimination<'_> {
        let r = self.free.len();
        super::reduced::Elimination {
            ge: &self.ge,
            basis: &self.basis,
            free: &self.free,
            h: &self.h[..r * r],
            g: &self.gr[..r],
        }
    }

    /// Gauss-Jordan elimination of `[E | f]`, row `i` pivoted on its largest
    /// remaining entry: the
    /// basic entries in `basis` (pivot row `i` reads `v_basis[i] + sum_j
    /// W_ij v_j = f'_i` over the free `j`), the free ones in `free`.
    /// `false` when `E` is rank deficient.
    fn eliminate(&mut self, e: Option<(&DMatrix<f64>, &[f64])>) -> bool {
        let n = self.n;
        self.basis.clear();
        self.free.clear();
        self.is_basic.fill(false);
        self.span = (0, 0);
        let Some((e, f)) = e else {
            self.free.extend(0..n);
            return true;
        };
        let p = e.nrows();
        let w = n + 1;
        let mut largest = 0.0f64;
        let (mut lo, mut hi) = (n, 0);
        for j in 0..n {
            let col = e.column(j);
            let mut any = false;
            for (i, v) in col.iter().enumerate() {
                self.ge[i * w + j] = *v;
                largest = largest.max(v.abs());
                any |= *v != 0.0;
            }
            if any {
                lo = lo.min(j);
                hi = j + 1;
            }
        }
        self.span = (lo.min(hi), hi);
        for (i, fi) in f.iter().enumerate().take(p) {
            self.ge[i * w + n] = *fi;
        }
        if largest == 0.0 {
            return p == 0;
        }
        for step in 0..p {
            // row `step`'s largest entry (its basic columns are zero by now)
            let (mut best, mut pc) = (0.0, 0);
            let (lo, hi) = self.span;
            for (j, v) in self.ge[step * w + lo..step * w + hi].iter().enumerate() {
                if v.abs() > best {
                    (best, pc) = (v.abs(), lo + j);
                }
            }
            if best <= PIVOT_TOLERANCE * largest {
                return false;
            }
            let inv = 1.0 / self.ge[step * w + pc];
            let (lo, hi) = self.span;
            for v in &mut self.ge[step * w + lo..step * w + hi] {
                *v *= inv;
            }
            self.ge[step * w + n] *= inv;
            self.ge[step * w + pc] = 1.0;
            let (head, rest) = self.ge.split_at_mut(step * w);
            let (pivot, tail) = rest.split_at_mut(w);
            for row in head.chunks_exact_mut(w).chain(tail.chunks_exact_mut(w).take(p - step - 1)) {
                let factor = row[pc];
                if factor != 0.0 {
                    // outside the span both rows are zero
                    for (x, pv) in row[lo..hi].iter_mut().zip(&pivot[lo..hi]) {
                        *x -= factor * pv;
                    }
                    row[n] -= factor * pivot[n];
                    row[pc] = 0.0;
                }
            }
            self.is_basic[pc] = true;
            self.basis.push(pc);
        }
        self.free.extend((0..n).filter(|&j| !self.is_basic[j]));
        true
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (mut s0, mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0, 0.0);
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        s0 += x[0] * y[0];
        s1 += x[1] * y[1];
        s2 += x[2] * y[2];
        s3 += x[3] * y[3];
    }
    let mut s = (s0 + s1) + (s2 + s3);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Solves `L L^T y = b` in place, `L` column-major `k x k` lower.
fn solve_lower(l: &[f64], k: usize, b: &mut [f64]) {
    for c in 0..k {
        let col = &l[c * k..(c + 1) * k];
        let v = b[c] / col[c];
        b[c] = v;
        for (x, lv) in b[c + 1..].iter_mut().zip(&col[c + 1..]) {
            *x -= lv * v;
        }
    }
    for c in (0..k).rev() {
        let col = &l[c * k..(c + 1) * k];
        let mut s = b[c];
        for (x, lv) in b[c + 1..].iter().zip(&col[c + 1..]) {
            s -= lv * x;
        }
        b[c] = s / col[c];
    }
}
