//! The band interior-point solver against the dense active-set solver (itself
//! tested against clarabel) and against clarabel directly, on random feasible
//! problems shaped like a horizon: `blocks` steps of `k` variables, a band
//! Hessian coupling neighbouring steps, boxes, two-sided difference rows
//! between steps and one-sided dense rows within a step, built around a known
//! feasible point so that every problem has a solution.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::needless_range_loop)]

use super::*;
use crate::dense::test_util::Rng;
use crate::qp::{QpProblem, QpStatus, QpWorkspace};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{DMatrix, DVector};

/// `DIFFIK_PROPTEST_CASES` (default 300), at most 600: each case also runs
/// the dense solver and an eigendecomposition.
fn cases() -> usize {
    std::env::var("DIFFIK_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(300)
        .min(600)
}

/// A random problem and its dense twin (`H`, rows as `C x <= d`).
struct Case {
    qp: BandedQp,
    h: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DVector<f64>,
}

fn random_case(rng: &mut Rng, blocks: usize, k: usize) -> Case {
    let n = blocks * k;
    let b = 2 * k;
    // H = B^T B + small diagonal, B with entries within the band's reach
    let mut h: DMatrix<f64> = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in i.saturating_sub(k)..=i {
            let v = 0.3 * rng.normal();
            h[(i, j)] += v;
            h[(j, i)] += if i == j { 0.0 } else { v };
        }
    }
    let min = h.clone().symmetric_eigenvalues().min();
    for i in 0..n {
        h[(i, i)] += -min + 1e-3 + 0.1 * rng.normal().abs();
    }
    let mut qp = BandedQp::new(n, b, 8 * n, 32 * n);
    for i in 0..n {
        for j in i.saturating_sub(b)..=i {
            qp.h.add(i, j, h[(i, j)]);
        }
    }
    for g in qp.g.iter_mut() {
        *g = 3.0 * rng.normal();
    }
    let feasible: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let mut dense_rows: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut add = |qp: &mut BandedQp, entries: &[(usize, f64)], lo: f64, hi: f64| {
        let mut a = vec![0.0; n];
        for &(j, v) in entries {
            a[j] += v;
        }
        if hi.is_finite() {
            dense_rows.push((a.clone(), hi));
        }
        if lo.is_finite() {
            dense_rows.push((a.iter().map(|v| -v).collect(), -lo));
        }
        qp.push_row(entries.iter().copied(), lo, hi);
    };
    let value = |entries: &[(usize, f64)]| entries.iter().map(|&(j, a)| a * feasible[j]).sum::<f64>();
    for j in 0..n {
        // boxes of random widths around the feasible point, some one-sided
        let e = [(j, 1.0)];
        let (w1, w2) = (rng.normal().abs(), rng.normal().abs());
        let lo = if rng.normal() > -1.0 { value(&e) - w1 } else { f64::NEG_INFINITY };
        let hi = if rng.normal() > -1.0 { value(&e) + w2 } else { f64::INFINITY };
        add(&mut qp, &e, lo, hi);
    }
    for blk in 1..blocks {
        for i in 0..k {
            // differences between steps (speed) and second differences (acceleration), narrow
            let e = [((blk - 1) * k + i, -1.0), (blk * k + i, 1.0)];
            let v = value(&e);
            add(&mut qp, &e, v - 0.1 * rng.normal().abs(), v + 0.1 * rng.normal().abs());
            if blk >= 2 {
                let e = [((blk - 2) * k + i, 1.0), ((blk - 1) * k + i, -2.0), (blk * k + i, 1.0)];
                let v = value(&e);
                add(&mut qp, &e, v - 0.02 * rng.normal().abs(), v + 0.02 * rng.normal().abs());
            }
        }
    }
    for blk in 0..blocks {
        // a dense one-sided row within the step, sometimes tight at the feasible point
        let e: Vec<(usize, f64)> = (0..k).map(|i| (blk * k + i, rng.normal())).collect();
        let v = value(&e);
        add(&mut qp, &e, v - 0.05 * rng.normal().abs(), f64::INFINITY);
    }
    let c = DMatrix::from_fn(dense_rows.len(), n, |r, j| dense_rows[r].0[j]);
    let d = DVector::from_iterator(dense_rows.len(), dense_rows.iter().map(|r| r.1));
    Case { qp, h, c, d }
}

