//! An allocation-free primal-dual interior-point solver for strictly convex
//! quadratic programs whose Hessian is a band matrix and whose rows are
//! sparse, the shape of a horizon of steps where each step couples only to
//! its neighbours:
//!
//! ```text
//! minimise    1/2 z^T H z + g^T z          (H: n x n band, half-bandwidth b, positive definite)
//! subject to  l_r <= a_r^T z <= u_r        (sparse rows; l_r may be -inf, u_r +inf)
//! ```
//!
//! The method is Mehrotra's predictor-corrector: slacks and multipliers
//! for each finite side, one Newton system `(H + sum_r w_r a_r a_r^T) dz =
//! rhs` a iteration, factored once ([`Band`], `n b^2`) and solved twice
//! (predictor and corrector) — provided every row spans at most `b + 1`
//! consecutive variables, which the caller guarantees, the system keeps the
//! band. Each row is scaled internally by its half-width (two-sided) or the
//! length of its normal (one-sided), so the tolerances below are relative.
//!
//! On [`IpmStatus::Solved`]: every row holds to `1e-9` of its scale
//! (half-width or normal length) and the solution's objective is within
//! `1e-9 (1 + |objective|)` of the optimum by the duality gap, or, when
//! polishing (the rows found active held as equalities) ended the solve, the
//! point meets the optimality conditions: rows to `1e-10 (1 + |a^T z|)` in
//! row scale, multipliers of the right signs, stationarity to `1e-8` of its
//! rounding scale. The tests compare with clarabel and with the dense
//! active-set solver ([`crate::qp`]).
//! The solver does not certify infeasibility: a problem it cannot solve in
//! [`MAX_ITERATIONS`] ends as [`IpmStatus::Infeasible`] when its rows are
//! still violated and [`IpmStatus::IterationLimit`] otherwise; callers fall
//! back to an elastic solve.

mod polish;
#[cfg(test)]
mod tests;

use super::banded::Band;

/// Most interior-point iterations of one solve.
pub(crate) const MAX_ITERATIONS: usize = 60;
/// Row violation (relative to the row's scale) and duality gap (relative to
/// `1 + |objective|`) accepted at the end.
const TOLERANCE: f64 = 1e-9;
/// The gap the solver goes on to while the iterates stay accurate: the
/// solution's error is about `sqrt(gap / lambda_min(H))`, so the gap is
/// driven well below the objective's tolerance.
const TIGHT_GAP: f64 = 1e-14;
/// Dual residual accepted at the end, componentwise relative to its rounding scale.
const DUAL_TOLERANCE: f64 = 1e-8;
/// Fraction of the distance to the boundary a step may go.
const STEP_FRACTION: f64 = 0.995;
/// Duality measure below which each Newton step is refined once.
const REFINE_BELOW: f64 = 1e-6;
/// Row violation (in row scale) and duality gap (relative to `1 +
/// |objective|`) at which polishing is first tried, once in a solve: from a
/// warm start, often the first iterate, whose active set is the last
/// solve's. Chosen on the Panda MPC of the benchmark (instructions per step
/// against 1e-9 .. 1; trying at every iteration costs more than it saves).
const POLISH_FROM: f64 = 1e-2;
/// Penalty of the polishing step, relative to `H`'s largest diagonal entry.
const POLISH_PENALTY: f64 = 1e6;
/// Solves of the polishing step's method of multipliers.
const POLISH_ROUNDS: usize = 6;
/// Row violation a polished point may have, relative to `1 + |a_r^T z|` in row scale.
const POLISH_FEASIBILITY: f64 = 1e-10;
/// Smallest starting slack (in row scale) from an arbitrary point: well inside.
const COLD_SLACK: f64 = 1.0;
/// Smallest starting slack from a point near the solution (the previous
/// step's plan, shifted): close to the boundary, about half the iterations.
const WARM_SLACK: f64 = 1e-3;
/// Smallest starting multiplier taken over from the last solve: the
/// inactive rows' multipliers end near zero, and an interior point needs
/// them positive. Chosen on the Panda MPC of the benchmark (iterations per
/// step against 1e-2 .. 1e-8).
const WARM_MULTIPLIER: f64 = 1e-5;

