//! Orientation error between a current rotation `R_c` and a desired one
//! `R_d`, as a 3-vector for the angular rows of a Cartesian controller.
//!
//! | kind | vector | exact? |
//! |---|---|---|
//! | [`OrientationErrorKind::AxisAngle`] | `theta k`, the log of `R_c^T R_d` (current axes) or of `R_d R_c^T` (base axes), rad | yes, for every angle in `[0, pi]` |
//! | [`OrientationErrorKind::Quaternion`] | vector part `sin(theta/2) k` of the error quaternion, short way round (`w >= 0`) | yes (a different length: about `theta/2` for small angles) |
//! | [`OrientationErrorKind::Zyz`], [`OrientationErrorKind::Rpy`] | `a_d - a_c`, Euler-angle differences wrapped to `(-pi, pi]`, rad | no: a small-angle approximation |
//!
//! Euler differences are coordinate differences, not a vector in any frame:
//! `a_d - a_c ~ E(a_c)^-1 e` for a small base-axes error `e` (see
//! [`euler_rate_matrix`](super::euler_rate_matrix)), so they equal the
//! rotation vector only where `E = I` (roll-pitch-yaw near zero), are off
//! by `O(theta^2)` for larger errors, and blow up near gimbal lock (ZYZ
//! `theta = 0`, which includes the identity; roll-pitch-yaw `pitch = +-pi/2`).

use nalgebra::{Matrix3, Vector3};

use super::euler::{matrix_to_euler, EulerConvention};
use super::quaternion::{quaternion_error, Quaternion};
use super::so3::{check_rotation, log_so3};
use crate::error::{Error, Result};

/// Which orientation error [`orientation_error`] returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrientationErrorKind {
    /// Rotation vector `theta k` (rad) of the error rotation; exact.
    #[default]
    AxisAngle,
    /// Vector part `sin(theta/2) k` of the error quaternion with `w >= 0`.
    Quaternion,
    /// ZYZ Euler-angle differences `(dphi, dtheta, dpsi)`, rad; approximate.
    Zyz,
    /// Roll-pitch-yaw differences `(droll, dpitch, dyaw)`, rad; approximate.
    Rpy,
}

impl OrientationErrorKind {
    /// Every accepted name, for error messages.
    pub const NAMES: [&'static str; 4] = ["axis_angle", "quaternion", "zyz", "rpy"];

    /// Parses "axis_angle", "quaternion", "zyz" or "rpy"; the error lists them.
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "axis_angle" | "axis-angle" | "axisangle" => Ok(Self::AxisAngle),
            "quaternion" | "quat" => Ok(Self::Quaternion),
            "zyz" => Ok(Self::Zyz),
            "rpy" | "roll_pitch_yaw" => Ok(Self::Rpy),
            _ => Err(Error::UnknownName {
                kind: "orientation error kind",
                name: name.to_string(),
                available: Self::NAMES.iter().map(|s| s.to_string()).collect(),
            }),
        }
    }

    /// True for the Euler-angle differences, which have no frame.
    pub fn is_euler(self) -> bool {
        matches!(self, Self::Zyz | Self::Rpy)
    }
}

/// In which axes [`orientation_error`] expresses an axis-angle or
/// quaternion error vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ErrorAxes {
    /// Base axes: `log(R_d R_c^T)`, so `exp(e) R_c = R_d`. Use with a
    /// world- or space-referenced Jacobian's angular rows.
    #[default]
    Base,
    /// Current (tip) axes: `log(R_c^T R_d)`, so `R_c exp(e) = R_d` (the
    /// notes' `R_cd`). Use with a body Jacobian.
    Current,
}

impl ErrorAxes {
    /// Parses "base" (also "world") or "current" (also "body", "local").
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "base" | "world" => Ok(Self::Base),
            "current" | "body" | "local" => Ok(Self::Current),
            _ => Err(Error::UnknownName {
                kind: "error frame",
                name: name.to_string(),
                available: vec!["base".into(), "current".into()],
            }),
        }
    }
}

/// The orientation error from `current` to `desired` (both rotation
/// matrices, checked to [`super::ROTATION_TOLERANCE`]) as a 3-vector.
///
/// - `AxisAngle`: `theta k` with `theta` in `[0, pi]`, in `axes`; accurate
///   near 0 and near pi (at exactly pi, `k` and `-k` are the same rotation).
/// - `Quaternion`: `sin(theta/2) k` in `axes`, from `q_d q_c^-1` (base) or
///   `q_c^-1 q_d` (current), sign chosen with `w >= 0`: the short way round.
/// - `Zyz`, `Rpy`: Euler-angle differences `a_d - a_c`, each wrapped to
///   `(-pi, pi]`; a small-angle approximation with no frame, so `axes` must
///   be [`ErrorAxes::Base`] (the default).
///
/// Errors: an input that is not a rotation (the message names it and says
/// how far it is off); `Current` axes with an Euler kind.
pub fn orientation_error(
    current: &Matrix3<f64>,
    desired: &Matrix3<f64>,
    kind: OrientationErrorKind,
    axes: ErrorAxes,
) -> Result<Vector3<f64>> {
    check_rotation("R_current", current)?;
    check_rotation("R_desired", desired)?;
    if kind.is_euler() && axes == ErrorAxes::Current {
        return Err(Error::invalid(
            "frame",
            "Euler-angle differences are differences of coordinates, not a vector in a frame; \
             use frame='base' (the default) or kind='axis_angle' / 'quaternion'",
        ));
    }
    Ok(orientation_error_unchecked(current, desired, kind, axes))
}

/// [`orientation_error`] without the input checks, for hot loops whose
/// rotations come from forward kinematics.
pub fn orientation_error_unchecked(
    current: &Matrix3<f64>,
    desired: &Matrix3<f64>,
    kind: OrientationErrorKind,
    axes: ErrorAxes,
) -> Vector3<f64> {
    match kind {
        OrientationErrorKind::AxisAngle => match axes {
            ErrorAxes::Base => log_so3(&(desired * current.transpose())),
            ErrorAxes::Current => log_so3(&current.tr_mul(desired)),
        },
        OrientationErrorKind::Quaternion => {
            let qc = Quaternion::from_matrix(current);
            let qd = Quaternion::from_matrix(desired);
            let dq = match axes {
                ErrorAxes::Base => quaternion_error(&qc, &qd),
                ErrorAxes::Current => qc.conjugate().mul(&qd).canonical(),
            };
            dq.vector()
        }
        OrientationErrorKind::Zyz => euler_difference(current, desired, EulerConvention::Zyz),
        OrientationErrorKind::Rpy => euler_difference(current, desired, EulerConvention::Rpy),
    }
}

fn euler_difference(current: &Matrix3<f64>, desired: &Matrix3<f64>, convention: EulerConvention) -> Vector3<f64> {
    let d = matrix_to_euler(desired, convention) - matrix_to_euler(current, convention);
    d.map(wrap_angle)
}

/// `a` wrapped to `(-pi, pi]`.
fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = a - TAU * (a / TAU).round();
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        use std::f64::consts::PI;
        for a in [-7.0, -PI, -3.0, 0.0, 3.0, PI, 7.0, 3.0 * PI] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(((a - w) / std::f64::consts::TAU - ((a - w) / std::f64::consts::TAU).round()).abs() < 1e-12);
        }
    }
}
