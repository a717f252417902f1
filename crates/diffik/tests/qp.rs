//! The dense QP solver against clarabel (an interior-point solver run to
//! tight tolerances), and its KKT conditions checked directly on its answer:
//! random feasible problems (SPD Hessians of condition up to 1e6, boxes
//! partly infinite, general rows built around a known interior point, some
//! with equality rows), random infeasible ones, degenerate ones, the elastic
//! mode, and bad input.
//!
//! The number of random cases per test is `DIFFIK_PROPTEST_CASES` (default
//! 300; CI runs 2000).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::needless_range_loop)]

mod common;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT, ZeroConeT,
};
use common::Rng;
use diffik::qp::{
    QpProblem, QpSolution, QpStatus, QpWorkspace, Side, DEPENDENT_EQUALITY_TOLERANCE, FEASIBILITY_TOLERANCE,
};
use diffik::Error;
use nalgebra::{DMatrix, DVector};

fn cases() -> usize {
    std::env::var("DIFFIK_PROPTEST_CASES").ok().and_then(|s| s.trim().parse().ok()).filter(|&n| n > 0).unwrap_or(300)
}

/// Stationarity, relative to `|H| |x| + |g| + |A^T| |lambda|` componentwise.
const STATIONARITY_TOL: f64 = 1e-9;
/// Objective agreement with clarabel, relative to `max(|f|, 1/2 |x^T H x|, |g^T x|)`.
const OBJECTIVE_TOL: f64 = 1e-9;
/// `|x - x_clarabel|_H` relative to `sqrt(max(|f|, ...)) + (1 + |x|) sqrt(max |H|)`:
/// clarabel's x is an interior-point iterate, accurate to about the square
/// root of its gap tolerance in the directions where the objective is flat.
const X_TOL: f64 = 1e-6;
/// clarabel's absolute gap tolerance (its relative one is `1e-12`).
const CLARABEL_GAP_ABS: f64 = 1e-12;

// ---------------------------------------------------------------- problems

/// An owned QP.
#[derive(Debug, Clone)]
struct Qp {
    h: DMatrix<f64>,
    g: DVector<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    c: DMatrix<f64>,
    d: Vec<f64>,
    e: Option<(DMatrix<f64>, Vec<f64>)>,
}

impl Qp {
    fn n(&self) -> usize {
        self.g.len()
    }

    fn view(&self) -> QpProblem<'_> {
        QpProblem {
            h: &self.h,
            g: &self.g,
            lower: &self.lower,
            upper: &self.upper,
            c: &self.c,
            d: &self.d,
            e: self.e.as_ref().map(|(e, f)| (e, f.as_slice())),
        }
    }

    fn unconstrained(h: DMatrix<f64>, g: DVector<f64>) -> Self {
        let n = g.len();
        Qp {
            h,
            g,
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            c: DMatrix::zeros(0, n),
            d: vec![],
            e: None,
        }
    }

    fn objective(&self, x: &DVector<f64>) -> f64 {
        0.5 * x.dot(&(&self.h * x)) + self.g.dot(x)
    }

    fn solve(&self) -> (QpSolution, DVector<f64>, QpWorkspace) {
        let mut ws = self.workspace();
        let mut x = DVector::zeros(self.n());
        let sol = ws.solve(&self.view(), &mut x).unwrap();
        (sol, x, ws)
    }

    fn workspace(&self) -> QpWorkspace {
        QpWorkspace::new(self.n(), self.c.nrows(), self.e.as_ref().map_or(0, |(e, _)| e.nrows()))
    }
}

trait RngExt {
    fn normal(&mut self) -> f64;
    fn int(&mut self, lo: usize, hi: usize) -> usize;
    fn chance(&mut self, p: f64) -> bool;
    fn gaussian(&mut self, r: usize, c: usize) -> DMatrix<f64>;
}

impl RngExt for Rng {
    fn normal(&mut self) -> f64 {
        let u1 = self.unit().max(1e-300);
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Uniform in `lo..=hi`.
    fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as usize
    }

    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    fn gaussian(&mut self, r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.normal())
    }
}

/// `Q diag(s) Q^T` with eigenvalues log-spread over `[scale / cond, scale]`,
/// exactly symmetric.
fn random_spd(rng: &mut Rng, n: usize, cond: f64, scale: f64) -> DMatrix<f64> {
    let q = rng.gaussian(n, n).qr().q();
    let s = DVector::from_fn(n, |i, _| {
        let t = if n == 1 { rng.unit() } else { i as f64 / (n - 1) as f64 };
        scale * cond.powf(-t)
    });
    let h = &q * DMatrix::from_diagonal(&s) * q.transpose();
    DMatrix::from_fn(n, n, |r, c| if r >= c { h[(r, c)] } else { h[(c, r)] })
}

