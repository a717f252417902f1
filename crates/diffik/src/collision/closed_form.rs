//! Closed-form signed distances between spheres, capsules, half-spaces and
//! boxes, in base coordinates: a sphere and a capsule are a point and a
//! segment grown by a radius, so their distance is that of the cores less
//! the radii, exact for penetration too (a convex core grown by `r` is left
//! through its nearest boundary point).

use nalgebra::Vector3;

use crate::spatial::SE3;

/// The signed distance between two shapes `a` and `b` and where it is
/// attained, all in base coordinates (m).
///
/// `point_b - point_a = distance * normal`: `normal` is the unit vector from
/// `a` towards `b` (moving `b` along it increases the distance), `distance`
/// is negative when the shapes overlap (minus the penetration depth).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Signed distance, m; negative = penetration depth.
    pub distance: f64,
    /// Witness point on (or, when penetrating, deepest in) shape `a`.
    pub point_a: Vector3<f64>,
    /// Witness point on shape `b`.
    pub point_b: Vector3<f64>,
    /// Unit normal from `a` to `b`.
    pub normal: Vector3<f64>,
}

impl Contact {
    /// The same contact seen from `b`.
    #[inline]
    pub fn flipped(&self) -> Contact {
        Contact { distance: self.distance, point_a: self.point_b, point_b: self.point_a, normal: -self.normal }
    }
}

/// Below this core distance (m) the direction between the cores is not
/// taken from their difference.
const TINY: f64 = 1e-12;

/// Two cores at `xa`, `xb` grown by `ra`, `rb`; `fallback` is the normal
/// when the cores meet.
#[inline]
fn grown(xa: Vector3<f64>, xb: Vector3<f64>, ra: f64, rb: f64, fallback: impl FnOnce() -> Vector3<f64>) -> Contact {
    let d = xb - xa;
    let len = d.norm();
    let normal = if len > TINY { d / len } else { fallback() };
    Contact { distance: len - ra - rb, point_a: xa + normal * ra, point_b: xb - normal * rb, normal }
}

/// A unit vector perpendicular to `v` (any, when `v` is zero: z).
fn perpendicular(v: &Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n <= TINY {
        return Vector3::z();
    }
    let u = v / n;
    let other = if u.x.abs() < 0.6 { Vector3::x() } else { Vector3::y() };
    u.cross(&other).normalize()
}

/// Sphere (centre `ca`, radius `ra`) to sphere.
#[inline]
pub fn sphere_sphere(ca: &Vector3<f64>, ra: f64, cb: &Vector3<f64>, rb: f64) -> Contact {
    grown(*ca, *cb, ra, rb, Vector3::z)
}

/// The point of segment `[a, b]` closest to `p`, and its parameter in [0, 1].
#[inline]
pub fn closest_on_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> (Vector3<f64>, f64) {
    let d = b - a;
    let dd = d.norm_squared();
    let t = if dd > 0.0 { ((p - a).dot(&d) / dd).clamp(0.0, 1.0) } else { 0.0 };
    (a + d * t, t)
}

/// Sphere to capsule (segment `[a, b]`, radius `rb`).
#[inline]
pub fn sphere_capsule(c: &Vector3<f64>, r: f64, a: &Vector3<f64>, b: &Vector3<f64>, rb: f64) -> Contact {
    let (x, _) = closest_on_segment(c, a, b);
    grown(*c, x, r, rb, || perpendicular(&(b - a)))
}

/// Closest points of segments `[p1, q1]` and `[p2, q2]`: `(x1, x2)`. When
/// they are parallel and overlap, one of the closest pairs.
pub fn segment_segment(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t) = if a <= 0.0 && e <= 0.0 {
        (0.0, 0.0)
    } else if a <= 0.0 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= 0.0 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Not parallel: the closest point of the lines, clamped to the first segment.
            let mut s = if denom > 1e-14 * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    (p1 + d1 * s, p2 + d2 * t)
}

/// Capsule (segment `[a1, b1]`, radius `r1`) to capsule.
#[inline]
pub fn capsule_capsule(
    a1: &Vector3<f64>,
    b1: &Vector3<f64>,
    r1: f64,
    a2: &Vector3<f64>,
    b2: &Vector3<f64>,
    r2: f64,
) -> Contact {
    let (x1, x2) = segment_segment(a1, b1, a2, b2);
    grown(x1, x2, r1, r2, || {
        let d1 = b1 - a1;
        let n = d1.cross(&(b2 - a2));
        if n.norm() > TINY {
            n.normalize()
        } else {
            perpendicular(&d1)
        }
    })
}

