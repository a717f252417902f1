//! Unit tests of the collision module: degenerate inputs of the closed
//! forms (no NaN), the half-space placement, the mesh-mode names.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::Vector3;

use super::closed_form::{capsule_box, capsule_capsule, sphere_capsule, sphere_sphere, Contact};
use super::distance::{distance, World};
use super::shapes::Shape;
use super::urdf::MeshMode;
use crate::spatial::SE3;

fn finite(c: &Contact) -> bool {
    c.distance.is_finite()
        && c.point_a.iter().chain(c.point_b.iter()).all(|v| v.is_finite())
        && (c.normal.norm() - 1.0).abs() < 1e-12
}

#[test]
fn coincident_cores_give_a_unit_normal_not_nan() {
    let o = Vector3::zeros();
    let c = sphere_sphere(&o, 0.1, &o, 0.2);
    assert!(finite(&c) && (c.distance + 0.3).abs() < 1e-15);
    let z = Vector3::new(0.0, 0.0, 1.0);
    let c = sphere_capsule(&(z * 0.5), 0.1, &o, &z, 0.1);
    assert!(finite(&c) && c.normal.dot(&z).abs() < 1e-12, "perpendicular to the segment: {c:?}");
    let x = Vector3::new(1.0, 0.0, 0.0);
    let c = capsule_capsule(&(-x), &x, 0.1, &(-z), &z, 0.1);
    assert!(finite(&c) && (c.distance + 0.2).abs() < 1e-15 && c.normal.x.abs() < 1e-12 && c.normal.z.abs() < 1e-12);
    // Zero-length segments are points.
    let c = capsule_capsule(&o, &o, 0.1, &x, &x, 0.1);
    assert!(finite(&c) && (c.distance - 0.8).abs() < 1e-15);
}

#[test]
fn a_segment_through_a_box_is_left_to_the_penetration_search() {
    let h = Vector3::new(0.1, 0.1, 0.1);
    let x = Vector3::new(1.0, 0.0, 0.0);
    assert!(capsule_box(&(-x), &x, 0.01, &SE3::identity(), &h).is_none());
    let c =
        distance(&Shape::capsule(0.01, 2.0).unwrap(), &SE3::identity(), &Shape::cuboid(h).unwrap(), &SE3::identity())
            .unwrap();
    assert!(finite(&c) && c.distance < -0.1, "{c:?}");
}

#[test]
fn a_half_space_moves_with_its_pose() {
    let floor = Shape::half_space(Vector3::new(0.0, 0.0, 2.0), 0.5).unwrap();
    let pose = SE3::from_xyz_rpy([0.0, 0.0, 1.0], [0.0; 3]);
    match World::new(&floor, &pose) {
        World::HalfSpace { n, offset } => {
            assert_eq!(n, Vector3::z());
            assert!((offset - 1.5).abs() < 1e-15);
        }
        other => panic!("{other:?}"),
    }
    let ball = Shape::sphere(0.1).unwrap();
    let c = distance(&ball, &SE3::from_translation(Vector3::new(0.0, 0.0, 2.0)), &floor, &pose).unwrap();
    assert!((c.distance - 0.4).abs() < 1e-15 && c.normal == -Vector3::z());
}

#[test]
fn mesh_modes_parse_and_list_the_names() {
    assert_eq!(MeshMode::parse("hull").ok(), Some(MeshMode::Hull));
    assert_eq!(MeshMode::parse("capsule").ok(), Some(MeshMode::Capsule));
    let err = MeshMode::parse("cylinder").err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("hull") && err.contains("capsule"), "{err}");
}
