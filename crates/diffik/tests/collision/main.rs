//! Collision geometry: the closed forms against parry on random pairs,
//! distance Jacobians against central differences, the built-in capsule
//! sets, the broad phase, URDF and STL loading, and the errors.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "../common/mod.rs"]
mod common;

mod closed_forms;
mod files;
mod ik;
mod jacobians;
mod model;

use common::{cases, Rng, SEED};
use diffik::collision::{self, CollisionModel, CollisionUrdfOptions, Geometry, MeshMode, Shape, Side};
use diffik::{robots, Error, Model, SE3};
use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Mat3, Pose, Rotation, Vector as PVec};

// ---------------------------------------------------------------- oracle

fn ppose(p: &SE3) -> Pose {
    let r = &p.rotation;
    let m = Mat3::from_cols(
        PVec::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
        PVec::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
        PVec::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
    );
    Pose::from_parts(PVec::new(p.translation.x, p.translation.y, p.translation.z), Rotation::from_mat3(&m))
}

fn pv(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

fn nv(v: PVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// parry's contact of two shapes, written here independently of diffik's dispatch.
fn parry_contact(a: &Shape, pa: &SE3, b: &Shape, pb: &SE3) -> collision::Contact {
    use parry3d_f64::shape as ps;
    fn boxed(s: &Shape, p: &SE3) -> (Box<dyn ps::Shape>, Pose) {
        match s {
            Shape::Sphere { radius } => (Box::new(ps::Ball::new(*radius)), ppose(p)),
            Shape::Capsule { a, b, radius } => (Box::new(ps::Capsule::new(pv(a), pv(b), *radius)), ppose(p)),
            Shape::Box { half_extents } => (Box::new(ps::Cuboid::new(pv(half_extents))), ppose(p)),
            Shape::HalfSpace { normal, offset } => {
                let moved = SE3::new(p.rotation, p.transform_point(&(normal * *offset)));
                (Box::new(ps::HalfSpace::new(pv(normal))), ppose(&moved))
            }
            Shape::ConvexHull(h) => {
                let pts: Vec<PVec> = h.vertices().iter().map(pv).collect();
                (Box::new(ps::ConvexPolyhedron::from_convex_hull(&pts).unwrap()), ppose(p))
            }
        }
    }
    if matches!(b, Shape::HalfSpace { .. }) {
        // parry 0.31 misplaces the half-space when it comes second.
        return parry_contact(b, pb, a, pa).flipped();
    }
    let (ga, qa) = boxed(a, pa);
    let (gb, qb) = boxed(b, pb);
    let c = parry3d_f64::query::contact(&qa, ga.as_ref(), &qb, gb.as_ref(), f64::MAX).unwrap().unwrap();
    collision::Contact { distance: c.dist, point_a: nv(c.point1), point_b: nv(c.point2), normal: nv(c.normal1) }
}

fn random_rotation(rng: &mut Rng) -> Matrix3<f64> {
    common::exp_so3(&(rng.unit_vector3() * rng.uniform(0.0, std::f64::consts::PI)))
}

fn random_pose(rng: &mut Rng, spread: f64) -> SE3 {
    SE3::new(random_rotation(rng), rng.vector3(-spread, spread))
}

fn random_shape(rng: &mut Rng, kind: &str) -> Shape {
    match kind {
        "sphere" => Shape::sphere(rng.uniform(0.02, 0.3)).unwrap(),
        "capsule" => {
            Shape::capsule_between(rng.vector3(-0.3, 0.3), rng.vector3(-0.3, 0.3), rng.uniform(0.02, 0.2)).unwrap()
        }
        "box" => Shape::cuboid(rng.vector3(0.02, 0.3)).unwrap(),
        "half-space" => Shape::half_space(rng.unit_vector3(), rng.uniform(-0.2, 0.2)).unwrap(),
        "hull" => {
            let pts: Vec<Vector3<f64>> = (0..12).map(|_| rng.vector3(-0.2, 0.2)).collect();
            Shape::convex_hull(&pts).unwrap()
        }
        _ => unreachable!(),
    }
}

/// A Panda with one geometry of every kind on its links and obstacles of every kind.
fn every_kind_on_panda() -> (Model, CollisionModel) {
    let robot = robots::panda().unwrap();
    let f = |n: &str| robot.frame_id(n).unwrap();
    let hull_pts: Vec<Vector3<f64>> = (0..10)
        .map(|i| {
            let a = i as f64 * 0.7;
            Vector3::new(0.05 * a.cos(), 0.05 * a.sin(), if i % 2 == 0 { -0.06 } else { 0.06 })
        })
        .collect();
    let geometries = vec![
        Geometry {
            name: "l1".into(),
            frame: f("panda_link1"),
            placement: SE3::identity(),
            shape: Shape::capsule(0.06, 0.2).unwrap(),
        },
        Geometry {
            name: "l3".into(),
            frame: f("panda_link3"),
            placement: SE3::from_xyz_rpy([0.0, 0.0, -0.1], [0.3, 0.0, 0.0]),
            shape: Shape::convex_hull(&hull_pts).unwrap(),
        },
        Geometry {
            name: "l5".into(),
            frame: f("panda_link5"),
            placement: SE3::from_xyz_rpy([0.0, 0.03, -0.15], [0.0, 0.2, 0.1]),
            shape: Shape::cuboid(Vector3::new(0.04, 0.05, 0.08)).unwrap(),
        },
        Geometry {
            name: "hand".into(),
            frame: f("panda_hand"),
            placement: SE3::from_xyz_rpy([0.0, 0.0, 0.05], [0.0; 3]),
            shape: Shape::sphere(0.05).unwrap(),
        },
    ];
    // Every pair of the four, given by name: the neutral-pose rule would drop the hand-link 5 pair.
    let names = ["l1", "l3", "l5", "hand"];
    let pairs: Vec<(String, String)> =
        (0..4).flat_map(|i| (i + 1..4).map(move |j| (names[i].to_string(), names[j].to_string()))).collect();
    let mut cm = CollisionModel::new(&robot, geometries, Some(&pairs)).unwrap();
    let t = |x: f64, y: f64, z: f64| SE3::from_xyz_rpy([x, y, z], [0.1, 0.2, 0.3]);
    cm.add_obstacle("ball", Shape::sphere(0.1).unwrap(), t(0.5, 0.3, 0.5)).unwrap();
    cm.add_obstacle("bar", Shape::capsule(0.05, 0.6).unwrap(), t(-0.4, 0.4, 0.6)).unwrap();
    cm.add_obstacle("crate", Shape::cuboid(Vector3::new(0.1, 0.2, 0.15)).unwrap(), t(0.6, -0.4, 0.3)).unwrap();
    cm.add_obstacle("floor", Shape::half_space(Vector3::z(), -0.1).unwrap(), SE3::identity()).unwrap();
    cm.add_obstacle("rock", Shape::convex_hull(&hull_pts).unwrap(), t(-0.5, -0.5, 0.4)).unwrap();
    (robot, cm)
}
