//! Euler-angle sets: ZYZ and roll-pitch-yaw, their matrices, extraction, and
//! the map from angle rates to angular velocity (for analytical Jacobians).

use nalgebra::{Matrix3, Vector3};

use super::se3::rpy_matrix;
use crate::error::{sci, Error, Result};

/// Which Euler-angle set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EulerConvention {
    /// R = Rz(phi) Ry(theta) Rz(psi); angles `(phi, theta, psi)`.
    Zyz,
    /// R = Rz(yaw) Ry(pitch) Rx(roll) (fixed-axis x-y-z); angles `(roll, pitch, yaw)`.
    Rpy,
}

impl EulerConvention {
    /// Parses "zyz" or "rpy"; the error lists both.
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "zyz" => Ok(Self::Zyz),
            "rpy" | "roll_pitch_yaw" => Ok(Self::Rpy),
            _ => Err(Error::UnknownName {
                kind: "Euler convention",
                name: name.to_string(),
                available: vec!["zyz".into(), "rpy".into()],
            }),
        }
    }
}

/// Rotation matrix of Euler angles `a` in `convention`.
pub fn euler_to_matrix(a: &Vector3<f64>, convention: EulerConvention) -> Matrix3<f64> {
    match convention {
        EulerConvention::Zyz => rot_z(a[0]) * rot_y(a[1]) * rot_z(a[2]),
        EulerConvention::Rpy => rpy_matrix(a[0], a[1], a[2]),
    }
}

/// Euler angles of `r`. At gimbal lock (theta = 0 or pi for ZYZ, pitch =
/// +-pi/2 for roll-pitch-yaw) the first angle is set to 0 and the other
/// absorbs the rotation, so `euler_to_matrix` still returns `r`.
pub fn matrix_to_euler(r: &Matrix3<f64>, convention: EulerConvention) -> Vector3<f64> {
    match convention {
        EulerConvention::Zyz => {
            let st = (r[(0, 2)].powi(2) + r[(1, 2)].powi(2)).sqrt();
            let theta = st.atan2(r[(2, 2)]);
            if st > 1e-12 {
                Vector3::new(r[(1, 2)].atan2(r[(0, 2)]), theta, r[(2, 1)].atan2(-r[(2, 0)]))
            } else if r[(2, 2)] > 0.0 {
                Vector3::new(0.0, theta, r[(1, 0)].atan2(r[(0, 0)]))
            } else {
                Vector3::new(0.0, theta, (-r[(1, 0)]).atan2(-r[(0, 0)]))
            }
        }
        EulerConvention::Rpy => {
            let cp = (r[(0, 0)].powi(2) + r[(1, 0)].powi(2)).sqrt();
            let pitch = (-r[(2, 0)]).atan2(cp);
            if cp > 1e-12 {
                Vector3::new(r[(2, 1)].atan2(r[(2, 2)]), pitch, r[(1, 0)].atan2(r[(0, 0)]))
            } else {
                Vector3::new(0.0, pitch, (-r[(0, 1)]).atan2(r[(1, 1)]))
            }
        }
    }
}

/// The matrix E with `omega = E(a) * a_dot` (angular velocity in base axes).
/// Its determinant is `-sin(theta)` for ZYZ and `cos(pitch)` for
/// roll-pitch-yaw; it is singular at gimbal lock.
pub fn euler_rate_matrix(a: &Vector3<f64>, convention: EulerConvention) -> Matrix3<f64> {
    match convention {
        EulerConvention::Zyz => {
            let (sp, cp) = a[0].sin_cos();
            let (st, ct) = a[1].sin_cos();
            Matrix3::new(0.0, -sp, cp * st, 0.0, cp, sp * st, 1.0, 0.0, ct)
        }
        EulerConvention::Rpy => {
            let (sp, cp) = a[1].sin_cos();
            let (sy, cy) = a[2].sin_cos();
            Matrix3::new(cy * cp, -sy, 0.0, sy * cp, cy, 0.0, -sp, 0.0, 1.0)
        }
    }
}

/// Smallest |det E| accepted before the rate map counts as gimbal lock.
pub const GIMBAL_LOCK_TOLERANCE: f64 = 1e-6;

/// E(a)^-1, or an error at (or within `GIMBAL_LOCK_TOLERANCE` of) gimbal lock.
pub fn euler_rate_matrix_inverse(a: &Vector3<f64>, convention: EulerConvention) -> Result<Matrix3<f64>> {
    let e = euler_rate_matrix(a, convention);
    let det = e.determinant();
    if det.abs() < GIMBAL_LOCK_TOLERANCE {
        let (angle, at) = match convention {
            EulerConvention::Zyz => ("theta", "theta = 0 or pi"),
            EulerConvention::Rpy => ("pitch", "pitch = +-pi/2"),
        };
        return Err(Error::Singular(format!(
            "gimbal lock: the {convention:?} rate map is singular at {at} (here {angle} = {:.6} rad, |det E| = {}); \
             use the geometric Jacobian or another Euler set",
            a[1],
            sci(det.abs(), 2)
        )));
    }
    e.try_inverse().ok_or_else(|| Error::Singular("Euler rate map is not invertible".into()))
}

/// Rotation about x by `a` radians.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y by `a` radians.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z by `a` radians.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
