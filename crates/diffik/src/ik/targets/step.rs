//! One step of the multi-target search: the damped least-squares step of
//! the stacked targets within the null space of the fixed frames'
//! Jacobian, joints at their limits held by an active set.
//!
//! With the free joints' columns `J_t` (targets, scaled by the weights and
//! masks) and `J_f` (fixed frames, masked), their errors `e_t` and drift
//! `e_f` (the held joints' given motion moved to the right-hand sides), and
//! the thin SVD `J_f = U S V^T` truncated to its numerical rank:
//!
//! - `dv_f = V S (S^2 + lambda_f)^-1 U^T e_f`, the (undamped when
//!   `lambda_f = 0`) least-norm step that takes out the drift;
//! - `A = J_t (I - V V^T)`, the targets' Jacobian restricted to the null
//!   space of `J_f`, and `dv_n = A^T (A A^T + lambda I)^-1 (e_t - J_t dv_f)`,
//!   the Levenberg-Marquardt step within it, a `k x k` system (`k` six per
//!   target) whatever the number of joints.
//!
//! `dv_f` lies in the row space of `J_f` and `dv_n` in its null space, so
//! `J_f dv = J_f dv_f`: the step keeps the fixed frames to first order
//! whatever the damping of the targets' part.

use nalgebra::{DMatrix, DVector};

use crate::ik::limits::Bound;

/// Singular values of `J_f` below this times the largest count as zero.
const RANK_TOLERANCE: f64 = 1e-10;

/// The smallest diagonal entry of the Cholesky factor of `J_f J_f^T` at
/// least this times the largest (about `cond(J_f) <= 1e5`): the fixed
/// frames' rows are then taken as of full rank without an SVD.
const CHOLESKY_SPREAD: f64 = 1e-5;

/// The linearised problem at one configuration.
pub(super) struct System {
    /// Stacked target Jacobian, `k x nv` (rows of masked components zero).
    pub jt: DMatrix<f64>,
    /// Stacked target error, `k`.
    pub et: DVector<f64>,
    /// Stacked fixed-frame Jacobian, `m x nv`.
    pub jf: DMatrix<f64>,
    /// Stacked fixed-frame drift (their pose at `q0` "minus" now), `m`.
    pub ef: DVector<f64>,
}

impl System {
    /// Six rows per target, `fixed_rows` rows of equalities.
    pub fn new(targets: usize, fixed_rows: usize, nv: usize) -> Self {
        Self {
            jt: DMatrix::zeros(6 * targets, nv),
            et: DVector::zeros(6 * targets),
            jf: DMatrix::zeros(fixed_rows, nv),
            ef: DVector::zeros(fixed_rows),
        }
    }
}

/// A one-value joint's limits in `v` (its entry `v`) and `q` (entry `q`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Limit {
    pub v: usize,
    pub q: usize,
    pub bound: Bound,
}

/// The step from `q` into `dv` (`nv`), with the targets' damping `lambda`
/// (> 0) and the drift's `lambda_f` (>= 0), every joint of `limits` kept
/// within its range by holding those whose step would cross it.
pub(super) fn step(
    sys: &System,
    lambda: f64,
    lambda_f: f64,
    limits: &[Limit],
    q: &[f64],
    held: &mut [Option<f64>],
    dv: &mut DVector<f64>,
) {
    held.fill(None);
    solve(sys, lambda, lambda_f, held, dv);
    for _ in 0..limits.len() {
        let mut changed = false;
        for l in limits {
            if !l.bound.blocks() || held[l.v].is_some() {
                continue;
            }
            let target = q[l.q] + dv[l.v];
            if target < l.bound.lower || target > l.bound.upper {
                held[l.v] = Some(target.clamp(l.bound.lower, l.bound.upper) - q[l.q]);
                changed = true;
            }
        }
        if !changed {
            break;
        }
        solve(sys, lambda, lambda_f, held, dv);
    }
}