/// Where a solve starts its slacks and multipliers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Start {
    /// From an arbitrary point: slacks at least [`COLD_SLACK`], multipliers 1.
    Cold,
    /// From a point near the solution (a previous step's plan, shifted):
    /// slacks at least [`WARM_SLACK`], and each row's multipliers those the
    /// last solve ended with (at least [`WARM_MULTIPLIER`]) when it had as
    /// many rows, else 1. A row is taken to be the same row as before when
    /// it has the same index: the caller keeps its rows in a fixed order.
    Warm,
}

/// A warm start's multiplier from the last solve's `lam` (1 if that was not finite).
fn warm_multiplier(lam: f64) -> f64 {
    if lam.is_finite() {
        lam.max(WARM_MULTIPLIER)
    } else {
        1.0
    }
}

/// The problem: `H`'s band, `g` and the rows, filled by the caller.
#[derive(Debug, Clone)]
pub(crate) struct BandedQp {
    pub h: Band,
    pub g: Vec<f64>,
    start: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum IpmStatus {
    Solved,
    IterationLimit,
    Infeasible,
}

impl BandedQp {
    /// `n` variables, half-bandwidth `b`, room for `rows` rows of `entries` non-zeros in all.
    pub(crate) fn new(n: usize, b: usize, rows: usize, entries: usize) -> Self {
        let mut start = Vec::with_capacity(rows + 1);
        start.push(0);
        Self {
            h: Band::new(n, b),
            g: vec![0.0; n],
            start,
            col: Vec::with_capacity(entries),
            val: Vec::with_capacity(entries),
            lower: Vec::with_capacity(rows),
            upper: Vec::with_capacity(rows),
        }
    }

    pub(crate) fn rows(&self) -> usize {
        self.lower.len()
    }

    /// Removes every row.
    pub(crate) fn clear_rows(&mut self) {
        self.start.truncate(1);
        self.col.clear();
        self.val.clear();
        self.lower.clear();
        self.upper.clear();
    }

    /// Appends the row `lower <= sum a_j z_j <= upper` over `entries` `(j, a_j)`.
    pub(crate) fn push_row(&mut self, entries: impl IntoIterator<Item = (usize, f64)>, lower: f64, upper: f64) {
        for (j, a) in entries {
            self.col.push(j);
            self.val.push(a);
        }
        self.start.push(self.col.len());
        self.lower.push(lower);
        self.upper.push(upper);
    }

    /// `(j, a_j)` of row `r`.
    pub(crate) fn row(&self, r: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (a, b) = (self.start[r], self.start[r + 1]);
        self.col[a..b].iter().copied().zip(self.val[a..b].iter().copied())
    }

    pub(crate) fn bounds(&self, r: usize) -> (f64, f64) {
        (self.lower[r], self.upper[r])
    }