/// A random feasible QP built around the interior point `x0` (returned):
/// rows `c_i x <= c_i x0 + slack` (slack sometimes zero), bounds around `x0`
/// (some infinite, some fixed at `x0`), equality rows through `x0` when
/// `with_eq`, and a gradient that puts the unconstrained minimum well
/// outside, so that many constraints are active.
fn random_feasible(rng: &mut Rng, n: usize, with_eq: bool) -> (Qp, DVector<f64>) {
    let cond = 10f64.powf(rng.uniform(0.0, 6.0));
    let scale = 10f64.powf(rng.uniform(-1.0, 1.0));
    let h = random_spd(rng, n, cond, scale);
    let x0 = DVector::from_fn(n, |_, _| rng.uniform(-1.0, 1.0));
    let g = DVector::from_fn(n, |_, _| 3.0 * scale * rng.normal());
    let mut lower = vec![f64::NEG_INFINITY; n];
    let mut upper = vec![f64::INFINITY; n];
    for j in 0..n {
        if rng.chance(0.05) {
            lower[j] = x0[j];
            upper[j] = x0[j];
            continue;
        }
        if rng.chance(0.7) {
            lower[j] = x0[j] - rng.uniform(0.0, 1.0);
        }
        if rng.chance(0.7) {
            upper[j] = x0[j] + rng.uniform(0.0, 1.0);
        }
    }
    let m = rng.int(0, 3 * n);
    let c = DMatrix::from_fn(m, n, |_, _| rng.normal());
    let d: Vec<f64> = (0..m)
        .map(|i| {
            let cx = c.row(i).dot(&x0.transpose());
            if rng.chance(0.1) {
                cx
            } else {
                cx + rng.uniform(0.0, 1.0) * c.row(i).norm()
            }
        })
        .collect();
    let e = (with_eq && n > 1).then(|| {
        let p = rng.int(1, (n - 1).min(3));
        let e = rng.gaussian(p, n);
        let f: Vec<f64> = (0..p).map(|k| e.row(k).dot(&x0.transpose())).collect();
        (e, f)
    });
    (Qp { h, g, lower, upper, c, d, e }, x0)
}

// ---------------------------------------------------------------- clarabel

