//! The shapes: sphere, capsule, box, half-space and convex hull, each in its
//! own geometry frame (m), with the bounding sphere the broad phase uses and
//! the conversion to parry's shapes for the pairs without a closed form.

use std::sync::Arc;

use nalgebra::Vector3;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::shape::ConvexPolyhedron;

use crate::error::{readable, Error, Result};

/// Most points a convex hull is built from (after duplicates are merged):
/// the hull's time grows faster than linearly with the points on it (about
/// 1.4 s for 100,000 points on a sphere), and a collision mesh needs far fewer.
pub const MAX_HULL_POINTS: usize = 100_000;

/// Largest size of a shape (m): every radius, half extent, capsule end,
/// hull point and half-space offset is at most this far from the origin.
/// Distances square such sizes (and products of them); at 1e6 m (a thousand
/// kilometres) they stay far from overflow, where a capsule of 1e150 m gave
/// NaN distances.
pub const MAX_SHAPE_SIZE: f64 = 1e6;

/// A collision shape in its geometry frame (metres).
#[derive(Debug, Clone)]
pub enum Shape {
    /// A ball of `radius` about the frame's origin.
    Sphere {
        /// Radius, m (> 0).
        radius: f64,
    },
    /// The points within `radius` of the segment from `a` to `b`.
    Capsule {
        /// One end of the segment.
        a: Vector3<f64>,
        /// The other end (may equal `a`: a sphere).
        b: Vector3<f64>,
        /// Radius, m (> 0).
        radius: f64,
    },
    /// A box centred on the origin, axes along the frame's.
    Box {
        /// Half the side lengths along x, y, z, m (each > 0).
        half_extents: Vector3<f64>,
    },
    /// The points `x` with `normal . x <= offset`: `normal` points out of the
    /// solid side (a floor is `normal = z`, `offset = 0`). Only for obstacles.
    HalfSpace {
        /// Outward unit normal (normalised when the shape is checked).
        normal: Vector3<f64>,
        /// Offset along the normal, m.
        offset: f64,
    },
    /// The convex hull of a point set; made by [`Shape::convex_hull`].
    ConvexHull(ConvexHull),
}

/// The convex hull of a point set: its vertices and parry's polyhedron.
#[derive(Debug, Clone)]
pub struct ConvexHull {
    vertices: Vec<Vector3<f64>>,
    pub(crate) poly: Arc<ConvexPolyhedron>,
}

impl ConvexHull {
    /// The hull's vertices, in the geometry frame (m).
    pub fn vertices(&self) -> &[Vector3<f64>] {
        &self.vertices
    }
}

/// Which kind of shape, for dispatch and messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// [`Shape::Sphere`]
    Sphere,
    /// [`Shape::Capsule`]
    Capsule,
    /// [`Shape::Box`]
    Box,
    /// [`Shape::HalfSpace`]
    HalfSpace,
    /// [`Shape::ConvexHull`]
    ConvexHull,
}

impl ShapeKind {
    /// Lower-case name: "sphere", "capsule", "box", "half-space", "convex hull".
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Sphere => "sphere",
            ShapeKind::Capsule => "capsule",
            ShapeKind::Box => "box",
            ShapeKind::HalfSpace => "half-space",
            ShapeKind::ConvexHull => "convex hull",
        }
    }
}

fn positive(what: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        within(what, v)
    } else {
        Err(Error::invalid(what, format!("got {}; it must be positive and finite (m)", readable(v))))
    }
}

/// Refuses a size beyond [`MAX_SHAPE_SIZE`] (in absolute value).
fn within(what: &str, v: f64) -> Result<f64> {
    if v.abs() <= MAX_SHAPE_SIZE {
        Ok(v)
    } else {
        Err(Error::invalid(
            what,
            format!(
                "got {} m; a shape's sizes and coordinates must be at most {} m so that distances stay finite",
                readable(v),
                readable(MAX_SHAPE_SIZE)
            ),
        ))
    }
}

fn finite3(what: &str, v: &Vector3<f64>) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite { what: what.to_string(), index, value: v[index] }),
        None => {
            for x in v.iter() {
                within(what, *x)?;
            }
            Ok(())
        }
    }
}

