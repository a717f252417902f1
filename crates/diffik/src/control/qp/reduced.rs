//! The QP of a level over the free entries `y = v_N` alone, its equalities
//! eliminated ([`super::fast`]): when the equality-constrained minimiser
//! breaks a bound or a row, the active-set solver takes
//!
//! ```text
//! minimise    1/2 y^T H_r y + g_r^T y
//! subject to  lower_N <= y <= upper_N                      (box)
//!             -W_i y <= upper_Bi - f'_i,  W_i y <= f'_i - lower_Bi   (each basic entry's finite bounds)
//!             (C S) y <= d - C s                           (the collision and hard rows)
//! ```
//!
//! `r` variables and no equality rows instead of `n` variables and `p`
//! equalities. The basic entries at an active row are set to their bound
//! exactly, so every bound holds exactly as the solver's box bounds do.

use nalgebra::{DMatrix, DVector};

use super::super::limits::Bounds;
use crate::error::Result;
use crate::qp::{QpProblem, QpStatus, QpWorkspace};

/// Buffers of the reduced QP of one level (`r` free entries, `p` basic).
#[derive(Debug, Clone)]
pub(super) struct ReducedQp {
    h: DMatrix<f64>,
    g: DVector<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    c: DMatrix<f64>,
    d: Vec<f64>,
    /// Per row of `c`: the basic entry it bounds and whether from above
    /// (`None`: a general row or padding).
    bound_of: Vec<Option<(usize, bool)>>,
    y: DVector<f64>,
    solver: QpWorkspace,
}

/// The elimination of [`super::fast::DirectSolve`], read-only.
pub(super) struct Elimination<'a> {
    /// `[E | f]` reduced, row-major `p x (n + 1)`.
    pub ge: &'a [f64],
    pub basis: &'a [usize],
    pub free: &'a [usize],
    /// `H_r`, lower triangle, column-major `r x r`, and `g_r`.
    pub h: &'a [f64],
    pub g: &'a [f64],
}

impl ReducedQp {
    /// For `r` free entries, `p` basic ones and at most `m` general rows.
    pub fn new(r: usize, p: usize, m: usize) -> Self {
        let rows = 2 * p + m;
        Self {
            h: DMatrix::zeros(r, r),
            g: DVector::zeros(r),
            lower: vec![0.0; r],
            upper: vec![0.0; r],
            c: DMatrix::zeros(rows, r),
            d: vec![1.0; rows],
            bound_of: vec![None; rows],
            y: DVector::zeros(r),
            solver: QpWorkspace::new(r, rows, 0),
        }
    }

    /// Solves the reduced QP; `x` (n) gets `S y + s` and `true` when the
    /// solver answers it, else `x` is left alone and `false` returned.
    pub fn solve(
        &mut self,
        el: &Elimination<'_>,
        bounds: &Bounds,
        c: &DMatrix<f64>,
        d: &[f64],
        x: &mut DVector<f64>,
    ) -> Result<bool> {
        let r = el.free.len();
        let p = el.basis.len();
        let w = r + p + 1;
        if self.h.nrows() != r || self.c.nrows() < 2 * p + c.nrows() {
            return Ok(false);
        }
        for k in 0..r {
            for m in k..r {
                self.h[(m, k)] = el.h[m + k * r];
            }
            self.g[k] = el.g[k];
            self.lower[k] = bounds.lower[el.free[k]];
            self.upper[k] = bounds.upper[el.free[k]];
        }
        self.c.fill(0.0);
        let mut row = 0;
        for (i, &bi) in el.basis.iter().enumerate() {
            let pivot = &el.ge[i * w..(i + 1) * w];
            for (side, bound) in [(true, bounds.upper[bi]), (false, bounds.lower[bi])] {
                self.bound_of[row] = None;
                self.d[row] = 1.0;
                if bound.is_finite() {
                    // upper: f' - W_i y <= u;  lower: f' - W_i y >= l
                    let sign = if side { -1.0 } else { 1.0 };
                    for (k, &j) in el.free.iter().enumerate() {
                        self.c[(row, k)] = sign * pivot[j];
                    }
                    self.d[row] = if side { bound - pivot[w - 1] } else { pivot[w - 1] - bound };
                    self.bound_of[row] = Some((bi, side));
                }
                row += 1;
            }
        }
        for i in 0..c.nrows() {
            let mut rhs = d[i];
            for (b, &bi) in el.basis.iter().enumerate() {
                rhs -= c[(i, bi)] * el.ge[b * w + w - 1];
            }
            for (k, &j) in el.free.iter().enumerate() {
                let mut v = c[(i, j)];
                for (b, &bi) in el.basis.iter().enumerate() {
                    v -= c[(i, bi)] * el.ge[b * w + j];
                }
                self.c[(row, k)] = v;
            }
            self.d[row] = rhs;
            self.bound_of[row] = None;
            row += 1;
        }
        // padding, 0 <= 1
        for k in row..self.d.len() {
            self.d[k] = 1.0;
            self.bound_of[k] = None;
        }
        let problem = QpProblem {
            h: &self.h,
            g: &self.g,
            lower: &self.lower,
            upper: &self.upper,
            c: &self.c,
            d: &self.d,
            e: None,
        };
        let solution = self.solver.solve(&problem, &mut self.y)?;
        if solution.status != QpStatus::Solved {
            return Ok(false);
        }
        for (k, &j) in el.free.iter().enumerate() {
            x[j] = self.y[k];
        }
        for (i, &bi) in el.basis.iter().enumerate() {
            let pivot = &el.ge[i * w..(i + 1) * w];
            let mut v = pivot[w - 1];
            for (k, &j) in el.free.iter().enumerate() {
                v -= pivot[j] * self.y[k];
            }
            x[bi] = v.clamp(bounds.lower[bi], bounds.upper[bi]);
        }
        for (i, _) in self.solver.active_rows() {
            if let Some(Some((bi, side))) = self.bound_of.get(i) {
                x[*bi] = if *side { bounds.upper[*bi] } else { bounds.lower[*bi] };
            }
        }
        Ok(true)
    }
}
