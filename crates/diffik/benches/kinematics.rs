//! Forward kinematics and Jacobians of the Panda: single queries and a
//! batch of 100,000 configurations.
//!
//! `cargo bench -p diffik --bench kinematics -- --warm-up-time 1 --measurement-time 3`

#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use diffik::{robots, Reference};

const BATCH: usize = 100_000;

fn single(c: &mut Criterion) {
    let panda = robots::panda().expect("built-in Panda");
    let mut data = panda.data();
    let q = panda.random_configurations(1, 42).unwrap();
    let tip = panda.tip();
    let mut group = c.benchmark_group("panda");

    group.bench_function("fk", |b| b.iter(|| panda.fk(&mut data, black_box(&q)).expect("fk").translation));
    group.bench_function("fk_world_jacobian", |b| {
        b.iter(|| {
            let j = panda.jacobian(&mut data, black_box(&q), Reference::World).expect("jacobian")[(0, 0)];
            let pose = panda.frame_pose(&data, tip).expect("pose");
            (pose.translation, j)
        })
    });
    group.bench_function("fk_then_world_jacobian", |b| {
        b.iter(|| {
            let pose = panda.fk(&mut data, black_box(&q)).expect("fk");
            let j = panda.jacobian(&mut data, black_box(&q), Reference::World).expect("jacobian")[(0, 0)];
            (pose.translation, j)
        })
    });
    for (name, reference) in
        [("jacobian_world", Reference::World), ("jacobian_body", Reference::Body), ("jacobian_space", Reference::Space)]
    {
        group.bench_function(name, |b| {
            b.iter(|| panda.jacobian(&mut data, black_box(&q), reference).expect("jacobian")[(0, 0)])
        });
    }
    group.finish();
}

fn batch(c: &mut Criterion) {
    let panda = robots::panda().expect("built-in Panda");
    let qs = panda.random_configurations(BATCH, 7).unwrap();
    let mut poses = vec![0.0; BATCH * 16];
    let mut jacobians = vec![0.0; BATCH * 6 * panda.nv()];
    let mut group = c.benchmark_group("panda_batch");
    group.throughput(Throughput::Elements(BATCH as u64));
    group.sample_size(20);
    group.bench_function("fk_jacobian_batch_100k", |b| {
        b.iter(|| {
            panda
                .fk_jacobian_batch(black_box(&qs), panda.tip(), Reference::World, &mut poses, &mut jacobians)
                .expect("batch");
            jacobians[0]
        })
    });
    group.bench_function("fk_batch_100k", |b| {
        b.iter(|| {
            panda.fk_batch(black_box(&qs), panda.tip(), &mut poses).expect("batch");
            poses[0]
        })
    });
    group.finish();
}

criterion_group!(benches, single, batch);
criterion_main!(benches);