/// clarabel's answer: `(status, x, objective)`.
fn clarabel(qp: &Qp) -> (SolverStatus, Vec<f64>, f64) {
    let n = qp.n();
    let triu: Vec<Vec<f64>> =
        (0..n).map(|r| (0..n).map(|c| if c >= r { qp.h[(r, c)] } else { 0.0 }).collect()).collect();
    let p = CscMatrix::from(&triu);
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b = Vec::new();
    let unit = |j: usize, s: f64| (0..n).map(|k| if k == j { s } else { 0.0 }).collect::<Vec<f64>>();
    // zero cone: equality rows and fixed variables
    if let Some((e, f)) = &qp.e {
        for k in 0..e.nrows() {
            rows.push(e.row(k).iter().copied().collect());
            b.push(f[k]);
        }
    }
    for j in 0..n {
        if qp.lower[j] == qp.upper[j] {
            rows.push(unit(j, 1.0));
            b.push(qp.lower[j]);
        }
    }
    let zeros = rows.len();
    for i in 0..qp.c.nrows() {
        rows.push(qp.c.row(i).iter().copied().collect());
        b.push(qp.d[i]);
    }
    for j in 0..n {
        if qp.lower[j] == qp.upper[j] {
            continue;
        }
        if qp.upper[j].is_finite() {
            rows.push(unit(j, 1.0));
            b.push(qp.upper[j]);
        }
        if qp.lower[j].is_finite() {
            rows.push(unit(j, -1.0));
            b.push(-qp.lower[j]);
        }
    }
    let nonneg = rows.len() - zeros;
    let a = if rows.is_empty() { CscMatrix::zeros((0, n)) } else { CscMatrix::from(&rows) };
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if zeros > 0 {
        cones.push(ZeroConeT(zeros));
    }
    if nonneg > 0 {
        cones.push(NonnegativeConeT(nonneg));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(400)
        .tol_gap_abs(CLARABEL_GAP_ABS)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .tol_ktratio(1e-10)
        .build()
        .unwrap();
    let q: Vec<f64> = qp.g.iter().copied().collect();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    (solver.solution.status, solver.solution.x.clone(), solver.solution.obj_val)
}

// ---------------------------------------------------------------- checks

/// Bounds and rows as the module documentation states them, and exact
/// active bounds.
fn assert_feasible(qp: &Qp, x: &DVector<f64>, ws: &QpWorkspace, what: &str) {
    assert!(x.iter().all(|v| v.is_finite()), "{what}: x {x}");
    for j in 0..qp.n() {
        assert!(qp.lower[j] <= x[j] && x[j] <= qp.upper[j], "{what}: x[{j}] = {} outside the box", x[j]);
    }
    for (j, side, _) in ws.active_bounds() {
        let b = if side == Side::Lower { qp.lower[j] } else { qp.upper[j] };
        assert_eq!(x[j], b, "{what}: active bound {j} {side:?} not exact");
    }
    for i in 0..qp.c.nrows() {
        let (v, s) = row(&qp.c, i, x, qp.d[i]);
        assert!(v <= FEASIBILITY_TOLERANCE * s, "{what}: row {i} violated by {v:e} (scale {s:e})");
    }
    if let Some((e, f)) = &qp.e {
        for k in 0..e.nrows() {
            let (v, s) = row(e, k, x, f[k]);
            // a row left out as dependent on the others holds to the looser bound
            let tol = if ws.active_equalities().any(|(a, _)| a == k) {
                FEASIBILITY_TOLERANCE
            } else {
                DEPENDENT_EQUALITY_TOLERANCE
            };
            assert!(v.abs() <= tol * s, "{what}: equality {k} off by {v:e} (scale {s:e})");
        }
    }
}

/// `(c_i x - d_i, |c_i| |x| + |d_i|)`.
fn row(c: &DMatrix<f64>, i: usize, x: &DVector<f64>, d: f64) -> (f64, f64) {
    let v: f64 = (0..x.len()).map(|k| c[(i, k)] * x[k]).sum::<f64>() - d;
    let s: f64 = (0..x.len()).map(|k| (c[(i, k)] * x[k]).abs()).sum::<f64>() + d.abs();
    (v, s)
}

/// KKT conditions on our answer: stationarity, dual feasibility,
/// complementarity (the active constraints hold with equality). Returns the
/// largest relative stationarity residual.
fn assert_kkt(qp: &Qp, x: &DVector<f64>, ws: &QpWorkspace, what: &str) -> f64 {
    let n = qp.n();
    let hx = &qp.h * x;
    let mut r = &hx + &qp.g;
    let mut scale =
        DVector::from_fn(n, |i, _| (0..n).map(|k| (qp.h[(i, k)] * x[k]).abs()).sum::<f64>() + qp.g[i].abs());
    for (j, side, lambda) in ws.active_bounds() {
        assert!(lambda >= 0.0, "{what}: bound multiplier {lambda}");
        r[j] += if side == Side::Upper { lambda } else { -lambda };
        scale[j] += lambda;
    }
    for (i, lambda) in ws.active_rows() {
        assert!(lambda >= 0.0, "{what}: row multiplier {lambda}");
        let (v, s) = row(&qp.c, i, x, qp.d[i]);
        assert!(v.abs() <= FEASIBILITY_TOLERANCE * s, "{what}: active row {i} off its bound by {v:e}");
        for k in 0..n {
            r[k] += lambda * qp.c[(i, k)];
            scale[k] += (lambda * qp.c[(i, k)]).abs();
        }
    }
    if let Some((e, _)) = &qp.e {
        for (k, mu) in ws.active_equalities() {
            for j in 0..n {
                r[j] += mu * e[(k, j)];
                scale[j] += (mu * e[(k, j)]).abs();
            }
        }
    }
    let worst = (0..n).map(|i| r[i].abs() / scale[i].max(f64::MIN_POSITIVE)).fold(0.0, f64::max);
    assert!(worst <= STATIONARITY_TOL, "{what}: stationarity residual {worst:e} relative\nr {r}\nscale {scale}");
    worst
}

/// Our answer against clarabel's: objective, `x`, and that clarabel agrees
/// the problem is feasible.
fn compare(qp: &Qp, what: &str) -> (f64, f64, f64) {
    let (sol, x, ws) = qp.solve();
    assert_eq!(sol.status, QpStatus::Solved, "{what}: {sol:?}\n{qp:?}");
    assert_feasible(qp, &x, &ws, what);
    let kkt = assert_kkt(qp, &x, &ws, what);
    let f = qp.objective(&x);
    let fscale = f.abs().max(0.5 * x.dot(&(&qp.h * &x)).abs()).max(qp.g.dot(&x).abs());
    // the rounding scale of evaluating the objective: 1/2 |x|^T |H| |x| + |g|^T |x|
    let (xa, ha) = (x.abs(), qp.h.abs());
    let eval_scale = 0.5 * xa.dot(&(&ha * &xa)) + qp.g.abs().dot(&xa);
    assert!((sol.objective - f).abs() <= 1e-13 * eval_scale, "{what}: objective {} vs {f}", sol.objective);
    let (status, xc, fc) = clarabel(qp);
    if status != SolverStatus::Solved {
        // clarabel short of its tight tolerances (counted by the caller); ours is checked above
        assert!(
            matches!(
                status,
                SolverStatus::AlmostSolved | SolverStatus::InsufficientProgress | SolverStatus::MaxIterations
            ),
            "{what}: clarabel says {status:?}"
        );
        return (kkt, f64::NAN, f64::NAN);
    }
    // clarabel's duality gap is within 1e-12 absolute (its tolerance), besides the relative one
    let df = ((f - fc).abs() - CLARABEL_GAP_ABS).max(0.0) / fscale.max(f64::MIN_POSITIVE);
    assert!(df <= OBJECTIVE_TOL, "{what}: objective {f} vs clarabel {fc} ({df:e} relative)\n{qp:?}");
    // ours is optimal to rounding, so f(xc) >= f - tol and |x - xc|_H^2 ~ 2 (f(xc) - f)
    let xc = DVector::from_vec(xc);
    let dx = &x - &xc;
    let h_dist = dx.dot(&(&qp.h * &dx)).abs().sqrt();
    let xscale = 1.0 + x.amax();
    let dx = h_dist / (fscale.sqrt() + xscale * qp.h.amax().sqrt());
    assert!(dx <= X_TOL, "{what}: |x - x_clarabel|_H = {h_dist:e} ({dx:e} relative)\nours {x}\nclarabel {xc}");
    (kkt, df, dx)
}

// ---------------------------------------------------------------- tests

#[test]
fn random_feasible_problems_agree_with_clarabel() {
    let mut rng = Rng::new(common::SEED);
    let (mut worst_kkt, mut worst_f, mut worst_x) = (0.0_f64, 0.0_f64, 0.0_f64);
    let (mut active, mut unsolved) = (0, 0);
    for case in 0..cases() {
        let n = rng.int(1, 12);
        let with_eq = case % 3 == 0;
        let (qp, _) = random_feasible(&mut rng, n, with_eq);
        let (kkt, df, dx) = compare(&qp, &format!("case {case} (n {n})"));
        worst_kkt = worst_kkt.max(kkt);
        if df.is_nan() {
            unsolved += 1;
        } else {
            worst_f = worst_f.max(df);
            worst_x = worst_x.max(dx);
        }
        let (_, _, ws) = qp.solve();
        active += ws.active_bounds().count() + ws.active_rows().count();
    }
    eprintln!(
        "worst stationarity {worst_kkt:e}, worst objective difference {worst_f:e}, worst x distance {worst_x:e}, \
         {active} active in all, clarabel short of its tolerances on {unsolved}"
    );
    assert!(active > cases(), "the problems should have active constraints");
    assert!(unsolved <= cases() / 50, "clarabel solved too few: {unsolved} of {}", cases());
}

#[test]
fn random_infeasible_problems_are_infeasible_for_both() {
    let mut rng = Rng::new(common::SEED ^ 0x1);
    for case in 0..cases() {
        let n = rng.int(1, 12);
        let (mut qp, _) = random_feasible(&mut rng, n, case % 4 == 0);
        let a = DVector::from_fn(n, |_, _| rng.normal());
        // a x <= -1 and -a x <= -1, or a row that no point of a finite box meets
        let extra: Vec<(DVector<f64>, f64)> = if case % 2 == 0 {
            vec![(a.clone(), -rng.uniform(0.1, 2.0)), (-a.clone(), -rng.uniform(0.1, 2.0))]
        } else {
            for j in 0..n {
                qp.lower[j] = qp.lower[j].max(-2.0);
                qp.upper[j] = qp.upper[j].min(2.0);
                if qp.lower[j] > qp.upper[j] {
                    (qp.lower[j], qp.upper[j]) = (-2.0, 2.0);
                }
            }
            let min: f64 = (0..n).map(|j| (a[j] * qp.lower[j]).min(a[j] * qp.upper[j])).sum();
            vec![(a.clone(), min - rng.uniform(0.01, 1.0) * a.norm())]
        };
        let m = qp.c.nrows();
        let mut c = qp.c.clone().resize_vertically(m + extra.len(), 0.0);
        for (k, (row, d)) in extra.iter().enumerate() {
            c.row_mut(m + k).copy_from(&row.transpose());
            qp.d.push(*d);
        }
        qp.c = c;
        // the extra rows go anywhere among the others
        let what = format!("case {case} (n {n})");
        let (sol, x, _) = qp.solve();
        assert_eq!(sol.status, QpStatus::Infeasible, "{what}: {sol:?}\n{qp:?}");
        assert!(x.iter().all(|v| v.is_finite()));
        for j in 0..n {
            assert!(qp.lower[j] <= x[j] && x[j] <= qp.upper[j], "{what}: infeasible x outside the box");
        }
        let (status, _, _) = clarabel(&qp);
        assert!(
            matches!(status, SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible),
            "{what}: clarabel says {status:?}"
        );
    }
}

#[test]
fn degenerate_problems() {
    let mut rng = Rng::new(common::SEED ^ 0x2);
    for case in 0..cases().div_ceil(10) {
        let n = rng.int(1, 8);
        let (base, _) = random_feasible(&mut rng, n, false);
        let what = |s: &str| format!("case {case} (n {n}): {s}");
        // duplicate rows and positive multiples of rows
        let mut qp = base.clone();
        let m = qp.c.nrows();
        if m > 0 {
            let mut c = qp.c.clone().resize_vertically(2 * m, 0.0);
            for i in 0..m {
                let k = if i % 2 == 0 { 1.0 } else { 3.5 };
                c.row_mut(m + i).copy_from(&(qp.c.row(i) * k));
                qp.d.push(qp.d[i] * k);
            }
            qp.c = c;
            compare(&qp, &what("duplicate rows"));
        }
        // redundant rows: far from the feasible set, and pairs making an equality
        let mut qp = base.clone();
        let m = qp.c.nrows();
        let mut c = qp.c.clone().resize_vertically(m + 3, 0.0);
        let a = DVector::from_fn(n, |_, _| rng.normal());
        c.row_mut(m).copy_from(&a.transpose());
        qp.d.push(1e6);
        // a x = t as two opposite rows, through a point of the box
        let mut qp2 = Qp::unconstrained(base.h.clone(), base.g.clone());
        qp2.lower.clone_from(&base.lower);
        qp2.upper.clone_from(&base.upper);
        let xin = DVector::from_fn(n, |j, _| {
            if qp2.lower[j].is_finite() {
                qp2.lower[j]
            } else if qp2.upper[j].is_finite() {
                qp2.upper[j]
            } else {
                0.0
            }
        });
        let pair = DMatrix::from_fn(2, n, |r, k| if r == 0 { a[k] } else { -a[k] });
        let at = a.dot(&xin);
        qp2.c = pair;
        qp2.d = vec![at, -at];
        compare(&qp2, &what("equality as two rows"));
        c.row_mut(m + 1).copy_from(&DVector::zeros(n).transpose());
        qp.d.push(0.0);
        c.row_mut(m + 2).copy_from(&DVector::zeros(n).transpose());
        qp.d.push(0.5);
        qp.c = c;
        compare(&qp, &what("redundant and zero rows with d >= 0"));
        // a zero row with d < 0
        let mut qp = base.clone();
        let m = qp.c.nrows();
        qp.c = qp.c.clone().resize_vertically(m + 1, 0.0);
        qp.d.push(-1e-3);
        let (sol, _, _) = qp.solve();
        assert_eq!(sol.status, QpStatus::Infeasible, "{}", what("zero row, d < 0"));
        // every variable fixed, or all bounds infinite
        let mut qp = Qp::unconstrained(base.h.clone(), base.g.clone());
        let (sol, x, ws) = qp.solve();
        assert_eq!(sol.status, QpStatus::Solved);
        assert_eq!(sol.iterations, 0);
        assert_kkt(&qp, &x, &ws, &what("unconstrained"));
        let x_fixed: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        qp.lower.clone_from(&x_fixed);
        qp.upper.clone_from(&x_fixed);
        let (sol, x, ws) = qp.solve();
        assert_eq!(sol.status, QpStatus::Solved);
        assert_eq!(x.as_slice(), x_fixed.as_slice(), "{}", what("fixed"));
        assert_eq!(ws.active_bounds().count(), n);
        assert_kkt(&qp, &x, &ws, &what("fixed"));
        // active at every bound at once: a gradient pushing out of a finite box
        let mut qp = Qp::unconstrained(base.h.clone(), base.g.clone());
        let scale = base.h.amax();
        for j in 0..n {
            qp.lower[j] = -rng.uniform(0.1, 1.0);
            qp.upper[j] = rng.uniform(0.1, 1.0);
        }
        let side: Vec<bool> = (0..n).map(|_| rng.chance(0.5)).collect();
        // g = -H x_target + push: x_target at the chosen corner, multipliers >= 1
        let corner = DVector::from_fn(n, |j, _| if side[j] { qp.upper[j] } else { qp.lower[j] });
        let push = DVector::from_fn(n, |j, _| if side[j] { -1.0 } else { 1.0 } * scale * rng.uniform(1.0, 2.0));
        qp.g = -(&qp.h * &corner) + push;
        let (sol, x, ws) = qp.solve();
        assert_eq!(sol.status, QpStatus::Solved);
        assert_eq!(x, corner, "{}", what("corner"));
        assert_eq!(ws.active_bounds().count(), n);
        compare(&qp, &what("corner"));
    }
}

#[test]
fn small_cases_by_hand() {
    // n = 1, m = 0: the unconstrained minimum and a bound
    let h = DMatrix::from_element(1, 1, 2.0);
    let g = DVector::from_element(1, -4.0);
    let mut qp = Qp::unconstrained(h, g);
    let (sol, x, _) = qp.solve();
    assert_eq!((sol.status, x[0], sol.objective), (QpStatus::Solved, 2.0, -4.0));
    qp.upper[0] = 1.5;
    let (sol, x, ws) = qp.solve();
    assert_eq!((sol.status, x[0]), (QpStatus::Solved, 1.5));
    assert_eq!(ws.active_bounds().collect::<Vec<_>>(), vec![(0, Side::Upper, 1.0)]);
    // lower == upper on one variable of two, the other at a row
    let h = DMatrix::identity(2, 2);
    let g = DVector::from_vec(vec![-1.0, -1.0]);
    let mut qp = Qp::unconstrained(h, g);
    qp.lower[0] = 0.25;
    qp.upper[0] = 0.25;
    qp.c = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    qp.d = vec![0.75];
    let (sol, x, ws) = qp.solve();
    assert_eq!(sol.status, QpStatus::Solved);
    assert_eq!(x[0], 0.25);
    assert!((x[1] - 0.5).abs() <= 1e-15);
    assert_kkt(&qp, &x, &ws, "fixed and row");
    let rows: Vec<_> = ws.active_rows().collect();
    assert_eq!(rows.len(), 1);
    assert!((rows[0].1 - 0.5).abs() <= 1e-15);
    // the fixed variable is held from above: H x + g = -0.75 + 0.5 (the row) on it
    let (j, side, mu) = ws.active_bounds().next().unwrap();
    assert_eq!((j, side), (0, Side::Upper));
    assert!((mu - 0.25).abs() <= 1e-15, "{mu}");
}

#[test]
fn elastic_mode_on_infeasible_problems_reports_its_violation() {
    let mut rng = Rng::new(common::SEED ^ 0x3);
    for case in 0..cases().div_ceil(2) {
        let n = rng.int(1, 12);
        let (mut qp, _) = random_feasible(&mut rng, n, case % 4 == 0);
        let a = DVector::from_fn(n, |_, _| rng.normal());
        let m = qp.c.nrows();
        let mut c = qp.c.clone().resize_vertically(m + 2, 0.0);
        c.row_mut(m).copy_from(&a.transpose());
        c.row_mut(m + 1).copy_from(&(-&a).transpose());
        qp.c = c;
        qp.d.push(-rng.uniform(0.1, 2.0));
        qp.d.push(-rng.uniform(0.1, 2.0));
        let rho = 10f64.powf(rng.uniform(0.0, 12.0));
        let what = format!("case {case} (n {n}, rho {rho:e})");
        let mut ws = qp.workspace();
        let mut x = DVector::zeros(n);
        let sol = ws.solve_elastic(&qp.view(), rho, &mut x).unwrap();
        assert_eq!(sol.status, QpStatus::Solved, "{what}: {sol:?}");
        assert!(x.iter().all(|v| v.is_finite()));
        for j in 0..n {
            assert!(qp.lower[j] <= x[j] && x[j] <= qp.upper[j], "{what}: outside the box");
        }
        let actual = (0..qp.c.nrows()).map(|i| row(&qp.c, i, &x, qp.d[i]).0).fold(0.0, f64::max);
        assert!(actual > 0.0);
        assert!((sol.max_violation - actual).abs() <= 1e-14 * actual, "{what}: {} vs {actual}", sol.max_violation);
        // the multipliers of the rows are 2 rho s_i
        for (i, lambda) in ws.active_rows() {
            // s itself is known to the rounding of c_i x - d_i
            let (s, scale) = row(&qp.c, i, &x, qp.d[i]);
            let tol = 2.0 * rho * FEASIBILITY_TOLERANCE * scale + 1e-9 * lambda;
            assert!((lambda - 2.0 * rho * s.max(0.0)).abs() <= tol, "{what}: row {i}: {lambda} vs s {s}");
        }
        // the same optimum as clarabel on the problem with explicit slacks
        let (status, fc) = clarabel_elastic(&qp, rho);
        if status == SolverStatus::Solved {
            let df = (sol.objective - fc).abs() / sol.objective.abs().max(1e-9);
            assert!(df <= OBJECTIVE_TOL * 10.0, "{what}: objective {} vs clarabel {fc} ({df:e})", sol.objective);
        }
    }
}

/// clarabel on `min f(x) + rho |s|^2, C x - s <= d, box, E x = f`.
fn clarabel_elastic(qp: &Qp, rho: f64) -> (SolverStatus, f64) {
    let (n, m) = (qp.n(), qp.c.nrows());
    let mut h = DMatrix::zeros(n + m, n + m);
    h.view_mut((0, 0), (n, n)).copy_from(&qp.h);
    for i in 0..m {
        h[(n + i, n + i)] = 2.0 * rho;
    }
    let mut c = DMatrix::zeros(m, n + m);
    c.view_mut((0, 0), (m, n)).copy_from(&qp.c);
    for i in 0..m {
        c[(i, n + i)] = -1.0;
    }
    let mut lower = qp.lower.clone();
    let mut upper = qp.upper.clone();
    lower.extend(std::iter::repeat_n(f64::NEG_INFINITY, m));
    upper.extend(std::iter::repeat_n(f64::INFINITY, m));
    let e = qp.e.as_ref().map(|(e, f)| (e.clone().resize_horizontally(n + m, 0.0), f.clone()));
    let g = qp.g.clone().resize_vertically(n + m, 0.0);
    let aug = Qp { h, g, lower, upper, c, d: qp.d.clone(), e };
    let (status, _, f) = clarabel(&aug);
    (status, f)
}

#[test]
fn elastic_mode_with_large_rho_agrees_with_the_hard_solve() {
    let mut rng = Rng::new(common::SEED ^ 0x4);
    for case in 0..cases().div_ceil(2) {
        let n = rng.int(1, 12);
        let (qp, _) = random_feasible(&mut rng, n, case % 3 == 0);
        let what = format!("case {case} (n {n})");
        let (hard, xh, ws_hard) = qp.solve();
        assert_eq!(hard.status, QpStatus::Solved, "{what}: {hard:?}\n{qp:?}");
        let lambda_max = ws_hard.active_rows().map(|(_, l)| l).fold(0.0, f64::max);
        let rho = 1e10;
        let mut ws = qp.workspace();
        let mut x = DVector::zeros(n);
        let sol = ws.solve_elastic(&qp.view(), rho, &mut x).unwrap();
        assert_eq!(sol.status, QpStatus::Solved, "{what}: {sol:?}\n{qp:?}\nhard {xh}");
        // s = lambda / (2 rho)
        assert!(sol.max_violation <= lambda_max / rho + 1e-12 * (1.0 + xh.amax()), "{what}: {sol:?} {lambda_max}");
        let h_dist = {
            let dx = &x - &xh;
            dx.dot(&(&qp.h * &dx)).sqrt()
        };
        // the elastic optimum is off by O(lambda^2 / rho) in objective, O(lambda / rho) in x
        let bound = 1e-6 * (1.0 + lambda_max) * (1.0 + xh.amax()) * qp.h.amax().sqrt();
        assert!(h_dist <= bound, "{what}: |x_elastic - x_hard|_H = {h_dist:e} > {bound:e}");
    }
}

#[test]
fn the_workspace_is_reused_across_sizes_and_modes() {
    // one workspace, problems with fewer rows than it holds, hard and elastic in turn
    let mut rng = Rng::new(common::SEED ^ 0x5);
    let n = 7;
    let mut ws = QpWorkspace::new(n, 40, 3);
    let mut x = DVector::zeros(n);
    for case in 0..cases().div_ceil(5) {
        let (qp, _) = random_feasible(&mut rng, n, case % 2 == 0);
        if qp.c.nrows() > 40 {
            continue;
        }
        let sol = if case % 3 == 1 {
            ws.solve_elastic(&qp.view(), 1e6, &mut x).unwrap()
        } else {
            ws.solve(&qp.view(), &mut x).unwrap()
        };
        assert_eq!(sol.status, QpStatus::Solved);
        let (fresh, xf, _) = qp.solve();
        if case % 3 != 1 {
            assert_eq!(sol, fresh);
            assert_eq!(x, xf);
        }
    }
}

#[test]
fn bad_input_is_an_error_that_says_how_to_fix_it() {
    let n = 3;
    let h = DMatrix::identity(n, n);
    let g = DVector::zeros(n);
    let qp = Qp::unconstrained(h, g);
    let mut ws = QpWorkspace::new(n, 2, 1);
    let mut x = DVector::zeros(n);
    let msg = |r: diffik::Result<QpSolution>| r.unwrap_err().to_string();
    let solve = |ws: &mut QpWorkspace, qp: &Qp, x: &mut DVector<f64>| ws.solve(&qp.view(), x);

    let mut bad = qp.clone();
    bad.g = DVector::zeros(2);
    assert!(matches!(solve(&mut ws, &bad, &mut x), Err(Error::SizeMismatch { expected: 3, got: 2, .. })));
    let mut bad = qp.clone();
    bad.h = DMatrix::identity(4, 4);
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("rows of H"));
    let mut bad = qp.clone();
    bad.lower = vec![0.0; 2];
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("lower bounds"));
    let mut x2 = DVector::zeros(2);
    assert!(msg(solve(&mut ws, &qp, &mut x2)).contains("entries of x"));
    let mut bad = qp.clone();
    bad.c = DMatrix::zeros(1, 2);
    bad.d = vec![0.0];
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("columns of C"));
    let mut bad = qp.clone();
    bad.c = DMatrix::zeros(1, 3);
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("entries of d"));
    let mut bad = qp.clone();
    bad.c = DMatrix::zeros(3, 3);
    bad.d = vec![0.0; 3];
    let m = msg(solve(&mut ws, &bad, &mut x));
    assert!(m.contains("max_rows >= 3"), "{m}");
    let mut bad = qp.clone();
    bad.e = Some((DMatrix::zeros(2, 3), vec![0.0; 2]));
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("max_eq >= 2"));
    let mut bad = qp.clone();
    bad.e = Some((DMatrix::zeros(1, 3), vec![]));
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("entries of f"));

    // NaN and infinity
    let mut bad = qp.clone();
    bad.h[(1, 2)] = f64::NAN;
    assert!(matches!(solve(&mut ws, &bad, &mut x), Err(Error::NonFinite { .. })));
    let mut bad = qp.clone();
    bad.g[0] = f64::INFINITY;
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("g must be finite"));
    let mut bad = qp.clone();
    bad.c = DMatrix::from_element(1, 3, f64::NAN);
    bad.d = vec![0.0];
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("C (column-major) must be finite"));
    let mut bad = qp.clone();
    bad.c = DMatrix::zeros(1, 3);
    bad.d = vec![f64::NEG_INFINITY];
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("d must be finite"));
    let mut bad = qp.clone();
    bad.lower[1] = f64::NAN;
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("use -inf / +inf for no bound"));
    let mut bad = qp.clone();
    bad.lower[1] = f64::INFINITY;
    assert!(msg(solve(&mut ws, &bad, &mut x)).contains("admits no x"));

    // lower > upper
    let mut bad = qp.clone();
    bad.lower[2] = 1.0;
    bad.upper[2] = 0.5;
    let m = msg(solve(&mut ws, &bad, &mut x));
    assert!(m.contains("lower[2] = 1 > upper[2] = 0.5"), "{m}");

    // H not positive definite: indefinite, singular, negative
    for hbad in [
        DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, -1.0, 1.0])),
        DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 0.0, 1.0])),
        -DMatrix::identity(3, 3),
        DMatrix::from_element(3, 3, 1.0),
    ] {
        let mut bad = qp.clone();
        bad.h = hbad;
        let m = msg(solve(&mut ws, &bad, &mut x));
        assert!(m.contains("not positive definite") && m.contains("add damping"), "{m}");
    }

    // rho
    for rho in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let m = msg(ws.solve_elastic(&qp.view(), rho, &mut x));
        assert!(m.contains("rho") && m.contains("positive and finite"), "{m}");
    }
    // a bad call leaves the workspace usable
    let sol = ws.solve(&qp.view(), &mut x).unwrap();
    assert_eq!(sol.status, QpStatus::Solved);
}

