//! `diffik.statics`' compiled helpers: `tau = J^T w`, the tip wrench from
//! joint torques, wrench and twist frame changes, the ellipsoids.
//! Conversion only; the statics is `diffik::statics`.

use diffik::spatial::{Twist, Wrench};
use diffik::statics::{self, WrenchSolver};
use diffik::Error;
use nalgebra::DMatrix;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::analysis::{matrix, vector};
use crate::convert::{f64_array, finite_result, shape_of, shape_str, slice, to_numpy};
use crate::errors::{raise, to_py, IntoPyResult};
use crate::model::pose_from_numpy;

/// A 2-D (m, n) or 3-D (N, m, n) array of finite values: (shape, values).
fn matrices(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let py = obj.py();
    let a = f64_array(obj, what)?;
    let shape = shape_of(&a);
    if !(shape.len() == 2 || shape.len() == 3) {
        return Err(raise(
            py,
            "ShapeError",
            format!("expected {what} of shape (m, n) or (N, m, n), got shape {}", shape_str(&shape)),
        ));
    }
    Ok((shape, slice(&a)?.to_vec()))
}

fn dmatrix(m: usize, n: usize, row_major: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(m, n, row_major)
}

/// `tau = J^T w`: J (m, n) and w (m,) give (n,); J (N, m, n) and w (N, m) give (N, n).
#[pyfunction]
#[pyo3(name = "_statics_joint_torques")]
pub(crate) fn joint_torques<'py>(
    py: Python<'py>,
    jacobian: &Bound<'py, PyAny>,
    wrench: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let (shape, jv) = matrices(jacobian, "J")?;
    let wa = f64_array(wrench, "wrench")?;
    let wshape = shape_of(&wa);
    let wv = slice(&wa)?;
    let (batch, m, n) = match shape.as_slice() {
        [m, n] => (None, *m, *n),
        [b, m, n] => (Some(*b), *m, *n),
        _ => (None, 0, 0),
    };
    let count = batch.unwrap_or(1);
    let expected_w: Vec<usize> = match batch {
        None => vec![m],
        Some(b) => vec![b, m],
    };
    if wshape != expected_w {
        return Err(raise(
            py,
            "ShapeError",
            format!(
                "expected a wrench of shape {} (one entry per row of J), got shape {}",
                shape_str(&expected_w),
                shape_str(&wshape)
            ),
        ));
    }
    let mut out = crate::convert::zeros(count * n)?;
    for ((j, w), tau) in jv.chunks((m * n).max(1)).zip(wv.chunks(m.max(1))).zip(out.chunks_mut(n.max(1))).take(count) {
        let jm = dmatrix(m, n, j);
        statics::joint_torques(&jm, w, tau).py(py)?;
    }
    let out_shape = match batch {
        None => vec![n],
        Some(b) => vec![b, n],
    };
    to_numpy(py, &out_shape, out)
}

/// The tip wrench balanced by joint torques; a dict (wrench, residual,
/// singular_values, force_gain, near_singular).
#[pyfunction]
#[pyo3(name = "_statics_tip_wrench")]
#[pyo3(signature = (jacobian, tau, method="pinv", rcond=1e-10, damping=0.05, near=1e-2))]
pub(crate) fn tip_wrench<'py>(
    py: Python<'py>,
    jacobian: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    method: &str,
    rcond: f64,
    damping: f64,
    near: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (shape, jv) = matrices(jacobian, "J")?;
    let [m, n] = shape.as_slice() else {
        return Err(raise(py, "ShapeError", format!("expected J of shape (m, n), got shape {}", shape_str(&shape))));
    };
    let solver = match method.to_ascii_lowercase().as_str() {
        "pinv" => WrenchSolver::Pinv { rcond },
        "dls" => WrenchSolver::Dls { damping },
        _ => {
            return Err(to_py(
                py,
                Error::UnknownName {
                    kind: "method",
                    name: method.to_string(),
                    available: vec!["pinv".into(), "dls".into()],
                },
            ))
        }
    };
    let ta = f64_array(tau, "tau")?;
    let tv = slice(&ta)?.to_vec();
    let jm = dmatrix(*m, *n, &jv);
    let tw = py.detach(|| statics::tip_wrench(&jm, &tv, solver, near)).py(py)?;
    let d = PyDict::new(py);
    d.set_item("wrench", vector(py, &tw.wrench)?)?;
    d.set_item("residual", vector(py, &tw.residual)?)?;
    d.set_item("singular_values", vector(py, &tw.singular_values)?)?;
    d.set_item("force_gain", tw.force_gain)?;
    d.set_item("near_singular", tw.near_singular)?;
    Ok(d)
}

