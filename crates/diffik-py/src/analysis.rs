//! `diffik._diffik.analyze`, `find_singularities`, `felt_singularity` and
//! the `Report` class: conversion of configurations, tasks and options, GIL
//! release, and the report's fields as numpy arrays; the analysis itself is
//! `diffik::analysis`.

use diffik::analysis::{
    felt_singularity as core_felt, find_singularities_until as core_find, AnalysisOptions, Analyzer, FeltOptions,
    PartReport, SearchOptions, Task,
};
use diffik::statics::Ellipsoid;

use diffik::{Error, Model, Report};
use nalgebra::{DMatrix, DVector};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{f64_array, integer, interruptible, shape_of, slice, to_numpy, Int};
use crate::errors::{to_py, IntoPyResult};
use crate::model::PyModel;

/// `task=`: "full", "position", "orientation" or six flags (non-zero selects a row).
pub(crate) fn parse_task(py: Python<'_>, task: &Bound<'_, PyAny>) -> PyResult<Task> {
    if let Ok(name) = task.cast::<PyString>() {
        return Task::parse(name.to_str()?).py(py);
    }
    let a = f64_array(task, "task mask")?;
    let v = slice(&a)?;
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(to_py(
            py,
            Error::NonFinite { what: "task mask (six flags, non-zero selects a row)".into(), index: i, value: v[i] },
        ));
    }
    let mask: Vec<bool> = v.iter().map(|&x| x != 0.0).collect();
    if shape_of(&a).len() != 1 {
        return Err(to_py(
            py,
            Error::SizeMismatch {
                what: "task mask entries ([vx, vy, vz, wx, wy, wz]) in a 1-D sequence".into(),
                expected: 6,
                got: v.len(),
            },
        ));
    }
    Task::from_mask(&mask).py(py)
}

fn options(rcond: Option<f64>, near: Option<f64>) -> AnalysisOptions {
    let d = AnalysisOptions::default();
    AnalysisOptions { rcond: rcond.unwrap_or(d.rcond), near: near.unwrap_or(d.near), frame: None }
}

/// Row-major copy of a matrix as a numpy array.
pub(crate) fn matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> PyResult<Bound<'py, PyAny>> {
    let (r, c) = m.shape();
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    to_numpy(py, &[r, c], v)
}

pub(crate) fn vector<'py>(py: Python<'py>, v: &DVector<f64>) -> PyResult<Bound<'py, PyAny>> {
    to_numpy(py, &[v.len()], v.as_slice().to_vec())
}

fn part<'py>(py: Python<'py>, p: &Option<PartReport>) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(p) = p else { return Ok(None) };
    let d = PyDict::new(py);
    d.set_item("rows", p.rows.clone())?;
    d.set_item("singular_values", vector(py, &p.singular_values)?)?;
    d.set_item("rank", p.rank)?;
    d.set_item("manipulability", p.manipulability)?;
    d.set_item("condition_number", p.condition_number)?;
    Ok(Some(d))
}

fn ellipsoid<'py>(py: Python<'py>, e: &Ellipsoid) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    Ok((matrix(py, &e.axes)?, vector(py, &e.lengths)?))
}

/// The singularity analysis of one configuration (see `diffik.analysis`).
#[pyclass(name = "Report", module = "diffik", frozen)]
pub struct PyReport {
    pub(crate) inner: Report,
}