#[test]
fn scaling_rows_or_the_objective_changes_nothing() {
    // scaled by powers of two the solver sees the same problem (it scales by
    // powers of two itself): the same x bit for bit; scaled by powers of ten,
    // the same bounds hold
    let mut rng = Rng::new(common::SEED ^ 0x6);
    for case in 0..cases().div_ceil(10) {
        let n = rng.int(1, 10);
        let (qp, _) = random_feasible(&mut rng, n, case % 3 == 0);
        let (sol, x, ws) = qp.solve();
        let what = format!("case {case} (n {n})");
        assert_eq!(sol.status, QpStatus::Solved, "{what}");
        let pow2 = case % 2 == 0;
        let mut factor = |range: f64| {
            let e = rng.uniform(-range, range).round();
            if pow2 {
                2f64.powf(e)
            } else {
                10f64.powf(e * 0.3)
            }
        };
        let mut scaled = qp.clone();
        let fh = factor(900.0);
        scaled.h *= fh;
        scaled.g *= fh;
        let fr: Vec<f64> = (0..qp.c.nrows()).map(|_| factor(900.0)).collect();
        for (i, f) in fr.iter().enumerate() {
            scaled.c.row_mut(i).scale_mut(*f);
            scaled.d[i] *= f;
        }
        if let Some((e, f)) = &mut scaled.e {
            let fe = factor(900.0);
            *e *= fe;
            f.iter_mut().for_each(|v| *v *= fe);
        }
        let what = format!("{what}: objective x {fh:e}, rows x {fr:?}");
        let (ssol, sx, sws) = scaled.solve();
        assert_eq!(ssol.status, QpStatus::Solved, "{what}");
        if pow2 {
            assert_eq!(sx, x, "{what}");
            assert_eq!(ssol.iterations, sol.iterations);
            // multipliers scale with the objective and against the rows
            for ((i, l), (si, sl)) in ws.active_rows().zip(sws.active_rows()) {
                assert_eq!((si, sl), (i, l * fh / fr[i]), "{what}");
            }
        } else {
            assert_feasible(&scaled, &sx, &sws, &what);
            let dx = (&sx - &x).amax();
            assert!(dx <= 1e-6 * (1.0 + x.amax()), "{what}: x moved by {dx:e}");
        }
    }
}

