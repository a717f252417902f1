//! Unit tests of the dual active-set engine: the factorisation's invariants
//! after many additions and removals, the iteration cap, and the sizes at
//! the edges (no variable, more than 16 variables).

#![allow(clippy::unwrap_used, clippy::expect_used)]
use super::*;
use crate::dense::test_util::Rng;

/// A random problem whose unconstrained minimum violates many of the rows
/// and bounds, feasible around the origin.
struct Owned {
    h: DMatrix<f64>,
    g: DVector<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    c: DMatrix<f64>,
    d: Vec<f64>,
    e: Option<(DMatrix<f64>, Vec<f64>)>,
}

impl Owned {
    fn random(rng: &mut Rng, n: usize, m: usize, p: usize) -> Self {
        let a = rng.with_singular_values(n + 3, n, &(0..n).map(|i| 10f64.powf(-(i as f64) / 2.0)).collect::<Vec<_>>());
        let mut h = a.transpose() * &a;
        h += DMatrix::identity(n, n) * 1e-3;
        let g = DVector::from_fn(n, |_, _| 5.0 * rng.normal());
        let bound = |v: f64| if v.abs() > 1.5 { f64::INFINITY } else { 0.2 + v.abs() };
        let lower: Vec<f64> = (0..n).map(|_| -bound(rng.normal())).collect();
        let upper: Vec<f64> = (0..n).map(|_| bound(rng.normal())).collect();
        let c = DMatrix::from_fn(m, n, |_, _| rng.normal());
        let d: Vec<f64> = (0..m).map(|_| 0.1 + rng.normal().abs()).collect();
        let e = (p > 0).then(|| (DMatrix::from_fn(p, n, |_, _| rng.normal()), vec![0.0; p]));
        Owned { h, g, lower, upper, c, d, e }
    }

    fn problem(&self) -> QpProblem<'_> {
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
}

#[test]
fn the_factorisation_keeps_its_invariants() {
    let mut rng = Rng(0x0051_7e57);
    let mut drops = 0;
    for case in 0..200 {
        let n = 1 + case % 9;
        let (m, p) = (3 * n, if case % 3 == 0 { n / 2 } else { 0 });
        let prob = Owned::random(&mut rng, n, m, p);
        let mut ws = QpWorkspace::new(n, m, p);
        let mut x = DVector::zeros(n);
        for rho in [None, Some(10f64.powi(case as i32 % 5))] {
            let sol = ws.run(&prob.problem(), rho, &mut x, None).unwrap();
            assert_eq!(sol.status, QpStatus::Solved, "case {case}");
            // iterations = additions + removals, and the additions less the removals remain active
            drops += (sol.iterations - (ws.engine.q - ws.engine.q_eq)) / 2;
            let v = view(&prob.problem(), &ws.scales, m, p, rho);
            let (metric, normals) = ws.engine.factorisation_errors(&v);
            // J^T G J = I and J^T N_A = [R; 0] to a few hundred eps after O(n + m) rotations
            assert!(metric <= 1e-11, "case {case}: |J^T G J - I| = {metric:e}");
            assert!(normals <= 1e-11, "case {case}: |J^T N_A - [R; 0]| = {normals:e}");
        }
    }
    assert!(drops > 50, "the cases should drop constraints too ({drops} drops)");
}

#[test]
fn the_iteration_cap_returns_a_finite_point_in_the_box() {
    let mut rng = Rng(0x0051_7e58);
    for case in 0..50 {
        let n = 2 + case % 7;
        let prob = Owned::random(&mut rng, n, 4 * n, 0);
        let mut ws = QpWorkspace::new(n, 4 * n, 0);
        let mut x = DVector::zeros(n);
        let full = ws.run(&prob.problem(), None, &mut x, None).unwrap();
        assert_eq!(full.status, QpStatus::Solved);
        if full.iterations < 2 {
            continue;
        }
        let capped = ws.run(&prob.problem(), None, &mut x, Some(full.iterations - 1)).unwrap();
        assert_eq!(capped.status, QpStatus::IterationLimit, "case {case}");
        assert_eq!(capped.iterations, full.iterations - 1);
        assert!(x.iter().all(|v| v.is_finite()) && capped.objective.is_finite());
        for j in 0..n {
            assert!(prob.lower[j] <= x[j] && x[j] <= prob.upper[j]);
        }
        // the cap itself is enough
        let exact = ws.run(&prob.problem(), None, &mut x, Some(full.iterations)).unwrap();
        assert_eq!(exact, full);
    }
}

#[test]
fn no_variables() {
    let mut ws = QpWorkspace::new(0, 2, 1);
    let (h, g) = (DMatrix::zeros(0, 0), DVector::zeros(0));
    let mut x = DVector::zeros(0);
    let c = DMatrix::zeros(2, 0);
    let p = QpProblem { h: &h, g: &g, lower: &[], upper: &[], c: &c, d: &[0.0, 1.0], e: None };
    let sol = ws.solve(&p, &mut x).unwrap();
    assert_eq!((sol.status, sol.objective, sol.max_violation), (QpStatus::Solved, 0.0, 0.0));
    let p = QpProblem { d: &[0.0, -1.0], ..p };
    assert_eq!(ws.solve(&p, &mut x).unwrap().status, QpStatus::Infeasible);
    let sol = ws.solve_elastic(&p, 2.0, &mut x).unwrap();
    assert_eq!((sol.status, sol.objective, sol.max_violation), (QpStatus::Solved, 2.0, 1.0));
}

#[test]
fn more_variables_than_the_stack_reciprocals_of_the_cholesky_solve() {
    // n > 16 takes cholesky_solve's division path; n + m slacks in elastic mode
    let mut rng = Rng(0x0051_7e59);
    for n in [17, 33, 64] {
        let prob = Owned::random(&mut rng, n, 2 * n, 4);
        let mut ws = QpWorkspace::new(n, 2 * n, 4);
        let mut x = DVector::zeros(n);
        for rho in [None, Some(1e4)] {
            let sol = ws.run(&prob.problem(), rho, &mut x, None).unwrap();
            assert_eq!(sol.status, QpStatus::Solved, "n {n}");
            let v = view(&prob.problem(), &ws.scales, 2 * n, 4, rho);
            let (metric, normals) = ws.engine.factorisation_errors(&v);
            assert!(metric <= 1e-10 && normals <= 1e-10, "n {n}: {metric:e} {normals:e}");
        }
    }
}
