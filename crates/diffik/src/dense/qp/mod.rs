//! A dense, allocation-free solver for small strictly convex quadratic
//! programs, the kind a velocity or acceleration controller solves every
//! cycle:
//!
//! ```text
//! minimise    1/2 x^T H x + g^T x
//! subject to  lower <= x <= upper      (box; entries may be -inf / +inf)
//!             C x <= d                 (m general rows)
//!             E x  = f                 (p equality rows, optional)
//! ```
//!
//! with `H` (`n x n`) symmetric positive definite. The method is Goldfarb
//! and Idnani's dual active-set method: it starts at the unconstrained
//! minimum `-H^-1 g` (one Cholesky factorisation), adds the most violated
//! constraint, drops constraints whose multiplier would turn negative, and
//! reports infeasibility when a violated constraint can be added by no dual
//! step. Box bounds are constraints of their own, unit rows that cost `O(n)`
//! rather than the `O(n^2)` of a general row. Each iteration costs
//! `O(n^2 + m n)`; everything lives in a [`QpWorkspace`] made once.
//!
//! ```
//! use diffik::qp::{QpProblem, QpStatus, QpWorkspace, Side};
//! use nalgebra::{DMatrix, DVector};
//! // minimise |x - (2, 1)|^2 / 2 subject to x_0 <= 1 and x_0 + x_1 <= 1.5
//! let (h, g) = (DMatrix::identity(2, 2), DVector::from_vec(vec![-2.0, -1.0]));
//! let c = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
//! let (lower, upper) = ([f64::NEG_INFINITY; 2], [1.0, f64::INFINITY]);
//! let problem = QpProblem { h: &h, g: &g, lower: &lower, upper: &upper, c: &c, d: &[1.5], e: None };
//! let mut ws = QpWorkspace::new(2, 1, 0); // n, max_rows, max_eq
//! let mut x = DVector::zeros(2);
//! let solution = ws.solve(&problem, &mut x)?;
//! assert_eq!(solution.status, QpStatus::Solved);
//! assert_eq!(x[0], 1.0); // an active bound holds exactly
//! assert!((x[1] - 0.5).abs() <= 1e-15);
//! let active: Vec<(usize, Side, f64)> = ws.active_bounds().collect();
//! assert_eq!((active[0].0, active[0].1), (0, Side::Upper));
//! assert!((active[0].2 - 0.5).abs() <= 1e-15);
//! # Ok::<(), diffik::Error>(())
//! ```
//!
//! # Accuracy
//!
//! On return with [`QpStatus::Solved`]:
//!
//! - every box bound holds exactly (`lower_j <= x_j <= upper_j` in floating
//!   point), and a bound in the active set holds with equality;
//! - every general row holds to `c_i^T x - d_i <= 1e-12 (|c_i|^T |x| + |d_i|)`
//!   ([`FEASIBILITY_TOLERANCE`]; `|c_i|^T |x|` is the rounding scale of the
//!   product itself), and every equality row to
//!   `|e_k^T x - f_k| <= 1e-12 (|e_k|^T |x| + |f_k|)` — except an equality
//!   row that depends on the others (more equality rows and fixed variables
//!   than `n`, or a rank-deficient `E`): it is left out of the active set
//!   when it holds to [`DEPENDENT_EQUALITY_TOLERANCE`] (`1e-9`, same measure)
//!   at the point the others determine, and the problem is
//!   [`QpStatus::Infeasible`] otherwise;
//! - the multipliers are dual feasible (`>= 0` on inequalities) and
//!   complementary (non-zero only on active constraints, which hold with
//!   equality to the bound above), and `x` is stationary,
//!   `H x + g + A^T lambda = 0`, to the rounding of an equality-constrained
//!   solve refined twice (two steps of iterative refinement through the
//!   factorisation). The tests assert `1e-9` componentwise relative to
//!   `|H| |x| + |g| + |A^T| |lambda|`; on their random problems (condition
//!   of `H` up to `1e6`) the largest seen is `3e-16`.
//!
//! A constraint whose normal lies within a relative `1e-10` of the span of
//! the active normals (in the metric of `H^-1`) is treated as dependent:
//! duplicates and redundant rows are harmless, a conflicting one makes the
//! problem [`QpStatus::Infeasible`]. An inactive constraint counts as
//! violated when it is off by more than `1e-13` in the measure above, so a
//! problem infeasible by less than that may be solved to within
//! [`FEASIBILITY_TOLERANCE`] instead.
//!
//! # Scaling
//!
//! Each row of `C` (with its `d_i`) and of `E` (with its `f_k`) and the
//! objective are scaled internally by exact powers of two (the largest entry
//! of a row, resp. of `diag H`, brought near 1): scaling any of them by a
//! power of two changes `x` by not one bit (barring subnormal numbers), and
//! data of any magnitude is fine as long as the unconstrained minimum
//! `-H^-1 g` is representable (when it overflows the result is
//! [`QpStatus::IterationLimit`] with the point of the box nearest the
//! origin).
//!
//! # Multipliers
//!
//! With `A x <= b` stacking the general rows `C`, the upper bounds `x_j <=
//! upper_j` (row `e_j`) and the lower bounds `-x_j <= -lower_j` (row
//! `-e_j`), the multipliers `lambda >= 0` of [`QpWorkspace::active_rows`] and
//! [`QpWorkspace::active_bounds`] and the equality multipliers `mu` of
//! [`QpWorkspace::active_equalities`] satisfy
//! `H x + g + A^T lambda + E^T mu = 0`.

