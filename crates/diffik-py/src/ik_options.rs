//! `diffik.IkOptions`: the options of a solve, spelled once here (the
//! [`OPTION_NAMES`] table and the one `match` of [`Settings::set`]),
//! checked when made, and reused by `ik`, `ik_all` and `IkSolver`.

use std::time::Duration;

use std::sync::Arc;

use diffik::collision::CollisionModel;
use diffik::ik::{
    IkCollision, IkMethod, IkObjective, IkOptions, TaskAxes, DEFAULT_INFLUENCE, FULL_POSE, ORIENTATION_ONLY,
    POSITION_ONLY,
};
use diffik::Error;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};

use crate::collision::PyCollisionModel;
use crate::convert::{f64_array, integer, shape_of, shape_str, slice, Int};
use crate::errors::{raise, to_py, IntoPyResult};
use crate::model::PyModel;

/// `InvalidParameterError` for option `name`.
fn invalid(name: &str, reason: impl Into<String>) -> Error {
    Error::InvalidParameter { name: name.to_string(), reason: reason.into() }
}

/// Every option, in the order `repr` prints them. `tolerance` is also
/// accepted when making options: it sets both tolerances.
pub(crate) const OPTION_NAMES: [&str; 23] = [
    "method",
    "frame",
    "task",
    "weights",
    "axes",
    "position_tolerance",
    "rotation_tolerance",
    "step_tolerance",
    "max_iterations",
    "max_restarts",
    "max_time",
    "seed",
    "objective",
    "prefer_nearest",
    "collision",
    "min_distance",
    "max_step",
    "damping",
    "damping_bias",
    "stall_window",
    "stall_ratio",
    "polish",
    "limit_avoidance",
];

/// Names accepted by `task=`.
const TASK_NAMES: [&str; 3] = ["full", "position", "orientation"];

/// `task`: a name or six flags.
#[derive(Debug, Clone, PartialEq)]
enum TaskSpec {
    Named(&'static str, [f64; 6]),
    Flags([f64; 6]),
}

impl TaskSpec {
    fn mask(&self) -> [f64; 6] {
        match self {
            Self::Named(_, m) | Self::Flags(m) => *m,
        }
    }
}

/// The options as given: the core options (frame unresolved), the frame's
/// name, the task and weights apart, and which method-dependent defaults
/// the caller set.
#[derive(Debug, Clone)]
pub(crate) struct Settings {
    pub core: IkOptions,
    pub frame: Option<String>,
    task: TaskSpec,
    weights: [f64; 6],
    /// Set by the caller, so a change of method keeps them:
    /// max_iterations, max_step, stall_window.
    explicit: [bool; 3],
    /// The Python collision model given (returned by the getter) and its snapshot.
    collision: Option<(Arc<Py<PyAny>>, Arc<CollisionModel>)>,
    min_distance: f64,
}

/// Default of `min_distance` (m): touching is allowed, overlapping is not.
const DEFAULT_MIN_DISTANCE: f64 = 0.0;

impl Default for Settings {
    fn default() -> Self {
        Self {
            core: IkOptions::default(),
            frame: None,
            task: TaskSpec::Named("full", FULL_POSE),
            weights: FULL_POSE,
            explicit: [false; 3],
            collision: None,
            min_distance: DEFAULT_MIN_DISTANCE,
        }
    }
}

fn number(py: Python<'_>, name: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    v.extract::<f64>().map_err(|_| {
        let got = v.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
        to_py(py, invalid(name, format!("expected a number, got {got}")))
    })
}

fn flag(py: Python<'_>, name: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    v.extract::<bool>().map_err(|_| {
        let got = v.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
        to_py(py, invalid(name, format!("expected True or False, got {got}")))
    })
}

fn count<T: TryFrom<i128>>(py: Python<'_>, name: &str, v: &Bound<'_, PyAny>) -> PyResult<T> {
    let n: Int = v.extract().map_err(|_| {
        let got = v.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
        to_py(py, invalid(name, format!("expected an integer, got {got}")))
    })?;
    integer(py, name, &n)
}

fn text<'a>(py: Python<'_>, name: &str, v: &'a Bound<'_, PyAny>) -> PyResult<std::borrow::Cow<'a, str>> {
    match v.cast::<PyString>() {
        Ok(s) => Ok(s.to_cow()?),
        Err(_) => Err(to_py(py, invalid(name, "expected a name (a str)".to_string()))),
    }
}

