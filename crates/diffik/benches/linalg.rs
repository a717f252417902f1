//! Workspace solves on a random 6 x 7 matrix, the shape of the Panda's
//! Jacobian, and on the Panda's world Jacobians at 64 fixed configurations
//! (joints uniform in [-1.5, 1.5] rad), cycled through so that the timing is
//! a mean over configurations, including any that take the SVD route.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use diffik::linalg::{self, LinalgWorkspace, DEFAULT_RCOND, DEFAULT_SDLS_GAMMA_MAX};
use diffik::{robots, Reference};
use nalgebra::{DVector, Matrix6xX, Vector6};

/// xorshift64*: a fixed, dependency-free input.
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

fn bench_linalg(c: &mut Criterion) {
    let v = random_values(48);
    let j = Matrix6xX::from_column_slice(&v[..42]);
    let x = Vector6::from_column_slice(&v[42..]);
    let mut ws = LinalgWorkspace::new(6, 7);
    let mut q = DVector::zeros(7);

    c.bench_function("dls_solve_6x7", |b| b.iter(|| ws.solve_dls(black_box(&j), black_box(&x), 0.05, &mut q)));
    c.bench_function("pinv_solve_6x7", |b| {
        b.iter(|| ws.solve_pinv(black_box(&j), black_box(&x), DEFAULT_RCOND, &mut q))
    });
    c.bench_function("dls_adaptive_solve_6x7", |b| {
        b.iter(|| ws.solve_dls_adaptive(black_box(&j), black_box(&x), 0.05, 0.1, &mut q))
    });
    c.bench_function("sdls_solve_6x7", |b| {
        b.iter(|| ws.solve_sdls(black_box(&j), black_box(&x), DEFAULT_SDLS_GAMMA_MAX, &mut q))
    });
    c.bench_function("pinv_alloc_6x7", |b| b.iter(|| linalg::pinv(black_box(&j), DEFAULT_RCOND)));
}

fn panda_jacobians() -> Vec<Matrix6xX<f64>> {
    let Ok(panda) = robots::panda() else { return Vec::new() };
    let mut data = panda.data();
    random_values(64 * 7)
        .chunks_exact(7)
        .filter_map(|q| {
            let q: Vec<f64> = q.iter().map(|v| 1.5 * v).collect();
            panda.jacobian(&mut data, &q, Reference::World).ok().cloned()
        })
        .collect()
}

fn bench_panda(c: &mut Criterion) {
    let js = panda_jacobians();
    if js.is_empty() {
        return;
    }
    let x = Vector6::from_column_slice(&random_values(6));
    let mut ws = LinalgWorkspace::new(6, 7);
    let mut q = DVector::zeros(7);
    let mut i = 0;
    let mut next = || {
        i = (i + 1) % js.len();
        &js[i]
    };
    c.bench_function("dls_solve_panda", |b| b.iter(|| ws.solve_dls(black_box(next()), black_box(&x), 0.05, &mut q)));
    c.bench_function("pinv_solve_panda", |b| {
        b.iter(|| ws.solve_pinv(black_box(next()), black_box(&x), DEFAULT_RCOND, &mut q))
    });
    c.bench_function("dls_adaptive_solve_panda", |b| {
        b.iter(|| ws.solve_dls_adaptive(black_box(next()), black_box(&x), 0.05, 0.1, &mut q))
    });
    c.bench_function("sdls_solve_panda", |b| {
        b.iter(|| ws.solve_sdls(black_box(next()), black_box(&x), DEFAULT_SDLS_GAMMA_MAX, &mut q))
    });
    c.bench_function("pinv_alloc_panda", |b| b.iter(|| linalg::pinv(black_box(next()), DEFAULT_RCOND)));
}

criterion_group!(benches, bench_linalg, bench_panda);
criterion_main!(benches);