#[pymethods]
impl PyReport {
    /// The configuration analysed, (n,), rad or m.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        vector(py, &self.inner.q)
    }
    /// "full", "position", "orientation" or "rows [..]".
    #[getter]
    fn task(&self) -> String {
        self.inner.task.label()
    }
    /// Rows of the world Jacobian analysed (0..6 for vx, vy, vz, wx, wy, wz).
    #[getter]
    fn rows(&self) -> Vec<usize> {
        self.inner.rows.clone()
    }
    /// (k,) singular values of the task Jacobian, descending.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        vector(py, &self.inner.singular_values)
    }
    #[getter]
    fn rank(&self) -> usize {
        self.inner.rank
    }
    #[getter]
    fn generic_rank(&self) -> usize {
        self.inner.generic_rank
    }
    #[getter]
    fn manipulability(&self) -> f64 {
        self.inner.manipulability
    }
    #[getter]
    fn condition_number(&self) -> f64 {
        self.inner.condition_number
    }
    /// dict (rows, singular_values, rank, manipulability, condition_number) or None.
    #[getter]
    fn translational<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        part(py, &self.inner.translational)
    }
    #[getter]
    fn rotational<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        part(py, &self.inner.rotational)
    }
    /// (axes (m_task, k), semi-axes (k,)).
    #[getter]
    fn velocity_ellipsoid<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        ellipsoid(py, &self.inner.velocity_ellipsoid)
    }
    #[getter]
    fn force_ellipsoid<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        ellipsoid(py, &self.inner.force_ellipsoid)
    }
    /// (m_task, d) unit columns.
    #[getter]
    fn lost_directions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.inner.lost_directions)
    }
    #[getter]
    fn lost_singular_values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        vector(py, &self.inner.lost_singular_values)
    }
    /// (n, d) unit columns.
    #[getter]
    fn dependent_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.inner.dependent_joints)
    }
    #[getter]
    fn singular(&self) -> bool {
        self.inner.singular
    }
    #[getter]
    fn near_singular(&self) -> bool {
        self.inner.near_singular
    }
    /// "regular", "boundary" or "internal".
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind.as_str()
    }
    /// "stretched", "folded" or None.
    #[getter]
    fn posture(&self) -> Option<&'static str> {
        self.inner.posture.map(|p| match p {
            diffik::analysis::Posture::Stretched => "stretched",
            diffik::analysis::Posture::Folded => "folded",
        })
    }
    /// "wrist", "elbow", "shoulder" or None.
    #[getter]
    fn name(&self) -> Option<&'static str> {
        self.inner.name
    }
    /// Pairs (i, j, angle rad) of dependent joints with aligned axes, 0-based.
    #[getter]
    fn aligned_axes(&self) -> Vec<(usize, usize, f64)> {
        self.inner.aligned.iter().map(|a| (a.first, a.second, a.angle)).collect()
    }
    /// Angle (rad) between the lost translation and the arm's reach, or None.
    #[getter]
    fn reach_angle(&self) -> Option<f64> {
        self.inner.reach_angle()
    }
    /// The analysis in plain words.
    fn explain(&self) -> String {
        self.inner.explain()
    }
    fn __repr__(&self) -> String {
        let name = self.inner.name.map(|n| format!(", name='{n}'")).unwrap_or_default();
        format!(
            "Report(kind='{}'{name}, rank={}/{}, manipulability={}, condition_number={})",
            self.inner.kind.as_str(),
            self.inner.rank,
            self.inner.singular_values.len(),
            crate::ik::scientific_digits(self.inner.manipulability, 4),
            crate::ik::scientific_digits(self.inner.condition_number, 4)
        )
    }
}

/// One report for q of shape (n,), a list of reports for (N, n).
#[pyfunction]
#[pyo3(name = "_analysis_analyze")]
#[pyo3(signature = (model, q, task=None, rcond=None, near=None, frame=None))]
pub(crate) fn analyze<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    q: &Bound<'py, PyAny>,
    task: Option<&Bound<'py, PyAny>>,
    rcond: Option<f64>,
    near: Option<f64>,
    frame: Option<String>,
) -> PyResult<Py<PyAny>> {
    let task = match task {
        Some(t) => parse_task(py, t)?,
        None => Task::Full,
    };
    let mut opts = options(rcond, near);
    opts.frame = Some(match &frame {
        None => model.inner.default_frame().py(py)?,
        Some(f) => model.inner.frame_id(f).py(py)?,
    });
    let (values, batch) = model.configurations(q)?;
    let qs = slice(&values)?.to_vec();
    let robot = model.inner.clone();
    match batch {
        None => {
            robot.check_configuration(&qs).py(py)?;
            let this: &PyModel = &model;
            let report = this.with_data(|data| py.detach(|| analyze_one(this, task, opts, data, &qs)));
            Ok(Py::new(py, PyReport { inner: report.py(py)? })?.into_any())
        }
        Some(count) => {
            let reports = py.detach(|| robot.analyze_batch(&qs, task, opts)).py(py)?;
            let out = stacked(py, &reports, count, robot.nq())?;
            let list: Vec<PyReport> = reports.into_iter().map(|inner| PyReport { inner }).collect();
            out.set_item("reports", list)?;
            Ok(out.into_any().unbind())
        }
    }
}

/// The analyzer of a model's last single call, reused when the next one has
/// the same task and options (a single call then costs the analysis); kept
/// in the Python Model, with the memo of the sampled structure.
pub(crate) type LastAnalyzer = (Task, AnalysisOptions, Analyzer);

fn analyze_one(
    model: &PyModel,
    task: Task,
    opts: AnalysisOptions,
    data: &mut diffik::Data,
    q: &[f64],
) -> diffik::Result<Report> {
    let robot: &Model = &model.inner;
    if let Ok(mut last) = model.last_analyzer.try_lock() {
        match last.as_mut() {
            Some((t, o, a)) if *t == task && *o == opts => a.analyze(robot, data, q),
            _ => {
                let mut a = Analyzer::with_memo(robot, task, opts, &model.structures)?;
                let report = a.analyze(robot, data, q);
                *last = Some((task, opts, a));
                report
            }
        }
    } else {
        Analyzer::with_memo(robot, task, opts, &model.structures)?.analyze(robot, data, q)
    }
}

