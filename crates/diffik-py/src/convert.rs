//! numpy <-> Rust conversion: any array-like in, C-contiguous float64 out.

use numpy::ndarray::{Array, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyReadwriteArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::raise;

/// Views `obj` as a C-contiguous float64 array, converting (lists, ints,
/// float32, strided or read-only views) only when it is not one already.
pub(crate) fn f64_array<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        if a.is_c_contiguous() {
            if let Ok(r) = a.try_readonly() {
                return Ok(r);
            }
        }
    }
    let py = obj.py();
    let numpy = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", numpy.getattr("float64")?)?;
    let converted = numpy.call_method("ascontiguousarray", (obj,), Some(&kwargs)).map_err(|e| {
        raise(py, "InvalidParameterError", format!("{what} must be an array of numbers: {}", e.value(py)))
    })?;
    let array = converted.cast_into::<PyArrayDyn<f64>>()?;
    Ok(array.try_readonly()?)
}

/// The contiguous data of a readonly array (always available after `f64_array`).
pub(crate) fn slice<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// The contiguous data of an array made by this crate.
pub(crate) fn mut_slice<'a>(a: &'a mut PyReadwriteArrayDyn<'_, f64>) -> PyResult<&'a mut [f64]> {
    a.as_slice_mut().map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// A new numpy array of `shape`, filled by `fill` with the GIL released.
///
/// The buffer comes from numpy's allocator, which asks the kernel for huge
/// pages on large arrays: for a batch of 100,000 Jacobians that saves
/// thousands of page faults over a `Vec` handed to numpy afterwards.
pub(crate) fn filled_array<'py, E, F>(
    py: Python<'py>,
    shape: &[usize],
    fill: F,
) -> PyResult<Result<Bound<'py, PyAny>, E>>
where
    E: Send,
    F: FnOnce(&mut [f64]) -> Result<(), E> + Send,
{
    let array = PyArrayDyn::<f64>::zeros(py, IxDyn(shape), false);
    let outcome = {
        let mut rw = array.try_readwrite()?;
        let out = mut_slice(&mut rw)?;
        py.detach(|| fill(out))
    };
    Ok(outcome.map(|()| array.into_any()))
}

/// A new numpy array of `shape` holding `values` (moved, not copied).
pub(crate) fn to_numpy<'py>(py: Python<'py>, shape: &[usize], values: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    let array = Array::from_shape_vec(IxDyn(shape), values)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py).into_any())
}

/// `(a, b, c)` for error messages.
pub(crate) fn shape_str(shape: &[usize]) -> String {
    let parts: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// The shape of a readonly array.
pub(crate) fn shape_of(a: &PyReadonlyArrayDyn<'_, f64>) -> Vec<usize> {
    a.shape().to_vec()
}

/// Row-major copy of the `6 x nv` Jacobian held in `data`.
pub(crate) fn copy_jacobian(data: &diffik::Data, out: &mut [f64]) {
    let j = data.jacobian();
    let nv = j.ncols();
    for c in 0..nv {
        for r in 0..6 {
            out[r * nv + c] = j[(r, c)];
        }
    }
}
