//! The Goldfarb–Idnani dual active-set iteration on validated input.
//!
//! Internally every constraint is written `n^T y >= b` (`y` the iterate of
//! dimension `nn`: the `n` variables, then in elastic mode one slack per
//! general row) and the Lagrangian is `1/2 y^T G y + a^T y - u^T (N^T y - b)`,
//! so stationarity reads `G y + a = N u` with `u >= 0` on inequalities. The
//! factorisation is Goldfarb and Idnani's: `J = L^-T Q` with
//! `J^T N_A = [R; 0]` (`R` upper triangular `q x q`, `J^T G J = I`), kept by
//! Givens rotations as constraints enter and leave (D. Goldfarb, A. Idnani,
//! *A numerically stable dual method for solving strictly convex quadratic
//! programs*, Math. Programming 27, 1983).
//!
//! A fixed variable (`lower == upper`) enters once, as an equality under its
//! lower-bound id (ids in [`super::view`]).

use nalgebra::DMatrix;

use super::view::{Con, View};
use super::QpStatus;
use crate::dense::cholesky::cholesky_solve;

/// Relative tolerance of the violation test that picks a constraint to add:
/// an inactive constraint counts as violated when `b - n^T y` exceeds
/// `SCAN_TOL (|n|^T |y| + |b|)`.
pub(super) const SCAN_TOL: f64 = 1e-13;
/// The bound guaranteed on return with `Solved`, in the same measure: every
/// general row and every equality row (ten times [`SCAN_TOL`]).
pub(super) const FEAS_TOL: f64 = 1e-12;
/// An equality row that depends on the equalities before it is left out
/// when it holds to this relative tolerance at the point they determine (its
/// residual is their rounding amplified by their conditioning); the problem
/// is infeasible otherwise.
pub(super) const DEPENDENT_EQ_TOL: f64 = 1e-9;
/// A constraint whose `d2 = J2^T n` is below `DEP_TOL |J^T n|` lies in the
/// span of the active normals (to working precision).
const DEP_TOL: f64 = 1e-10;
/// The same for a softened row in elastic mode: its own slack keeps it
/// independent of every other normal, and the part of `d2` that its slack
/// contributes, about `|J^T n| / sqrt(2 rho |J^T n|^2)`, is no rounding
/// artefact however small; only below a few `eps` is it lost.
const DEP_TOL_SOFT: f64 = 1e-14;
/// Entries of the dual step `r` at most `R_TOL max|r|` count as zero.
const R_TOL: f64 = 1e-12;
/// Refinement passes on the final active set.
const POLISH_PASSES: usize = 2;

/// What the final checks found.
enum Finish {
    Done,
    Violated(usize),
    Inaccurate,
}

/// Buffers of the iteration, sized once for dimension at most `cap` and at
/// most `max_rows` general rows.
#[derive(Debug, Clone)]
pub(super) struct Engine {
    pub(super) max_rows: usize,
    /// Dimension of the current solve (`n`, or `n + m` in elastic mode).
    nn: usize,
    /// `J`, `nn x nn` column-major.
    jm: Vec<f64>,
    /// `R`, upper triangular, `nn x nn` column-major (the first `q` columns).
    rm: Vec<f64>,
    /// The iterate, `nn`.
    pub(super) y: Vec<f64>,
    y_save: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    /// Multipliers of the active constraints; `u[q]` is the candidate's.
    pub(super) u: Vec<f64>,
    pub(super) active: Vec<usize>,
    pub(super) q: usize,
    /// The first `q_eq` active constraints are equalities (never dropped).
    pub(super) q_eq: usize,
    in_active: Vec<bool>,
    /// `m + 2n` of the current solve: the ids that `in_active` tracks.
    n_ineq: usize,
    cx: Vec<f64>,
    cabs: Vec<f64>,
    row_norm: Vec<f64>,
    nx: Vec<f64>,
    rs: Vec<f64>,
    rc: Vec<f64>,
    t: Vec<f64>,
    w: Vec<f64>,
}

