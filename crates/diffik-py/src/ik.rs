//! `diffik.ik`, `diffik.ik_all`, `diffik.IkSolver` and the results
//! `IkResult` (one solve) and `IkBatchResult` (a batch): conversion of
//! targets and starts, GIL release, Ctrl-C, and the result objects; the
//! options are `crate::ik_options`, the search `diffik::Model::ik*`.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use diffik::ik::{target_from_row_major, IkOptions, IkResult, IkSolver, PoseLibraries, MERGE_TOLERANCE};
use diffik::{Error, Model, SE3};
use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyIndexError, PyTypeError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyDict;

use crate::convert::{f64_array, interruptible, shape_of, shape_str, slice, small_f64, to_numpy};
use crate::errors::{raise, IntoPyResult};
use crate::ik_options::{PyIkOptions, Settings};
use crate::model::PyModel;

/// Read-only, since every read returns this one cached array.
fn cached<'py>(
    py: Python<'py>,
    cell: &PyOnceLock<Py<PyAny>>,
    make: impl FnOnce() -> PyResult<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let init = || -> PyResult<Py<PyAny>> {
        let a = make()?;
        if a.hasattr("setflags")? {
            let kwargs = PyDict::new(py);
            kwargs.set_item("write", false)?;
            a.call_method("setflags", (), Some(&kwargs))?;
        }
        Ok(a.unbind())
    };
    Ok(cell.get_or_try_init(py, init)?.bind(py).clone())
}

/// `x` as Python prints `f"{x:.3e}"`: `3.469e-11`, `0.000e+00`.
fn scientific(x: f64) -> String {
    scientific_digits(x, 3)
}

/// `x` as Python prints `f"{x:.{digits}e}"` (`6.390e-02`, `0.0000e+00`): the one exponent style of every
/// repr and message of the bindings.
pub(crate) fn scientific_digits(x: f64, digits: usize) -> String {
    let s = format!("{x:.digits$e}");
    match s.split_once('e') {
        Some((mantissa, exp)) => match exp.parse::<i32>() {
            Ok(e) => format!("{mantissa}e{}{:02}", if e < 0 { '-' } else { '+' }, e.unsigned_abs()),
            Err(_) => s,
        },
        None => s,
    }
}

/// The outcome of one solve (of :func:`diffik.ik` on one target, an item of
/// an IkBatchResult, an element of :func:`diffik.ik_all`'s list). Read-only.
#[pyclass(name = "IkResult", module = "diffik", frozen)]
pub struct PyIkResult {
    inner: IkResult,
    q: PyOnceLock<Py<PyAny>>,
    alternatives: PyOnceLock<Py<PyAny>>,
}

impl PyIkResult {
    fn new(inner: IkResult) -> Self {
        Self { inner, q: PyOnceLock::new(), alternatives: PyOnceLock::new() }
    }
}

#[pymethods]
impl PyIkResult {
    /// The solution (n,), rad or m, within the joint limits (continuous joints
    /// wrapped to [-pi, pi]); when not converged, the best configuration
    /// found. A read-only array.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        cached(py, &self.q, || to_numpy(py, &[self.inner.q.len()], self.inner.q.clone()))
    }

    /// True when the errors are within the tolerances (status "converged").
    #[getter]
    fn success(&self) -> bool {
        self.inner.success
    }

    /// Why the search stopped: "converged", "max_iterations", "stalled",
    /// "timeout", or "collision" (with a collision model: the best pose found
    /// keeps the task but not min_distance).
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.name()
    }

    /// With an objective other than "first": the other distinct solutions
    /// found, best first by the objective, (k, n) (k may be 0). Without: (0, n).
    /// A read-only array.
    #[getter]
    fn alternatives<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        cached(py, &self.alternatives, || {
            let n = self.inner.q.len();
            let v: Vec<f64> = self.inner.alternatives.iter().flatten().copied().collect();
            to_numpy(py, &[self.inner.alternatives.len(), n], v)
        })
    }

    /// Norm of the selected position error components at q, m.
    #[getter]
    fn position_error(&self) -> f64 {
        self.inner.position_error
    }

    /// Norm of the selected rotation error components at q, rad (the rotation
    /// angle to the target when all three are selected).
    #[getter]
    fn rotation_error(&self) -> f64 {
        self.inner.rotation_error
    }

    /// Iterations over all attempts.
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Attempts after the first (random restarts).
    #[getter]
    fn restarts(&self) -> usize {
        self.inner.restarts
    }

    /// Wall time of the solve in the core, s.
    #[getter]
    fn elapsed(&self) -> f64 {
        self.inner.elapsed.as_secs_f64()
    }

    fn __bool__(&self) -> PyResult<bool> {
        Err(PyTypeError::new_err("the truth value of an IkResult is ambiguous; use result.success"))
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        let q: Vec<String> = r.q.iter().map(|v| format!("{:.6}", v + 0.0).replace("-0.000000", "0.000000")).collect();
        format!(
            "IkResult(success={}, status='{}', q=[{}], position_error={} m, rotation_error={} rad, \
             iterations={}, restarts={}, elapsed={:.1} us)",
            if r.success { "True" } else { "False" },
            r.status.name(),
            q.join(", "),
            scientific(r.position_error),
            scientific(r.rotation_error),
            r.iterations,
            r.restarts,
            r.elapsed.as_secs_f64() * 1e6
        )
    }
}

