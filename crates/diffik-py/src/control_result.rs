//! `diffik.control.ControlResult`: one solve's rates, errors and status,
//! its arrays built once and read-only.

use diffik::control::ControlResult;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyDict;

use crate::convert::to_numpy;
use crate::model::pose_to_numpy;

/// The result of one `solve`; its arrays are read-only (each read returns the same array).
#[pyclass(name = "ControlResult", module = "diffik.control", frozen)]
pub struct PyControlResult {
    inner: ControlResult,
    q_dot: PyOnceLock<Py<PyAny>>,
    error: PyOnceLock<Py<PyAny>>,
    pose: PyOnceLock<Py<PyAny>>,
}

impl PyControlResult {
    pub(crate) fn new(inner: ControlResult) -> Self {
        Self { inner, q_dot: PyOnceLock::new(), error: PyOnceLock::new(), pose: PyOnceLock::new() }
    }
}

/// The array `make` builds, made read-only and kept in `cell`: every read returns that one array.
fn read_only<'py>(
    py: Python<'py>,
    cell: &PyOnceLock<Py<PyAny>>,
    make: impl FnOnce() -> PyResult<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let init = || -> PyResult<Py<PyAny>> {
        let a = make()?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("write", false)?;
        a.call_method("setflags", (), Some(&kwargs))?;
        Ok(a.unbind())
    };
    Ok(cell.get_or_try_init(py, init)?.bind(py).clone())
}

#[pymethods]
impl PyControlResult {
    /// Joint rates (n,), rad/s or m/s; read-only.
    #[getter]
    fn q_dot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        read_only(py, &self.q_dot, || to_numpy(py, &[self.inner.q_dot.len()], self.inner.q_dot.as_slice().to_vec()))
    }
    /// `[p_d - p; e_o]` (6,) in base axes: m, and rad for axis-angle; read-only.
    #[getter]
    fn error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        read_only(py, &self.error, || to_numpy(py, &[6], self.inner.error.as_slice().to_vec()))
    }
    /// The frame's pose at q (4, 4); read-only.
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        read_only(py, &self.pose, || pose_to_numpy(py, &self.inner.pose))
    }
    /// `|p_d - p|`, m.
    #[getter]
    fn position_error(&self) -> f64 {
        self.inner.position_error()
    }
    /// `|e_o|`, rad for axis-angle.
    #[getter]
    fn orientation_error(&self) -> f64 {
        self.inner.orientation_error()
    }
    /// Smallest singular value of the task rows (0 when rank-deficient).
    #[getter]
    fn sigma_min(&self) -> f64 {
        self.inner.sigma_min
    }
    /// `sqrt(det(J J^T))` of the task rows.
    #[getter]
    fn manipulability(&self) -> f64 {
        self.inner.manipulability
    }
    /// Uniform factor in (0, 1] applied to meet the velocity limits.
    #[getter]
    fn scale(&self) -> f64 {
        self.inner.scale
    }
    /// Damping used by the inverse (0 when undamped).
    #[getter]
    fn damping(&self) -> f64 {
        self.inner.damping
    }
    /// "ok", "scaled", "infeasible" or "iteration_limit".
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.name()
    }
    /// Active constraints as (kind, joint or pair index) pairs (QP controllers).
    #[getter]
    fn active(&self) -> Vec<(&'static str, usize)> {
        self.inner.active.iter().map(|a| (a.kind.name(), a.index)).collect()
    }
    fn __repr__(&self) -> String {
        format!(
            "ControlResult(status='{}', position_error={} m, orientation_error={} rad, sigma_min={:.4}, scale={:.4})",
            self.inner.status.name(),
            crate::ik::scientific_digits(self.inner.position_error(), 3),
            crate::ik::scientific_digits(self.inner.orientation_error(), 3),
            self.inner.sigma_min,
            self.inner.scale
        )
    }
}
