//! `diffik.ik`, `diffik.ik_all` and `diffik.IkResult`: position inverse
//! kinematics. Conversion of targets, starts and options, GIL release, and
//! the result object; the search itself is `diffik::Model::ik*`.

use std::time::Duration;

use diffik::ik::{
    target_from_row_major, IkMethod, IkOptions, IkResult, TaskAxes, FULL_POSE, MERGE_TOLERANCE, ORIENTATION_ONLY,
    POSITION_ONLY,
};
use diffik::{Error, SE3};
use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyIndexError, PyTypeError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyString;

use crate::convert::{f64_array, integer, interruptible, shape_of, shape_str, slice, to_numpy, Int};
use crate::errors::{raise, to_py, IntoPyResult};
use crate::model::PyModel;

/// Names accepted by `task=`.
const TASK_NAMES: [&str; 3] = ["full", "position", "orientation"];

/// The default `max_time` of a solve, seconds (from `IkOptions::default`).
fn default_max_time() -> Option<f64> {
    IkOptions::default().max_time.map(|d| d.as_secs_f64())
}

/// The keyword options shared by `ik` and `ik_all`, as Python gave them.
struct OptionArgs<'a, 'py> {
    method: &'a str,
    frame: Option<&'a str>,
    task: Option<&'a Bound<'py, PyAny>>,
    weights: Option<&'a Bound<'py, PyAny>>,
    axes: &'a str,
    tolerance: Option<f64>,
    position_tolerance: Option<f64>,
    rotation_tolerance: Option<f64>,
    step_tolerance: Option<f64>,
    max_iterations: Option<Int>,
    max_restarts: Option<Int>,
    max_time: Option<f64>,
    seed: Option<Int>,
    prefer_nearest: bool,
    max_step: Option<f64>,
    damping: Option<f64>,
    damping_bias: Option<f64>,
    stall_window: Option<Int>,
    stall_ratio: Option<f64>,
    polish: Option<bool>,
    limit_avoidance: Option<f64>,
}

/// `task=`: a name, or six flags (non-zero selects a component).
fn task_mask(py: Python<'_>, task: Option<&Bound<'_, PyAny>>) -> PyResult<[f64; 6]> {
    let Some(task) = task else { return Ok(FULL_POSE) };
    if let Ok(name) = task.cast::<PyString>() {
        let name = name.to_str()?;
        return match name.to_ascii_lowercase().as_str() {
            "full" | "pose" => Ok(FULL_POSE),
            "position" => Ok(POSITION_ONLY),
            "orientation" | "rotation" => Ok(ORIENTATION_ONLY),
            _ => Err(to_py(
                py,
                Error::UnknownName {
                    kind: "task",
                    name: name.to_string(),
                    available: TASK_NAMES.iter().map(|s| s.to_string()).collect(),
                },
            )),
        };
    }
    let v = six(py, task, "task")?;
    let mut mask = [0.0; 6];
    for (m, x) in mask.iter_mut().zip(v) {
        *m = if x != 0.0 { 1.0 } else { 0.0 };
    }
    Ok(mask)
}

/// Six finite values from an array-like.
fn six(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 6]> {
    let a = f64_array(obj, what)?;
    let v = slice(&a)?;
    let one_d = shape_of(&a).len() == 1;
    let out: [f64; 6] = v.try_into().ok().filter(|_| one_d).ok_or_else(|| {
        raise(
            py,
            "ShapeError",
            format!(
                "expected 6 {what} values [x, y, z, rx, ry, rz], got {} (shape {})",
                v.len(),
                shape_str(&shape_of(&a))
            ),
        )
    })?;
    if let Some(i) = out.iter().position(|x| !x.is_finite()) {
        return Err(to_py(py, Error::NonFinite { what: what.to_string(), index: i, value: out[i] }));
    }
    Ok(out)
}