fn objective(h: &DMatrix<f64>, g: &[f64], z: &[f64]) -> f64 {
    let z = DVector::from_column_slice(z);
    0.5 * z.dot(&(h * &z)) + DVector::from_column_slice(g).dot(&z)
}

fn violation(case: &Case, z: &[f64]) -> f64 {
    let z = DVector::from_column_slice(z);
    let r = &case.c * &z - &case.d;
    r.iter().fold(0.0_f64, |m, v| m.max(*v))
}

#[test]
fn random_horizon_problems_match_the_active_set_solver() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut worst_iterations = 0;
    for case_no in 0..cases() {
        let (blocks, k) = (1 + case_no % 12, 1 + (case_no / 12) % 7);
        let case = random_case(&mut rng, blocks, k);
        let n = blocks * k;
        let mut ws = IpmWorkspace::new(n, 2 * k, case.qp.rows());
        let mut z = vec![0.0; n];
        assert_eq!(ws.solve(&case.qp, &mut z, Start::Cold), IpmStatus::Solved, "case {case_no}");
        worst_iterations = worst_iterations.max(ws.iterations());
        assert_matches_dense(&case, &z, case_no);
    }
    assert!(worst_iterations <= 40, "at most 40 iterations, saw {worst_iterations}");
}

/// `z` against the dense active-set solver's solution of the same problem:
/// the objective to `1e-8`, the point as close as that objective allows, the rows to `1e-8`.
fn assert_matches_dense(case: &Case, z: &[f64], case_no: usize) {
    let n = z.len();
    let g = DVector::from_column_slice(&case.qp.g);
    let inf = vec![f64::INFINITY; n];
    let ninf = vec![f64::NEG_INFINITY; n];
    let dense = QpProblem { h: &case.h, g: &g, lower: &ninf, upper: &inf, c: &case.c, d: case.d.as_slice(), e: None };
    let mut dws = QpWorkspace::new(n, case.c.nrows(), 0);
    let mut x = DVector::zeros(n);
    assert_eq!(dws.solve(&dense, &mut x).unwrap().status, QpStatus::Solved, "dense, case {case_no}");
    let (fi, fd) = (objective(&case.h, &case.qp.g, z), objective(&case.h, &case.qp.g, x.as_slice()));
    assert!((fi - fd).abs() <= 1e-8 * (1.0 + fd.abs()), "case {case_no}: objective {fi} vs {fd}");
    // f(z) - f(x*) >= |z - x*|_H^2 / 2 for a feasible z: the solution error the objective's allows
    let lmin = case.h.clone().symmetric_eigenvalues().min();
    let dz = DVector::from_column_slice(z) - &x;
    let allowed = (2.0 * (fi - fd).abs().max(1e-12 * (1.0 + fd.abs())) / lmin).sqrt();
    assert!(dz.amax() <= 1.5 * allowed + 1e-9, "case {case_no}: |z - x| {} > {allowed}", dz.amax());
    assert!(violation(case, z) <= 1e-8, "case {case_no}: rows violated by {}", violation(case, z));
}