/// The outcome of a batch of N solves, as arrays; ``len(batch)`` and
/// ``batch[i]`` (an IkResult; negative indices count from the end) give the items.
#[pyclass(name = "IkBatchResult", module = "diffik", frozen)]
pub struct PyIkBatchResult {
    items: Vec<IkResult>,
    nq: usize,
    q: PyOnceLock<Py<PyAny>>,
    success: PyOnceLock<Py<PyAny>>,
    position_error: PyOnceLock<Py<PyAny>>,
    rotation_error: PyOnceLock<Py<PyAny>>,
}

impl PyIkBatchResult {
    fn new(items: Vec<IkResult>, nq: usize) -> Self {
        Self {
            items,
            nq,
            q: PyOnceLock::new(),
            success: PyOnceLock::new(),
            position_error: PyOnceLock::new(),
            rotation_error: PyOnceLock::new(),
        }
    }

    fn floats<'py>(&self, py: Python<'py>, f: impl Fn(&IkResult) -> f64) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.items.len()], self.items.iter().map(f).collect())
    }

    fn ints<'py>(&self, py: Python<'py>, f: impl Fn(&IkResult) -> usize) -> Bound<'py, PyAny> {
        let v: Vec<i64> = self.items.iter().map(|r| i64::try_from(f(r)).unwrap_or(i64::MAX)).collect();
        PyArray1::from_vec(py, v).into_any()
    }
}

