//! Unit quaternions for rotations, stored and exchanged as `(x, y, z, w)`
//! (vector part first, as `scipy.spatial.transform.Rotation`).
//!
//! `q = w + x i + y j + z k` rotates by `theta` about unit axis `k` when
//! `(x, y, z) = sin(theta / 2) k` and `w = cos(theta / 2)`; `q` and `-q` are
//! the same rotation. Products are Hamilton products: `(a * b)` applies `b`
//! first, like `R_a * R_b`.

use nalgebra::{Matrix3, Vector3};

use super::series::sinc;
use crate::error::{Error, Result};

/// A quaternion `(x, y, z, w)`. Rotation methods expect unit length; use
/// [`Quaternion::normalize`] on other input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    /// i component.
    pub x: f64,
    /// j component.
    pub y: f64,
    /// k component.
    pub z: f64,
    /// Scalar component.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::identity()
    }
}

impl Quaternion {
    /// From components in `(x, y, z, w)` order; not normalized.
    pub const fn new(x: f64, y: f64, z: f64, w: f64) -> Self {
        Self { x, y, z, w }
    }

    /// The identity rotation `(0, 0, 0, 1)`.
    pub const fn identity() -> Self {
        Self::new(0.0, 0.0, 0.0, 1.0)
    }

    /// From `[x, y, z, w]`; not normalized.
    pub const fn from_array(q: [f64; 4]) -> Self {
        Self::new(q[0], q[1], q[2], q[3])
    }

    /// As `[x, y, z, w]`.
    pub const fn to_array(&self) -> [f64; 4] {
        [self.x, self.y, self.z, self.w]
    }

    /// The vector part `(x, y, z)`; `sin(theta / 2) k` for a unit quaternion.
    pub fn vector(&self) -> Vector3<f64> {
        Vector3::new(self.x, self.y, self.z)
    }

    /// Euclidean norm of the four components.
    pub fn norm(&self) -> f64 {
        self.dot(self).sqrt()
    }

    /// Four-component dot product; `|a . b|` is `cos` of half the angle between unit rotations.
    pub fn dot(&self, other: &Quaternion) -> f64 {
        self.x * other.x + self.y * other.y + self.z * other.z + self.w * other.w
    }

    /// Scaled to unit length. Fails on a zero or non-finite quaternion.
    pub fn normalize(&self) -> Result<Quaternion> {
        let n = self.norm();
        if !n.is_finite() || n == 0.0 {
            return Err(Error::invalid(
                "quaternion",
                format!("expected finite nonzero (x, y, z, w), got ({}, {}, {}, {})", self.x, self.y, self.z, self.w),
            ));
        }
        Ok(self.scale(1.0 / n))
    }

    /// `(-x, -y, -z, w)`: the inverse rotation of a unit quaternion.
    pub fn conjugate(&self) -> Quaternion {
        Self::new(-self.x, -self.y, -self.z, self.w)
    }

    /// `-q`, the same rotation on the other hemisphere.
    pub fn negate(&self) -> Quaternion {
        self.scale(-1.0)
    }

    /// The Hamilton product `self * other`.
    pub fn mul(&self, other: &Quaternion) -> Quaternion {
        let (a, b) = (self.vector(), other.vector());
        let v = b * self.w + a * other.w + a.cross(&b);
        Self::new(v.x, v.y, v.z, self.w * other.w - a.dot(&b))
    }

    /// The same rotation with `w >= 0`, i.e. angle in `[0, pi]`.
    pub fn canonical(&self) -> Quaternion {
        if self.w < 0.0 {
            self.negate()
        } else {
            *self
        }
    }

    /// The rotation matrix of a unit quaternion.
    pub fn to_matrix(&self) -> Matrix3<f64> {
        let Quaternion { x, y, z, w } = *self;
        let (xx, yy, zz) = (x * x, y * y, z * z);
        let (xy, xz, yz) = (x * y, x * z, y * z);
        let (wx, wy, wz) = (w * x, w * y, w * z);
        Matrix3::new(
            1.0 - 2.0 * (yy + zz),
            2.0 * (xy - wz),
            2.0 * (xz + wy),
            2.0 * (xy + wz),
            1.0 - 2.0 * (xx + zz),
            2.0 * (yz - wx),
            2.0 * (xz - wy),
            2.0 * (yz + wx),
            1.0 - 2.0 * (xx + yy),
        )
    }