mod engine;
mod view;

use nalgebra::{DMatrix, DVector};

use crate::dense::cholesky::cholesky_in_place;
use crate::dense::scale::pow2_near;
use crate::error::{check_finite, readable, Error, Result};
use engine::Engine;
use view::{decode, Con, View};

/// The relative bound of every general and equality row on return with
/// [`QpStatus::Solved`] (see the [module](self) documentation).
pub const FEASIBILITY_TOLERANCE: f64 = engine::FEAS_TOL;

/// The relative bound of an equality row left out as dependent on the
/// others (see the [module](self) documentation).
pub const DEPENDENT_EQUALITY_TOLERANCE: f64 = engine::DEPENDENT_EQ_TOL;

/// How a solve ended. Input errors are `Err`, never a status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// The minimiser, to the bounds of the module documentation.
    Solved,
    /// No `x` satisfies the constraints (in elastic mode: the box and the
    /// equalities). `x` is the last iterate, clamped into the box.
    Infeasible,
    /// The iteration cap `10 (n + m + 2n + p) + 50` was reached, the final
    /// accuracy check failed, or the iteration overflowed; `x` is the last
    /// finite iterate, clamped into the box, but not optimal.
    IterationLimit,
}

/// Which side of a box bound is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// `x_j = lower_j`.
    Lower,
    /// `x_j = upper_j`.
    Upper,
}

/// The outcome of a solve; `x` itself is written into the caller's vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSolution {
    /// How the solve ended.
    pub status: QpStatus,
    /// Constraint additions and removals (each counts one).
    pub iterations: usize,
    /// `1/2 x^T H x + g^T x` at the returned `x`; in elastic mode plus the
    /// penalty `rho |s|^2` of the slacks `s_i = max(0, c_i^T x - d_i)`.
    pub objective: f64,
    /// `max(0, max_i (c_i^T x - d_i), max_k |e_k^T x - f_k|)` at the
    /// returned `x` (the box always holds). In elastic mode this is the
    /// largest slack, the violation of the softened rows.
    pub max_violation: f64,
}

/// A quadratic program, borrowed. Shapes: `h` is `n x n` (symmetric positive
/// definite; only its lower triangle is read), `g`, `lower` and `upper` have
/// `n` entries, `c` is `m x n` with `m <= max_rows` (it may have no rows, and
/// then any number of columns) and `d` has `m`; `e = Some((E, f))` with `E`
/// `p x n`, `p <= max_eq`, and `f` of length `p`. Everything must be finite
/// except the bounds, which may be infinite on their own side (`lower_j =
/// -inf`, `upper_j = +inf`), with `lower_j <= upper_j`.
#[derive(Debug, Clone, Copy)]
pub struct QpProblem<'a> {
    /// `H`, `n x n`.
    pub h: &'a DMatrix<f64>,
    /// `g`, `n`.
    pub g: &'a DVector<f64>,
    /// Lower bounds, `n`; `-inf` for none.
    pub lower: &'a [f64],
    /// Upper bounds, `n`; `+inf` for none.
    pub upper: &'a [f64],
    /// General rows `C`, `m x n`.
    pub c: &'a DMatrix<f64>,
    /// Right-hand sides `d`, `m`.
    pub d: &'a [f64],
    /// Optional equality rows `(E, f)`, `p x n` and `p`.
    pub e: Option<(&'a DMatrix<f64>, &'a [f64])>,
}