#[pymethods]
impl PyIkBatchResult {
    /// The solutions (N, n), rad or m, each within the joint limits; a
    /// failed item holds the best configuration found. A read-only array.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        cached(py, &self.q, || {
            let mut v = Vec::with_capacity(self.items.len() * self.nq);
            for r in &self.items {
                v.extend_from_slice(&r.q);
            }
            to_numpy(py, &[self.items.len(), self.nq], v)
        })
    }

    /// (N,) bool: status "converged".
    #[getter]
    fn success<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        cached(py, &self.success, || {
            let v: Vec<bool> = self.items.iter().map(|r| r.success).collect();
            Ok(PyArray1::from_vec(py, v).into_any())
        })
    }

    /// N strings: "converged", "max_iterations", "stalled", "timeout" or "collision".
    #[getter]
    fn status(&self) -> Vec<&'static str> {
        self.items.iter().map(|r| r.status.name()).collect()
    }

    /// (N,) norms of the selected position error components, m.
    #[getter]
    fn position_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        cached(py, &self.position_error, || self.floats(py, |r| r.position_error))
    }

    /// (N,) norms of the selected rotation error components, rad.
    #[getter]
    fn rotation_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        cached(py, &self.rotation_error, || self.floats(py, |r| r.rotation_error))
    }

    /// (N,) int64: iterations over all attempts.
    #[getter]
    fn iterations<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.ints(py, |r| r.iterations)
    }

    /// (N,) int64: attempts after the first.
    #[getter]
    fn restarts<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.ints(py, |r| r.restarts)
    }

    /// (N,) wall time of each item's solve in the core, s.
    #[getter]
    fn elapsed<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.floats(py, |r| r.elapsed.as_secs_f64())
    }

    fn __len__(&self) -> usize {
        self.items.len()
    }

    /// Item `i` as an IkResult (negative indices count from the end).
    fn __getitem__(&self, i: isize) -> PyResult<PyIkResult> {
        let n = self.items.len();
        let k = if i < 0 { n.checked_sub(i.unsigned_abs()) } else { Some(i.unsigned_abs()) };
        match k.and_then(|k| self.items.get(k)) {
            Some(r) => Ok(PyIkResult::new(r.clone())),
            None => Err(PyIndexError::new_err(format!("index {i} out of range for a batch of {n}"))),
        }
    }

    fn __repr__(&self) -> String {
        let n = self.items.len();
        let ok = self.items.iter().filter(|r| r.success).count();
        let rate = if n > 0 { 100.0 * ok as f64 / n as f64 } else { 0.0 };
        let mut counts: Vec<(&str, usize)> = Vec::new();
        for r in &self.items {
            match counts.iter_mut().find(|(s, _)| *s == r.status.name()) {
                Some((_, c)) => *c += 1,
                None => counts.push((r.status.name(), 1)),
            }
        }
        let statuses: Vec<String> = counts.iter().map(|(s, c)| format!("'{s}': {c}")).collect();
        let total = self.items.iter().fold(0.0, |t, r| t + r.elapsed.as_secs_f64());
        format!(
            "IkBatchResult(batch of {n}, nq={}, success {ok}/{n} ({rate:.2} %), status {{{}}}, total solve time {:.3} ms)",
            self.nq,
            statuses.join(", "),
            total * 1e3
        )
    }
}

