//! The one mapping from `diffik::Error` to the Python exception classes
//! defined in `diffik/_errors.py`.

use pyo3::prelude::*;
use pyo3::types::PyType;

/// Raises `class_name` from `diffik._errors` with `message`.
pub(crate) fn raise(py: Python<'_>, class_name: &str, message: String) -> PyErr {
    match exception_class(py, class_name) {
        Ok(class) => PyErr::from_type(class, message),
        Err(e) => e,
    }
}

fn exception_class<'py>(py: Python<'py>, class_name: &str) -> PyResult<Bound<'py, PyType>> {
    let module = py.import("diffik._errors")?;
    Ok(module.getattr(class_name)?.cast_into::<PyType>()?)
}

/// Converts a core error into the matching `DiffikError` subclass.
pub(crate) fn to_py(py: Python<'_>, error: diffik::Error) -> PyErr {
    use diffik::Error as E;
    match &error {
        E::OutOfMemory { .. } => return pyo3::exceptions::PyMemoryError::new_err(error.to_string()),
        E::Interrupted => return pyo3::exceptions::PyKeyboardInterrupt::new_err(()),
        _ => {}
    }
    let class = match &error {
        E::Urdf(_) => "UrdfError",
        E::UnknownName { .. } => "UnknownNameError",
        E::SizeMismatch { .. } => "ShapeError",
        E::NonFinite { .. } => "NonFiniteError",
        E::InvalidParameter { .. } => "InvalidParameterError",
        E::Singular(_) => "SingularError",
        _ => "DiffikError",
    };
    let message = error.to_string();
    let err = raise(py, class, message);
    if let E::UnknownName { name, available, .. } = &error {
        let value = err.value(py);
        // Attributes for programs that want the valid names without parsing.
        let _ = value.setattr("name", name.clone());
        let _ = value.setattr("available", available.clone());
    }
    err
}

/// `diffik::Result<T>` -> `PyResult<T>`.
pub(crate) trait IntoPyResult<T> {
    fn py(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for diffik::Result<T> {
    fn py(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py(py, e))
    }
}
