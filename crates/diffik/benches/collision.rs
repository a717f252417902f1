//! Collision queries on the Panda's built-in capsules (12 capsules, 44
//! self-collision pairs) with 3 obstacles (a sphere, a box and a floor):
//! distances of every pair, then the distance Jacobians of the pairs within
//! 0.1 m, as a velocity QP controller asks each control step.
//!
//! `cargo bench -p diffik --bench collision -- --warm-up-time 1 --measurement-time 3`

#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use diffik::collision::{CollisionModel, Shape};
use diffik::{robots, SE3};
use nalgebra::Vector3;

fn panda(c: &mut Criterion) {
    let robot = robots::panda().expect("built-in Panda");
    let mut cm = CollisionModel::builtin(&robot).expect("capsules");
    let at = |x: f64, y: f64, z: f64| SE3::from_translation(Vector3::new(x, y, z));
    cm.add_obstacle("ball", Shape::sphere(0.1).unwrap(), at(0.45, 0.3, 0.55)).unwrap();
    cm.add_obstacle("crate", Shape::cuboid(Vector3::new(0.15, 0.1, 0.1)).unwrap(), at(0.5, -0.3, 0.2)).unwrap();
    cm.add_obstacle("floor", Shape::half_space(Vector3::z(), -0.1).unwrap(), SE3::identity()).unwrap();
    let mut data = robot.data();
    let mut cdata = cm.data(&robot);
    // A configuration with the wrist near the ball, nothing in contact.
    let q = [0.0, 0.3, 0.0, -2.0, 0.0, 2.3, 0.8];
    robot.forward_kinematics(&mut data, &q).unwrap();
    cm.compute(&robot, &data, &mut cdata, f64::INFINITY).unwrap();
    let near = cdata.results().iter().filter(|r| r.distance <= 0.1).count();
    println!("{} pairs, {near} within 0.1 m, min distance {:.3} m", cm.pairs().len(), cdata.min_distance());

    let mut group = c.benchmark_group("panda_collision");
    group.bench_function("distances_all_pairs", |b| {
        b.iter(|| {
            cm.compute(&robot, &data, &mut cdata, f64::INFINITY).unwrap();
            cdata.min_distance()
        })
    });
    group.bench_function("distances_and_jacobians_within_0.1", |b| {
        b.iter(|| {
            cm.compute(&robot, &data, &mut cdata, black_box(0.1)).unwrap();
            cm.compute_jacobians(&robot, &data, &mut cdata, 0.1).unwrap()
        })
    });
    group.bench_function("fk_distances_and_jacobians_within_0.1", |b| {
        b.iter(|| {
            robot.forward_kinematics(&mut data, black_box(&q)).unwrap();
            cm.compute(&robot, &data, &mut cdata, 0.1).unwrap();
            cm.compute_jacobians(&robot, &data, &mut cdata, 0.1).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, panda);
criterion_main!(benches);
