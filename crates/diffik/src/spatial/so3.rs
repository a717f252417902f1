//! Rotations SO(3): the skew map, exp/log (exponential coordinates), the
//! axis-angle form of Rodrigues' formula, checks and orthonormalization.
//!
//! A rotation vector `w = theta * k` has unit axis `k` and angle `theta` in
//! radians; `exp(w)` rotates by `theta` about `k` (right-handed). Logs are
//! returned with `theta` in `[0, pi]`.

use nalgebra::{Matrix3, Vector3};

use super::series::{one_minus_cos_over_sq, sinc};
use crate::error::{sci, Error, Result};

/// Largest deviation from `R^T R = I` and `det R = 1` that [`axis_angle`]
/// accepts.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// Above this cosine of the angle (angle below 2 pi / 3) the log reads the
/// axis from the antisymmetric part; closer to pi, where that part vanishes,
/// it reads it from the symmetric part.
const ANTISYMMETRIC_AXIS_ABOVE_COS: f64 = -0.5;

/// Below this `tan(theta)` (an angle of 3.6 degrees) the log takes the
/// angle from a series instead of `atan2`; see [`atan_over_t`].
const SMALL_ANGLE_TAN: f64 = 1.0 / 16.0;

/// `atan(t) / t` for `x = t^2 <= 1 / 256`, by the series `sum (-x)^k / (2k + 1)`
/// to `k = 6` (the first omitted term, `x^7 / 15`, is below 1e-18).
#[inline(always)]
fn atan_over_t(x: f64) -> f64 {
    1.0 + x * (-1.0 / 3.0 + x * (1.0 / 5.0 + x * (-1.0 / 7.0 + x * (1.0 / 9.0 + x * (-1.0 / 11.0 + x * (1.0 / 13.0))))))
}

/// The skew matrix `S(w)` (the notes' S(k)) with `S(w) p = w x p`.
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// Inverse of [`hat`]. Reads the antisymmetric part `(m - m^T) / 2`, so for
/// a rotation matrix it is `sin(theta) * k`.
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5
}

/// The rotation `exp(S(w))` for the rotation vector `w` (rad, any length).
/// Accurate for every angle, including 0 and pi.
pub fn exp_so3(w: &Vector3<f64>) -> Matrix3<f64> {
    let theta = w.norm();
    let k = hat(w);
    Matrix3::identity() + k * sinc(theta) + k * k * one_minus_cos_over_sq(theta)
}

/// The rotation vector `w` with `exp_so3(w) = r`, angle `|w|` in `[0, pi]`.
///
/// Precondition: `r` is a rotation (see [`is_rotation`]); this is not
/// checked, use [`axis_angle`] for a checked conversion. At an angle of
/// exactly pi, `w` and `-w` are the same rotation and either may be returned.
pub fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    let a = vee(r);
    let c = 0.5 * (r.trace() - 1.0);
    let s = a.norm();
    if SMALL_ANGLE_TAN * c > s {
        // `a = sin(theta) k`, `s = sin(theta)`, `c = cos(theta)`: `theta k =
        // a theta / s`, and `theta / s = atan(t) / (t c)` with `t = s / c`
        // small, by its series (the angles of the last iterations of IK).
        let inv_c = 1.0 / c;
        let x = s * s * inv_c * inv_c;
        return a * (atan_over_t(x) * inv_c);
    }
    let theta = s.atan2(c);
    if c > ANTISYMMETRIC_AXIS_ABOVE_COS {
        // As above, `theta / s`, which tends to 1 with the angle.
        return if s > 0.0 { a * (theta / s) } else { a };
    }
    // The symmetric part is cos(theta) I + (1 - cos(theta)) k k^T; its largest
    // diagonal entry gives the best-conditioned column of k k^T.
    let kkt = (r + r.transpose()) * 0.5 - Matrix3::identity() * c;
    let i = (0..3).fold(0, |best, j| if kkt[(j, j)] > kkt[(best, best)] { j } else { best });
    let col = kkt.column(i).into_owned();
    let n = col.norm();
    if n == 0.0 {
        // Not reachable for a rotation; keeps garbage input finite.
        return a / sinc(theta);
    }
    let k = col / n;
    // The antisymmetric part is sin(theta) k with sin(theta) >= 0: its sign picks k over -k.
    if k.dot(&a) < 0.0 {
        -k * theta
    } else {
        k * theta
    }
}

/// Rodrigues' formula `R = I + S(k) sin(theta) + S(k)^2 (1 - cos(theta))`:
/// rotation by `angle` (rad) about `axis` (any nonzero length; normalized
/// here). Fails if `axis` is zero or either input is not finite.
pub fn rodrigues(axis: &Vector3<f64>, angle: f64) -> Result<Matrix3<f64>> {
    let k = unit_axis(axis)?;
    if !angle.is_finite() {
        return Err(Error::invalid("angle", format!("expected a finite angle in radians, got {angle}")));
    }
    let s = hat(&k);
    let half = (0.5 * angle).sin();
    // 1 - cos = 2 sin^2(theta/2) avoids cancellation at small angles.
    Ok(Matrix3::identity() + s * angle.sin() + s * s * (2.0 * half * half))
}