fn build_options(py: Python<'_>, robot: &PyModel, a: &OptionArgs<'_, '_>) -> PyResult<IkOptions> {
    let method = IkMethod::parse(a.method).py(py)?;
    let mut o = IkOptions::for_method(method);
    if let Some(name) = a.frame {
        o.frame = Some(robot.frame(py, Some(name))?);
    }
    let mask = task_mask(py, a.task)?;
    let weights = match a.weights {
        Some(w) => six(py, w, "weights")?,
        None => FULL_POSE,
    };
    for ((o, m), w) in o.weights.iter_mut().zip(mask).zip(weights) {
        *o = m * w;
    }
    o.axes = TaskAxes::parse(a.axes).py(py)?;
    if let Some(t) = a.tolerance {
        o.position_tolerance = t;
        o.rotation_tolerance = t;
    }
    if let Some(t) = a.position_tolerance {
        o.position_tolerance = t;
    }
    if let Some(t) = a.rotation_tolerance {
        o.rotation_tolerance = t;
    }
    if let Some(t) = a.step_tolerance {
        o.step_tolerance = t;
    }
    if let Some(n) = &a.max_iterations {
        o.max_iterations = integer(py, "max_iterations", n)?;
    }
    if let Some(n) = &a.max_restarts {
        o.max_restarts = integer(py, "max_restarts", n)?;
    }
    o.max_time = match a.max_time {
        None => None,
        Some(s) => Some(Duration::try_from_secs_f64(s).map_err(|_| {
            to_py(
                py,
                Error::InvalidParameter {
                    name: "max_time".into(),
                    reason: format!("got {s:?}; must be a positive number of seconds, or None for no time limit"),
                },
            )
        })?),
    };
    if let Some(s) = &a.seed {
        o.seed = integer(py, "seed", s)?;
    }
    o.prefer_nearest = a.prefer_nearest;
    if let Some(s) = a.max_step {
        o.max_step = s;
    }
    if let Some(d) = a.damping {
        o.damping = d;
    }
    if let Some(d) = a.damping_bias {
        o.damping_bias = d;
    }
    if let Some(w) = &a.stall_window {
        o.stall_window = integer(py, "stall_window", w)?;
    }
    if let Some(r) = a.stall_ratio {
        o.stall_ratio = r;
    }
    if let Some(p) = a.polish {
        o.polish = p;
    }
    if let Some(g) = a.limit_avoidance {
        o.limit_avoidance = g;
    }
    // The core validates the options (against the model) at the start of every solve.
    Ok(o)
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
                out.push(target_from_row_major(m, &format!("targets[{i}]")).py(py)?);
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

/// The result of `diffik.ik`: one solve, or a batch whose fields are arrays.
#[pyclass(name = "IkResult", module = "diffik", frozen)]
pub struct PyIkResult {
    items: Vec<IkResult>,
    nq: usize,
    batched: bool,
    q: PyOnceLock<Py<PyAny>>,
    success: PyOnceLock<Py<PyAny>>,
    position_error: PyOnceLock<Py<PyAny>>,
    rotation_error: PyOnceLock<Py<PyAny>>,
}

impl PyIkResult {
    fn new(items: Vec<IkResult>, nq: usize, batched: bool) -> Self {
        Self {
            items,
            nq,
            batched,
            q: PyOnceLock::new(),
            success: PyOnceLock::new(),
            position_error: PyOnceLock::new(),
            rotation_error: PyOnceLock::new(),
        }
    }

    fn one(&self) -> PyResult<&IkResult> {
        self.items.first().ok_or_else(|| PyIndexError::new_err("empty IkResult"))
    }

    fn floats<'py>(&self, py: Python<'py>, f: impl Fn(&IkResult) -> f64) -> PyResult<Bound<'py, PyAny>> {
        if self.batched {
            to_numpy(py, &[self.items.len()], self.items.iter().map(f).collect())
        } else {
            Ok(f(self.one()?).into_pyobject(py)?.into_any())
        }
    }

    fn ints<'py>(&self, py: Python<'py>, f: impl Fn(&IkResult) -> usize) -> PyResult<Bound<'py, PyAny>> {
        if self.batched {
            let v: Vec<i64> = self.items.iter().map(|r| i64::try_from(f(r)).unwrap_or(i64::MAX)).collect();
            Ok(PyArray1::from_vec(py, v).into_any())
        } else {
            Ok(f(self.one()?).into_pyobject(py)?.into_any())
        }
    }

    fn cached<'py>(
        &self,
        py: Python<'py>,
        cell: &PyOnceLock<Py<PyAny>>,
        make: impl FnOnce() -> PyResult<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        // Read-only, since every read returns this one cached array.
        let init = || -> PyResult<Py<PyAny>> {
            let a = make()?;
            if a.hasattr("setflags")? {
                let kwargs = pyo3::types::PyDict::new(py);
                kwargs.set_item("write", false)?;
                a.call_method("setflags", (), Some(&kwargs))?;
            }
            Ok(a.unbind())
        };
        Ok(cell.get_or_try_init(py, init)?.bind(py).clone())
    }

    fn repr_one(r: &IkResult) -> String {
        let q: Vec<String> = r.q.iter().map(|v| format!("{v:.6}")).collect();
        format!(
            "IkResult(success={}, status='{}', q=[{}], position_error={:.3e} m, rotation_error={:.3e} rad, \
             iterations={}, restarts={}, elapsed={:.1} us)",
            if r.success { "True" } else { "False" },
            r.status.name(),
            q.join(", "),
            r.position_error,
            r.rotation_error,
            r.iterations,
            r.restarts,
            r.elapsed.as_secs_f64() * 1e6
        )
    }
}