#[test]
fn an_unconstrained_minimum_beyond_f64_gives_a_finite_point() {
    // -H^-1 g overflows: the dual method has no starting point, so the
    // result is the iteration limit with a finite point of the box, not NaN
    let mut rng = Rng::new(common::SEED ^ 0x9);
    for case in 0..cases().div_ceil(20) {
        let n = rng.int(1, 10);
        let (mut qp, _) = random_feasible(&mut rng, n, false);
        qp.h *= 1e-150;
        qp.g *= 1e200;
        let (sol, x, _) = qp.solve();
        assert!(x.iter().all(|v| v.is_finite()), "case {case}: {sol:?}");
        assert!(!sol.objective.is_nan());
        assert_eq!(sol.status, QpStatus::IterationLimit);
        for j in 0..n {
            assert!(qp.lower[j] <= x[j] && x[j] <= qp.upper[j]);
        }
    }
}

#[test]
fn many_rows_agree_with_clarabel() {
    // a controller's n = 7 with a few hundred rows, and larger n
    let mut rng = Rng::new(common::SEED ^ 0x7);
    for case in 0..cases().div_ceil(40) {
        let n = if case % 2 == 0 { 7 } else { rng.int(13, 40) };
        let (mut qp, x0) = random_feasible(&mut rng, n, case % 3 == 0);
        let m = rng.int(50, 300);
        qp.c = DMatrix::from_fn(m, n, |_, _| rng.normal());
        qp.d = (0..m).map(|i| qp.c.row(i).dot(&x0.transpose()) + rng.uniform(0.0, 0.3) * qp.c.row(i).norm()).collect();
        compare(&qp, &format!("case {case} (n {n}, m {m})"));
        // and the elastic mode with slacks for all of them
        let mut ws = qp.workspace();
        let mut x = DVector::zeros(n);
        let sol = ws.solve_elastic(&qp.view(), 1e3, &mut x).unwrap();
        assert_eq!(sol.status, QpStatus::Solved, "case {case} elastic");
        let (status, fc) = clarabel_elastic(&qp, 1e3);
        if status == SolverStatus::Solved {
            let df = ((sol.objective - fc).abs() - CLARABEL_GAP_ABS).max(0.0) / sol.objective.abs().max(1e-9);
            assert!(df <= OBJECTIVE_TOL * 10.0, "case {case} elastic: {} vs {fc}", sol.objective);
        }
    }
}

