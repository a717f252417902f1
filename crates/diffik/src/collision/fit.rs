//! A capsule that holds a point set: its axis along the points' principal
//! direction, the smallest radius about that axis, and the shortest segment
//! whose capsule of that radius holds every point.

use nalgebra::Vector3;

use super::shapes::Shape;
use crate::dense::eigen::{symmetric_eigen, MAX};
use crate::error::{Error, Result};

/// The capsule described in the module docs, in the points' frame.
pub fn fit_capsule(points: &[Vector3<f64>]) -> Result<Shape> {
    if points.is_empty() {
        return Err(Error::invalid("capsule fit", "no points to fit a capsule to"));
    }
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let mut cov = [0.0; MAX * MAX];
    for p in points {
        let d = p - mean;
        for r in 0..3 {
            for c in 0..3 {
                cov[r * 3 + c] += d[r] * d[c] / n;
            }
        }
    }
    let mut e = [0.0; MAX * MAX];
    symmetric_eigen(&mut cov, &mut e, 3);
    let best = (0..3).max_by(|&i, &j| cov[i * 3 + i].total_cmp(&cov[j * 3 + j])).unwrap_or(2);
    let axis = Vector3::new(e[best], e[3 + best], e[6 + best]);
    let axis = if axis.norm() > 0.0 { axis.normalize() } else { Vector3::z() };
    // Axial coordinate and squared distance from the axis through the mean.
    let split = |p: &Vector3<f64>| {
        let d = p - mean;
        let t = d.dot(&axis);
        (t, (d - axis * t).norm_squared())
    };
    let radius2 = points.iter().map(|p| split(p).1).fold(0.0, f64::max);
    let radius = radius2.sqrt().max(1e-9);
    let r2 = radius * radius;
    // A point at (t, rho) is held when an end-cap centre lies within
    // sqrt(r^2 - rho^2) of t along the axis, or t lies between them.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in points {
        let (t, rho2) = split(p);
        let s = (r2 - rho2).max(0.0).sqrt();
        lo = lo.min(t + s);
        hi = hi.max(t - s);
    }
    if lo > hi {
        let m = 0.5 * (lo + hi);
        lo = m;
        hi = m;
    }
    Shape::capsule_between(mean + axis * lo, mean + axis * hi, radius)
}