/// Preallocated buffers for problems of `n` variables, at most `max_rows`
/// general rows and `max_eq` equality rows. [`QpWorkspace::solve`] and
/// [`QpWorkspace::solve_elastic`] do not allocate (except to build an
/// `Error`). It holds two `(n + max_rows)^2` matrices, sized for the elastic
/// mode's slacks: 160 KB for `n = 7`, `max_rows = 93`.
#[derive(Debug, Clone)]
pub struct QpWorkspace {
    n: usize,
    max_eq: usize,
    l: DMatrix<f64>,
    engine: Engine,
    scales: Scales,
    /// `m` of the last solve, to decode the active set.
    last_m: usize,
}

/// Exact power-of-two scales of the last solve: each row of `C` with its
/// `d_i` and each row of `E` with its `f_k` brought near unit size, and the
/// objective near unit curvature, so that no sum of squares in the
/// iteration overflows or underflows. The multipliers are reported unscaled.
#[derive(Debug, Clone)]
struct Scales {
    row: Vec<f64>,
    eq: Vec<f64>,
    h: f64,
}

impl Scales {
    fn compute(&mut self, p: &QpProblem, m: usize, pe: usize) {
        // 2^-900 |d_i| keeps the scaled right-hand side finite for a row of tiny entries
        let tiny = 2f64.powi(-900);
        for (i, sc) in self.row[..m].iter_mut().enumerate() {
            let amax = p.c.row(i).iter().fold(tiny * p.d[i].abs(), |a, b| a.max(b.abs()));
            *sc = 1.0 / pow2_near(amax);
        }
        if let Some((e, f)) = p.e {
            for (k, sc) in self.eq[..pe].iter_mut().enumerate() {
                let amax = e.row(k).iter().fold(tiny * f[k].abs(), |a, b| a.max(b.abs()));
                *sc = 1.0 / pow2_near(amax);
            }
        }
        let hmax = p.h.diagonal().iter().fold(0.0_f64, |a, b| a.max(*b));
        self.h = 1.0 / pow2_near(hmax);
    }
}

impl QpWorkspace {
    /// A workspace for `n` variables, at most `max_rows` rows of `C` and at
    /// most `max_eq` rows of `E`.
    pub fn new(n: usize, max_rows: usize, max_eq: usize) -> Self {
        let scales = Scales { row: vec![1.0; max_rows], eq: vec![1.0; max_eq], h: 1.0 };
        QpWorkspace { n, max_eq, l: DMatrix::zeros(n, n), engine: Engine::new(n, max_rows), scales, last_m: 0 }
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Solves `p`, writing the minimiser into `x` (`n` entries). Errors only
    /// for bad input: wrong sizes, NaN or infinity in `H`, `g`, `C`, `d`,
    /// `E`, `f`, NaN bounds, `lower > upper`, or an `H` that is not positive
    /// definite to working precision. Never panics.
    pub fn solve(&mut self, p: &QpProblem, x: &mut DVector<f64>) -> Result<QpSolution> {
        self.run(p, None, x, None)
    }

    /// The least-violating fallback for rows that conflict: solves
    ///
    /// ```text
    /// minimise    1/2 x^T H x + g^T x + rho |s|^2
    /// subject to  lower <= x <= upper,  C x <= d + s,  E x = f
    /// ```
    ///
    /// (`s >= 0` holds at the optimum by itself, `s_i = max(0, c_i^T x -
    /// d_i)`). The box and the equalities stay hard: the result is
    /// [`QpStatus::Infeasible`] only when they conflict. The largest slack is
    /// [`QpSolution::max_violation`], and the multiplier of row `i` is
    /// `2 rho s_i`. `rho` must be positive and finite; as `rho` grows the
    /// solution tends to the hard one (when that exists) with
    /// `|s| = O(|lambda| / rho)`. The tests cover `rho / max(diag H)` up to
    /// `1e12`; near `1e16` the softened rows become dependent to working
    /// precision and the result may be `Infeasible` or `IterationLimit`.
    /// The iterate has `n + m` entries (one slack per row) and an iteration
    /// costs `O((n + m)(n + q))` for `q` active constraints; same accuracy
    /// bounds as [`QpWorkspace::solve`] on the softened rows
    /// `c_i^T x - s_i <= d_i`.
    pub fn solve_elastic(&mut self, p: &QpProblem, rho: f64, x: &mut DVector<f64>) -> Result<QpSolution> {
        if !(rho.is_finite() && rho > 0.0) {
            return Err(Error::invalid(
                "rho",
                format!("the penalty of the slacks must be positive and finite, got {}", readable(rho)),
            ));
        }
        self.run(p, Some(rho), x, None)
    }

    /// The active box bounds after the last solve: `(variable, side,
    /// multiplier >= 0)`. A fixed variable (`lower == upper`) is reported on
    /// the side its multiplier's sign selects.
    pub fn active_bounds(&self) -> impl Iterator<Item = (usize, Side, f64)> + '_ {
        let (m, n, q_eq, hs) = (self.last_m, self.n, self.engine.q_eq, self.scales.h);
        self.active().map(move |(pos, id, u)| (pos, id, u / hs)).filter_map(move |(pos, id, u)| {
            match decode(id, m, n) {
                Con::Lower(j) if pos < q_eq => Some(if u >= 0.0 { (j, Side::Lower, u) } else { (j, Side::Upper, -u) }),
                Con::Lower(j) => Some((j, Side::Lower, u.max(0.0))),
                Con::Upper(j) => Some((j, Side::Upper, u.max(0.0))),
                _ => None,
            }
        })
    }