impl Engine {
    pub(super) fn new(n: usize, max_rows: usize) -> Self {
        let cap = n.saturating_add(max_rows);
        let sq = cap.saturating_mul(cap);
        let v = |len: usize| vec![0.0; len];
        Engine {
            max_rows,
            nn: 0,
            jm: v(sq),
            rm: v(sq),
            y: v(cap),
            y_save: v(cap),
            d: v(cap),
            z: v(cap),
            r: v(cap),
            u: v(cap + 1),
            active: vec![0; cap],
            q: 0,
            q_eq: 0,
            in_active: vec![false; max_rows + 2 * n],
            n_ineq: 0,
            cx: v(max_rows),
            cabs: v(max_rows),
            row_norm: v(max_rows),
            nx: v(n),
            rs: v(cap),
            rc: v(cap),
            t: v(cap),
            w: v(cap),
        }
    }

    /// Starts from the unconstrained minimum: `y = -G^-1 a`, `J = L^-T`
    /// (and `I / sqrt(2 rho)` on the slacks), no active constraint. `l` is
    /// the Cholesky factor of `H` (lower triangle).
    pub(super) fn start(&mut self, v: &View, l: &DMatrix<f64>) {
        let (n, nn) = (v.n, v.dim());
        self.nn = nn;
        self.q = 0;
        self.q_eq = 0;
        self.n_ineq = v.m + 2 * n;
        self.in_active[..self.n_ineq].fill(false);
        let j = &mut self.jm[..nn * nn];
        j.fill(0.0);
        // column k of L^-T: L^T y = e_k, upper triangular (y_i = 0 for i > k)
        for k in 0..n {
            let col = &mut j[k * nn..k * nn + n];
            for i in (0..=k).rev() {
                let mut s = if i == k { 1.0 } else { 0.0 };
                for (jj, yj) in col.iter().enumerate().take(k + 1).skip(i + 1) {
                    s -= l[(jj, i)] * yj;
                }
                col[i] = s / l[(i, i)];
            }
        }
        if let Some(w) = v.slack_curvature {
            let s = 1.0 / w.sqrt();
            for k in n..nn {
                j[k * nn + k] = s;
            }
        }
        let y = &mut self.y[..nn];
        y.fill(0.0);
        for (yi, gi) in y.iter_mut().zip(v.g) {
            *yi = -gi * v.h_scale;
        }
        cholesky_solve(l, &mut y[..n]);
        for (i, rn) in self.row_norm[..v.m].iter_mut().enumerate() {
            *rn = (0..n).map(|k| v.c_at(i, k).powi(2)).sum::<f64>().sqrt();
        }
    }

    /// The iteration; returns the status and the number of constraint
    /// additions and removals.
    pub(super) fn run(&mut self, v: &View, max_iter: usize) -> (QpStatus, usize) {
        let (m, n) = (v.m, v.n);
        for jv in 0..n {
            if v.lower[jv] == v.upper[jv] {
                self.in_active[m + jv] = true;
                self.in_active[m + n + jv] = true;
                if !self.add_equality(v, m + jv) {
                    return (QpStatus::Infeasible, 0);
                }
            }
        }
        for k in 0..v.p {
            if !self.add_equality(v, m + 2 * n + k) {
                return (QpStatus::Infeasible, 0);
            }
        }
        self.q_eq = self.q;
        if !self.y[..self.nn].iter().all(|x| x.is_finite()) {
            return (QpStatus::IterationLimit, 0);
        }
        let mut iterations = 0;
        let mut pick = None;
        loop {
            let p = match pick.take().or_else(|| self.most_violated(v)) {
                Some(p) => p,
                None => match self.finish(v) {
                    Finish::Done => return (QpStatus::Solved, iterations),
                    Finish::Inaccurate => return (QpStatus::IterationLimit, iterations),
                    Finish::Violated(p) => p,
                },
            };
            match self.add_violated(v, p, &mut iterations, max_iter) {
                Step::Added | Step::Skipped => {}
                Step::Infeasible => return (QpStatus::Infeasible, iterations),
                Step::Stopped => return (QpStatus::IterationLimit, iterations),
            }
        }
    }

