//! The distance between two placed shapes: a closed form where one exists
//! (sphere, capsule against sphere, capsule, half-space; sphere against box),
//! parry's GJK/EPA otherwise.

use nalgebra::Vector3;
use parry3d_f64::math::{Mat3, Pose, Rotation, Vector as PVec};
use parry3d_f64::shape::{Ball, Capsule, Cuboid, HalfSpace, Segment};

use super::closed_form::{self as cf, Contact};
use super::shapes::Shape;
use crate::error::{Error, Result};
use crate::spatial::SE3;

/// A shape's features in base coordinates, computed once per placement.
#[derive(Debug, Clone, Copy)]
pub(crate) enum World {
    Sphere { c: Vector3<f64>, r: f64 },
    Capsule { a: Vector3<f64>, b: Vector3<f64>, r: f64 },
    HalfSpace { n: Vector3<f64>, offset: f64 },
    Box { h: Vector3<f64> },
    Hull,
}

impl World {
    /// The features of `shape` placed at `pose` (geometry frame in base).
    #[inline]
    pub(crate) fn new(shape: &Shape, pose: &SE3) -> World {
        match shape {
            Shape::Sphere { radius } => World::Sphere { c: pose.translation, r: *radius },
            Shape::Capsule { a, b, radius } => {
                World::Capsule { a: pose.transform_point(a), b: pose.transform_point(b), r: *radius }
            }
            Shape::HalfSpace { normal, offset } => {
                let n = pose.rotation * normal;
                World::HalfSpace { n, offset: offset + n.dot(&pose.translation) }
            }
            Shape::Box { half_extents } => World::Box { h: *half_extents },
            Shape::ConvexHull(_) => World::Hull,
        }
    }
}

/// Signed distance, witness points and normal between `a` placed at
/// `pose_a` and `b` at `pose_b` (both in base coordinates). Two half-spaces
/// have no distance and are refused.
pub fn distance(a: &Shape, pose_a: &SE3, b: &Shape, pose_b: &SE3) -> Result<Contact> {
    let wa = World::new(a, pose_a);
    let wb = World::new(b, pose_b);
    placed_distance(a, pose_a, &wa, b, pose_b, &wb)
}

/// [`distance`] with the features already in base coordinates.
#[inline]
pub(crate) fn placed_distance(
    a_shape: &Shape,
    pose_a: &SE3,
    wa: &World,
    b_shape: &Shape,
    pose_b: &SE3,
    wb: &World,
) -> Result<Contact> {
    use World as W;
    Ok(match (wa, wb) {
        (W::Sphere { c: ca, r: ra }, W::Sphere { c: cb, r: rb }) => cf::sphere_sphere(ca, *ra, cb, *rb),
        (W::Sphere { c, r }, W::Capsule { a, b, r: rb }) => cf::sphere_capsule(c, *r, a, b, *rb),
        (W::Capsule { a, b, r: ra }, W::Sphere { c, r }) => cf::sphere_capsule(c, *r, a, b, *ra).flipped(),
        (W::Capsule { a: a1, b: b1, r: r1 }, W::Capsule { a: a2, b: b2, r: r2 }) => {
            cf::capsule_capsule(a1, b1, *r1, a2, b2, *r2)
        }
        (W::Sphere { c, r }, W::HalfSpace { n, offset }) => cf::sphere_half_space(c, *r, n, *offset),
        (W::HalfSpace { n, offset }, W::Sphere { c, r }) => cf::sphere_half_space(c, *r, n, *offset).flipped(),
        (W::Capsule { a, b, r }, W::HalfSpace { n, offset }) => cf::capsule_half_space(a, b, *r, n, *offset),
        (W::HalfSpace { n, offset }, W::Capsule { a, b, r }) => cf::capsule_half_space(a, b, *r, n, *offset).flipped(),
        (W::Sphere { c, r }, W::Box { h }) => cf::sphere_box(c, *r, pose_b, h),
        (W::Box { h }, W::Sphere { c, r }) => cf::sphere_box(c, *r, pose_a, h).flipped(),
        (W::Capsule { a, b, r }, W::Box { h }) => match cf::capsule_box(a, b, *r, pose_b, h) {
            Some(c) => c,
            None => parry_distance(a_shape, pose_a, b_shape, pose_b)?,
        },
        (W::Box { h }, W::Capsule { a, b, r }) => match cf::capsule_box(a, b, *r, pose_a, h) {
            Some(c) => c.flipped(),
            None => parry_distance(a_shape, pose_a, b_shape, pose_b)?,
        },
        (W::HalfSpace { .. }, W::HalfSpace { .. }) => {
            return Err(Error::invalid(
                "pair",
                "two half-spaces have no distance (they always meet unless parallel); \
                 give obstacles other shapes or leave this pair out",
            ))
        }
        _ => parry_distance(a_shape, pose_a, b_shape, pose_b)?,
    })
}

/// A parry pose from an SE3.
#[inline]
pub(crate) fn parry_pose(pose: &SE3) -> Pose {
    let r = &pose.rotation;
    let m = Mat3::from_cols(
        PVec::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
        PVec::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
        PVec::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
    );
    let t = &pose.translation;
    Pose::from_parts(PVec::new(t.x, t.y, t.z), Rotation::from_mat3(&m).normalize())
}

