//! The dense QP solver against clarabel on a robot's velocity QP: 7 joint
//! velocities, 14 box bounds (velocity limits tightened by position limits),
//! 6 general rows (say, distances to obstacles), `H = J^T J + 1e-3 I` plus a
//! posture term, for a random `6 x 7` `J` and a desired twist large enough
//! that a few bounds and rows are active. clarabel builds its solver on
//! every call (`DefaultSolver::new`, then `solve`), as a controller feeding
//! it new data each cycle would, with its default tolerances.

use std::hint::black_box;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT};
use criterion::{criterion_group, criterion_main, Criterion};
use diffik::qp::{QpProblem, QpStatus, QpWorkspace};
use nalgebra::{DMatrix, DVector};

/// xorshift64*: a fixed, dependency-free input in [-1, 1).
fn random_values(count: usize) -> Vec<f64> {
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    (0..count)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

struct VelocityQp {
    h: DMatrix<f64>,
    g: DVector<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    c: DMatrix<f64>,
    d: Vec<f64>,
}

fn velocity_qp() -> VelocityQp {
    let v = random_values(42 + 6 + 7 + 42 + 6 + 7);
    let (n, dt) = (7, 0.01);
    let j = DMatrix::from_column_slice(6, n, &v[..42]);
    let twist = DVector::from_column_slice(&v[42..48]) * 10.0;
    let posture = DVector::from_column_slice(&v[48..55]) * 0.5;
    let w_posture = 1e-2;
    let h = j.transpose() * &j + DMatrix::identity(n, n) * (1e-3 + w_posture);
    let g = -(j.transpose() * &twist) - posture * w_posture;
    // velocity limits 1.5 rad/s, position limits 2.5 rad away... or close
    let q: Vec<f64> = v[97..104].iter().map(|x| 2.4 * x).collect();
    let lower: Vec<f64> = q.iter().map(|qi| (-1.5_f64).max((-2.5 - qi) / dt)).collect();
    let upper: Vec<f64> = q.iter().map(|qi| 1.5_f64.min((2.5 - qi) / dt)).collect();
    let c = DMatrix::from_column_slice(6, n, &v[55..97]);
    let d: Vec<f64> = (0..6).map(|i| 1.0 + v[i].abs()).collect();
    VelocityQp { h, g, lower, upper, c, d }
}

fn bench_qp(crit: &mut Criterion) {
    let p = velocity_qp();
    let n = p.g.len();
    let problem = QpProblem { h: &p.h, g: &p.g, lower: &p.lower, upper: &p.upper, c: &p.c, d: &p.d, e: None };
    let mut ws = QpWorkspace::new(n, 6, 0);
    let mut x = DVector::zeros(n);
    let Ok(sol) = ws.solve(&problem, &mut x) else { return };
    assert_eq!(sol.status, QpStatus::Solved);
    let bounds = ws.active_bounds().count();
    let rows = ws.active_rows().count();
    eprintln!("velocity QP: {} iterations, {bounds} active bounds, {rows} active rows", sol.iterations);

    crit.bench_function("qp_velocity_7x14x6/diffik", |b| {
        b.iter(|| ws.solve(black_box(&problem), &mut x).map(|s| s.objective))
    });
    crit.bench_function("qp_velocity_7x14x6/diffik_elastic", |b| {
        b.iter(|| ws.solve_elastic(black_box(&problem), 1e4, &mut x).map(|s| s.objective))
    });

    // clarabel: P upper triangle; A = [C; I; -I], b = [d; upper; -lower]
    let triu: Vec<Vec<f64>> =
        (0..n).map(|r| (0..n).map(|c| if c >= r { p.h[(r, c)] } else { 0.0 }).collect()).collect();
    let pm = CscMatrix::from(&triu);
    let mut rows_a: Vec<Vec<f64>> = (0..6).map(|i| p.c.row(i).iter().copied().collect()).collect();
    let mut b_vec = p.d.clone();
    for jv in 0..n {
        rows_a.push((0..n).map(|k| if k == jv { 1.0 } else { 0.0 }).collect());
        b_vec.push(p.upper[jv]);
        rows_a.push((0..n).map(|k| if k == jv { -1.0 } else { 0.0 }).collect());
        b_vec.push(-p.lower[jv]);
    }
    let am = CscMatrix::from(&rows_a);
    let cones = [NonnegativeConeT(rows_a.len())];
    let q: Vec<f64> = p.g.iter().copied().collect();
    let Ok(settings) = DefaultSettingsBuilder::default().verbose(false).build() else { return };
    let clarabel = || {
        let mut s = DefaultSolver::new(&pm, &q, &am, &b_vec, &cones, settings.clone()).ok()?;
        s.solve();
        Some(s.solution.obj_val)
    };
    if let Some(obj) = clarabel() {
        eprintln!("objective: diffik {:.12}, clarabel {obj:.12}", sol.objective);
    }
    crit.bench_function("qp_velocity_7x14x6/clarabel", |b| b.iter(|| black_box(clarabel())));
}

criterion_group!(benches, bench_qp);
criterion_main!(benches);