    /// Adds equality `id` with a full step; `false` when it conflicts with
    /// the equalities before it. A dependent, consistent one is skipped.
    fn add_equality(&mut self, v: &View, id: usize) -> bool {
        let con = v.decode(id);
        let dep = self.directions(v, con);
        let zn = v.dot_normal(con, &self.z[..self.nn]);
        if dep || zn.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            self.polish(v, None);
            let (s, scale) = v.value(con, &self.y[..self.nn]);
            return s.abs() <= DEPENDENT_EQ_TOL * scale;
        }
        let (s, _) = v.value(con, &self.y[..self.nn]);
        let t = -s / zn;
        self.step(t, true);
        self.u[self.q] = t;
        self.add_constraint(id);
        true
    }

    /// Computes `d = J^T n`, `z = J2 d2` and `r = R^-1 d1`; returns whether
    /// `n` is in the span of the active normals.
    fn directions(&mut self, v: &View, con: Con) -> bool {
        let (nn, q) = (self.nn, self.q);
        v.j_transpose_normal(con, &self.jm[..nn * nn], nn, &mut self.nx, &mut self.d[..nn]);
        let d = &self.d[..nn];
        let z = &mut self.z[..nn];
        z.fill(0.0);
        for (k, &dk) in d.iter().enumerate().skip(q) {
            if dk != 0.0 {
                for (zi, jik) in z.iter_mut().zip(&self.jm[k * nn..(k + 1) * nn]) {
                    *zi += dk * jik;
                }
            }
        }
        for i in (0..q).rev() {
            let mut s = d[i];
            for k in i + 1..q {
                s -= self.rm[k * nn + i] * self.r[k];
            }
            self.r[i] = s / self.rm[i * nn + i];
        }
        // sums of squares relative to the largest entry: no overflow or underflow
        let dmax = d.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        if dmax == 0.0 {
            return true;
        }
        let inv = 1.0 / dmax;
        let all: f64 = d.iter().map(|x| (x * inv).powi(2)).sum();
        let tail: f64 = d[q..].iter().map(|x| (x * inv).powi(2)).sum();
        let tol = if v.slack_curvature.is_some() && matches!(con, Con::Row(_)) { DEP_TOL_SOFT } else { DEP_TOL };
        tail <= tol * tol * all
    }

    /// `y += t z` (when `primal`), `u[..q] -= t r`, `u[q] += t`.
    fn step(&mut self, t: f64, primal: bool) {
        let (nn, q) = (self.nn, self.q);
        if primal {
            for (yi, zi) in self.y[..nn].iter_mut().zip(&self.z[..nn]) {
                *yi += t * zi;
            }
        }
        for (uk, rk) in self.u[..q].iter_mut().zip(&self.r[..q]) {
            *uk -= t * rk;
        }
        self.u[q] += t;
    }

    /// Goldfarb–Idnani step 2 for the violated constraint `p`: partial steps
    /// (each dropping a blocking constraint) until the full step adds it.
    fn add_violated(&mut self, v: &View, p: usize, iterations: &mut usize, max_iter: usize) -> Step {
        let con = v.decode(p);
        self.u[self.q] = 0.0;
        loop {
            *iterations += 1;
            if *iterations > max_iter {
                *iterations = max_iter;
                return Step::Stopped;
            }
            let dep = self.directions(v, con);
            let nn = self.nn;
            let (s, _) = v.value(con, &self.y[..nn]);
            let zn = v.dot_normal(con, &self.z[..nn]);
            let rmax = self.r[self.q_eq..self.q].iter().fold(0.0_f64, |a, b| a.max(b.abs()));
            let (mut t1, mut block) = (f64::INFINITY, None);
            for k in self.q_eq..self.q {
                let rk = self.r[k];
                if rk > R_TOL * rmax {
                    let ratio = self.u[k].max(0.0) / rk;
                    if ratio < t1 {
                        t1 = ratio;
                        block = Some(k);
                    }
                }
            }
            let primal = !dep && zn > 0.0;
            let t2 = if primal { (-s / zn).max(0.0) } else { f64::INFINITY };
            let Some(partial) = block.filter(|_| t1 < t2) else {
                if !primal {
                    return self.dependent_without_blocker(v, con);
                }
                self.y_save[..nn].copy_from_slice(&self.y[..nn]);
                self.step(t2, true);
                if !self.y[..nn].iter().all(|x| x.is_finite()) {
                    self.y[..nn].copy_from_slice(&self.y_save[..nn]);
                    return Step::Stopped;
                }
                self.add_constraint(p);
                return Step::Added;
            };
            self.y_save[..nn].copy_from_slice(&self.y[..nn]);
            self.step(t1, primal);
            if !self.y[..nn].iter().all(|x| x.is_finite()) {
                self.y[..nn].copy_from_slice(&self.y_save[..nn]);
                return Step::Stopped;
            }
            self.drop_constraint(partial);
        }
    }

    /// `n_p = N_A r` with no `r_k > 0` on an inequality: infeasible, unless
    /// the violation was rounding (then `p` is folded into the active set's
    /// multipliers and left out).
    fn dependent_without_blocker(&mut self, v: &View, con: Con) -> Step {
        let up = self.u[self.q];
        self.polish(v, Some((con, up)));
        let (s, scale) = v.value(con, &self.y[..self.nn]);
        if s < -SCAN_TOL * scale {
            return Step::Infeasible;
        }
        for k in 0..self.q {
            self.u[k] += up * self.r[k];
            if k >= self.q_eq {
                self.u[k] = self.u[k].max(0.0);
            }
        }
        self.u[self.q] = 0.0;
        Step::Skipped
    }

    /// Appends constraint `id` (its `d` computed) to the active set: Givens
    /// rotations of the columns `q..nn` of `J` fold `d[q..]` into `d[q]`.
    fn add_constraint(&mut self, id: usize) {
        let (nn, q) = (self.nn, self.q);
        for k in q + 1..nn {
            let b = self.d[k];
            if b == 0.0 {
                continue;
            }
            let a = self.d[q];
            let h = a.hypot(b);
            let (c, s) = (a / h, b / h);
            self.d[q] = h;
            self.d[k] = 0.0;
            rotate_columns(&mut self.jm[..nn * nn], nn, q, k, c, s);
        }
        self.rm[q * nn..q * nn + q + 1].copy_from_slice(&self.d[..=q]);
        self.active[q] = id;
        if id < self.n_ineq {
            self.in_active[id] = true;
        }
        self.q += 1;
    }

    /// Removes the active constraint at position `pos` (an inequality) and
    /// restores `R` to triangular form; the candidate's multiplier moves
    /// down with the others.
    fn drop_constraint(&mut self, pos: usize) {
        let (nn, q) = (self.nn, self.q);
        let id = self.active[pos];
        if id < self.n_ineq {
            self.in_active[id] = false;
        }
        for k in pos..q - 1 {
            self.active[k] = self.active[k + 1];
            self.rm.copy_within((k + 1) * nn..(k + 1) * nn + k + 2, k * nn);
        }
        self.u.copy_within(pos + 1..=q, pos);
        self.u[q] = 0.0;
        self.rm[(q - 1) * nn..q * nn].fill(0.0);
        let q = q - 1;
        self.q = q;
        for jc in pos..q {
            let a = self.rm[jc * nn + jc];
            let b = self.rm[jc * nn + jc + 1];
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (c, s) = (a / h, b / h);
            self.rm[jc * nn + jc] = h;
            self.rm[jc * nn + jc + 1] = 0.0;
            for k in jc + 1..q {
                let (t1, t2) = (self.rm[k * nn + jc], self.rm[k * nn + jc + 1]);
                self.rm[k * nn + jc] = c * t1 + s * t2;
                self.rm[k * nn + jc + 1] = c * t2 - s * t1;
            }
            rotate_columns(&mut self.jm[..nn * nn], nn, jc, jc + 1, c, s);
        }
    }

    /// The inactive inequality with the largest violation beyond
    /// [`SCAN_TOL`], measured as a distance (divided by the row's norm).
    fn most_violated(&mut self, v: &View) -> Option<usize> {
        let (m, n) = (v.m, v.n);
        let y = &self.y[..self.nn];
        let (cx, cabs) = (&mut self.cx[..m], &mut self.cabs[..m]);
        cx.fill(0.0);
        cabs.fill(0.0);
        if m > 0 {
            for (col, &xk) in v.c.chunks_exact(m).zip(y) {
                for (((a, b), c), sc) in cx.iter_mut().zip(cabs.iter_mut()).zip(col).zip(v.row_scale) {
                    let t = c * sc * xk;
                    *a += t;
                    *b += t.abs();
                }
            }
        }
        let mut best = None;
        let mut best_score = 0.0;
        for i in 0..m {
            if self.in_active[i] {
                continue;
            }
            let s = if v.slack_curvature.is_some() { y[n + i] * v.row_scale[i] } else { 0.0 };
            let di = v.d_at(i);
            let viol = cx[i] - s - di;
            if viol > SCAN_TOL * (cabs[i] + s.abs() + di.abs()) {
                let score = viol / self.row_norm[i].max(f64::MIN_POSITIVE);
                if score > best_score {
                    best_score = score;
                    best = Some(i);
                }
            }
        }
        for (j, &yj) in y.iter().enumerate().take(n) {
            let (lo, hi) = (v.lower[j], v.upper[j]);
            for (id, viol, b) in [(m + j, lo - yj, lo), (m + n + j, yj - hi, hi)] {
                if b.is_finite() && !self.in_active[id] && viol > SCAN_TOL * (yj.abs() + b.abs()) && viol > best_score {
                    best_score = viol;
                    best = Some(id);
                }
            }
        }
        best
    }

    /// Iterative refinement of `(y, u)` on the current active set (with the
    /// candidate's multiplier held fixed): solves the KKT correction
    /// `G dy - N du = -(G y + a - N u)`, `N^T dy = -(N^T y - b)` through
    /// `J` and `R`.
    fn polish(&mut self, v: &View, candidate: Option<(Con, f64)>) {
        let (nn, q) = (self.nn, self.q);
        let y = &self.y[..nn];
        let rs = &mut self.rs[..nn];
        v.gradient(y, rs);
        for (&id, &uk) in self.active[..q].iter().zip(&self.u[..q]) {
            v.add_normal(v.decode(id), -uk, rs);
        }
        if let Some((con, up)) = candidate {
            v.add_normal(con, -up, rs);
        }
        for (rc, &id) in self.rc[..q].iter_mut().zip(&self.active[..q]) {
            *rc = v.value(v.decode(id), y).0;
        }
        let jm = &self.jm[..nn * nn];
        let rm = &self.rm[..nn * nn];
        // t = J^T rs
        for (tk, col) in self.t[..nn].iter_mut().zip(jm.chunks_exact(nn)) {
            *tk = col.iter().zip(rs.iter()).map(|(a, b)| a * b).sum();
        }
        // w1 = -R^-T rc, w2 = -t2
        let w = &mut self.w[..nn];
        for i in 0..q {
            let mut s = -self.rc[i];
            for k in 0..i {
                s -= rm[i * nn + k] * w[k];
            }
            w[i] = s / rm[i * nn + i];
        }
        for (wk, tk) in w[q..].iter_mut().zip(&self.t[q..nn]) {
            *wk = -tk;
        }
        // du = R^-1 (w1 + t1), into rc
        for i in (0..q).rev() {
            let mut s = w[i] + self.t[i];
            for k in i + 1..q {
                s -= rm[k * nn + i] * self.rc[k];
            }
            self.rc[i] = s / rm[i * nn + i];
        }
        for (uk, du) in self.u[..q].iter_mut().zip(&self.rc[..q]) {
            *uk += du;
        }
        // y += J w
        for (wk, col) in w.iter().zip(jm.chunks_exact(nn)) {
            if *wk != 0.0 {
                for (yi, jik) in self.y[..nn].iter_mut().zip(col) {
                    *yi += wk * jik;
                }
            }
        }
    }

    /// Refines the final active set, sets active bounds exactly, checks that
    /// nothing became violated, clamps into the box and checks the stated
    /// bounds.
    fn finish(&mut self, v: &View) -> Finish {
        let nn = self.nn;
        self.y_save[..nn].copy_from_slice(&self.y[..nn]);
        for _ in 0..POLISH_PASSES {
            self.polish(v, None);
        }
        if !self.y[..nn].iter().all(|x| x.is_finite()) {
            self.y[..nn].copy_from_slice(&self.y_save[..nn]);
        }
        self.snap_active_bounds(v);
        if let Some(p) = self.most_violated(v) {
            return Finish::Violated(p);
        }
        self.clamp(v);
        for i in 0..v.m {
            let (s, scale) = v.value(Con::Row(i), &self.y[..nn]);
            if s < -FEAS_TOL * scale {
                return Finish::Inaccurate;
            }
        }
        let first_eq = v.m + 2 * v.n;
        for k in 0..v.p {
            let (s, scale) = v.value(Con::Eq(k), &self.y[..nn]);
            let tol = if self.active[..self.q_eq].contains(&(first_eq + k)) { FEAS_TOL } else { DEPENDENT_EQ_TOL };
            if s.abs() > tol * scale {
                return Finish::Inaccurate;
            }
        }
        Finish::Done
    }

    fn snap_active_bounds(&mut self, v: &View) {
        for &id in &self.active[..self.q] {
            match v.decode(id) {
                Con::Lower(j) => self.y[j] = v.lower[j],
                Con::Upper(j) => self.y[j] = v.upper[j],
                _ => {}
            }
        }
    }

    /// Moves `x` into the box (exact for fixed variables).
    pub(super) fn clamp(&mut self, v: &View) {
        for ((x, &lo), &hi) in self.y.iter_mut().zip(v.lower).zip(v.upper) {
            *x = x.max(lo).min(hi);
        }
    }
}