/// The settings of a call: `options` (or the defaults) with `overrides`.
fn settings(
    py: Python<'_>,
    options: Option<&PyIkOptions>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Settings> {
    match (options, overrides) {
        (Some(o), None) => Ok(o.settings.clone()),
        (Some(o), Some(kw)) => o.settings.with(py, Some(kw)),
        (None, kw) => Settings::default().with(py, kw),
    }
}

/// One solve, where Ctrl-C can stop it when its budget is large.
fn solve_one(
    py: Python<'_>,
    options: &IkOptions,
    solve: impl FnOnce(&(dyn Fn() -> bool + Sync)) -> diffik::Result<IkResult> + Send,
) -> PyResult<PyIkResult> {
    let r = if may_run_long(options) { interruptible(py, solve)? } else { py.detach(|| solve(&|| false)) };
    Ok(PyIkResult::new(r.py(py)?))
}

/// Solves `target` (one or a batch) with `options` on `model`.
fn solve_targets(
    py: Python<'_>,
    model: &Model,
    libraries: &Arc<PoseLibraries>,
    target: &Bound<'_, PyAny>,
    q0: Option<&Bound<'_, PyAny>>,
    options: &IkOptions,
    one: impl FnOnce(&SE3, Option<&[f64]>, &(dyn Fn() -> bool + Sync)) -> diffik::Result<IkResult> + Send,
) -> PyResult<Py<PyAny>> {
    let nq = model.nq();
    // One target, or its start, given as a float64 array (the common call) is
    // copied out; `targets` and `start` convert anything else.
    let single = small_f64(target, &[4, 4]).map(|v| target_from_row_major(&v, "target").py(py)).transpose()?;
    let targets = match single {
        Some(t) => Targets::One(t),
        None => targets(py, target)?,
    };
    match targets {
        Targets::One(t) => {
            let q0 = match q0.map(|q| (small_f64(q, &[nq]), q)) {
                None => None,
                Some((Some(v), _)) => Some(v),
                Some((None, q)) => {
                    start(py, Some(q), nq, None)?.as_ref().map(|a| slice(a).map(<[f64]>::to_vec)).transpose()?
                }
            };
            let q0 = q0.as_deref();
            let r = solve_one(py, options, |interrupted| one(&t, q0, interrupted))?;
            Ok(Py::new(py, r)?.into_any())
        }
        Targets::Many(ts) => {
            let start = start(py, q0, nq, Some(ts.len()))?;
            let q0 = start.as_ref().map(slice).transpose()?;
            let rs = batch_in_chunks(py, model, libraries, &ts, q0, options)?;
            Ok(Py::new(py, PyIkBatchResult::new(rs, nq))?.into_any())
        }
    }
}

/// Inverse kinematics: joint values that place the options' frame (default:
/// the tip) at `target`, a (4, 4) homogeneous pose in the base frame (m).
///
/// `target` may also be a batch (N, 4, 4): it is solved over the cores with
/// the GIL released, item i restarting from seed `seed + i`, and an
/// IkBatchResult is returned. `q0` is the start, (n,) rad or m (for a batch
/// also (N, n)); default: none, and then the search for the first solution
/// starts from the configuration of the model's pose library whose pose is
/// nearest the target (the objectives from the neutral configuration, which
/// "nearest" measures from). A start up to 1e-4
/// outside a limit is clamped; further out it is an InvalidParameterError
/// saying by how much. The target's rotation must be orthonormal within
/// 1e-6 (it is then made exact); NaN or inf raises NonFiniteError.
///
/// `options` is an IkOptions (default: IkOptions()); keyword `overrides`
/// change some of its fields for this call (`dk.ik(robot, T, seed=3)`).
/// Not converging is a status ("max_iterations", "stalled", "timeout"),
/// never an exception; q is then the best configuration found, within the
/// limits. To solve many targets one after another (a control loop), an
/// IkSolver skips the per-call setup.
///
/// Several frames at once, on a whole robot (a tree, a floating base):
/// `targets={frame: (4, 4) pose, ...}` instead of `target`, with optional
/// `masks={frame: "pose" | "position" | "orientation" | 6 bools}`,
/// `weights={frame: float}` and `fixed=[frames]` held where they are at
/// `q0` (masks apply to them too); returns a MultiIkResult.
#[pyfunction]
#[pyo3(signature = (robot, target=None, q0=None, options=None, *, targets=None, masks=None, weights=None, fixed=None, **overrides))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn ik(
    py: Python<'_>,
    robot: &PyModel,
    target: Option<&Bound<'_, PyAny>>,
    q0: Option<&Bound<'_, PyAny>>,
    options: Option<PyRef<'_, PyIkOptions>>,
    targets: Option<&Bound<'_, PyAny>>,
    masks: Option<&Bound<'_, PyAny>>,
    weights: Option<&Bound<'_, PyAny>>,
    fixed: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyAny>> {
    let target = match (target, targets) {
        (None, Some(ts)) => {
            return crate::ik_targets::ik_targets(
                py,
                robot,
                ts,
                q0,
                options.as_deref(),
                overrides,
                masks,
                weights,
                fixed,
            )
        }
        (Some(_), Some(_)) => {
            return Err(PyTypeError::new_err("give either target (one frame) or targets={frame: pose, ...}, not both"))
        }
        (None, None) => return Err(PyTypeError::new_err("ik() needs a target (4, 4) or targets={frame: pose, ...}")),
        (Some(_), None) if masks.is_some() || fixed.is_some() => {
            return Err(PyTypeError::new_err(
                "masks= and fixed= go with targets={frame: pose, ...}; for one target use task= and weights=",
            ));
        }
        (Some(t), None) => t,
    };
    // One target: `weights` is its IkOptions field, as an override.
    let merged = match weights {
        Some(w) => {
            let d = overrides.map_or_else(|| Ok(PyDict::new(py)), |o| o.copy())?;
            d.set_item("weights", w)?;
            Some(d)
        }
        None => None,
    };
    let overrides = merged.as_ref().or(overrides);
    let options = settings(py, options.as_deref(), overrides)?.for_robot(py, robot)?;
    let model = &*robot.inner;
    let libraries = &robot.libraries;
    solve_targets(py, model, libraries, target, q0, &options, |t, q0, interrupted| {
        model.ik_until_with(t, q0, &options, libraries, interrupted)
    })
}

/// Distinct solutions for one (4, 4) target (base frame, m): a list of
/// IkResult sorted by distance from the start, empty when none converges.
///
/// Runs `max_restarts + 1` searches (the first from `q0`, the others from
/// random configurations drawn from `seed`) within the total `max_time`
/// (if one is set); converged configurations closer than `merge_tolerance`
/// (rad or m) in every joint count once. Each result's `restarts` is the
/// index of the search that found it. `options` and `overrides` as for
/// `ik` (`prefer_nearest` and `objective` are ignored).
#[pyfunction]
#[pyo3(signature = (robot, target, q0=None, options=None, *, merge_tolerance=MERGE_TOLERANCE, **overrides))]
#[pyo3(text_signature = "(robot, target, q0=None, options=None, *, merge_tolerance=0.001, **overrides)")]
pub(crate) fn ik_all(
    py: Python<'_>,
    robot: &PyModel,
    target: &Bound<'_, PyAny>,
    q0: Option<&Bound<'_, PyAny>>,
    options: Option<PyRef<'_, PyIkOptions>>,
    merge_tolerance: f64,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<PyIkResult>> {
    let options = settings(py, options.as_deref(), overrides)?.for_robot(py, robot)?;
    let model = &robot.inner;
    let nq = model.nq();
    let Targets::One(t) = targets(py, target)? else {
        return Err(raise(py, "ShapeError", "ik_all takes one target of shape (4, 4), not a batch".to_string()));
    };
    let start = start(py, q0, nq, None)?;
    let q0 = start.as_ref().map(slice).transpose()?;
    let all = py.detach(|| model.ik_all(&t, q0, &options, merge_tolerance)).py(py)?;
    Ok(all.into_iter().map(PyIkResult::new).collect())
}

/// A solver for one robot and one set of options that keeps its workspace
/// between solves: the options are checked once, here, and
/// ``solver.solve(target, q0)`` pays only for the solve. For a control loop.
///
/// ``IkSolver(robot, options=None, **overrides)``; ``solve`` takes a (4, 4)
/// target (an IkResult) or a batch (N, 4, 4) (an IkBatchResult), with the
/// same results as ``dk.ik(robot, target, q0, options)``. One solve runs at
/// a time per solver (others wait); make one solver per thread.
#[pyclass(name = "IkSolver", module = "diffik", frozen)]
pub struct PyIkSolver {
    robot: Py<PyModel>,
    options: Py<PyIkOptions>,
    kind: SolverKind,
}

/// One frame (the IK of the notes) or several at once (`frames=`).
enum SolverKind {
    One { core: IkOptions, solver: Box<Mutex<IkSolver<Arc<Model>>>> },
    Several(crate::ik_targets::MultiSolver),
}

#[pymethods]
impl PyIkSolver {
    #[new]
    #[pyo3(signature = (robot, options=None, *, frames=None, masks=None, weights=None, fixed=None, **overrides))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        robot: Bound<'_, PyModel>,
        options: Option<Bound<'_, PyIkOptions>>,
        frames: Option<&Bound<'_, PyAny>>,
        masks: Option<&Bound<'_, PyAny>>,
        weights: Option<&Bound<'_, PyAny>>,
        fixed: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let model = robot.get();
        if let Some(frames) = frames {
            let given = options.as_ref().map(|o| o.get());
            let multi =
                crate::ik_targets::MultiSolver::new(py, model, frames, masks, weights, fixed, given, overrides)?;
            let options = match (options, overrides) {
                (Some(o), None) => o,
                (o, kw) => Bound::new(py, PyIkOptions { settings: settings(py, o.as_ref().map(|o| o.get()), kw)? })?,
            };
            return Ok(Self { robot: robot.unbind(), options: options.unbind(), kind: SolverKind::Several(multi) });
        }
        if masks.is_some() || fixed.is_some() {
            return Err(PyTypeError::new_err(
                "masks= and fixed= go with frames=[...] (several frames at once); for one frame use task= and weights=",
            ));
        }
        let overrides = match weights {
            Some(w) => {
                let d = overrides.map_or_else(|| Ok(PyDict::new(py)), |o| o.copy())?;
                d.set_item("weights", w)?;
                Some(d)
            }
            None => overrides.cloned(),
        };
        let options = match (options, overrides.as_ref()) {
            (Some(o), None) => o,
            (o, kw) => {
                let s = settings(py, o.as_ref().map(|o| o.get()), kw)?;
                Bound::new(py, PyIkOptions { settings: s })?
            }
        };
        let core = options.get().settings.for_robot(py, model)?;
        let solver = IkSolver::with_libraries(model.inner.clone(), core.clone(), model.libraries.clone()).py(py)?;
        let kind = SolverKind::One { core, solver: Box::new(Mutex::new(solver)) };
        Ok(Self { robot: robot.unbind(), options: options.unbind(), kind })
    }

    /// The robot.
    #[getter]
    fn robot(&self, py: Python<'_>) -> Py<PyModel> {
        self.robot.clone_ref(py)
    }

    /// The options (an IkOptions).
    #[getter]
    fn options(&self, py: Python<'_>) -> Py<PyIkOptions> {
        self.options.clone_ref(py)
    }

    /// Solves `target`, a (4, 4) pose in the base frame (m) -> IkResult, or a
    /// batch (N, 4, 4) -> IkBatchResult; `q0` as for :func:`diffik.ik`. A
    /// solver of several `frames` takes a dict {frame: (4, 4)} (one pose
    /// per frame) -> MultiIkResult, or a list of N dicts -> a list of N
    /// results solved over the cores (`q0` (nq,) or (N, nq)).
    #[pyo3(signature = (target, q0=None))]
    fn solve(&self, py: Python<'_>, target: &Bound<'_, PyAny>, q0: Option<&Bound<'_, PyAny>>) -> PyResult<Py<PyAny>> {
        let robot = self.robot.get();
        let (core, solver) = match &self.kind {
            SolverKind::One { core, solver } => (core, solver),
            SolverKind::Several(multi) => return multi.solve(py, robot, target, q0),
        };
        solve_targets(py, &robot.inner, &robot.libraries, target, q0, core, |t, q0, interrupted| {
            // A solve that panicked cannot have left the workspace in a state
            // the next solve depends on: each solve sets it up afresh.
            let mut s = solver.lock().unwrap_or_else(|e| e.into_inner());
            s.solve_until(t, q0, interrupted)
        })
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let options = self.options.bind(py).repr()?;
        let frames = match &self.kind {
            SolverKind::One { .. } => String::new(),
            SolverKind::Several(multi) => format!(", {}", multi.describe()),
        };
        Ok(format!("IkSolver(robot='{}'{frames}, options={options})", self.robot.get().inner.name()))
    }
}

/// A single (4, 4) target or a batch (N, 4, 4), checked.
enum Targets {
    One(SE3),
    Many(Vec<SE3>),
}

fn targets(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Targets> {
    let a = f64_array(obj, "target")?;
    let shape = shape_of(&a);
    let v = slice(&a)?;
    match shape.as_slice() {
        [4, 4] => Ok(Targets::One(target_from_row_major(v, "target").py(py)?)),
        [n, 4, 4] => {
            let mut out = Vec::new();
            out.try_reserve_exact(*n).map_err(|_| {
                pyo3::exceptions::PyMemoryError::new_err(format!(
                    "cannot allocate {n} IK targets; solve fewer at a time"
                ))
            })?;
            for (i, m) in v.chunks_exact(16).enumerate() {
                // The name is made only for a bad item: converted again under it.
                let t =
                    target_from_row_major(m, "targets").or_else(|_| target_from_row_major(m, &format!("targets[{i}]")));
                out.push(t.py(py)?);
            }
            Ok(Targets::Many(out))
        }
        _ => Err(raise(
            py,
            "ShapeError",
            format!("expected target of shape (4, 4) or (N, 4, 4), got shape {}", shape_str(&shape)),
        )),
    }
}

/// `q0` as a flat vector: (nq,) or, for a batch of `n`, also (n, nq).
fn start<'py>(
    py: Python<'py>,
    q0: Option<&Bound<'py, PyAny>>,
    nq: usize,
    batch: Option<usize>,
) -> PyResult<Option<PyReadonlyArrayDyn<'py, f64>>> {
    let Some(q0) = q0 else { return Ok(None) };
    let a = f64_array(q0, "q0")?;
    let shape = shape_of(&a);
    let ok = match (shape.as_slice(), batch) {
        ([m], _) => *m == nq,
        ([n, m], Some(b)) => *n == b && *m == nq,
        _ => false,
    };
    if !ok {
        let expected = match batch {
            None => format!("({nq},)"),
            Some(b) => format!("({nq},) or ({b}, {nq})"),
        };
        let message = match shape.as_slice() {
            [m] if batch.is_none() => format!("expected {nq} joint values in q0, got {m}"),
            _ => format!("expected q0 of shape {expected}, got shape {}", shape_str(&shape)),
        };
        return Err(raise(py, "ShapeError", message));
    }
    Ok(Some(a))
}