    fn dot(&self, r: usize, z: &[f64]) -> f64 {
        self.row(r).map(|(j, a)| a * z[j]).sum()
    }
}

/// `(j, a_j / tau_r)` of row `r`, from the scaled values `sval`.
#[inline]
fn scaled<'a>(qp: &'a BandedQp, sval: &'a [f64], r: usize) -> impl Iterator<Item = (usize, f64)> + 'a {
    let (a, b) = (qp.start[r], qp.start[r + 1]);
    qp.col[a..b].iter().copied().zip(sval[a..b].iter().copied())
}

/// The columns and scaled values of each row in turn.
#[inline]
fn scaled_rows<'a>(qp: &'a BandedQp, sval: &'a [f64]) -> impl Iterator<Item = (&'a [usize], &'a [f64])> + 'a {
    qp.start.windows(2).map(|w| (&qp.col[w[0]..w[1]], &sval[w[0]..w[1]]))
}

/// Per-row state of one side (lower or upper) of the scaled rows.
#[derive(Debug, Clone, Default)]
struct Side {
    /// Slack, multiplier, their steps and the affine steps.
    s: Vec<f64>,
    lam: Vec<f64>,
    ds: Vec<f64>,
    dlam: Vec<f64>,
    /// Primal residual and complementarity right-hand side.
    rp: Vec<f64>,
    rc: Vec<f64>,
    /// Whether the side exists (finite bound).
    on: Vec<bool>,
}

impl Side {
    /// Zeros for `rows` rows; the multipliers kept as they are with `keep_lam`.
    fn reset(&mut self, rows: usize, keep_lam: bool) {
        for v in [&mut self.s, &mut self.ds, &mut self.dlam, &mut self.rp, &mut self.rc] {
            v.clear();
            v.resize(rows, 0.0);
        }
        if !keep_lam {
            self.lam.clear();
            self.lam.resize(rows, 0.0);
        }
        self.on.clear();
        self.on.resize(rows, false);
    }
}

/// The solver's buffers, made once for a size and reused.
#[derive(Debug, Clone)]
pub(crate) struct IpmWorkspace {
    /// The Newton matrix, factored, and as assembled (for refinement).
    m: Band,
    m0: Band,
    fix: Vec<f64>,
    /// The last iterate that met the tolerances.
    best: Vec<f64>,
    rd: Vec<f64>,
    rhs: Vec<f64>,
    dz: Vec<f64>,
    /// Row scale, the rows' entries divided by it, and the scaled `a_r^T z`, `a_r^T dz`.
    scale: Vec<f64>,
    sval: Vec<f64>,
    /// The rows' entries `a_i a_j / tau^2` of the Newton matrix, `j <= i`:
    /// the band's slot and the two scaled values, row `r`'s ending at `outer_end[r]`.
    outer: Vec<(usize, f64, f64)>,
    outer_end: Vec<usize>,
    v: Vec<f64>,
    dv: Vec<f64>,
    lo: Side,
    up: Side,
    iterations: usize,
    /// Most iterations of one solve ([`MAX_ITERATIONS`] unless set).
    cap: usize,
}

impl IpmWorkspace {
    pub(crate) fn new(n: usize, b: usize, rows: usize) -> Self {
        let side = || Side { on: Vec::with_capacity(rows), ..Side::default() };
        let mut ws = Self {
            m: Band::new(n, b),
            m0: Band::new(n, b),
            fix: vec![0.0; n],
            best: vec![0.0; n],
            rd: vec![0.0; n],
            rhs: vec![0.0; n],
            dz: vec![0.0; n],
            scale: Vec::with_capacity(rows),
            sval: Vec::new(),
            outer: Vec::new(),
            outer_end: Vec::with_capacity(rows),
            v: Vec::with_capacity(rows),
            dv: Vec::with_capacity(rows),
            lo: side(),
            up: side(),
            iterations: 0,
            cap: MAX_ITERATIONS,
        };
        ws.lo.reset(rows, false);
        ws.up.reset(rows, false);
        // no multipliers to start warm from yet
        ws.lo.lam.clear();
        ws
    }

    /// Reorders the last solve's multipliers for a problem of `rows` rows
    /// whose row `r` continues the rows `from(r)` of the last one (a horizon
    /// shifted by a step; the larger multiplier of two), for a
    /// [`Start::Warm`]; rows without one get 1.
    pub(crate) fn carry_multipliers(&mut self, rows: usize, from: impl Fn(usize) -> [Option<usize>; 2]) {
        for side in [&mut self.lo, &mut self.up] {
            side.dlam.clear();
            side.dlam.extend((0..rows).map(|r| {
                let old = from(r).into_iter().flatten().filter_map(|o| side.lam.get(o).copied());
                old.reduce(f64::max).unwrap_or(1.0)
            }));
            std::mem::swap(&mut side.lam, &mut side.dlam);
        }
    }

    /// Most iterations of the next solves (at least 1, at most
    /// [`MAX_ITERATIONS`]): a solve stopped there ends as
    /// [`IpmStatus::IterationLimit`] or [`IpmStatus::Infeasible`] with its
    /// last iterate in `z`.
    pub(crate) fn set_cap(&mut self, cap: usize) {
        self.cap = cap.clamp(1, MAX_ITERATIONS);
    }

    /// Iterations of the last solve.
    pub(crate) fn iterations(&self) -> usize {
        self.iterations
    }

    /// Rows at a bound in the last solve: `(row, upper)`, the multiplier
    /// larger than the slack.
    pub(crate) fn active(&self) -> impl Iterator<Item = (usize, bool)> + '_ {
        let side = |s: &Side, r: usize| s.on[r] && s.lam[r] > s.s[r];
        (0..self.scale.len()).filter_map(move |r| {
            if side(&self.lo, r) {
                Some((r, false))
            } else if side(&self.up, r) {
                Some((r, true))
            } else {
                None
            }
        })
    }