/// Outcome of adding one violated constraint.
enum Step {
    Added,
    Skipped,
    Infeasible,
    Stopped,
}

/// `(J_a, J_b) <- (c J_a + s J_b, c J_b - s J_a)` on columns of an
/// `nn x nn` column-major matrix.
fn rotate_columns(j: &mut [f64], nn: usize, a: usize, b: usize, c: f64, s: f64) {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    let (head, tail) = j.split_at_mut(hi * nn);
    let (col_lo, col_hi) = (&mut head[lo * nn..(lo + 1) * nn], &mut tail[..nn]);
    let (ca, cb) = if a < b { (col_lo, col_hi) } else { (col_hi, col_lo) };
    for (x, y) in ca.iter_mut().zip(cb.iter_mut()) {
        let (t1, t2) = (*x, *y);
        *x = c * t1 + s * t2;
        *y = c * t2 - s * t1;
    }
}

#[cfg(test)]
impl Engine {
    /// `(max |J^T G J - I|, max |J^T N_A - [R; 0]| / max |R|)`: how far the
    /// factorisation is from its invariants.
    pub(super) fn factorisation_errors(&self, v: &View) -> (f64, f64) {
        let (nn, q) = (self.nn, self.q);
        let jm = &self.jm[..nn * nn];
        let mut gj = vec![0.0; nn];
        let mut metric = 0.0_f64;
        for (a, col_a) in jm.chunks_exact(nn).enumerate() {
            v.gradient(col_a, &mut gj);
            for (gi, g0) in gj.iter_mut().zip(v.g) {
                *gi -= g0 * v.h_scale;
            }
            for (b, col_b) in jm.chunks_exact(nn).enumerate() {
                let e: f64 = col_b.iter().zip(&gj).map(|(x, y)| x * y).sum();
                metric = metric.max((e - if a == b { 1.0 } else { 0.0 }).abs());
            }
        }
        let rmax = self.rm[..nn * nn].iter().fold(0.0_f64, |a, b| a.max(b.abs())).max(f64::MIN_POSITIVE);
        let mut normals = 0.0_f64;
        for (k, &id) in self.active[..q].iter().enumerate() {
            for (c, col) in jm.chunks_exact(nn).enumerate() {
                let want = if c <= k { self.rm[k * nn + c] } else { 0.0 };
                normals = normals.max((v.dot_normal(v.decode(id), col) - want).abs() / rmax);
            }
        }
        (metric, normals)
    }
}