/// Sphere to the half-space `n . x <= offset` (unit `n`, base coordinates).
#[inline]
pub fn sphere_half_space(c: &Vector3<f64>, r: f64, n: &Vector3<f64>, offset: f64) -> Contact {
    let height = n.dot(c) - offset;
    Contact { distance: height - r, point_a: c - n * r, point_b: c - n * height, normal: -n }
}

/// Capsule to the half-space `n . x <= offset`: the lower end (the middle of
/// the segment when it lies parallel to the plane).
#[inline]
pub fn capsule_half_space(a: &Vector3<f64>, b: &Vector3<f64>, r: f64, n: &Vector3<f64>, offset: f64) -> Contact {
    let (ha, hb) = (n.dot(a), n.dot(b));
    let x = if ha < hb {
        *a
    } else if hb < ha {
        *b
    } else {
        (a + b) * 0.5
    };
    sphere_half_space(&x, r, n, offset)
}

/// Sphere (centre `c`, radius `r`) to a box with half extents `h` placed at `pose`.
pub fn sphere_box(c: &Vector3<f64>, r: f64, pose: &SE3, h: &Vector3<f64>) -> Contact {
    let local = pose.rotation.tr_mul(&(c - pose.translation));
    let clamped = Vector3::new(local.x.clamp(-h.x, h.x), local.y.clamp(-h.y, h.y), local.z.clamp(-h.z, h.z));
    let gap = clamped - local;
    let len = gap.norm();
    if len > TINY {
        let normal = pose.rotation * (gap / len);
        return Contact { distance: len - r, point_a: c + normal * r, point_b: pose.transform_point(&clamped), normal };
    }
    // Centre inside (or on) the box: it leaves through the nearest face.
    let mut axis = 0;
    let mut depth = f64::MAX;
    for i in 0..3 {
        let d = h[i] - local[i].abs();
        if d < depth {
            depth = d;
            axis = i;
        }
    }
    let sign = if local[axis] < 0.0 { -1.0 } else { 1.0 };
    let mut face = local;
    face[axis] = sign * h[axis];
    let mut out = Vector3::zeros();
    out[axis] = sign;
    let normal = -(pose.rotation * out);
    Contact { distance: -(depth + r), point_a: c + normal * r, point_b: pose.transform_point(&face), normal }
}

/// Capsule (segment `[a, b]`, radius `r`) to a box with half extents `h` at
/// `pose`, exact while the segment stays outside the box (`None` when it
/// meets it): the squared distance from the box along the segment is
/// piecewise quadratic between the parameters where a coordinate crosses a
/// face plane, so each piece is minimised in closed form.
pub fn capsule_box(a: &Vector3<f64>, b: &Vector3<f64>, r: f64, pose: &SE3, h: &Vector3<f64>) -> Option<Contact> {
    let p = pose.rotation.tr_mul(&(a - pose.translation));
    let d = pose.rotation.tr_mul(&(b - a));
    let mut cuts = [0.0; 8];
    let mut n = 0;
    cuts[n] = 0.0;
    n += 1;
    for i in 0..3 {
        if d[i] != 0.0 {
            for face in [-h[i], h[i]] {
                let t = (face - p[i]) / d[i];
                if t > 0.0 && t < 1.0 {
                    cuts[n] = t;
                    n += 1;
                }
            }
        }
    }
    cuts[n] = 1.0;
    n += 1;
    let cuts = &mut cuts[..n];
    cuts.sort_by(|x, y| x.total_cmp(y));
    let gap = |t: f64| {
        let x = p + d * t;
        let q = Vector3::new(x.x.clamp(-h.x, h.x), x.y.clamp(-h.y, h.y), x.z.clamp(-h.z, h.z));
        (x, q, (x - q).norm_squared())
    };
    let (mut best_t, mut best) = (0.0, f64::INFINITY);
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let mid = p + d * (0.5 * (t0 + t1));
        // On this piece each coordinate stays on one side of its slab.
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..3 {
            let offset = if mid[i] > h[i] {
                h[i]
            } else if mid[i] < -h[i] {
                -h[i]
            } else {
                continue;
            };
            num += (p[i] - offset) * d[i];
            den += d[i] * d[i];
        }
        let t = if den > 0.0 { (-num / den).clamp(t0, t1) } else { t0 };
        for t in [t, t0, t1] {
            let f = gap(t).2;
            if f < best {
                best = f;
                best_t = t;
            }
        }
    }
    let (x, q, f) = gap(best_t);
    let len = f.sqrt();
    if len.is_nan() || len <= TINY {
        return None;
    }
    let normal = pose.rotation * ((q - x) / len);
    let on_segment = pose.transform_point(&x);
    Some(Contact { distance: len - r, point_a: on_segment + normal * r, point_b: pose.transform_point(&q), normal })
}