impl Shape {
    /// A sphere of `radius` (m) about the origin.
    pub fn sphere(radius: f64) -> Result<Shape> {
        Shape::Sphere { radius }.checked()
    }

    /// A capsule of `radius` whose segment of `length` (m, between the two
    /// centres of its end caps, so the whole is `length + 2 radius` long)
    /// runs along z, centred on the origin.
    pub fn capsule(radius: f64, length: f64) -> Result<Shape> {
        if !(length.is_finite() && length >= 0.0) {
            return Err(Error::invalid(
                "capsule length",
                format!("got {}; it must be >= 0 and finite (m, between the end-cap centres)", readable(length)),
            ));
        }
        within("capsule length", length)?;
        let h = 0.5 * length;
        Shape::Capsule { a: Vector3::new(0.0, 0.0, -h), b: Vector3::new(0.0, 0.0, h), radius }.checked()
    }

    /// A capsule of `radius` around the segment from `a` to `b` (m).
    pub fn capsule_between(a: Vector3<f64>, b: Vector3<f64>, radius: f64) -> Result<Shape> {
        Shape::Capsule { a, b, radius }.checked()
    }

    /// A box with these half side lengths (m), centred on the origin.
    pub fn cuboid(half_extents: Vector3<f64>) -> Result<Shape> {
        Shape::Box { half_extents }.checked()
    }

    /// The half-space `normal . x <= offset` (`normal` is normalised).
    pub fn half_space(normal: Vector3<f64>, offset: f64) -> Result<Shape> {
        Shape::HalfSpace { normal, offset }.checked()
    }

    /// The convex hull of `points` (m); duplicates are merged. The points must
    /// span a volume (not all on one plane).
    pub fn convex_hull(points: &[Vector3<f64>]) -> Result<Shape> {
        for (i, p) in points.iter().enumerate() {
            finite3(&format!("convex hull point {i}"), p)?;
        }
        let mut pts: Vec<[f64; 3]> = Vec::new();
        pts.try_reserve_exact(points.len()).map_err(|_| Error::OutOfMemory {
            what: "convex hull points".into(),
            count: points.len() as u128,
            item_bytes: 24,
        })?;
        pts.extend(points.iter().map(|p| [p.x, p.y, p.z]));
        pts.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        pts.dedup();
        if pts.len() > MAX_HULL_POINTS {
            return Err(Error::invalid(
                "convex hull",
                format!(
                    "{} distinct points; at most {MAX_HULL_POINTS} are accepted (simplify the mesh first, or load meshes \
                     as fitted capsules)",
                    pts.len()
                ),
            ));
        }
        let unique: Vec<Vector3<f64>> = pts.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect();
        check_volume(&unique)?;
        let input: Vec<PVec> = unique.iter().map(|p| PVec::new(p.x, p.y, p.z)).collect();
        // parry's hull has internal assertions; a failure there is this error, not a crash.
        let built = std::panic::catch_unwind(|| ConvexPolyhedron::from_convex_hull(&input)).ok().flatten();
        let poly = built.ok_or_else(|| {
            Error::invalid(
                "convex hull",
                "the hull of these points could not be built (they are nearly flat or degenerate); \
                 use a box or a capsule instead",
            )
        })?;
        let vertices = poly.points().iter().map(|p| Vector3::new(p.x, p.y, p.z)).collect();
        Ok(Shape::ConvexHull(ConvexHull { vertices, poly: Arc::new(poly) }))
    }

    /// Its kind.
    pub fn kind(&self) -> ShapeKind {
        match self {
            Shape::Sphere { .. } => ShapeKind::Sphere,
            Shape::Capsule { .. } => ShapeKind::Capsule,
            Shape::Box { .. } => ShapeKind::Box,
            Shape::HalfSpace { .. } => ShapeKind::HalfSpace,
            Shape::ConvexHull(_) => ShapeKind::ConvexHull,
        }
    }