/// The fixed-size fields of a batch, stacked: arrays with a leading N.
fn stacked<'py>(py: Python<'py>, reports: &[Report], count: usize, nq: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let k = reports.first().map_or(0, |r| r.singular_values.len());
    let mut q = Vec::with_capacity(count * nq);
    let mut s = Vec::with_capacity(count * k);
    for r in reports {
        q.extend_from_slice(r.q.as_slice());
        s.extend_from_slice(r.singular_values.as_slice());
    }
    d.set_item("q", to_numpy(py, &[count, nq], q)?)?;
    d.set_item("singular_values", to_numpy(py, &[count, k], s)?)?;
    let f = |g: &dyn Fn(&Report) -> f64| reports.iter().map(g).collect::<Vec<f64>>();
    d.set_item("manipulability", to_numpy(py, &[count], f(&|r| r.manipulability))?)?;
    d.set_item("condition_number", to_numpy(py, &[count], f(&|r| r.condition_number))?)?;
    d.set_item("rank", reports.iter().map(|r| r.rank).collect::<Vec<usize>>())?;
    d.set_item("generic_rank", reports.iter().map(|r| r.generic_rank).collect::<Vec<usize>>())?;
    d.set_item("singular", reports.iter().map(|r| r.singular).collect::<Vec<bool>>())?;
    d.set_item("near_singular", reports.iter().map(|r| r.near_singular).collect::<Vec<bool>>())?;
    d.set_item("kind", reports.iter().map(|r| r.kind.as_str()).collect::<Vec<&str>>())?;
    d.set_item("name", reports.iter().map(|r| r.name).collect::<Vec<Option<&str>>>())?;
    Ok(d)
}

/// Distinct singular poses: a list of reports, each with `.q` and `.name`.
#[pyfunction]
#[pyo3(name = "_analysis_find_singularities")]
#[pyo3(signature = (model, task=None, starts=Int(Some(64)), seed=Int(Some(0)), max_iterations=Int(Some(60)), tolerance=1e-12, near=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn find_singularities(
    py: Python<'_>,
    model: PyRef<'_, PyModel>,
    task: Option<&Bound<'_, PyAny>>,
    starts: Int,
    seed: Int,
    max_iterations: Int,
    tolerance: f64,
    near: Option<f64>,
) -> PyResult<Vec<PyReport>> {
    let starts: usize = integer(py, "starts", &starts)?;
    let seed: u64 = integer(py, "seed", &seed)?;
    let max_iterations: usize = integer(py, "max_iterations", &max_iterations)?;
    let task = match task {
        Some(t) => parse_task(py, t)?,
        None => Task::Full,
    };
    let options = SearchOptions { task, starts, seed, max_iterations, tolerance, analysis: self::options(None, near) };
    let robot = model.inner.clone();
    let found = interruptible(py, |interrupted| core_find(&robot, &options, interrupted))?.py(py)?;
    Ok(found.into_iter().map(|inner| PyReport { inner }).collect())
}

/// The curves of the felt singularity as a dict of numpy arrays.
#[pyfunction]
#[pyo3(name = "_analysis_felt_singularity")]
#[pyo3(signature = (model, q, joint, distances=None, damping=0.05, task=None))]
pub(crate) fn felt_singularity<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    q: &Bound<'py, PyAny>,
    joint: usize,
    distances: Option<&Bound<'py, PyAny>>,
    damping: f64,
    task: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut options = FeltOptions::new(joint);
    options.damping = damping;
    if let Some(t) = task {
        options.task = parse_task(py, t)?;
    }
    if let Some(d) = distances {
        let a = f64_array(d, "distances")?;
        options.distances = slice(&a)?.to_vec();
    }
    let qa = model.one_configuration(q)?;
    let qv = slice(&qa)?.to_vec();
    let robot = model.inner.clone();
    let felt = py.detach(|| core_felt(&robot, &qv, &options)).py(py)?;
    let out = PyDict::new(py);
    let n = felt.distance.len();
    out.set_item("distance", to_numpy(py, &[n], felt.distance)?)?;
    out.set_item("sigma_min", to_numpy(py, &[n], felt.sigma_min)?)?;
    out.set_item("pinv_rate", to_numpy(py, &[n], felt.pinv_rate)?)?;
    out.set_item("dls_rate", to_numpy(py, &[n], felt.dls_rate)?)?;
    out.set_item("worst_rate", to_numpy(py, &[n], felt.worst_rate)?)?;
    out.set_item("direction", vector(py, &felt.direction)?)?;
    out.set_item("dls_bound", felt.dls_bound)?;
    out.set_item("damping", damping)?;
    Ok(out)
}

/// Adds the analysis functions and the `Report` class to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyReport>()?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(find_singularities, m)?)?;
    m.add_function(wrap_pyfunction!(felt_singularity, m)?)?;
    Ok(())
}
