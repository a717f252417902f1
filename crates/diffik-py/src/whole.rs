//! The whole-robot queries of `diffik.Model`: centre of mass, relative poses
//! and Jacobians, several frames' Jacobians from one pass, reduced models.
//! The methods in model.rs call these.

use diffik::{Model, Reference};
use nalgebra::{Matrix3xX, Matrix6xX};
use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{f64_array, mut_slice, numpy_zeros, slice, to_numpy};
use crate::errors::{raise, IntoPyResult};
use crate::model::{pose_to_numpy, PyModel};

fn row_major<const R: usize>(
    m: &nalgebra::Matrix<
        f64,
        nalgebra::Const<R>,
        nalgebra::Dyn,
        nalgebra::VecStorage<f64, nalgebra::Const<R>, nalgebra::Dyn>,
    >,
) -> Vec<f64> {
    let nv = m.ncols();
    let mut out = vec![0.0; R * nv];
    for r in 0..R {
        for c in 0..nv {
            out[r * nv + c] = m[(r, c)];
        }
    }
    out
}

pub(crate) fn com<'py>(model: &PyModel, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let a = model.one_configuration(q)?;
    let values = slice(&a)?;
    let c = model.with_data(|d| model.inner.com(d, values)).py(py)?;
    to_numpy(py, &[3], c.as_slice().to_vec())
}

/// J (3, nv), or (com (3,), J) when `with_com`; J written straight into numpy.
pub(crate) fn com_jacobian<'py>(
    model: &PyModel,
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
    with_com: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let a = model.one_configuration(q)?;
    let values = slice(&a)?;
    let nv = model.inner.nv();
    let mut j = Matrix3xX::zeros(nv);
    let c = model.with_data(|d| model.inner.com_jacobian(d, values, &mut j)).py(py)?;
    let array = numpy_zeros(py, &[3, nv])?;
    {
        let mut rw = array.try_readwrite()?;
        let out = mut_slice(&mut rw)?;
        for (r, row) in out.chunks_exact_mut(nv.max(1)).enumerate().take(3) {
            for (c, x) in row.iter_mut().enumerate() {
                *x = j[(r, c)];
            }
        }
    }
    if !with_com {
        return Ok(array.into_any());
    }
    let com = to_numpy(py, &[3], c.as_slice().to_vec())?;
    Ok(pyo3::types::PyTuple::new(py, [com, array.into_any()])?.into_any())
}

pub(crate) fn relative<'py>(
    model: &PyModel,
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
    frame: &str,
    relative_to: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (b, a) = (model.inner.frame_id(frame).py(py)?, model.inner.frame_id(relative_to).py(py)?);
    let q = model.one_configuration(q)?;
    let values = slice(&q)?;
    let mut j = Matrix6xX::zeros(model.inner.nv());
    let pose = model.with_data(|d| model.inner.relative_jacobian(d, values, b, a, &mut j)).py(py)?;
    Ok((pose_to_numpy(py, &pose)?, to_numpy(py, &[6, model.inner.nv()], row_major(&j))?))
}

pub(crate) fn jacobians<'py>(
    model: &PyModel,
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
    frames: Vec<String>,
    reference: Reference,
) -> PyResult<Bound<'py, PyAny>> {
    let ids = frames.iter().map(|f| model.inner.frame_id(f)).collect::<diffik::Result<Vec<_>>>().py(py)?;
    let a = model.one_configuration(q)?;
    let values = slice(&a)?;
    let nv = model.inner.nv();
    let mut out = vec![0.0; ids.len() * 6 * nv];
    model
        .with_data(|d| -> diffik::Result<()> {
            model.inner.forward_kinematics(d, values)?;
            for (k, &id) in ids.iter().enumerate() {
                let j = model.inner.frame_jacobian_after_fk(d, id, reference)?;
                for r in 0..6 {
                    for c in 0..nv {
                        out[k * 6 * nv + r * nv + c] = j[(r, c)];
                    }
                }
            }
            Ok(())
        })
        .py(py)?;
    to_numpy(py, &[ids.len(), 6, nv], out)
}

/// `lock`: joint name -> its value (a float for a one-value joint, nq_j values for the others).
pub(crate) fn reduced(model: &PyModel, py: Python<'_>, lock: &Bound<'_, PyDict>) -> PyResult<PyModel> {
    let m: &Model = &model.inner;
    let mut q = m.neutral();
    let mut names = Vec::with_capacity(lock.len());
    for (k, v) in lock.iter() {
        let name: String = k.extract()?;
        let j = m.joint_id(&name).py(py)?;
        let (at, nq) = (m.idx_q(j).unwrap_or(0), m.joints()[j].kind.nq());
        let values = f64_array(&v, &format!("lock['{name}']"))?;
        let values = slice(&values)?;
        if values.len() != nq {
            return Err(raise(
                py,
                "ShapeError",
                format!("lock['{name}'] has {} values; joint '{name}' takes {nq}", values.len()),
            ));
        }
        q[at..at + nq].copy_from_slice(values);
        names.push(name);
    }
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    m.reduced(&refs, &q).py(py).map(PyModel::new)
}
