//! Checks of rigid transforms given by users: finite, a proper rotation, a
//! homogeneous bottom row. Every pose that enters a model, a target or a
//! frame change goes through here.

use nalgebra::{Matrix3, Vector3};

use super::so3::rotation_deviations;
use super::{orthonormalize, SE3};
use crate::error::{sci, Error, Result};

/// A rotation given by a user may deviate from `R^T R = I`, `det R = 1` by at
/// most this (largest entry): room for values rounded to single precision
/// (about 1e-7) or printed with 7 digits. Within it, it is replaced by the
/// nearest rotation.
pub const POSE_ROTATION_TOLERANCE: f64 = 1e-6;

/// Below this deviation a rotation is used as it is.
const EXACT_ENOUGH: f64 = 1e-12;

/// Checks `pose` and returns it with its rotation made exactly orthonormal.
/// `what` names it in the error ("tool", "targets[3]").
pub fn check_pose(pose: &SE3, what: &str) -> Result<SE3> {
    let r = &pose.rotation;
    // The usual pose, finite and exactly a rotation, passes on this first
    // test; the messages are made only on failure.
    let (orth, det) = rotation_deviations(r);
    let finite = r.iter().fold(true, |ok, v| ok & v.is_finite()) & pose.translation.iter().all(|v| v.is_finite());
    if finite && orth <= EXACT_ENOUGH && det <= EXACT_ENOUGH {
        return Ok(*pose);
    }
    let values = r.iter().chain(pose.translation.iter());
    if let Some((i, v)) = values.enumerate().find(|(_, v)| !v.is_finite()) {
        // Report the row-major index of the 4 x 4 matrix.
        let index = if i < 9 { 4 * (i % 3) + i / 3 } else { 4 * (i - 9) + 3 };
        return Err(Error::NonFinite { what: what.to_string(), index, value: *v });
    }
    if !(orth <= POSE_ROTATION_TOLERANCE && det <= POSE_ROTATION_TOLERANCE) {
        return Err(Error::invalid(
            what,
            format!(
                "its rotation is not orthonormal: |R^T R - I| = {}, det R = {:.6}, tolerance \
                 {}; a rigid transform needs a rotation matrix (e.g. orthonormalize it)",
                sci(orth, 3),
                r.determinant(),
                crate::error::py_float(POSE_ROTATION_TOLERANCE)
            ),
        ));
    }
    Ok(SE3::new(orthonormalize(r)?, pose.translation))
}

/// A pose from a row-major 4 x 4 homogeneous matrix (16 values), checked as
/// in [`check_pose`] and with bottom row `[0, 0, 0, 1]` (within the rotation
/// tolerance).
pub fn pose_from_row_major(m: &[f64], what: &str) -> Result<SE3> {
    if m.len() != 16 {
        return Err(Error::SizeMismatch {
            what: format!("values in {what} (a 4 x 4 matrix)"),
            expected: 16,
            got: m.len(),
        });
    }
    if let Some(index) = m.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite { what: what.to_string(), index, value: m[index] });
    }
    let bottom = [m[12], m[13], m[14], m[15]];
    let expected = [0.0, 0.0, 0.0, 1.0];
    if bottom.iter().zip(expected).any(|(a, b)| (a - b).abs() > POSE_ROTATION_TOLERANCE) {
        return Err(Error::invalid(
            what,
            format!("expected a homogeneous transform with bottom row [0, 0, 0, 1], got {bottom:?}"),
        ));
    }
    let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    check_pose(&SE3::new(r, Vector3::new(m[3], m[7], m[11])), what)
}