fn six(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 6]> {
    let py = obj.py();
    let a = f64_array(obj, what)?;
    let shape = shape_of(&a);
    let v = slice(&a)?;
    let out: [f64; 6] = v.try_into().map_err(|_| {
        raise(py, "ShapeError", format!("expected {what} of shape (6,), got shape {}", shape_str(&shape)))
    })?;
    if shape.len() != 1 {
        return Err(raise(py, "ShapeError", format!("expected {what} of shape (6,), got shape {}", shape_str(&shape))));
    }
    if let Some(i) = out.iter().position(|x| !x.is_finite()) {
        return Err(raise(py, "NonFiniteError", format!("{what} must be finite, got {} at index {i}", out[i])));
    }
    Ok(out)
}

/// A wrench `[f; m]` given in frame A (about A's origin, A's axes) as the
/// same load about the origin of B in B's axes; `pose` is A's pose in B.
#[pyfunction]
#[pyo3(name = "_statics_wrench_to_frame")]
pub(crate) fn wrench_to_frame<'py>(
    py: Python<'py>,
    wrench: &Bound<'py, PyAny>,
    pose: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let w = Wrench::from_slice(&six(wrench, "wrench")?).py(py)?;
    let t = pose_from_numpy(pose, "pose")?;
    finite_result(py, t.act_wrench(&w).to_vector().as_slice(), "the wrench in the new frame")?;
    to_numpy(py, &[6], t.act_wrench(&w).to_vector().as_slice().to_vec())
}

/// A twist `[v; w]` given at frame A as the same rigid motion at B's
/// origin in B's axes; `pose` is A's pose in B.
#[pyfunction]
#[pyo3(name = "_statics_twist_to_frame")]
pub(crate) fn twist_to_frame<'py>(
    py: Python<'py>,
    twist: &Bound<'py, PyAny>,
    pose: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let tw = Twist::from_slice(&six(twist, "twist")?).py(py)?;
    let t = pose_from_numpy(pose, "pose")?;
    finite_result(py, t.act_twist(&tw).to_vector().as_slice(), "the twist in the new frame")?;
    to_numpy(py, &[6], t.act_twist(&tw).to_vector().as_slice().to_vec())
}

/// (axes (m, k), lengths (k,)) of the velocity (`force=False`) or force ellipsoid of J (m, n).
#[pyfunction]
#[pyo3(name = "_statics_ellipsoid")]
#[pyo3(signature = (jacobian, force=true))]
pub(crate) fn ellipsoid<'py>(
    py: Python<'py>,
    jacobian: &Bound<'py, PyAny>,
    force: bool,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (shape, jv) = matrices(jacobian, "J")?;
    let [m, n] = shape.as_slice() else {
        return Err(raise(py, "ShapeError", format!("expected J of shape (m, n), got shape {}", shape_str(&shape))));
    };
    let jm = dmatrix(*m, *n, &jv);
    let e = if force { statics::force_ellipsoid(&jm) } else { statics::velocity_ellipsoid(&jm) }.py(py)?;
    Ok((matrix(py, &e.axes)?, vector(py, &e.lengths)?))
}

/// Adds the statics helpers to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(joint_torques, m)?)?;
    m.add_function(wrap_pyfunction!(tip_wrench, m)?)?;
    m.add_function(wrap_pyfunction!(wrench_to_frame, m)?)?;
    m.add_function(wrap_pyfunction!(twist_to_frame, m)?)?;
    m.add_function(wrap_pyfunction!(ellipsoid, m)?)?;
    Ok(())
}