    /// Checks the parameters of a shape written as an enum literal and
    /// returns it normalised (a half-space's normal of unit length).
    pub fn checked(self) -> Result<Shape> {
        match self {
            Shape::Sphere { radius } => Ok(Shape::Sphere { radius: positive("sphere radius", radius)? }),
            Shape::Capsule { a, b, radius } => {
                finite3("capsule end a", &a)?;
                finite3("capsule end b", &b)?;
                within("capsule length", (b - a).norm())?;
                Ok(Shape::Capsule { a, b, radius: positive("capsule radius", radius)? })
            }
            Shape::Box { half_extents: h } => {
                for (i, axis) in ["x", "y", "z"].iter().enumerate() {
                    positive(&format!("box half extent along {axis}"), h[i])?;
                }
                Ok(Shape::Box { half_extents: h })
            }
            Shape::HalfSpace { normal, offset } => {
                // the normal is a direction: any finite size, scaled by its largest entry first
                // so that [1e200, 1e200, 0] keeps its direction (as a joint axis does)
                if let Some(index) = normal.iter().position(|x| !x.is_finite()) {
                    return Err(Error::NonFinite { what: "half-space normal".into(), index, value: normal[index] });
                }
                if !offset.is_finite() {
                    return Err(Error::NonFinite { what: "half-space offset".into(), index: 0, value: offset });
                }
                within("half-space offset", offset)?;
                let scale = normal.amax();
                let n = if scale > 0.0 { scale * (normal / scale).norm() } else { 0.0 };
                if n.is_nan() || n <= 1e-12 {
                    return Err(Error::invalid(
                        "half-space normal",
                        format!(
                            "it has length {}; give the outward normal of the solid side, e.g. [0, 0, 1] for a floor",
                            readable(n)
                        ),
                    ));
                }
                let unit = normal / scale;
                Ok(Shape::HalfSpace { normal: unit / unit.norm(), offset })
            }
            hull @ Shape::ConvexHull(_) => Ok(hull),
        }
    }

    /// A sphere that holds the shape: centre in the geometry frame and
    /// radius (m); `None` for a half-space, which is unbounded.
    pub fn bounding_sphere(&self) -> Option<(Vector3<f64>, f64)> {
        match self {
            Shape::Sphere { radius } => Some((Vector3::zeros(), *radius)),
            Shape::Capsule { a, b, radius } => Some(((a + b) * 0.5, 0.5 * (b - a).norm() + radius)),
            Shape::Box { half_extents } => Some((Vector3::zeros(), half_extents.norm())),
            Shape::HalfSpace { .. } => None,
            Shape::ConvexHull(h) => {
                let (mut lo, mut hi) = (Vector3::repeat(f64::MAX), Vector3::repeat(f64::MIN));
                for v in &h.vertices {
                    lo = lo.inf(v);
                    hi = hi.sup(v);
                }
                let c = (lo + hi) * 0.5;
                let r = h.vertices.iter().map(|v| (v - c).norm()).fold(0.0, f64::max);
                Some((c, r))
            }
        }
    }
}

/// Refuses points that do not span a volume: the smallest principal extent
/// must be a small fraction of the largest.
fn check_volume(points: &[Vector3<f64>]) -> Result<()> {
    let flat = || {
        Error::invalid(
            "convex hull",
            format!(
                "the {} distinct points do not span a volume (fewer than 4, or all on one plane or line); \
                 use a box or a capsule for a flat part",
                points.len()
            ),
        )
    };
    if points.len() < 4 {
        return Err(flat());
    }
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let mut cov = [0.0; crate::dense::eigen::MAX * crate::dense::eigen::MAX];
    for p in points {
        let d = p - mean;
        for r in 0..3 {
            for c in 0..3 {
                cov[r * 3 + c] += d[r] * d[c] / n;
            }
        }
    }
    let mut e = [0.0; crate::dense::eigen::MAX * crate::dense::eigen::MAX];
    crate::dense::eigen::symmetric_eigen(&mut cov, &mut e, 3);
    let eig = [cov[0], cov[4], cov[8]];
    let largest = eig.iter().copied().fold(0.0, f64::max);
    let smallest = eig.iter().copied().fold(f64::MAX, f64::min);
    if !(largest > 0.0 && largest.is_finite()) || smallest <= 1e-14 * largest {
        return Err(flat());
    }
    Ok(())
}