/// Whether one solve's budget allows more than about 0.1 s of work (a
/// time limit above that, or none with a large iteration budget): such a
/// solve runs where Ctrl-C can stop it, the others without that thread's cost.
fn may_run_long(o: &IkOptions) -> bool {
    const LONG_ITERATIONS: usize = 100_000;
    let budget = o.max_iterations.saturating_mul(o.max_restarts.saturating_add(1));
    match o.max_time {
        Some(t) => t > Duration::from_millis(100) && budget > LONG_ITERATIONS,
        None => budget > LONG_ITERATIONS,
    }
}

/// Bounds of the number of targets per call of the core batch. Signals
/// (Ctrl-C) are checked between calls; the chunk grows while a call takes
/// under [`CHUNK_FAST`] and shrinks when it takes over [`CHUNK_SLOW`], so a
/// long batch stops within about a tenth of a second, whether its targets
/// take microseconds (reachable) or milliseconds (unreachable, every
/// restart spent), and a fast batch pays the split only a few dozen times.
const CHUNK_MIN: usize = 16;
const CHUNK_MAX: usize = 8192;
const CHUNK_FAST: std::time::Duration = std::time::Duration::from_millis(20);
const CHUNK_SLOW: std::time::Duration = std::time::Duration::from_millis(80);

