//! `diffik.orientation_error`: single and batched.

use diffik::spatial::{orientation_error as core_error, ErrorAxes, OrientationErrorKind};
use nalgebra::Matrix3;
use pyo3::prelude::*;

use crate::convert::{f64_array, shape_of, shape_str, slice, to_numpy};
use crate::errors::{raise, IntoPyResult};

/// Splits a `(3, 3)` or `(N, 3, 3)` array into (values, batch size or None).
fn rotations<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<(numpy::PyReadonlyArrayDyn<'py, f64>, Option<usize>)> {
    let a = f64_array(obj, what)?;
    let shape = shape_of(&a);
    match shape.as_slice() {
        [3, 3] => Ok((a, None)),
        [n, 3, 3] => Ok((a, Some(*n))),
        _ => Err(raise(
            obj.py(),
            "ShapeError",
            format!("expected {what} of shape (3, 3) or (N, 3, 3), got shape {}", shape_str(&shape)),
        )),
    }
}

/// Names the batch item an error belongs to.
fn in_item(i: usize, error: diffik::Error) -> diffik::Error {
    use diffik::Error as E;
    match error {
        E::NonFinite { what, index, value } => E::NonFinite { what: format!("{what}[{i}]"), index, value },
        E::InvalidParameter { name, reason } if name.starts_with("R_") => {
            E::InvalidParameter { name: format!("{name}[{i}]"), reason }
        }
        other => other,
    }
}

/// Orientation error from `R_current` to `R_desired` as a rotation 3-vector (rad).
///
/// Shapes: each of `R_current`, `R_desired` is `(3, 3)` or `(N, 3, 3)`; a single matrix
/// broadcasts against a batch. Returns `(3,)` or `(N, 3)`.
///
/// `kind`:
/// - `"axis_angle"` (default): `theta k = log(R_d R_c^T)` (frame="base", base axes) or
///   `log(R_c^T R_d)` (frame="current", current tip axes: the notes' `R_cd`); `theta` in
///   `[0, pi]`; exact near 0 and near pi. Use with the angular rows of a world (base) or
///   body (current) Jacobian.
/// - `"quaternion"`: the vector part `sin(theta/2) k` of the error quaternion
///   `q_d q_c^-1` (base) or `q_c^-1 q_d` (current), sign chosen with `w >= 0` so the
///   error goes the short way round; about half the axis-angle vector for small angles.
/// - `"zyz"`, `"rpy"`: Euler-angle differences `a_d - a_c`, each wrapped to `(-pi, pi]`.
///   A small-angle approximation with no frame (only frame="base"): it is not a rotation
///   vector, is off by `O(theta^2)` and blows up near gimbal lock (ZYZ theta = 0, which
///   includes the identity; roll-pitch-yaw pitch = +-pi/2).
///
/// Raises ShapeError, NonFiniteError, InvalidParameterError (a matrix that is not a rotation,
/// or frame="current" with an Euler kind), UnknownNameError (kind, frame).
#[pyfunction]
#[pyo3(signature = (R_current, R_desired, kind="axis_angle", frame="base"))]
#[allow(non_snake_case)]
pub(crate) fn orientation_error<'py>(
    py: Python<'py>,
    R_current: &Bound<'py, PyAny>,
    R_desired: &Bound<'py, PyAny>,
    kind: &str,
    frame: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let kind = OrientationErrorKind::parse(kind).py(py)?;
    let axes = ErrorAxes::parse(frame).py(py)?;
    let (ca, cb) = rotations(R_current, "R_current")?;
    let (da, db) = rotations(R_desired, "R_desired")?;
    let (cv, dv) = (slice(&ca)?, slice(&da)?);
    let count = match (cb, db) {
        (None, None) => {
            let e = core_error(&Matrix3::from_row_slice(cv), &Matrix3::from_row_slice(dv), kind, axes).py(py)?;
            return to_numpy(py, &[3], e.as_slice().to_vec());
        }
        (Some(n), None) | (None, Some(n)) => n,
        (Some(a), Some(b)) if a == b => a,
        (Some(a), Some(b)) => {
            return Err(raise(
                py,
                "ShapeError",
                format!("expected R_current and R_desired with the same batch size, got {a} and {b}"),
            ))
        }
    };
    let pick = |v: &[f64], i: usize| -> Matrix3<f64> {
        let s = if v.len() == 9 { v } else { v.get(9 * i..9 * i + 9).unwrap_or(&[0.0; 9]) };
        Matrix3::from_row_slice(s)
    };
    let mut out = crate::convert::zeros(3 * count)?;
    let result = py.detach(|| -> diffik::Result<()> {
        for (i, o) in out.chunks_exact_mut(3).enumerate() {
            let e = core_error(&pick(cv, i), &pick(dv, i), kind, axes).map_err(|e| in_item(i, e))?;
            o.copy_from_slice(e.as_slice());
        }
        Ok(())
    });
    result.py(py)?;
    to_numpy(py, &[count, 3], out)
}