/// Six finite values from an array-like.
pub(crate) fn six(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 6]> {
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

/// `task=`: a name, or six flags (non-zero selects a component).
fn task_spec(py: Python<'_>, task: &Bound<'_, PyAny>) -> PyResult<TaskSpec> {
    if let Ok(name) = task.cast::<PyString>() {
        let name = name.to_str()?;
        return match name.to_ascii_lowercase().as_str() {
            "full" | "pose" => Ok(TaskSpec::Named("full", FULL_POSE)),
            "position" => Ok(TaskSpec::Named("position", POSITION_ONLY)),
            "orientation" | "rotation" => Ok(TaskSpec::Named("orientation", ORIENTATION_ONLY)),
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
    Ok(TaskSpec::Flags(v.map(|x| if x != 0.0 { 1.0 } else { 0.0 })))
}

impl Settings {
    /// Applies `name=value`; `None` restores the default of `name` (no time
    /// limit for `max_time`, the model's tip for `frame`).
    fn set(&mut self, py: Python<'_>, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let d = IkOptions::for_method(self.core.method);
        let o = &mut self.core;
        let none = value.is_none();
        match name {
            "method" => {
                let m = if none { IkMethod::default() } else { IkMethod::parse(&text(py, name, value)?).py(py)? };
                let new = IkOptions::for_method(m);
                o.method = m;
                if !self.explicit[0] {
                    o.max_iterations = new.max_iterations;
                }
                if !self.explicit[1] {
                    o.max_step = new.max_step;
                }
                if !self.explicit[2] {
                    o.stall_window = new.stall_window;
                }
            }
            "frame" => self.frame = if none { None } else { Some(text(py, name, value)?.into_owned()) },
            "task" => self.task = if none { TaskSpec::Named("full", FULL_POSE) } else { task_spec(py, value)? },
            "weights" => self.weights = if none { FULL_POSE } else { six(py, value, "weights")? },
            "axes" => o.axes = if none { TaskAxes::Base } else { TaskAxes::parse(&text(py, name, value)?).py(py)? },
            "tolerance" => {
                let t = if none { d.position_tolerance } else { number(py, name, value)? };
                o.position_tolerance = t;
                o.rotation_tolerance = if none { d.rotation_tolerance } else { t };
            }
            "position_tolerance" => {
                o.position_tolerance = if none { d.position_tolerance } else { number(py, name, value)? }
            }
            "rotation_tolerance" => {
                o.rotation_tolerance = if none { d.rotation_tolerance } else { number(py, name, value)? }
            }
            "step_tolerance" => o.step_tolerance = if none { d.step_tolerance } else { number(py, name, value)? },
            "max_iterations" => {
                o.max_iterations = if none { d.max_iterations } else { count(py, name, value)? };
                self.explicit[0] = !none;
            }
            "max_restarts" => o.max_restarts = if none { d.max_restarts } else { count(py, name, value)? },
            "max_time" => {
                o.max_time = if none {
                    None
                } else {
                    let s = number(py, name, value)?;
                    Some(Duration::try_from_secs_f64(s).map_err(|_| {
                        to_py(
                            py,
                            invalid(
                                name,
                                format!("got {s:?}; must be a positive number of seconds, or None for no time limit"),
                            ),
                        )
                    })?)
                }
            }
            "seed" => o.seed = if none { d.seed } else { count(py, name, value)? },
            "objective" => {
                o.objective =
                    if none { IkObjective::default() } else { IkObjective::parse(&text(py, name, value)?).py(py)? }
            }
            "prefer_nearest" => o.prefer_nearest = if none { d.prefer_nearest } else { flag(py, name, value)? },
            "collision" => {
                self.collision = if none {
                    None
                } else {
                    let cm = value.cast::<PyCollisionModel>().map_err(|_| {
                        let got = value.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
                        to_py(
                            py,
                            invalid(name, format!("expected a diffik.collision.CollisionModel or None, got {got}")),
                        )
                    })?;
                    Some((Arc::new(value.clone().unbind()), Arc::new(cm.get().snapshot(py)?)))
                }
            }
            "min_distance" => self.min_distance = if none { DEFAULT_MIN_DISTANCE } else { number(py, name, value)? },
            "max_step" => {
                o.max_step = if none { d.max_step } else { number(py, name, value)? };
                self.explicit[1] = !none;
            }
            "damping" => o.damping = if none { d.damping } else { number(py, name, value)? },
            "damping_bias" => o.damping_bias = if none { d.damping_bias } else { number(py, name, value)? },
            "stall_window" => {
                o.stall_window = if none { d.stall_window } else { count(py, name, value)? };
                self.explicit[2] = !none;
            }
            "stall_ratio" => o.stall_ratio = if none { d.stall_ratio } else { number(py, name, value)? },
            "polish" => o.polish = if none { d.polish } else { flag(py, name, value)? },
            "limit_avoidance" => o.limit_avoidance = if none { d.limit_avoidance } else { number(py, name, value)? },
            _ => {
                let mut available: Vec<String> = OPTION_NAMES.iter().map(|s| s.to_string()).collect();
                available.push("tolerance".into());
                return Err(to_py(py, Error::UnknownName { kind: "IK option", name: name.to_string(), available }));
            }
        }
        Ok(())
    }

    /// These settings with `overrides` applied (the method first, so that
    /// the others change its defaults), checked.
    pub(crate) fn with(&self, py: Python<'_>, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut s = self.clone();
        if let Some(kw) = overrides {
            if let Some(m) = kw.get_item("method")? {
                s.set(py, "method", &m)?;
            }
            for (k, v) in kw.iter() {
                let k = k.cast::<PyString>()?.to_cow()?;
                if k != "method" {
                    s.set(py, &k, &v)?;
                }
            }
        }
        for ((w, m), given) in s.core.weights.iter_mut().zip(s.task.mask()).zip(s.weights) {
            *w = m * given;
        }
        s.core.collision = s.collision.as_ref().map(|(_, model)| IkCollision {
            model: model.clone(),
            min_distance: s.min_distance,
            influence: DEFAULT_INFLUENCE,
        });
        s.core.check().py(py)?;
        Ok(s)
    }

    /// The core options for `robot`, the frame resolved.
    pub(crate) fn for_robot(&self, py: Python<'_>, robot: &PyModel) -> PyResult<IkOptions> {
        let mut o = self.core.clone();
        if let Some(name) = &self.frame {
            o.frame = Some(robot.frame(py, Some(name))?);
        }
        Ok(o)
    }
}

/// Options of :func:`diffik.ik`, :func:`diffik.ik_all` and
/// :class:`diffik.IkSolver`, checked once when made and reusable.
///
/// ``IkOptions(**options)`` takes any of the fields below by keyword
/// (``tolerance`` sets both tolerances); a field left out, or given as None,
/// has its default, and the defaults of ``max_iterations``, ``max_step`` and
/// ``stall_window`` follow ``method``. ``options.replace(**changes)`` is a
/// copy with some fields changed. Bad values raise InvalidParameterError,
/// unknown names UnknownNameError (with the valid names).
///
/// >>> import diffik as dk
/// >>> opts = dk.IkOptions(task="position", max_restarts=10)
/// >>> opts.max_restarts, opts.max_time
/// (10, None)
#[pyclass(name = "IkOptions", module = "diffik", frozen)]
pub struct PyIkOptions {
    pub(crate) settings: Settings,
}

impl PyIkOptions {
    pub(crate) fn from_kwargs(py: Python<'_>, options: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Self { settings: Settings::default().with(py, options)? })
    }
}

#[pymethods]
impl PyIkOptions {
    #[new]
    #[pyo3(signature = (**options))]
    fn new(py: Python<'_>, options: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self::from_kwargs(py, options)
    }

    /// A copy with the fields in ``changes`` changed (checked as when made).
    #[pyo3(signature = (**changes))]
    fn replace(&self, py: Python<'_>, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Self { settings: self.settings.with(py, changes)? })
    }

    /// "lm" (Levenberg-Marquardt with error-scaled damping; default), "newton"
    /// (dq = J^+ dx, the notes' loop) or "transpose" (dq = alpha J^T e, slow, for teaching).
    #[getter]
    fn method(&self) -> &'static str {
        self.settings.core.method.name()
    }

    /// Name of the frame to place (robot.frame_names); None: the model's tip.
    #[getter]
    fn frame(&self) -> Option<&str> {
        self.settings.frame.as_deref()
    }

    /// "full" (default), "position", "orientation", or six 0/1 flags
    /// (x, y, z, rx, ry, rz) selecting error components.
    #[getter]
    fn task<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.settings.task {
            TaskSpec::Named(n, _) => Ok(PyString::new(py, n).into_any()),
            TaskSpec::Flags(m) => Ok(PyTuple::new(py, m)?.into_any()),
        }
    }

    /// Six non-negative weights of the components (x, y, z, rx, ry, rz); 1 m
    /// counts as 1 rad. Default all 1. Multiplied by the task's flags.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.settings.weights)
    }

    /// Axes of the six components: "base" (default) or "target" (the target
    /// frame's axes; with rz masked the roll about the tool's z axis is free).
    #[getter]
    fn axes(&self) -> &'static str {
        match self.settings.core.axes {
            TaskAxes::Base => "base",
            TaskAxes::Target => "target",
        }
    }

    /// Success when the norm of the selected position components is at most this, m. Default 1e-6.
    #[getter]
    fn position_tolerance(&self) -> f64 {
        self.settings.core.position_tolerance
    }

    /// ... and the norm of the selected rotation components at most this, rad. Default 1e-6.
    #[getter]
    fn rotation_tolerance(&self) -> f64 {
        self.settings.core.rotation_tolerance
    }

    /// An attempt ends when ||dq|| (rad or m) falls below this, the notes' epsilon. Default 1e-12.
    #[getter]
    fn step_tolerance(&self) -> f64 {
        self.settings.core.step_tolerance
    }

    /// Iterations per attempt. Default 60 (lm), 100 (newton), 2000 (transpose).
    #[getter]
    fn max_iterations(&self) -> usize {
        self.settings.core.max_iterations
    }

    /// Further attempts: from the model's pose-library entries nearest the
    /// target (the first ten), then from random configurations within the
    /// limits. Default 100.
    #[getter]
    fn max_restarts(&self) -> usize {
        self.settings.core.max_restarts
    }

    /// Wall-time budget of a solve (of each item of a batch), s; None (the
    /// default): no limit, so iterations and restarts bound the work and
    /// results do not depend on the machine's load.
    #[getter]
    fn max_time(&self) -> Option<f64> {
        self.settings.core.max_time.map(|d| d.as_secs_f64())
    }

    /// Seed of the restarts' random draws (those after the pose library's);
    /// item i of a batch uses seed + i. Default 0.
    #[getter]
    fn seed(&self) -> u64 {
        self.settings.core.seed
    }

    /// Search through the whole budget and return the converged solution
    /// nearest q0. Default False. (ik_all ignores it.)
    #[getter]
    fn prefer_nearest(&self) -> bool {
        self.settings.core.prefer_nearest
    }

    /// Which solution to return: "first" (default, the fastest), "nearest"
    /// (to q0), "manipulability" (largest sqrt(det(J J^T)) of the selected
    /// rows) or "limit_margin" (farthest from the joint limits). Other than
    /// "first", the search runs through every restart of its budget and keeps
    /// the distinct solutions; the others are in result.alternatives.
    #[getter]
    fn objective(&self) -> &'static str {
        self.settings.core.objective.name()
    }

    /// A diffik.collision.CollisionModel of the robot (self pairs and
    /// obstacles, as they are when the options are made), or None (default):
    /// every success keeps each pair at least min_distance apart.
    #[getter]
    fn collision(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.settings.collision.as_ref().map(|(obj, _)| obj.clone_ref(py))
    }

    /// With a collision model: the smallest distance between any pair in a
    /// success, m (>= 0). Default 0: touching allowed, overlap not.
    #[getter]
    fn min_distance(&self) -> f64 {
        self.settings.min_distance
    }

    /// Largest joint step per iteration (infinity norm), rad or m; longer
    /// steps are scaled down. Default inf (lm, newton), 0.5 (transpose).
    #[getter]
    fn max_step(&self) -> f64 {
        self.settings.core.max_step
    }

    /// Levenberg-Marquardt: the initial factor mu of the damping
    /// lambda = mu E + damping_bias (E: the error energy). Default 0.1.
    #[getter]
    fn damping(&self) -> f64 {
        self.settings.core.damping
    }

    /// Levenberg-Marquardt: the floor of the damping. Default 1e-9.
    #[getter]
    fn damping_bias(&self) -> f64 {
        self.settings.core.damping_bias
    }

    /// An attempt whose error energy after an accepted step is above
    /// stall_ratio times its value stall_window accepted steps earlier ends as
    /// stalled and the search restarts; 0 turns it off; at most 8. Default 2 (0 for transpose).
    #[getter]
    fn stall_window(&self) -> usize {
        self.settings.core.stall_window
    }

    /// See stall_window; in (0, 1]. Default 0.7.
    #[getter]
    fn stall_ratio(&self) -> f64 {
        self.settings.core.stall_ratio
    }

    /// After convergence, one more step, kept if it lowers the error. Default True.
    #[getter]
    fn polish(&self) -> bool {
        self.settings.core.polish
    }

    /// Gain of a null-space motion pulling limited joints away from their
    /// limits (only with more joints than selected components); 0 turns it off. Default 0.3.
    #[getter]
    fn limit_avoidance(&self) -> f64 {
        self.settings.core.limit_avoidance
    }

    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let mut parts = Vec::with_capacity(OPTION_NAMES.len());
        for name in OPTION_NAMES {
            parts.push(format!("{name}={}", slf.getattr(name)?.repr()?));
        }
        Ok(format!("IkOptions({})", parts.join(", ")))
    }
}