    /// The active rows of `C` after the last solve: `(row, multiplier >= 0)`.
    pub fn active_rows(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (m, n, sc) = (self.last_m, self.n, &self.scales);
        self.active().filter_map(move |(_, id, u)| match decode(id, m, n) {
            Con::Row(i) => Some((i, (u * sc.row[i] / sc.h).max(0.0))),
            _ => None,
        })
    }

    /// The rows of `E` in the active set after the last solve, with their
    /// multipliers `mu` (any sign). A row left out was dependent on the
    /// others (and consistent with them); its multiplier is 0.
    pub fn active_equalities(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (m, n, sc) = (self.last_m, self.n, &self.scales);
        self.active().filter_map(move |(_, id, u)| match decode(id, m, n) {
            Con::Eq(k) => Some((k, -u * sc.eq[k] / sc.h)),
            _ => None,
        })
    }

    fn active(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let q = self.engine.q;
        self.engine.active.iter().zip(&self.engine.u).take(q).enumerate().map(|(pos, (&id, &u))| (pos, id, u))
    }

    /// The solve (elastic with penalty `rho` when given), with the iteration
    /// cap `max_iter` when given (tests).
    fn run(
        &mut self,
        p: &QpProblem,
        rho: Option<f64>,
        x: &mut DVector<f64>,
        max_iter: Option<usize>,
    ) -> Result<QpSolution> {
        let (m, pe) = self.validate(p, x)?;
        self.scales.compute(p, m, pe);
        self.l.copy_from(p.h);
        self.l *= self.scales.h;
        if !cholesky_in_place(&mut self.l) {
            return Err(Error::invalid(
                "H",
                format!(
                    "the {n} x {n} Hessian is not positive definite to working precision (a Cholesky pivot fell \
                     below n eps max(diag H)); add damping, e.g. H + 1e-6 max(diag H) I",
                    n = self.n
                ),
            ));
        }
        let view = view(p, &self.scales, m, pe, rho);
        self.last_m = m;
        let max_iter = max_iter.unwrap_or(10 * (3 * self.n + m + pe) + 50);
        let mut status = if self.n == 0 {
            self.engine.q = 0;
            self.engine.q_eq = 0;
            let feasible = p.d.iter().all(|&di| di >= 0.0) && view.f.iter().all(|&fk| fk == 0.0);
            (if feasible || rho.is_some() { QpStatus::Solved } else { QpStatus::Infeasible }, 0)
        } else {
            self.engine.start(&view, &self.l);
            self.engine.run(&view, max_iter)
        };
        if !self.engine.y[..self.n].iter().all(|v| v.is_finite()) {
            // overflow on extreme data: the point of the box nearest the origin instead
            self.engine.y[..self.n].fill(0.0);
            status.0 = QpStatus::IterationLimit;
        }
        self.engine.clamp(&view);
        x.as_mut_slice().copy_from_slice(&self.engine.y[..self.n]);
        let mut objective = view.objective(x.as_slice());
        let mut max_violation = 0.0_f64;
        for i in 0..m {
            let s = view.row_residual(i, x.as_slice());
            max_violation = max_violation.max(s);
            if let Some(rho) = rho {
                objective += rho * s.max(0.0).powi(2);
            }
        }
        for k in 0..pe {
            max_violation = max_violation.max(view.eq_residual(k, x.as_slice()).abs());
        }
        Ok(QpSolution { status: status.0, iterations: status.1, objective, max_violation })
    }