    /// The unit quaternion (with `w >= 0`) of a rotation matrix, by
    /// Shepperd's method: the largest of `|w|, |x|, |y|, |z|` is taken from a
    /// square root of the diagonal, the others from off-diagonal sums and
    /// differences divided by it, so no division is by a small number.
    ///
    /// Precondition: `r` is a rotation; small orthonormality errors are
    /// absorbed by the final normalization. Non-finite input gives NaN.
    pub fn from_matrix(r: &Matrix3<f64>) -> Quaternion {
        let (r00, r11, r22) = (r[(0, 0)], r[(1, 1)], r[(2, 2)]);
        let trace = r00 + r11 + r22;
        let q = if trace >= r00 && trace >= r11 && trace >= r22 {
            let w = 0.5 * (1.0 + trace).sqrt();
            let f = 0.25 / w;
            Self::new((r[(2, 1)] - r[(1, 2)]) * f, (r[(0, 2)] - r[(2, 0)]) * f, (r[(1, 0)] - r[(0, 1)]) * f, w)
        } else if r00 >= r11 && r00 >= r22 {
            let x = 0.5 * (1.0 + r00 - r11 - r22).sqrt();
            let f = 0.25 / x;
            Self::new(x, (r[(0, 1)] + r[(1, 0)]) * f, (r[(0, 2)] + r[(2, 0)]) * f, (r[(2, 1)] - r[(1, 2)]) * f)
        } else if r11 >= r22 {
            let y = 0.5 * (1.0 - r00 + r11 - r22).sqrt();
            let f = 0.25 / y;
            Self::new((r[(0, 1)] + r[(1, 0)]) * f, y, (r[(1, 2)] + r[(2, 1)]) * f, (r[(0, 2)] - r[(2, 0)]) * f)
        } else {
            let z = 0.5 * (1.0 - r00 - r11 + r22).sqrt();
            let f = 0.25 / z;
            Self::new((r[(0, 2)] + r[(2, 0)]) * f, (r[(1, 2)] + r[(2, 1)]) * f, z, (r[(1, 0)] - r[(0, 1)]) * f)
        };
        q.scale(1.0 / q.norm()).canonical()
    }

    /// The unit quaternion of the rotation vector `w` (rad; see
    /// [`exp_so3`](super::exp_so3)).
    pub fn from_rotation_vector(w: &Vector3<f64>) -> Quaternion {
        let half = 0.5 * w.norm();
        let v = w * (0.5 * sinc(half));
        Self::new(v.x, v.y, v.z, half.cos())
    }

    /// The rotation vector (rad, angle in `[0, pi]`) of a unit quaternion;
    /// `q` and `-q` give the same vector.
    pub fn to_rotation_vector(&self) -> Vector3<f64> {
        let q = self.canonical();
        let v = q.vector();
        let s = v.norm();
        if s == 0.0 {
            return Vector3::zeros();
        }
        // atan2 keeps the angle accurate near 0 and near pi (w -> 0).
        v * (2.0 * s.atan2(q.w) / s)
    }

    /// Rotation by `angle` (rad) about `axis` (any nonzero length). Fails if
    /// `axis` is zero or an input is not finite.
    pub fn from_axis_angle(axis: &Vector3<f64>, angle: f64) -> Result<Quaternion> {
        let n = axis.norm();
        if !n.is_finite() || n == 0.0 || !angle.is_finite() {
            return Err(Error::invalid(
                "axis, angle",
                format!(
                    "expected a finite nonzero axis and finite angle, got axis [{}, {}, {}], angle {angle}",
                    axis.x, axis.y, axis.z
                ),
            ));
        }
        let (s, c) = (0.5 * angle).sin_cos();
        let v = axis * (s / n);
        Ok(Self::new(v.x, v.y, v.z, c))
    }

    fn scale(&self, f: f64) -> Quaternion {
        Self::new(self.x * f, self.y * f, self.z * f, self.w * f)
    }
}

impl std::ops::Mul for Quaternion {
    type Output = Quaternion;
    fn mul(self, rhs: Quaternion) -> Quaternion {
        Quaternion::mul(&self, &rhs)
    }
}

/// Quaternion orientation error `dq = desired * current^-1` (unit inputs),
/// so `dq * current = desired` with the rotation in base axes. The sign is
/// chosen with `w >= 0`, the short way round (angle at most pi), since `q`
/// and `-q` are the same orientation.
///
/// `dq.vector()` is the notes' `n` error, `sin(theta / 2) k` (about half
/// the rotation vector for small errors); `dq.to_rotation_vector()` is the
/// exact axis-angle error, equal to
/// [`rotation_error`](super::rotation_error) of the matrices.
pub fn quaternion_error(current: &Quaternion, desired: &Quaternion) -> Quaternion {
    desired.mul(&current.conjugate()).canonical()
}