/// As a controller uses it: solved, then the problem moves a little (its
/// linear term, a target that moved) and is solved again from the last
/// solution with the last multipliers. The warm answer is the dense
/// solver's, and takes fewer iterations in all than a cold start.
#[test]
fn a_warm_start_after_a_small_change_gives_the_answer_in_fewer_iterations() {
    let mut rng = Rng(0x0dd_ba11_5eed_1e55);
    let (mut warm_iterations, mut cold_iterations) = (0, 0);
    for case_no in 0..cases().min(200) {
        let (blocks, k) = (2 + case_no % 10, 1 + (case_no / 10) % 7);
        let mut case = random_case(&mut rng, blocks, k);
        let n = blocks * k;
        let mut ws = IpmWorkspace::new(n, 2 * k, case.qp.rows());
        let mut z = vec![0.0; n];
        // a warm start with nothing to start from is a cold one
        assert_eq!(ws.solve(&case.qp, &mut z, Start::Warm), IpmStatus::Solved, "case {case_no}");
        for g in case.qp.g.iter_mut() {
            *g += 0.01 * rng.normal();
        }
        let mut cold = IpmWorkspace::new(n, 2 * k, case.qp.rows());
        let mut z_cold = vec![0.0; n];
        assert_eq!(cold.solve(&case.qp, &mut z_cold, Start::Cold), IpmStatus::Solved, "cold, case {case_no}");
        assert_eq!(ws.solve(&case.qp, &mut z, Start::Warm), IpmStatus::Solved, "warm, case {case_no}");
        assert_matches_dense(&case, &z, case_no);
        warm_iterations += ws.iterations();
        cold_iterations += cold.iterations();
    }
    println!("iterations: warm {warm_iterations}, cold {cold_iterations}");
    assert!(warm_iterations < cold_iterations, "warm {warm_iterations} against cold {cold_iterations}");
}

#[test]
fn a_sample_matches_clarabel() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for case_no in 0..20 {
        let case = random_case(&mut rng, 4 + case_no % 9, 7);
        let n = case.h.nrows();
        let mut ws = IpmWorkspace::new(n, 14, case.qp.rows());
        let mut z = vec![0.0; n];
        assert_eq!(ws.solve(&case.qp, &mut z, Start::Cold), IpmStatus::Solved);
        let triu: Vec<Vec<f64>> =
            (0..n).map(|r| (0..n).map(|c| if c >= r { case.h[(r, c)] } else { 0.0 }).collect()).collect();
        let rows: Vec<Vec<f64>> = (0..case.c.nrows()).map(|r| case.c.row(r).iter().copied().collect()).collect();
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-11)
            .tol_gap_rel(1e-11)
            .tol_feas(1e-11)
            .build()
            .unwrap();
        let cones = [NonnegativeConeT(rows.len())];
        let mut solver = DefaultSolver::new(
            &CscMatrix::from(&triu),
            &case.qp.g,
            &CscMatrix::from(&rows),
            case.d.as_slice(),
            &cones,
            settings,
        )
        .unwrap();
        solver.solve();
        assert_eq!(solver.solution.status, SolverStatus::Solved);
        let fc = solver.solution.obj_val;
        let fi = objective(&case.h, &case.qp.g, &z);
        assert!((fi - fc).abs() <= 1e-7 * (1.0 + fc.abs()), "case {case_no}: {fi} vs clarabel {fc}");
        for j in 0..n {
            assert!((z[j] - solver.solution.x[j]).abs() <= 1e-5 * (1.0 + z[j].abs()), "case {case_no}, z[{j}]");
        }
    }
}

#[test]
fn conflicting_rows_end_infeasible_and_bad_bounds_at_once() {
    let mut qp = BandedQp::new(2, 1, 4, 8);
    qp.h.add(0, 0, 1.0);
    qp.h.add(1, 1, 1.0);
    qp.push_row([(0, 1.0), (1, 1.0)], 1.0, f64::INFINITY);
    qp.push_row([(0, 1.0), (1, 1.0)], f64::NEG_INFINITY, -1.0);
    let mut ws = IpmWorkspace::new(2, 1, 4);
    let mut z = vec![0.0; 2];
    assert_ne!(ws.solve(&qp, &mut z, Start::Cold), IpmStatus::Solved);
    assert!(z.iter().all(|v| v.is_finite()));
    qp.clear_rows();
    qp.push_row([(0, 1.0)], 2.0, 1.0);
    assert_eq!(ws.solve(&qp, &mut z, Start::Cold), IpmStatus::Infeasible);
    qp.clear_rows();
    qp.g.copy_from_slice(&[-1.0, 2.0]);
    assert_eq!(ws.solve(&qp, &mut z, Start::Cold), IpmStatus::Solved);
    assert_eq!(z, vec![1.0, -2.0]);
}