    /// Solves `qp` from the starting point `z`, leaving the solution (or the
    /// last iterate) in `z`. [`Start::Warm`] from a point near the solution
    /// takes fewer iterations there, more or a failure elsewhere.
    ///
    /// Polishing is tried once early (at [`POLISH_FROM`]) and ends the solve
    /// when it gives a point that meets the tolerances as a solution
    /// (feasible, multipliers of the right signs, stationary: the optimum of
    /// a strictly convex problem); else the iteration goes on to a duality
    /// gap of [`TIGHT_GAP`] for the last digits, and is polished there.
    pub(crate) fn solve(&mut self, qp: &BandedQp, z: &mut [f64], start: Start) -> IpmStatus {
        let rows = qp.rows();
        let n = qp.g.len();
        self.iterations = 0;
        // the last solve's multipliers are kept for a warm start of as many rows
        let warm = start == Start::Warm && self.lo.lam.len() == rows;
        self.lo.reset(rows, warm);
        self.up.reset(rows, warm);
        self.scale.clear();
        self.sval.clear();
        self.outer.clear();
        self.outer_end.clear();
        self.v.clear();
        self.v.resize(rows, 0.0);
        self.dv.clear();
        self.dv.resize(rows, 0.0);
        let mut sides = 0usize;
        for r in 0..rows {
            let (l, u) = qp.bounds(r);
            if l > u || l.is_nan() || u.is_nan() {
                return IpmStatus::Infeasible;
            }
            let norm = qp.row(r).map(|(_, a)| a * a).sum::<f64>().sqrt();
            let width = u - l;
            let tau = if width.is_finite() && width > 0.0 { 0.5 * width } else { norm };
            let tau = if tau > 0.0 && tau.is_finite() { tau } else { 1.0 };
            self.scale.push(tau);
            let (a, b) = (qp.start[r], qp.start[r + 1]);
            self.sval.extend(qp.val[a..b].iter().map(|v| v / tau));
            // the row's entries of the Newton matrix: where, and the two factors
            for (i, ai) in scaled(qp, &self.sval, r) {
                for (j, aj) in scaled(qp, &self.sval, r) {
                    if let Some(slot) = qp.h.slot(i, j) {
                        self.outer.push((slot, ai, aj));
                    }
                }
            }
            self.outer_end.push(self.outer.len());
            self.lo.on[r] = l.is_finite();
            self.up.on[r] = u.is_finite();
            sides += usize::from(l.is_finite()) + usize::from(u.is_finite());
        }
        // starting slacks from the starting point, multipliers centred on a common product
        self.scaled_products(qp, z);
        let slack = if start == Start::Warm { WARM_SLACK } else { COLD_SLACK };
        // a side without a bound keeps a zero multiplier
        let first = |on: bool, lam: f64| match (on, warm) {
            (false, _) => 0.0,
            (true, true) => warm_multiplier(lam),
            (true, false) => 1.0,
        };
        for r in 0..rows {
            let (l, u) = qp.bounds(r);
            let tau = self.scale[r];
            self.lo.lam[r] = first(self.lo.on[r], self.lo.lam[r]);
            self.up.lam[r] = first(self.up.on[r], self.up.lam[r]);
            if self.lo.on[r] {
                self.lo.s[r] = (self.v[r] - l / tau).max(slack);
            }
            if self.up.on[r] {
                self.up.s[r] = (u / tau - self.v[r]).max(slack);
            }
        }
        if sides == 0 {
            // unconstrained: one Newton step
            self.m.copy_from(&qp.h);
            if !self.m.factor() {
                return IpmStatus::Infeasible;
            }
            for (r, g) in self.rhs.iter_mut().zip(&qp.g) {
                *r = -g;
            }
            self.m.solve(&mut self.rhs);
            z[..n].copy_from_slice(&self.rhs[..n]);
            return IpmStatus::Solved;
        }
        let mut worst_rp = f64::INFINITY;
        let mut accepted = false;
        let mut tried = false;
        while self.iterations < self.cap {
            self.scaled_products(qp, z);
            // residuals: dual r_d = H z + g - sum a_r (lam_lo - lam_up) / tau, primal per side
            self.rd.copy_from_slice(&qp.g);
            qp.h.mul_add(z, &mut self.rd);
            // the rounding scale of r_d, componentwise: |g| + |H z| + |G^T lam| bounded by their sum
            self.rhs.iter_mut().zip(&self.rd).for_each(|(s, r)| *s = r.abs());
            let mut mu = 0.0;
            worst_rp = 0.0_f64;
            for (r, (cols, vals)) in scaled_rows(qp, &self.sval).enumerate() {
                let (l, u) = qp.bounds(r);
                let tau = self.scale[r];
                let y = self.lo.lam[r] - self.up.lam[r];
                if y != 0.0 {
                    for (&j, a) in cols.iter().zip(vals) {
                        self.rd[j] -= a * y;
                        self.rhs[j] += (a * y).abs();
                    }
                }
                if self.lo.on[r] {
                    self.lo.rp[r] = self.v[r] - l / tau - self.lo.s[r];
                    worst_rp = worst_rp.max(self.lo.rp[r].abs());
                    mu += self.lo.s[r] * self.lo.lam[r];
                }
                if self.up.on[r] {
                    self.up.rp[r] = u / tau - self.v[r] - self.up.s[r];
                    worst_rp = worst_rp.max(self.up.rp[r].abs());
                    mu += self.up.s[r] * self.up.lam[r];
                }
            }
            mu /= sides as f64;
            let worst_rd = self.rd.iter().zip(&self.rhs).fold(0.0_f64, |m, (v, s)| m.max(v.abs() / (1.0 + s)));
            if !(mu.is_finite() && worst_rd.is_finite()) {
                break;
            }
            let gap = mu * sides as f64;
            // the objective (a band product) only once the residuals are small
            let near = worst_rp <= TOLERANCE && worst_rd <= DUAL_TOLERANCE;
            let polish = !tried && worst_rp <= POLISH_FROM;
            let size = if near || polish { 1.0 + self.objective(qp, z).abs() } else { f64::INFINITY };
            // polishing tried once, early: near a warm start's solution its active set is often already right
            if polish && gap <= POLISH_FROM * size {
                tried = true;
                if self.polish(qp, z) {
                    return IpmStatus::Solved;
                }
            }
            if near && gap <= TOLERANCE * size {
                accepted = true;
                self.best[..n].copy_from_slice(&z[..n]);
                if gap <= TIGHT_GAP * size {
                    break;
                }
            } else if accepted {
                // the iterates lost accuracy going on: the last accepted one is the answer
                break;
            }
            self.iterations += 1;
            // the Newton matrix H + sum_r (lam/s)_r a_r a_r^T / tau^2
            self.m.copy_from(&qp.h);
            let mut first = 0;
            for (r, &end) in self.outer_end.iter().enumerate() {
                let mut w = 0.0;
                if self.lo.on[r] {
                    w += self.lo.lam[r] / self.lo.s[r];
                }
                if self.up.on[r] {
                    w += self.up.lam[r] / self.up.s[r];
                }
                for &(slot, ai, aj) in &self.outer[first..end] {
                    self.m.add_at(slot, w * ai * aj);
                }
                first = end;
            }
            // the assembled matrix is kept only for the refinement's residual
            let refine = mu < REFINE_BELOW;
            if refine {
                self.m0.copy_from(&self.m);
            }
            if !self.m.factor() {
                break;
            }
            // predictor: complementarity to zero
            for side in [&mut self.lo, &mut self.up] {
                for ((rc, on), (s, lam)) in side.rc.iter_mut().zip(&side.on).zip(side.s.iter().zip(&side.lam)) {
                    *rc = if *on { s * lam } else { 0.0 };
                }
            }
            self.direction(qp, refine);
            let alpha = self.max_step();
            let mut mu_aff = 0.0;
            for side in [&self.lo, &self.up] {
                let steps = side.s.iter().zip(&side.ds).zip(side.lam.iter().zip(&side.dlam));
                for (on, ((s, ds), (lam, dlam))) in side.on.iter().zip(steps) {
                    if *on {
                        mu_aff += (s + alpha * ds) * (lam + alpha * dlam);
                    }
                }
            }
            mu_aff /= sides as f64;
            let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
            // corrector: centring and the second-order term of the predictor
            for side in [&mut self.lo, &mut self.up] {
                let steps = side.s.iter().zip(&side.ds).zip(side.lam.iter().zip(&side.dlam));
                for ((rc, on), ((s, ds), (lam, dlam))) in side.rc.iter_mut().zip(&side.on).zip(steps) {
                    if *on {
                        *rc = s * lam + ds * dlam - sigma * mu;
                    }
                }
            }
            self.direction(qp, refine);
            let alpha = (STEP_FRACTION * self.max_step()).min(1.0);
            for (zj, dj) in z.iter_mut().zip(&self.dz) {
                *zj += alpha * dj;
            }
            for side in [&mut self.lo, &mut self.up] {
                let state = side.s.iter_mut().zip(side.lam.iter_mut());
                for ((on, (s, lam)), (ds, dlam)) in side.on.iter().zip(state).zip(side.ds.iter().zip(&side.dlam)) {
                    if *on {
                        *s += alpha * ds;
                        *lam += alpha * dlam;
                    }
                }
            }
        }
        if accepted {
            z[..n].copy_from_slice(&self.best[..n]);
            self.polish(qp, z);
            IpmStatus::Solved
        } else if worst_rp <= TOLERANCE {
            IpmStatus::IterationLimit
        } else {
            IpmStatus::Infeasible
        }
    }