#[pymethods]
impl PyIkResult {
    /// The solution (n,), rad or m, within the joint limits (continuous joints
    /// wrapped to [-pi, pi]); when not converged, the best configuration
    /// found. (N, n) for a batch.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.cached(py, &self.q, || {
            let mut v = Vec::with_capacity(self.items.len() * self.nq);
            for r in &self.items {
                v.extend_from_slice(&r.q);
            }
            if self.batched {
                to_numpy(py, &[self.items.len(), self.nq], v)
            } else {
                to_numpy(py, &[self.nq], v)
            }
        })
    }

    /// True when the errors are within the tolerances (status "converged").
    /// A bool array (N,) for a batch.
    #[getter]
    fn success<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.cached(py, &self.success, || {
            if self.batched {
                let v: Vec<bool> = self.items.iter().map(|r| r.success).collect();
                Ok(PyArray1::from_vec(py, v).into_any())
            } else {
                Ok(self.one()?.success.into_pyobject(py)?.to_owned().into_any())
            }
        })
    }

    /// Why the search stopped: "converged", "max_iterations", "stalled" or
    /// "timeout". A list of N strings for a batch.
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if self.batched {
            let names: Vec<&'static str> = self.items.iter().map(|r| r.status.name()).collect();
            Ok(names.into_pyobject(py)?.into_any())
        } else {
            Ok(PyString::new(py, self.one()?.status.name()).into_any())
        }
    }

    /// Norm of the selected position error components at q, m. (N,) for a batch.
    #[getter]
    fn position_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.cached(py, &self.position_error, || self.floats(py, |r| r.position_error))
    }

    /// Norm of the selected rotation error components at q, rad (the rotation
    /// angle to the target when all three are selected). (N,) for a batch.
    #[getter]
    fn rotation_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.cached(py, &self.rotation_error, || self.floats(py, |r| r.rotation_error))
    }

    /// Iterations over all attempts. (N,) int64 for a batch.
    #[getter]
    fn iterations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.ints(py, |r| r.iterations)
    }

    /// Attempts after the first (random restarts). (N,) int64 for a batch.
    #[getter]
    fn restarts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.ints(py, |r| r.restarts)
    }

    /// Wall time of the solve in the core, s. (N,) for a batch (each item's own time).
    #[getter]
    fn elapsed<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.floats(py, |r| r.elapsed.as_secs_f64())
    }

    /// True for the result of a batch of targets.
    #[getter]
    fn batched(&self) -> bool {
        self.batched
    }

    /// Number of solves in a batch.
    fn __len__(&self) -> PyResult<usize> {
        if self.batched {
            Ok(self.items.len())
        } else {
            Err(PyTypeError::new_err("a single IkResult has no len(); only batched results do"))
        }
    }

    /// Item `i` of a batch, as a single IkResult (negative indices count from the end).
    fn __getitem__(&self, i: isize) -> PyResult<Self> {
        if !self.batched {
            return Err(PyTypeError::new_err("a single IkResult cannot be indexed; only batched results can"));
        }
        let n = self.items.len();
        let k = if i < 0 { n.checked_sub(i.unsigned_abs()) } else { Some(i.unsigned_abs()) };
        match k.and_then(|k| self.items.get(k)) {
            Some(r) => Ok(Self::new(vec![r.clone()], self.nq, false)),
            None => Err(PyIndexError::new_err(format!("index {i} out of range for a batch of {n}"))),
        }
    }

    fn __bool__(&self) -> PyResult<bool> {
        Err(PyTypeError::new_err("the truth value of an IkResult is ambiguous; use result.success"))
    }

    fn __repr__(&self) -> String {
        if !self.batched {
            return self.items.first().map(Self::repr_one).unwrap_or_else(|| "IkResult()".into());
        }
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
            "IkResult(batch of {n}, nq={}, success {ok}/{n} ({rate:.2} %), status {{{}}}, total solve time {:.3} ms)",
            self.nq,
            statuses.join(", "),
            total * 1e3
        )
    }
}

