//! The engine's view of a validated problem: each constraint's normal `n`
//! and right-hand side `b` in the form `n^T y >= b`, without materialising
//! them (a box bound is a unit vector, a row of `C` is read in place).
//!
//! Constraint ids: general rows `0..m`, lower bounds `m..m + n`, upper bounds
//! `m + n..m + 2n`, equality rows `m + 2n..m + 2n + p`. In elastic mode the
//! iterate `y` has `n + m` entries, the last `m` being the slacks, and row
//! `i` reads `c_i x - s_i <= d_i`, i.e. `n = (-c_i, e_i)`, `b = -d_i`.

/// One constraint, decoded from its id.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Con {
    Row(usize),
    Lower(usize),
    Upper(usize),
    Eq(usize),
}

/// The validated problem, borrowed: column-major slices, sizes checked by
/// the caller (`h`: `n x n`, `c`: `m x n`, `e`: `p x n`).
pub(super) struct View<'a> {
    pub n: usize,
    pub m: usize,
    pub p: usize,
    pub h: &'a [f64],
    pub g: &'a [f64],
    pub lower: &'a [f64],
    pub upper: &'a [f64],
    pub c: &'a [f64],
    pub d: &'a [f64],
    pub e: &'a [f64],
    pub f: &'a [f64],
    /// Elastic mode: `2 rho h_scale`, the curvature of every slack (slack
    /// `i` is variable `n + i`, soft row `i` reads `c_i x - s_i <= d_i`).
    pub slack_curvature: Option<f64>,
    /// Powers of two that bring each row of `C` (with its `d_i`), resp. of
    /// `E`, near unit size; the engine sees the scaled rows.
    pub row_scale: &'a [f64],
    pub eq_scale: &'a [f64],
    /// A power of two bringing `H` near unit size: the engine minimises
    /// `h_scale` times the objective (same minimiser).
    pub h_scale: f64,
}