/// Axis and angle of a rotation, the inverse of [`rodrigues`]: unit axis `k`
/// and `theta` in `[0, pi]`. The notes' `acos((tr R - 1) / 2)` and
/// off-diagonal differences over `2 sin(theta)` are evaluated as in
/// [`log_so3`], which stays accurate near 0 and pi. At angle 0 the axis is
/// arbitrary and `(0, 0, 1)` is returned.
///
/// Fails if `r` is not finite or not a rotation within
/// [`ROTATION_TOLERANCE`]; [`orthonormalize`] repairs drifted matrices.
pub fn axis_angle(r: &Matrix3<f64>) -> Result<(Vector3<f64>, f64)> {
    check_rotation("r", r)?;
    let w = log_so3(r);
    let theta = w.norm();
    if theta < f64::MIN_POSITIVE {
        return Ok((Vector3::z(), 0.0));
    }
    Ok((w / theta, theta))
}

/// Whether `r` is finite, `|R^T R - I|` (largest entry) is at most `tol` and
/// `|det R - 1|` is at most `tol`.
pub fn is_rotation(r: &Matrix3<f64>, tol: f64) -> bool {
    let (orth, det) = rotation_deviations(r);
    r.iter().all(|v| v.is_finite()) && orth <= tol && det <= tol
}

/// How far a finite `r` is from a rotation: the largest entry of `R^T R - I`
/// (its six distinct entries, the columns' dot products) and `|det R - 1|`.
#[inline]
pub(crate) fn rotation_deviations(r: &Matrix3<f64>) -> (f64, f64) {
    let c = [r.column(0).into_owned(), r.column(1).into_owned(), r.column(2).into_owned()];
    let gram = [
        c[0].dot(&c[0]) - 1.0,
        c[1].dot(&c[1]) - 1.0,
        c[2].dot(&c[2]) - 1.0,
        c[0].dot(&c[1]),
        c[0].dot(&c[2]),
        c[1].dot(&c[2]),
    ];
    let orth = gram.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let det = (c[0].dot(&c[1].cross(&c[2])) - 1.0).abs();
    (orth, det)
}

/// The rotation nearest to `m` in the Frobenius norm (`U diag(1, 1, d) V^T`
/// from the SVD, `d = det(U V^T)`), e.g. to remove drift after integrating
/// rotations. A reflection is mapped to the nearest proper rotation.
///
/// Fails if `m` is not finite or has rank below 2, where the nearest
/// rotation is not unique.
pub fn orthonormalize(m: &Matrix3<f64>) -> Result<Matrix3<f64>> {
    if let Some((index, value)) = m.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFinite { what: "matrix to orthonormalize".into(), index, value: *value });
    }
    let svd = m
        .try_svd(true, true, f64::EPSILON, 1000)
        .ok_or_else(|| Error::invalid("m", "the SVD of the matrix did not converge"))?;
    let sv = svd.singular_values;
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(Error::invalid("m", "the SVD did not return singular vectors"));
    };
    let mut sorted = [sv[0], sv[1], sv[2]];
    sorted.sort_by(|x, y| y.total_cmp(x));
    if sorted[0] == 0.0 || sorted[1] <= 1e-12 * sorted[0] {
        return Err(Error::invalid(
            "m",
            format!("expected a matrix of rank at least 2 (close to a rotation), got singular values {sv:?}"),
        ));
    }
    let d = (u * v_t).determinant().signum();
    Ok(u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t)
}

/// The angle (rad, in `[0, pi]`) of the rotation taking `a` to `b`, i.e. of
/// `a^T b`. Uses atan2 of sine and cosine, so it is accurate near 0 and pi.
pub fn angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let r = a.transpose() * b;
    vee(&r).norm().atan2(0.5 * (r.trace() - 1.0))
}

/// Axis-angle orientation error: the rotation vector `e` (rad, base axes)
/// with `exp_so3(e) * current = desired`. Equals `current * log(current^T
/// desired)`, the notes' `R_cd` error rotated to base axes, ready for the
/// angular rows of a world-frame Jacobian.
pub fn rotation_error(current: &Matrix3<f64>, desired: &Matrix3<f64>) -> Vector3<f64> {
    log_so3(&(desired * current.transpose()))
}

fn unit_axis(axis: &Vector3<f64>) -> Result<Vector3<f64>> {
    let n = axis.norm();
    if !n.is_finite() || n == 0.0 {
        return Err(Error::invalid(
            "axis",
            format!("expected a finite nonzero rotation axis, got [{}, {}, {}]", axis.x, axis.y, axis.z),
        ));
    }
    Ok(axis / n)
}

/// Checks that `r` is finite and a rotation within [`ROTATION_TOLERANCE`].
pub(crate) fn check_rotation(name: &str, r: &Matrix3<f64>) -> Result<()> {
    if let Some((index, value)) = r.transpose().iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFinite { what: name.to_string(), index, value: *value });
    }
    let (orth, det) = rotation_deviations(r);
    if orth <= ROTATION_TOLERANCE && det <= ROTATION_TOLERANCE {
        return Ok(());
    }
    Err(Error::invalid(
        name,
        format!(
            "expected a rotation matrix (|R^T R - I| and |det R - 1| <= {}), \
             got |R^T R - I| = {}, det R = {:.6}; use orthonormalize() to repair drift",
            crate::error::py_float(ROTATION_TOLERANCE),
            sci(orth, 3),
            r.determinant()
        ),
    ))
}