/// Inverse kinematics: joint values that place `frame` (default: the tip) at
/// `target`, a (4, 4) homogeneous pose in the base frame (m).
///
/// `target` may also be a batch (N, 4, 4): it is solved over the cores with
/// the GIL released, item i restarting from seed `seed + i`, and the one
/// IkResult returned has array fields (`q` (N, n), `success` (N,), ...).
/// `q0` is the start, (n,) rad or m (for a batch also (N, n)); it must lie
/// within the joint limits (within 1e-9 it is clamped); default: the
/// neutral configuration. The target's rotation must be orthonormal within
/// 1e-6 (it is then made exact); NaN or inf raises NonFiniteError.
///
/// Options: method "lm" | "newton" | "transpose"; frame (a frame name);
/// task "full" | "position" | "orientation" or six flags [x, y, z, rx, ry,
/// rz]; weights (6,), >= 0; axes "base" | "target"; tolerance (both),
/// position_tolerance (m), rotation_tolerance (rad), step_tolerance;
/// max_iterations per attempt, max_restarts, max_time (s, or None for no
/// limit), seed, prefer_nearest; max_step, damping, damping_bias (LM);
/// stall_window, stall_ratio (early restart of attempts that plateau),
/// polish (one more step after convergence), limit_avoidance (null-space
/// pull away from the joint limits, redundant tasks only). None keeps the
/// method's default.
/// Not converging is a status ("max_iterations", "stalled", "timeout"), never
/// an exception; q is then the best configuration found, within the limits.
#[pyfunction]
#[pyo3(signature = (
    robot, target, q0=None, *, method="lm", frame=None, task=None, weights=None, axes="base",
    tolerance=None, position_tolerance=None, rotation_tolerance=None, step_tolerance=None,
    max_iterations=None, max_restarts=None, max_time=default_max_time(), seed=None,
    prefer_nearest=false, max_step=None, damping=None, damping_bias=None, stall_window=None, stall_ratio=None, polish=None,
    limit_avoidance=None
))]
#[pyo3(text_signature = "(robot, target, q0=None, *, method='lm', frame=None, task=None, weights=None, axes='base', \
    tolerance=None, position_tolerance=None, rotation_tolerance=None, step_tolerance=None, max_iterations=None, \
    max_restarts=None, max_time=0.005, seed=None, prefer_nearest=False, max_step=None, damping=None, \
    damping_bias=None, stall_window=None, stall_ratio=None, polish=None, limit_avoidance=None)")]