#[test]
fn nearly_parallel_rows() {
    // rows at angles down to 1e-15 from each other, both through the interior point or one redundant
    let mut rng = Rng::new(common::SEED ^ 0x8);
    for case in 0..cases().div_ceil(5) {
        let n = rng.int(2, 8);
        let (mut qp, x0) = random_feasible(&mut rng, n, false);
        let a = DVector::from_fn(n, |_, _| rng.normal());
        let tilt = 10f64.powf(-rng.uniform(3.0, 15.0));
        let b = &a + DVector::from_fn(n, |_, _| tilt * rng.normal());
        let m = qp.c.nrows();
        let mut c = qp.c.clone().resize_vertically(m + 2, 0.0);
        c.row_mut(m).copy_from(&a.transpose());
        c.row_mut(m + 1).copy_from(&b.transpose());
        qp.c = c;
        qp.d.push(a.dot(&x0));
        qp.d.push(b.dot(&x0) + if case % 2 == 0 { 0.0 } else { tilt });
        let what = format!("case {case} (n {n}, tilt {tilt:e})");
        let (sol, x, ws) = qp.solve();
        assert_eq!(sol.status, QpStatus::Solved, "{what}: {sol:?}\n{qp:?}");
        assert_feasible(&qp, &x, &ws, &what);
        assert_kkt(&qp, &x, &ws, &what);
    }
}
