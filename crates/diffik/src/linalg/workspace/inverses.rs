//! The inverses the workspace forms for the allocating functions and the
//! batches (the `solve_*` methods never form one): the Gram-route
//! pseudo-inverse, the normal-equations inverse, the LU inverse, and the
//! full-rank check of the closed forms.

use nalgebra::{DMatrix, Dim, Matrix, RawStorage};

use super::LinalgWorkspace;
use crate::dense::cholesky::{cholesky_in_place, cholesky_solve, gram_lower};
use crate::dense::gram::{gram_pinv, GramPinvScratch};
use crate::dense::lu::{lu_in_place, lu_inverse};
use crate::dense::scale::pow2_near;
use crate::error::{readable, Error, Result};
use crate::linalg::{check_result, DEFAULT_RCOND};

impl LinalgWorkspace {
    /// Refuses the last decomposed matrix when `sigma_min <= rcond * sigma_max`
    /// (call [`svd`](Self::svd) first); `form` names the closed form that
    /// needs full rank.
    pub(crate) fn check_full_rank(&self, rcond: f64, form: &str) -> Result<()> {
        let s = &self.sigma;
        let (Some(&smax), Some(&smin)) = (s.iter().next(), s.iter().next_back()) else {
            return Ok(());
        };
        if smin > rcond * smax {
            Ok(())
        } else {
            Err(Error::Singular(format!(
                "J is rank-deficient or nearly so (smallest singular value {}, largest {}, ratio at or \
                 below {}) and the {form} needs full rank; use pinv, or dls near a singularity",
                readable(smin),
                readable(smax),
                readable(rcond)
            )))
        }
    }

    /// `J^+` (`n x m`) into `out` by the Gram route when it accepts `J` for
    /// `rcond` and proves `sigma_min >= min_sigma`; false (nothing written)
    /// sends the caller to the SVD. `scratch` is `GramPinvScratch::new(m)`.
    /// Leaves the last SVD untouched.
    pub(crate) fn gram_pinv_into<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        rcond: f64,
        min_sigma: f64,
        scratch: &mut GramPinvScratch,
        out: &mut DMatrix<f64>,
    ) -> bool {
        match self.gram_route(j, rcond) {
            Some((c, sigma_min_bound)) if sigma_min_bound >= min_sigma => {
                gram_pinv(&self.jbuf, &self.gram, c, scratch, out);
                true
            }
            _ => false,
        }
    }

    /// `J^T (J J^T + l2 I)^-1` (`m <= n`) or `(J^T J + l2 I)^-1 J^T`, row-major
    /// `n x m` into `out`, by Cholesky of the Gram matrix of `J / s` with
    /// `l2 / s^2`, `s` the power of two nearest `max |J_ij|` (exact scaling, so
    /// that the Gram matrix neither overflows nor underflows). False when that
    /// matrix is not positive definite or the sizes disagree. Leaves the last
    /// SVD untouched.
    pub(crate) fn normal_inverse_into<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        l2: f64,
        out: &mut [f64],
    ) -> bool {
        let (m, n) = (self.m, self.n);
        if j.shape() != (m, n) {
            return false;
        }
        let mut rows = std::mem::take(&mut self.rows);
        for (r, row) in rows.chunks_exact_mut(n.max(1)).enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = j[(r, c)];
            }
        }
        let ok = self.normal_inverse_row_major(&rows, l2, out);
        self.rows = rows;
        ok
    }

    /// [`normal_inverse_into`](Self::normal_inverse_into) for `J` given
    /// row-major (`m * n` values, as numpy stores it): plain slice loops, one
    /// scaled copy, no transposing view.
    pub(crate) fn normal_inverse_row_major(&mut self, item: &[f64], l2: f64, out: &mut [f64]) -> bool {
        let (m, n) = (self.m, self.n);
        let wide = m <= n;
        let (k, p) = (m.min(n), m.max(n));
        if item.len() != m * n || out.len() != n * m || self.jbuf.shape() != (p, k) || self.y.len() != k {
            return false;
        }
        let amax = item.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let inv = 1.0 / pow2_near(amax);
        let l2s = l2 * inv * inv; // inf (not NaN) when 1/s^2 overflows
        if !l2s.is_finite() {
            // J J^T is negligible next to l2: the inverse is J^T / l2
            for (r, out_row) in out.chunks_exact_mut(m).enumerate() {
                for (c, o) in out_row.iter_mut().enumerate() {
                    *o = item[c * n + r] / l2;
                }
            }
            return true;
        }
        // jbuf's k columns are the vectors of the smaller Gram matrix: the rows
        // of J (wide: row-major J is column-major J^T) or its columns (tall)
        let dst = self.jbuf.as_mut_slice();
        if wide {
            for (d, v) in dst.iter_mut().zip(item) {
                *d = v * inv;
            }
        } else {
            for (r, row) in item.chunks_exact(n).enumerate() {
                for (c, v) in row.iter().enumerate() {
                    dst[c * m + r] = v * inv;
                }
            }
        }
        gram_lower(&self.jbuf, l2s, &mut self.gram);
        if !cholesky_in_place(&mut self.gram) {
            return false;
        }
        // the other side: each column (wide) or row (tall) of J gives a row
        // (wide) or column (tall) of the inverse
        let y = self.y.as_mut_slice();
        if wide {
            for (c, out_row) in out.chunks_exact_mut(m).enumerate() {
                for (i, slot) in y.iter_mut().enumerate() {
                    *slot = item[i * n + c] * inv;
                }
                cholesky_solve(&self.gram, y);
                for (o, v) in out_row.iter_mut().zip(y.iter()) {
                    *o = v * inv;
                }
            }
        } else {
            for (r, row) in item.chunks_exact(n).enumerate() {
                for (slot, v) in y.iter_mut().zip(row) {
                    *slot = v * inv;
                }
                cholesky_solve(&self.gram, y);
                for (i, v) in y.iter().enumerate() {
                    out[i * m + r] = v * inv;
                }
            }
        }
        true
    }

    /// `J^-1` of a square `J` into `out` (`n x n`) by LU with partial
    /// pivoting, after the SVD has checked that `sigma_min > DEFAULT_RCOND *
    /// sigma_max`; `piv` holds n entries. The SVD is left in the workspace.
    pub(crate) fn inverse_into<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        j: &Matrix<f64, R, C, S>,
        piv: &mut [usize],
        out: &mut DMatrix<f64>,
    ) -> Result<()> {
        self.svd(j)?;
        self.check_full_rank(DEFAULT_RCOND, "inverse J^-1")?;
        // square: jbuf is n x n and holds J
        Self::load(&mut self.jbuf, j, false, None);
        if !(lu_in_place(&mut self.jbuf, piv) && lu_inverse(&self.jbuf, piv, out)) {
            return Err(Error::Singular("J is singular; use pinv or dls".to_string()));
        }
        check_result(out.as_slice(), "use pinv or dls")
    }
}