#[allow(clippy::too_many_arguments)]
pub(crate) fn ik(
    py: Python<'_>,
    robot: &PyModel,
    target: &Bound<'_, PyAny>,
    q0: Option<&Bound<'_, PyAny>>,
    method: &str,
    frame: Option<&str>,
    task: Option<&Bound<'_, PyAny>>,
    weights: Option<&Bound<'_, PyAny>>,
    axes: &str,
    tolerance: Option<f64>,
    position_tolerance: Option<f64>,
    rotation_tolerance: Option<f64>,
    step_tolerance: Option<f64>,
    max_iterations: Option<Int>,
    max_restarts: Option<Int>,
    max_time: Option<f64>,
    seed: Option<Int>,
    prefer_nearest: bool,
    max_step: Option<f64>,
    damping: Option<f64>,
    damping_bias: Option<f64>,
    stall_window: Option<Int>,
    stall_ratio: Option<f64>,
    polish: Option<bool>,
    limit_avoidance: Option<f64>,
) -> PyResult<PyIkResult> {
    let args = OptionArgs {
        method,
        frame,
        task,
        weights,
        axes,
        tolerance,
        position_tolerance,
        rotation_tolerance,
        step_tolerance,
        max_iterations,
        max_restarts,
        max_time,
        seed,
        prefer_nearest,
        max_step,
        damping,
        damping_bias,
        stall_window,
        stall_ratio,
        polish,
        limit_avoidance,
    };
    let options = build_options(py, robot, &args)?;
    let model = &robot.inner;
    let nq = model.nq();
    match targets(py, target)? {
        Targets::One(t) => {
            let start = start(py, q0, nq, None)?;
            let q0 = start.as_ref().map(slice).transpose()?;
            let r = if may_run_long(&options) {
                interruptible(py, |interrupted| model.ik_until(&t, q0, &options, interrupted))?
            } else {
                py.detach(|| model.ik(&t, q0, &options))
            };
            Ok(PyIkResult::new(vec![r.py(py)?], nq, false))
        }
        Targets::Many(ts) => {
            let start = start(py, q0, nq, Some(ts.len()))?;
            let q0 = start.as_ref().map(slice).transpose()?;
            let rs = batch_in_chunks(py, model, &ts, q0, &options)?;
            Ok(PyIkResult::new(rs, nq, true))
        }
    }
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

/// Targets per call of the core batch; signals (Ctrl-C) are checked between
/// calls, so a long batch stops within about one chunk's time.
const CHUNK: usize = 2048;

/// `model.ik_batch` in chunks of [`CHUNK`] targets, with the GIL released
/// during each and signals checked between them. Item `i` keeps its seed
/// `options.seed + i`, so the results equal one call's.
fn batch_in_chunks(
    py: Python<'_>,
    model: &diffik::Model,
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
    for (c, chunk) in targets.chunks(CHUNK).enumerate() {
        let first = c * CHUNK;
        let mut o = options.clone();
        o.seed = options.seed.wrapping_add(first as u64);
        let starts = match q0 {
            Some(q) if per_item => q.get(first * nq..(first + chunk.len()) * nq),
            other => other,
        };
        let rs = py.detach(|| model.ik_batch(chunk, starts, &o)).map_err(|e| reindex(e, first)).py(py)?;
        out.extend(rs);
        py.check_signals()?;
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

/// Distinct solutions for one (4, 4) target (base frame, m): a list of
/// IkResult sorted by distance from the start, empty when none converges.
///
/// Runs `max_restarts + 1` searches (the first from `q0`, the others from
/// random configurations drawn from `seed`) within the total `max_time`;
/// converged configurations closer than `merge_tolerance` (rad or m) in
/// every joint count once. Each result's `restarts` is the index of the
/// search that found it. Options as for `ik`.
#[pyfunction]
#[pyo3(signature = (
    robot, target, q0=None, *, merge_tolerance=MERGE_TOLERANCE, method="lm", frame=None, task=None,
    weights=None, axes="base", tolerance=None, position_tolerance=None, rotation_tolerance=None,
    step_tolerance=None, max_iterations=None, max_restarts=None, max_time=default_max_time(), seed=None,
    max_step=None, damping=None, damping_bias=None, stall_window=None, stall_ratio=None, polish=None,
    limit_avoidance=None
))]
#[pyo3(text_signature = "(robot, target, q0=None, *, merge_tolerance=0.001, method='lm', frame=None, task=None, \
    weights=None, axes='base', tolerance=None, position_tolerance=None, rotation_tolerance=None, step_tolerance=None, \
    max_iterations=None, max_restarts=None, max_time=0.005, seed=None, max_step=None, damping=None, \
    damping_bias=None, stall_window=None, stall_ratio=None, polish=None, limit_avoidance=None)")]
#[allow(clippy::too_many_arguments)]
pub(crate) fn ik_all(
    py: Python<'_>,
    robot: &PyModel,
    target: &Bound<'_, PyAny>,
    q0: Option<&Bound<'_, PyAny>>,
    merge_tolerance: f64,
    method: &str,
    frame: Option<&str>,
    task: Option<&Bound<'_, PyAny>>,
    weights: Option<&Bound<'_, PyAny>>,
    axes: &str,
    tolerance: Option<f64>,
    position_tolerance: Option<f64>,
    rotation_tolerance: Option<f64>,
    step_tolerance: Option<f64>,
    max_iterations: Option<Int>,
    max_restarts: Option<Int>,
    max_time: Option<f64>,
    seed: Option<Int>,
    max_step: Option<f64>,
    damping: Option<f64>,
    damping_bias: Option<f64>,
    stall_window: Option<Int>,
    stall_ratio: Option<f64>,
    polish: Option<bool>,
    limit_avoidance: Option<f64>,
) -> PyResult<Vec<PyIkResult>> {
    let args = OptionArgs {
        method,
        frame,
        task,
        weights,
        axes,
        tolerance,
        position_tolerance,
        rotation_tolerance,
        step_tolerance,
        max_iterations,
        max_restarts,
        max_time,
        seed,
        prefer_nearest: false,
        max_step,
        damping,
        damping_bias,
        stall_window,
        stall_ratio,
        polish,
        limit_avoidance,
    };
    let options = build_options(py, robot, &args)?;
    let model = &robot.inner;
    let nq = model.nq();
    let Targets::One(t) = targets(py, target)? else {
        return Err(raise(py, "ShapeError", "ik_all takes one target of shape (4, 4), not a batch".to_string()));
    };
    let start = start(py, q0, nq, None)?;
    let q0 = start.as_ref().map(slice).transpose()?;
    let all = py.detach(|| model.ik_all(&t, q0, &options, merge_tolerance)).py(py)?;
    Ok(all.into_iter().map(|r| PyIkResult::new(vec![r], nq, false)).collect())
}