/// `model.ik_batch` in chunks (see [`CHUNK_MIN`]), with the GIL released
/// during each and signals checked between them. Item `i` keeps its seed
/// `options.seed + i`, so the results equal one call's.
fn batch_in_chunks(
    py: Python<'_>,
    model: &diffik::Model,
    libraries: &Arc<PoseLibraries>,
    targets: &[SE3],
    q0: Option<&[f64]>,
    options: &IkOptions,
) -> PyResult<Vec<IkResult>> {
    let nq = model.nq();
    let per_item = q0.is_some_and(|q| q.len() != nq && nq > 0);
    let mut out = Vec::new();
    out.try_reserve_exact(targets.len()).map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!("cannot allocate {} IK results", targets.len()))
    })?;
    let (mut first, mut size) = (0, 4 * CHUNK_MIN);
    while first < targets.len() {
        let chunk = &targets[first..(first + size).min(targets.len())];
        let mut o = options.clone();
        o.seed = options.seed.wrapping_add(first as u64);
        let starts = match q0 {
            Some(q) if per_item => q.get(first * nq..(first + chunk.len()) * nq),
            other => other,
        };
        let t0 = std::time::Instant::now();
        let rs =
            py.detach(|| model.ik_batch_with(chunk, starts, &o, libraries)).map_err(|e| reindex(e, first)).py(py)?;
        let took = t0.elapsed();
        out.extend(rs);
        py.check_signals()?;
        first += chunk.len();
        size = if took < CHUNK_FAST {
            (2 * size).min(CHUNK_MAX)
        } else if took > CHUNK_SLOW {
            (size / 2).max(CHUNK_MIN)
        } else {
            size
        };
    }
    Ok(out)
}

/// An error about item `q0[k]` of a chunk, renamed `q0[first + k]`.
fn reindex(e: Error, first: usize) -> Error {
    // "q0[404]" or "q0[404] (joint 'panda_joint2')"
    let rename = |text: String| -> String {
        let Some(rest) = text.strip_prefix("q0[") else { return text };
        let Some(close) = rest.find(']') else { return text };
        match rest[..close].parse::<usize>() {
            Ok(k) => format!("q0[{}]{}", first + k, &rest[close + 1..]),
            Err(_) => text,
        }
    };
    match e {
        Error::InvalidParameter { name, reason } => Error::InvalidParameter { name: rename(name), reason },
        Error::NonFinite { what, index, value } => Error::NonFinite { what: rename(what), index, value },
        other => other,
    }
}