/// The step with the joints of `held` moving by their given amounts.
fn solve(sys: &System, lambda: f64, lambda_f: f64, held: &[Option<f64>], dv: &mut DVector<f64>) {
    let free: Vec<usize> = (0..held.len()).filter(|&i| held[i].is_none()).collect();
    let mut rt = sys.et.clone();
    let mut rf = sys.ef.clone();
    for (i, d) in held.iter().enumerate() {
        if let Some(d) = *d {
            dv[i] = d;
            rt.axpy(-d, &sys.jt.column(i), 1.0);
            rf.axpy(-d, &sys.jf.column(i), 1.0);
        }
    }
    if free.is_empty() {
        return;
    }
    let jt = sys.jt.select_columns(free.iter());
    let mut dv_free = DVector::zeros(free.len());
    let mut a = jt.clone();
    if sys.jf.nrows() > 0 {
        let jf = sys.jf.select_columns(free.iter());
        // the masked components' rows are zero: leave them out of the factor
        let rows: Vec<usize> = (0..jf.nrows()).filter(|&i| jf.row(i).iter().any(|x| *x != 0.0)).collect();
        let (jf_rows, rf_rows) = (jf.select_rows(rows.iter()), rf.select_rows(rows.iter()));
        if !rows.is_empty() && project_well_conditioned(&jf_rows, &jt, &rf_rows, lambda_f, &mut a, &mut dv_free) {
            return finish(&jt, &a, &rt, lambda, free, dv_free, dv);
        }
        let svd = jf.svd(true, true);
        if let (Some(u), Some(vt)) = (&svd.u, &svd.v_t) {
            let smax = svd.singular_values.iter().fold(0.0_f64, |m, s| m.max(*s));
            let cut = (RANK_TOLERANCE * smax).max(1e-14);
            for (k, &s) in svd.singular_values.iter().enumerate() {
                if s <= cut {
                    continue;
                }
                let vk = vt.row(k).transpose();
                let coef = s / (s * s + lambda_f) * u.column(k).dot(&rf);
                dv_free.axpy(coef, &vk, 1.0);
                // A <- A - (A v_k) v_k^T: the columns of V are orthonormal.
                let av = &a * &vk;
                a.ger(-1.0, &av, &vk, 1.0);
            }
        }
    }
    finish(&jt, &a, &rt, lambda, free, dv_free, dv);
}

/// The fixed frames' part through the Cholesky factor of `J_f J_f^T`
/// (`m x m`) when `J_f` is well conditioned (its rank full, the factor's
/// diagonal within [`CHOLESKY_SPREAD`]): `dv_f = J_f^T (J_f J_f^T +
/// lambda_f I)^-1 r_f` and `A = J_t - (J_t J_f^T) (J_f J_f^T)^-1 J_f`, the
/// SVD forms' values with every singular value kept, at a fraction of the
/// cost. False (and nothing written) otherwise: the SVD then truncates.
fn project_well_conditioned(
    jf: &DMatrix<f64>,
    jt: &DMatrix<f64>,
    rf: &DVector<f64>,
    lambda_f: f64,
    a: &mut DMatrix<f64>,
    dv_free: &mut DVector<f64>,
) -> bool {
    let g = jf * jf.transpose();
    let Some(l) = g.clone().cholesky() else { return false };
    let diag = l.l_dirty().diagonal();
    let (lo, hi) = diag.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &d| (lo.min(d), hi.max(d)));
    if lo.is_nan() || lo <= CHOLESKY_SPREAD * hi {
        return false;
    }
    let y = if lambda_f > 0.0 {
        let mut gd = g;
        for i in 0..gd.nrows() {
            gd[(i, i)] += lambda_f;
        }
        match gd.cholesky() {
            Some(c) => c.solve(rf),
            None => return false,
        }
    } else {
        l.solve(rf)
    };
    dv_free.gemv_tr(1.0, jf, &y, 0.0);
    // X = (J_f J_f^T)^-1 J_f J_t^T, m x k; A = J_t - X^T J_f
    let x = l.solve(&(jf * jt.transpose()));
    a.gemm_tr(-1.0, &x, jf, 1.0);
    true
}

/// Adds the targets' damped least-squares step within the null space to
/// `dv_free` and writes the free joints' entries of `dv`.
fn finish(
    jt: &DMatrix<f64>,
    a: &DMatrix<f64>,
    rt: &DVector<f64>,
    lambda: f64,
    free: Vec<usize>,
    mut dv_free: DVector<f64>,
    dv: &mut DVector<f64>,
) {
    let r = rt - jt * &dv_free;
    let gram = a * a.transpose();
    let mut damping = lambda;
    for _ in 0..8 {
        let mut g = gram.clone();
        for i in 0..g.nrows() {
            g[(i, i)] += damping;
        }
        if let Some(ch) = g.cholesky() {
            let y = ch.solve(&r);
            dv_free += a.transpose() * y;
            break;
        }
        damping = (damping * 10.0).max(1e-12);
    }
    for (k, &i) in free.iter().enumerate() {
        dv[i] = dv_free[k];
    }
}