#[inline]
fn v3(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

#[inline]
fn na(v: PVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// Calls `f` with `shape` as a parry shape and the pose parry expects for it
/// (a half-space through the origin, moved out to its offset).
fn with_parry<R>(shape: &Shape, pose: &SE3, f: impl FnOnce(&dyn parry3d_f64::shape::Shape, &Pose) -> R) -> R {
    match shape {
        Shape::Sphere { radius } => f(&Ball::new(*radius), &parry_pose(pose)),
        Shape::Capsule { a, b, radius } if *radius == 0.0 => f(&Segment::new(v3(a), v3(b)), &parry_pose(pose)),
        Shape::Capsule { a, b, radius } => f(&Capsule::new(v3(a), v3(b), *radius), &parry_pose(pose)),
        Shape::Box { half_extents } => f(&Cuboid::new(v3(half_extents)), &parry_pose(pose)),
        Shape::HalfSpace { normal, offset } => {
            let moved = SE3::new(pose.rotation, pose.transform_point(&(normal * *offset)));
            f(&HalfSpace::new(v3(normal)), &parry_pose(&moved))
        }
        Shape::ConvexHull(h) => f(h.poly.as_ref(), &parry_pose(pose)),
    }
}

/// The signed distance by parry's contact query (GJK, EPA inside). A
/// capsule enters as its segment and the radius is added afterwards (exact:
/// a convex core grown by `r` is `r` closer, or `r` deeper), because parry's
/// GJK stops early on rounded shapes (errors near 1e-5 m) and is far tighter
/// on polytopes. A half-space goes first: parry 0.31's (shape, half-space)
/// order places the half-space at the inverse of its relative pose.
fn parry_distance(a: &Shape, pose_a: &SE3, b: &Shape, pose_b: &SE3) -> Result<Contact> {
    if matches!(b, Shape::HalfSpace { .. }) && !matches!(a, Shape::HalfSpace { .. }) {
        return parry_distance(b, pose_b, a, pose_a).map(|c| c.flipped());
    }
    let core = |s: &Shape| match s {
        Shape::Capsule { a, b, radius } => (Shape::Capsule { a: *a, b: *b, radius: 0.0 }, *radius),
        other => (other.clone(), 0.0),
    };
    if let (Shape::Capsule { .. }, _) | (_, Shape::Capsule { .. }) = (a, b) {
        let ((ca, ra), (cb, rb)) = (core(a), core(b));
        let c = parry_in_order(&ca, pose_a, &cb, pose_b)?;
        return Ok(Contact {
            distance: c.distance - ra - rb,
            point_a: c.point_a + c.normal * ra,
            point_b: c.point_b - c.normal * rb,
            normal: c.normal,
        });
    }
    parry_in_order(a, pose_a, b, pose_b)
}

fn parry_in_order(a: &Shape, pose_a: &SE3, b: &Shape, pose_b: &SE3) -> Result<Contact> {
    let unsupported =
        || Error::invalid("pair", format!("no distance between a {} and a {}", a.kind().name(), b.kind().name()));
    // parry asserts on cases it thinks unreachable; such a failure is taken as
    // "no contact found" and answered by the closest points below, not a crash.
    let contact = || {
        with_parry(a, pose_a, |ga, pa| {
            with_parry(b, pose_b, |gb, pb| parry3d_f64::query::contact(pa, ga, pb, gb, f64::MAX).ok())
        })
    };
    let found = std::panic::catch_unwind(std::panic::AssertUnwindSafe(contact))
        .unwrap_or(Some(None))
        .ok_or_else(unsupported)?;
    if let Some(c) = found {
        let contact = Contact { distance: c.dist, point_a: na(c.point1), point_b: na(c.point2), normal: na(c.normal1) };
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if contact.distance.is_finite()
            && finite(&contact.normal)
            && finite(&contact.point_a)
            && finite(&contact.point_b)
        {
            return Ok(contact);
        }
    }
    // The penetration search found nothing (a degenerate overlap): the
    // shapes touch or overlap by a negligible depth; take the closest points.
    let closest = || {
        with_parry(a, pose_a, |ga, pa| {
            with_parry(b, pose_b, |gb, pb| parry3d_f64::query::closest_points(pa, ga, pb, gb, f64::MAX).ok())
        })
    };
    let points =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(closest)).ok().flatten().ok_or_else(unsupported)?;
    let (pa, pb) = match points {
        parry3d_f64::query::ClosestPoints::WithinMargin(p1, p2) if na(p1 - p2).iter().all(|v| v.is_finite()) => {
            (na(p1), na(p2))
        }
        _ => (pose_a.translation, pose_a.translation),
    };
    let d = pb - pa;
    let len = d.norm();
    let normal = if len > 1e-12 {
        d / len
    } else {
        let between = pose_b.translation - pose_a.translation;
        if between.norm() > 1e-12 {
            between.normalize()
        } else {
            Vector3::z()
        }
    };
    Ok(Contact { distance: len, point_a: pa, point_b: pb, normal })
}