    fn objective(&mut self, qp: &BandedQp, z: &[f64]) -> f64 {
        self.dz.fill(0.0);
        qp.h.mul_add(z, &mut self.dz);
        z.iter().zip(&self.dz).zip(&qp.g).map(|((z, hz), g)| z * (0.5 * hz + g)).sum()
    }

    /// `v_r = a_r^T z / tau_r`.
    fn scaled_products(&mut self, qp: &BandedQp, z: &[f64]) {
        for (v, (cols, vals)) in self.v.iter_mut().zip(scaled_rows(qp, &self.sval)) {
            *v = cols.iter().zip(vals).map(|(&j, a)| a * z[j]).sum();
        }
    }

    /// The Newton step for the current `rc` (the matrix factored): `dz`,
    /// then each side's `ds` and `dlam`.
    fn direction(&mut self, qp: &BandedQp, refine: bool) {
        for (r, d) in self.rhs.iter_mut().zip(&self.rd) {
            *r = -d;
        }
        // - G^T S^-1 (rc + Lam rp): lower side's row is +a/tau, upper side's -a/tau; the rows' weights in dv
        self.dv.fill(0.0);
        for (side, sign) in [(&self.lo, 1.0), (&self.up, -1.0)] {
            let terms = side.rc.iter().zip(&side.lam).zip(side.rp.iter().zip(&side.s));
            for ((t, on), ((rc, lam), (rp, s))) in self.dv.iter_mut().zip(&side.on).zip(terms) {
                if *on {
                    *t += sign * ((rc + lam * rp) / s);
                }
            }
        }
        for (t, (cols, vals)) in self.dv.iter().zip(scaled_rows(qp, &self.sval)) {
            if *t != 0.0 {
                for (&j, a) in cols.iter().zip(vals) {
                    self.rhs[j] -= a * t;
                }
            }
        }
        self.dz.copy_from_slice(&self.rhs);
        self.m.solve(&mut self.dz);
        // one step of iterative refinement once the matrix grows ill-conditioned (slacks vanishing)
        if refine {
            for (f, r) in self.fix.iter_mut().zip(&self.rhs) {
                *f = -r;
            }
            self.m0.mul_add(&self.dz, &mut self.fix);
            self.m.solve(&mut self.fix);
            for (d, f) in self.dz.iter_mut().zip(&self.fix) {
                *d -= f;
            }
        }
        for (dv, (cols, vals)) in self.dv.iter_mut().zip(scaled_rows(qp, &self.sval)) {
            *dv = cols.iter().zip(vals).map(|(&j, a)| a * self.dz[j]).sum();
        }
        for (side, sign) in [(&mut self.lo, 1.0), (&mut self.up, -1.0)] {
            let Side { s, lam, ds, dlam, rp, rc, on } = side;
            let state = on.iter().zip(s.iter().zip(lam.iter())).zip(rp.iter().zip(rc.iter()));
            let steps = ds.iter_mut().zip(dlam.iter_mut()).zip(&self.dv);
            for (((on, (s, lam)), (rp, rc)), ((ds, dlam), dv)) in state.zip(steps) {
                if *on {
                    *ds = sign * dv + rp;
                    *dlam = -(rc + lam * *ds) / s;
                }
            }
        }
    }

    /// Largest step in (0, 1] keeping every slack and multiplier non-negative.
    fn max_step(&self) -> f64 {
        let mut alpha = 1.0_f64;
        for side in [&self.lo, &self.up] {
            let steps = side.s.iter().zip(&side.ds).zip(side.lam.iter().zip(&side.dlam));
            for (on, ((s, ds), (l, dl))) in side.on.iter().zip(steps) {
                // a NaN ratio is passed over, as by f64::min
                if *on && *ds < 0.0 && -s / ds < alpha {
                    alpha = -s / ds;
                }
                if *on && *dl < 0.0 && -l / dl < alpha {
                    alpha = -l / dl;
                }
            }
        }
        alpha
    }
}
