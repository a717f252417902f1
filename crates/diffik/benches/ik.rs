//! Position IK under TRAC-IK's protocol: targets from forward kinematics of
//! configurations drawn uniformly within the limits, initial guesses from a
//! separate uniform draw, or none (the first attempt then starts from the
//! pose library's entry nearest the target). Single solves cycle through a fixed set of 1000
//! targets (so a sample is the mean over that set, failures and restarts
//! included); the batch solves the whole set on all cores.
//!
//! `cargo bench -p diffik --bench ik -- --warm-up-time 1 --measurement-time 5`

#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use diffik::collision::{CollisionModel, Shape};
use diffik::ik::{IkCollision, IkOptions, IkSolver, PoseLibraries};
use diffik::{robots, Model, SE3};
use nalgebra::Vector3;

const SET: usize = 1000;

struct Problems {
    model: Model,
    targets: Vec<SE3>,
    guesses: Vec<f64>,
}

fn problems(model: Model) -> Problems {
    let mut data = model.data();
    let nq = model.nq();
    let targets =
        model.random_configurations(SET, 1).unwrap().chunks(nq).map(|q| model.fk(&mut data, q).unwrap()).collect();
    let guesses = model.random_configurations(SET, 2).unwrap();
    Problems { model, targets, guesses }
}

fn single(c: &mut Criterion) {
    let options = IkOptions::default();
    let mut group = c.benchmark_group("ik");
    for (name, model) in [("panda", robots::panda()), ("ur5", robots::ur5()), ("iiwa14", robots::iiwa14())] {
        let p = problems(model.unwrap());
        let nq = p.model.nq();
        // the model's pose libraries, kept between solves as a caller that solves again and again keeps them
        let libraries = std::sync::Arc::new(PoseLibraries::default());
        let mut i = 0;
        group.bench_function(format!("{name}_single_random_q0"), |b| {
            b.iter(|| {
                i = (i + 1) % SET;
                let q0 = &p.guesses[i * nq..(i + 1) * nq];
                p.model.ik_with(black_box(&p.targets[i]), Some(q0), &options, &libraries).unwrap().success
            })
        });
        let mut i = 0;
        group.bench_function(format!("{name}_single_no_q0"), |b| {
            b.iter(|| {
                i = (i + 1) % SET;
                p.model.ik_with(black_box(&p.targets[i]), None, &options, &libraries).unwrap().success
            })
        });
    }
    group.finish();
}

fn batch(c: &mut Criterion) {
    let options = IkOptions::default();
    let p = problems(robots::panda().unwrap());
    let mut group = c.benchmark_group("ik");
    group.throughput(Throughput::Elements(SET as u64));
    group.sample_size(20);
    group.bench_function("panda_batch_1000", |b| {
        b.iter(|| p.model.ik_batch(black_box(&p.targets), Some(&p.guesses), &options).unwrap().len())
    });
    group.finish();
}

/// Collision-free IK on the Panda with its built-in capsules and three
/// balls round the workspace (10 cm, at 40-60 cm from the base), through one
/// `IkSolver` (its collision workspace kept), cycling over the targets of
/// the set whose configurations keep 1 cm of clearance; and the same
/// targets without the collision model.
fn collision_free(c: &mut Criterion) {
    let p = problems(robots::panda().unwrap());
    let mut cm = CollisionModel::builtin(&p.model).unwrap();
    for (k, centre) in [[0.5, 0.3, 0.4], [0.4, -0.4, 0.5], [0.6, 0.0, 0.2]].into_iter().enumerate() {
        let pose = SE3::from_translation(Vector3::new(centre[0], centre[1], centre[2]));
        cm.add_obstacle(&format!("ball{k}"), Shape::sphere(0.1).unwrap(), pose).unwrap();
    }
    let nq = p.model.nq();
    let (mut data, mut cdata) = (p.model.data(), cm.data(&p.model));
    let clear: Vec<SE3> = p
        .model
        .random_configurations(SET, 1)
        .unwrap()
        .chunks(nq)
        .zip(&p.targets)
        .filter(|(q, _)| {
            p.model.forward_kinematics(&mut data, q).unwrap();
            cm.compute(&p.model, &data, &mut cdata, f64::INFINITY).unwrap();
            cdata.min_distance() >= 0.01
        })
        .map(|(_, t)| *t)
        .collect();
    let options = IkOptions { collision: Some(IkCollision::new(cm, 0.01)), ..IkOptions::default() };
    let mut solver = IkSolver::new(&p.model, options).unwrap();
    let mut plain = IkSolver::new(&p.model, IkOptions::default()).unwrap();
    let mut group = c.benchmark_group("ik");
    let mut i = 0;
    group.bench_function("panda_collision_free_3_balls", |b| {
        b.iter(|| {
            i = (i + 1) % clear.len();
            solver.solve(black_box(&clear[i]), None).unwrap().success
        })
    });
    let mut i = 0;
    group.bench_function("panda_same_targets_without_collision", |b| {
        b.iter(|| {
            i = (i + 1) % clear.len();
            plain.solve(black_box(&clear[i]), None).unwrap().success
        })
    });
    group.finish();
}

criterion_group!(benches, single, batch, collision_free);
criterion_main!(benches);
