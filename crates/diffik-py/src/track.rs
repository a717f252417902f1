//! `diffik.control.track`: a whole path run in Rust with the GIL released,
//! Ctrl-C and a progress callback checked every 1024 steps or 50 ms.

use diffik::control::{track, TrackLog};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::control::PyController;
use crate::convert::{f64_array, shape_of, slice, to_numpy, zeros};
use crate::errors::{raise, IntoPyResult};
use crate::trajectory::PyTrajectory;

/// Every step of a tracked path, as arrays (K steps, n joints).
#[pyclass(name = "TrackResult", module = "diffik.control", frozen)]
pub struct PyTrackResult {
    log: TrackLog,
}

fn poses<'py>(py: Python<'py>, poses: &[diffik::SE3]) -> PyResult<Bound<'py, PyAny>> {
    let mut out = zeros(16 * poses.len())?;
    for (p, o) in poses.iter().zip(out.chunks_mut(16)) {
        p.write_row_major(o);
    }
    to_numpy(py, &[poses.len(), 4, 4], out)
}

#[pymethods]
impl PyTrackResult {
    /// Times t_k = k dt (K,), s.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.log.len()], self.log.t.clone())
    }
    /// Configurations at the start of each step (K, nq).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.log.len(), self.log.nq], self.log.q.clone())
    }
    /// Rates applied over each step (K, nv).
    #[getter]
    fn q_dot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.log.len(), self.log.nv], self.log.q_dot.clone())
    }
    /// Pose of the controlled frame at each q (K, 4, 4).
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        poses(py, &self.log.pose)
    }
    /// Desired pose at each t (K, 4, 4).
    #[getter]
    fn desired<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        poses(py, &self.log.desired)
    }
    /// |p_d - p| (K,), m.
    #[getter]
    fn position_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.log.len()], self.log.position_error.clone())
    }
    /// Orientation error norm (K,), rad for axis-angle.
    #[getter]
    fn orientation_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.log.len()], self.log.orientation_error.clone())
    }
    /// Smallest singular value of the task rows (K,).
    #[getter]
    fn sigma_min<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.log.len()], self.log.sigma_min.clone())
    }
    /// Manipulability of the task rows (K,).
    #[getter]
    fn manipulability<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.log.len()], self.log.manipulability.clone())
    }
    /// Velocity scale factor (K,).
    #[getter]
    fn scale<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.log.len()], self.log.scale.clone())
    }
    /// Status of each step (K strings).
    #[getter]
    fn status(&self) -> Vec<&'static str> {
        self.log.status.iter().map(|s| s.name()).collect()
    }
    /// (step, kind, index) for every constraint active at a step.
    #[getter]
    fn active(&self) -> Vec<(usize, &'static str, usize)> {
        self.log.active.iter().map(|(k, a)| (*k, a.kind.name(), a.index)).collect()
    }
    /// Max and RMS position error (m), max orientation error, max joint rate, min sigma,
    /// scaled and failed steps, controller time per step (s).
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.log.summary();
        let d = PyDict::new(py);
        d.set_item("steps", s.steps)?;
        d.set_item("max_position_error", s.max_position_error)?;
        d.set_item("rms_position_error", s.rms_position_error)?;
        d.set_item("max_orientation_error", s.max_orientation_error)?;
        d.set_item("max_joint_rate", s.max_joint_rate)?;
        d.set_item("min_sigma", s.min_sigma)?;
        d.set_item("scaled_steps", s.scaled_steps)?;
        d.set_item("failed_steps", s.failed_steps)?;
        d.set_item("seconds_per_step", s.seconds_per_step)?;
        Ok(d)
    }
    fn __len__(&self) -> usize {
        self.log.len()
    }
    fn __repr__(&self) -> String {
        let s = self.log.summary();
        format!(
            "TrackResult({} steps, max position error {} m, max joint rate {:.3} rad/s, min sigma {:.4})",
            s.steps,
            crate::ik::scientific_digits(s.max_position_error, 3),
            s.max_joint_rate,
            s.min_sigma
        )
    }
}

/// Runs `controller` along `trajectory` from `q0` with Euler steps of `dt`; `progress`
/// (a callable taking (done, total)) is called every 1024 steps or 50 ms.
#[pyfunction]
#[pyo3(signature = (trajectory, controller, dt, q0, progress=None))]
fn _track(
    py: Python<'_>,
    trajectory: &PyTrajectory,
    controller: &Bound<'_, PyController>,
    dt: f64,
    q0: &Bound<'_, PyAny>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyTrackResult> {
    let qa = f64_array(q0, "q0")?;
    let mut c = crate::exclusive::exclusive(controller)?;
    c.sync_targets(py)?;
    let n = c.inner.get().model().nq();
    if shape_of(&qa) != [n] {
        return Err(raise(py, "ShapeError", format!("expected q0 of shape ({n},) (nq)")));
    }
    let q0 = slice(&qa)?.to_vec();
    let pending: std::sync::Mutex<Option<PyErr>> = std::sync::Mutex::new(None);
    let keep = |e: PyErr| {
        if let Ok(mut p) = pending.lock() {
            p.get_or_insert(e);
        }
    };
    let interrupted = || {
        Python::attach(|py| match py.check_signals() {
            Ok(()) => false,
            Err(e) => {
                keep(e);
                true
            }
        })
    };
    let mut on_progress = |done: usize, total: usize| {
        if let Some(cb) = progress.as_ref() {
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (done, total)) {
                    keep(e);
                }
            });
        }
    };
    let inner = c.inner.get();
    let outcome = py.detach(|| track(inner, trajectory.timed(), dt, &q0, &interrupted, &mut on_progress));
    if let Ok(mut p) = pending.lock() {
        if let Some(e) = p.take() {
            return Err(e);
        }
    }
    Ok(PyTrackResult { log: outcome.py(py)? })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTrackResult>()?;
    m.add_function(wrap_pyfunction!(_track, m)?)
}