    /// Sizes, finiteness and bound order; returns `(m, p)`.
    fn validate(&self, p: &QpProblem, x: &DVector<f64>) -> Result<(usize, usize)> {
        let n = self.n;
        let size = |what: &str, expected: usize, got: usize| {
            if expected == got {
                Ok(())
            } else {
                Err(Error::SizeMismatch { what: what.to_string(), expected, got })
            }
        };
        size("rows of H (the workspace's n)", n, p.h.nrows())?;
        size("columns of H (the workspace's n)", n, p.h.ncols())?;
        size("entries of g", n, p.g.len())?;
        size("lower bounds", n, p.lower.len())?;
        size("upper bounds", n, p.upper.len())?;
        size("entries of x", n, x.len())?;
        let m = p.c.nrows();
        if m > 0 {
            size("columns of C", n, p.c.ncols())?;
        }
        if m > self.engine.max_rows {
            return Err(Error::invalid(
                "C",
                format!(
                    "{m} rows, but the workspace holds at most {}; make it with QpWorkspace::new(n, max_rows, \
                     max_eq) and max_rows >= {m}",
                    self.engine.max_rows
                ),
            ));
        }
        size("entries of d (one per row of C)", m, p.d.len())?;
        check_finite("H (column-major)", p.h.as_slice())?;
        check_finite("g", p.g.as_slice())?;
        if m > 0 {
            check_finite("C (column-major)", p.c.as_slice())?;
        }
        check_finite("d", p.d)?;
        for (j, (&lo, &hi)) in p.lower.iter().zip(p.upper).enumerate() {
            if lo.is_nan() || hi.is_nan() {
                return Err(Error::invalid(
                    "bounds",
                    format!(
                        "lower[{j}] = {}, upper[{j}] = {}: use -inf / +inf for no bound",
                        readable(lo),
                        readable(hi)
                    ),
                ));
            }
            if lo == f64::INFINITY || hi == f64::NEG_INFINITY {
                return Err(Error::invalid(
                    "bounds",
                    format!(
                        "lower[{j}] = {}, upper[{j}] = {}: a lower bound of +inf or an upper bound of -inf admits \
                         no x; use -inf / +inf for no bound",
                        readable(lo),
                        readable(hi)
                    ),
                ));
            }
            if lo > hi {
                return Err(Error::invalid(
                    "bounds",
                    format!(
                        "lower[{j}] = {} > upper[{j}] = {}: every lower bound must be at most its upper bound \
                         (swap them?)",
                        readable(lo),
                        readable(hi)
                    ),
                ));
            }
        }
        let pe = match p.e {
            None => 0,
            Some((e, f)) => {
                let pe = e.nrows();
                if pe > self.max_eq {
                    return Err(Error::invalid(
                        "E",
                        format!(
                            "{pe} equality rows, but the workspace holds at most {}; make it with \
                             QpWorkspace::new(n, max_rows, max_eq) and max_eq >= {pe}",
                            self.max_eq
                        ),
                    ));
                }
                if pe > 0 {
                    size("columns of E", n, e.ncols())?;
                    check_finite("E (column-major)", e.as_slice())?;
                }
                size("entries of f (one per row of E)", pe, f.len())?;
                check_finite("f", f)?;
                pe
            }
        };
        Ok((m, pe))
    }
}

/// The engine's view of a validated problem with `m` general and `pe`
/// equality rows, scaled by `scales` (elastic with penalty `rho` when given).
fn view<'a>(p: &QpProblem<'a>, scales: &'a Scales, m: usize, pe: usize, rho: Option<f64>) -> View<'a> {
    let (e, f): (&[f64], &[f64]) = match p.e {
        Some((e, f)) if pe > 0 => (e.as_slice(), f),
        _ => (&[], &[]),
    };
    View {
        n: p.g.len(),
        m,
        p: pe,
        h: p.h.as_slice(),
        g: p.g.as_slice(),
        lower: p.lower,
        upper: p.upper,
        c: if m > 0 { p.c.as_slice() } else { &[] },
        d: p.d,
        e,
        f,
        slack_curvature: rho.map(|rho| 2.0 * rho * scales.h),
        row_scale: &scales.row[..m],
        eq_scale: &scales.eq[..pe],
        h_scale: scales.h,
    }
}

#[cfg(test)]
mod tests;