impl View<'_> {
    pub(super) fn dim(&self) -> usize {
        self.n + if self.slack_curvature.is_some() { self.m } else { 0 }
    }

    pub(super) fn decode(&self, id: usize) -> Con {
        decode(id, self.m, self.n)
    }

    /// Entry `(i, k)` of the scaled `C`.
    pub(super) fn c_at(&self, i: usize, k: usize) -> f64 {
        self.c[k * self.m + i] * self.row_scale[i]
    }

    /// Entry `i` of the scaled `d`.
    pub(super) fn d_at(&self, i: usize) -> f64 {
        self.d[i] * self.row_scale[i]
    }

    fn e_at(&self, i: usize, k: usize) -> f64 {
        self.e[k * self.p + i] * self.eq_scale[i]
    }

    fn f_at(&self, i: usize) -> f64 {
        self.f[i] * self.eq_scale[i]
    }

    /// `c_i^T x - d_i` of the rows as given (unscaled).
    pub(super) fn row_residual(&self, i: usize, x: &[f64]) -> f64 {
        x.iter().enumerate().map(|(k, xk)| self.c[k * self.m + i] * xk).sum::<f64>() - self.d[i]
    }

    /// `e_k^T x - f_k` of the rows as given (unscaled).
    pub(super) fn eq_residual(&self, k: usize, x: &[f64]) -> f64 {
        x.iter().enumerate().map(|(i, xi)| self.e[i * self.p + k] * xi).sum::<f64>() - self.f[k]
    }

    /// `(n^T y - b, |n|^T |y| + |b|)`: the constraint's value (negative when
    /// violated) and the scale of its rounding error.
    pub(super) fn value(&self, con: Con, y: &[f64]) -> (f64, f64) {
        match con {
            Con::Row(i) => {
                let di = self.d_at(i);
                let (mut s, mut a) = (di, di.abs());
                for (k, &yk) in y.iter().take(self.n).enumerate() {
                    let cik = self.c_at(i, k);
                    s -= cik * yk;
                    a += (cik * yk).abs();
                }
                if self.slack_curvature.is_some() {
                    let si = y[self.n + i] * self.row_scale[i];
                    s += si;
                    a += si.abs();
                }
                (s, a)
            }
            Con::Lower(j) => (y[j] - self.lower[j], y[j].abs() + self.lower[j].abs()),
            Con::Upper(j) => (self.upper[j] - y[j], y[j].abs() + self.upper[j].abs()),
            Con::Eq(k) => {
                let fk = self.f_at(k);
                let (mut s, mut a) = (-fk, fk.abs());
                for (i, &yi) in y.iter().take(self.n).enumerate() {
                    let eki = self.e_at(k, i);
                    s += eki * yi;
                    a += (eki * yi).abs();
                }
                (s, a)
            }
        }
    }

    /// `n^T v`.
    pub(super) fn dot_normal(&self, con: Con, v: &[f64]) -> f64 {
        match con {
            Con::Row(i) => {
                let mut s: f64 = v.iter().take(self.n).enumerate().map(|(k, vk)| -self.c_at(i, k) * vk).sum();
                if self.slack_curvature.is_some() {
                    s += v[self.n + i] * self.row_scale[i];
                }
                s
            }
            Con::Lower(j) => v[j],
            Con::Upper(j) => -v[j],
            Con::Eq(k) => v.iter().take(self.n).enumerate().map(|(i, vi)| self.e_at(k, i) * vi).sum(),
        }
    }

    /// `out += alpha n`.
    pub(super) fn add_normal(&self, con: Con, alpha: f64, out: &mut [f64]) {
        match con {
            Con::Row(i) => {
                for (k, o) in out.iter_mut().take(self.n).enumerate() {
                    *o -= alpha * self.c_at(i, k);
                }
                if self.slack_curvature.is_some() {
                    out[self.n + i] += alpha * self.row_scale[i];
                }
            }
            Con::Lower(j) => out[j] += alpha,
            Con::Upper(j) => out[j] -= alpha,
            Con::Eq(k) => {
                for (i, o) in out.iter_mut().take(self.n).enumerate() {
                    *o += alpha * self.e_at(k, i);
                }
            }
        }
    }

    /// `d = J^T n` for the `nn x nn` column-major `j`; `nx` is `n`-vector
    /// scratch for the dense part of a row's normal.
    pub(super) fn j_transpose_normal(&self, con: Con, j: &[f64], nn: usize, nx: &mut [f64], d: &mut [f64]) {
        let n = self.n;
        let cols = j.chunks_exact(nn).zip(d.iter_mut());
        match con {
            Con::Lower(v) => cols.for_each(|(col, dk)| *dk = col[v]),
            Con::Upper(v) => cols.for_each(|(col, dk)| *dk = -col[v]),
            Con::Row(i) => {
                for (k, x) in nx.iter_mut().enumerate() {
                    *x = -self.c_at(i, k);
                }
                let slack = self.slack_curvature.map(|_| n + i);
                let sigma = self.row_scale[i];
                for (col, dk) in cols {
                    let mut s: f64 = col.iter().zip(nx.iter()).map(|(a, b)| a * b).sum();
                    if let Some(si) = slack {
                        s += col[si] * sigma;
                    }
                    *dk = s;
                }
            }
            Con::Eq(k) => {
                for (i, x) in nx.iter_mut().enumerate() {
                    *x = self.e_at(k, i);
                }
                for (col, dk) in cols {
                    *dk = col.iter().zip(nx.iter()).map(|(a, b)| a * b).sum();
                }
            }
        }
    }

    /// `out = G y + a` of the scaled objective: `H` read from its lower
    /// triangle, plus the slacks' curvature.
    pub(super) fn gradient(&self, y: &[f64], out: &mut [f64]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        out[..n].copy_from_slice(self.g);
        for (jc, col) in self.h.chunks_exact(n).enumerate() {
            let yj = y[jc];
            out[jc] += col[jc] * yj;
            for i in jc + 1..n {
                out[i] += col[i] * yj;
                out[jc] += col[i] * y[i];
            }
        }
        for o in &mut out[..n] {
            *o *= self.h_scale;
        }
        if let Some(w) = self.slack_curvature {
            for (o, s) in out[n..].iter_mut().zip(&y[n..]) {
                *o = w * s;
            }
        }
    }

    /// `1/2 x^T H x + g^T x` (lower triangle of `H`, unscaled).
    pub(super) fn objective(&self, x: &[f64]) -> f64 {
        let n = self.n;
        let mut f = 0.0;
        if n == 0 {
            return f;
        }
        for (jc, col) in self.h.chunks_exact(n).enumerate() {
            let xj = x[jc];
            let mut s = 0.5 * col[jc] * xj;
            for i in jc + 1..n {
                s += col[i] * x[i];
            }
            f += xj * (s + self.g[jc]);
        }
        f
    }
}

pub(super) fn decode(id: usize, m: usize, n: usize) -> Con {
    if id < m {
        Con::Row(id)
    } else if id < m + n {
        Con::Lower(id - m)
    } else if id < m + 2 * n {
        Con::Upper(id - m - n)
    } else {
        Con::Eq(id - m - 2 * n)
    }
}
