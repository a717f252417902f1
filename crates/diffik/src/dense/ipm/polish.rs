//! Polishing of an interior-point solution: the active rows held as
//! equalities by the method of multipliers.

use super::{BandedQp, IpmWorkspace, DUAL_TOLERANCE, POLISH_FEASIBILITY, POLISH_PENALTY, POLISH_ROUNDS};

impl IpmWorkspace {
    /// Polishing: the rows the interior point found active held as
    /// equalities, the equality-constrained minimum found by the method of
    /// multipliers from the interior point's multipliers (a penalty of
    /// [`POLISH_PENALTY`] times `H`'s largest diagonal entry, one
    /// factorisation, [`POLISH_ROUNDS`] solves). Kept only when every row
    /// then holds to [`POLISH_FEASIBILITY`] of its scale and every
    /// multiplier has its side's sign: the interior point's slow last digits
    /// become an active-set solution's exact ones. Whether it was kept; the
    /// iterate's slacks, multipliers and dual residual `rd` are left as they
    /// were; `rc`, `rhs`, `fix`, `dz` and the matrices are not.
    pub(super) fn polish(&mut self, qp: &BandedQp, z: &mut [f64]) -> bool {
        let n = qp.g.len();
        let rows = qp.rows();
        let rho = POLISH_PENALTY * (0..n).map(|i| qp.h.get(i, i)).fold(1.0_f64, f64::max);
        // y: multiplier of the active side (>= 0 lower, <= 0 upper), 0 elsewhere; kept in lo.rc, bound in up.rc
        let mut any = false;
        for r in 0..rows {
            let (l, u) = qp.bounds(r);
            let tau = self.scale[r];
            let (lo, up) =
                (self.lo.on[r] && self.lo.lam[r] > self.lo.s[r], self.up.on[r] && self.up.lam[r] > self.up.s[r]);
            self.lo.rc[r] = if lo {
                self.lo.lam[r]
            } else if up {
                -self.up.lam[r]
            } else {
                0.0
            };
            self.up.rc[r] = if lo {
                l / tau
            } else if up {
                u / tau
            } else {
                f64::NAN
            };
            any |= lo || up;
        }
        self.m.copy_from(&qp.h);
        for r in 0..rows {
            if self.up.rc[r].is_nan() {
                continue;
            }
            let w = rho / (self.scale[r] * self.scale[r]);
            for (i, ai) in qp.row(r) {
                for (j, aj) in qp.row(r) {
                    if j <= i {
                        self.m.add(i, j, w * ai * aj);
                    }
                }
            }
        }
        self.m0.copy_from(&self.m);
        if !self.m.factor() {
            return false;
        }
        // without active rows the first solve is the (unconstrained) answer
        for _ in 0..if any { POLISH_ROUNDS } else { 1 } {
            // (H + rho A^T A) z = -g + A^T (y + rho b), then y -= rho (A z - b)
            for (r, g) in self.rhs.iter_mut().zip(&qp.g) {
                *r = -g;
            }
            for r in 0..rows {
                let b = self.up.rc[r];
                if b.is_nan() {
                    continue;
                }
                let tau = self.scale[r];
                let t = self.lo.rc[r] + rho * b;
                for (j, a) in qp.row(r) {
                    self.rhs[j] += a / tau * t;
                }
            }
            self.dz.copy_from_slice(&self.rhs);
            self.m.solve(&mut self.dz);
            // one refinement through the assembled matrix
            for (f, r) in self.fix.iter_mut().zip(&self.rhs) {
                *f = -r;
            }
            self.m0.mul_add(&self.dz, &mut self.fix);
            self.m.solve(&mut self.fix);
            for (d, f) in self.dz.iter_mut().zip(&self.fix) {
                *d -= f;
            }
            for r in 0..rows {
                let b = self.up.rc[r];
                if !b.is_nan() {
                    let v = qp.dot(r, &self.dz) / self.scale[r];
                    self.lo.rc[r] -= rho * (v - b);
                }
            }
        }
        // accept only a feasible point with multipliers of the right signs
        for r in 0..rows {
            let (l, u) = qp.bounds(r);
            let tau = self.scale[r];
            let v = qp.dot(r, &self.dz) / tau;
            let y = self.lo.rc[r];
            let b = self.up.rc[r];
            let sign_ok = b.is_nan() || (if b == l / tau { y >= 0.0 } else { y <= 0.0 });
            let tol = POLISH_FEASIBILITY * (1.0 + v.abs());
            if v < l / tau - tol || v > u / tau + tol || !sign_ok || !v.is_finite() {
                return false;
            }
        }
        // and stationary: H z + g - sum_r a_r y_r / tau_r = 0, relative to the terms' sizes
        // (the residual in fix, its rounding scale in rhs: rd is still the iteration's)
        self.fix.copy_from_slice(&qp.g);
        qp.h.mul_add(&self.dz, &mut self.fix);
        self.rhs.iter_mut().zip(&self.fix).for_each(|(s, r)| *s = r.abs());
        for r in 0..rows {
            if !self.up.rc[r].is_nan() {
                for (j, a) in qp.row(r) {
                    let t = a / self.scale[r] * self.lo.rc[r];
                    self.fix[j] -= t;
                    self.rhs[j] += t.abs();
                }
            }
        }
        if self.fix.iter().zip(&self.rhs).any(|(r, s)| r.abs() > DUAL_TOLERANCE * (1.0 + s)) {
            return false;
        }
        z[..n].copy_from_slice(&self.dz[..n]);
        true
    }
}
