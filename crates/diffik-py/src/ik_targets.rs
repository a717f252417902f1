//! `diffik.ik(robot, targets={frame: pose, ...}, masks=, weights=, fixed=)`:
//! several frames to their targets at once on a whole robot (the core's
//! `Model::ik_targets`), and its result `MultiIkResult`.

use std::sync::Arc;
use std::time::Duration;

use diffik::ik::target_from_row_major;
use diffik::ik::targets::{FixedFrame, Mask, MultiIkOptions, MultiIkResult, MultiIkSolver, TargetFrame, TargetSpec};
use diffik::{FrameId, Model};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString};

use crate::convert::{f64_array, interruptible, shape_of, shape_str, slice, to_numpy};
use crate::errors::{raise, IntoPyResult};
use crate::ik::scientific_digits;
use crate::ik_options::PyIkOptions;
use crate::model::PyModel;

/// Fields of IkOptions that belong to one frame's task: with `targets=` the
/// masks and weights are given per frame instead.
const SINGLE_FRAME_FIELDS: [&str; 7] = ["frame", "task", "weights", "axes", "objective", "prefer_nearest", "method"];

/// The outcome of :func:`diffik.ik` with ``targets=``: the configuration,
/// the status, and per target frame its errors and whether it is met.
/// Read-only.
#[pyclass(name = "MultiIkResult", module = "diffik", frozen)]
pub struct PyMultiIkResult {
    inner: MultiIkResult,
    names: Vec<String>,
    fixed_names: Vec<String>,
    q: PyOnceLock<Py<PyAny>>,
}

#[pymethods]
impl PyMultiIkResult {
    /// The solution (nq,), rad or m (a free-flyer's position and unit
    /// quaternion x, y, z, w first), within the joint limits; when not
    /// converged the best configuration found with the fixed frames held.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let init = || -> PyResult<Py<PyAny>> {
            let a = to_numpy(py, &[self.inner.q.len()], self.inner.q.clone())?;
            let kwargs = PyDict::new(py);
            kwargs.set_item("write", false)?;
            a.call_method("setflags", (), Some(&kwargs))?;
            Ok(a.unbind())
        };
        Ok(self.q.get_or_try_init(py, init)?.bind(py).clone())
    }

    /// True when every target is met and every fixed frame held (status "converged").
    #[getter]
    fn success(&self) -> bool {
        self.inner.success
    }

    /// "converged", or why the last attempt ended: "max_iterations", "stalled", "timeout".
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.name()
    }

    /// {frame: (position_error m, rotation_error rad)}: norms of the selected
    /// components of each target's error at q, in the order given.
    #[getter]
    fn errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, t) in self.names.iter().zip(&self.inner.targets) {
            d.set_item(n, (t.position_error, t.rotation_error))?;
        }
        Ok(d)
    }

    /// {frame: bool}: each target within the tolerances at q.
    #[getter]
    fn met<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, t) in self.names.iter().zip(&self.inner.targets) {
            d.set_item(n, t.met)?;
        }
        Ok(d)
    }

    /// {frame: drift}: each fixed frame's largest selected error from its
    /// pose at q0 (m or rad); at most 1e-10 in a converged solve.
    #[getter]
    fn fixed_drift<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, v) in self.fixed_names.iter().zip(&self.inner.fixed_drift) {
            d.set_item(n, *v)?;
        }
        Ok(d)
    }

    /// With "com" among the fixed frames: the largest held-axis drift of the
    /// centre of mass from q0's (m); else None.
    #[getter]
    fn com_drift(&self) -> Option<f64> {
        self.inner.com_drift
    }

    /// Trial steps over all attempts.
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
        Err(PyTypeError::new_err("the truth value of a MultiIkResult is ambiguous; use result.success"))
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        let targets: Vec<String> = self
            .names
            .iter()
            .zip(&r.targets)
            .map(|(n, t)| {
                format!(
                    "'{n}': ({} m, {} rad{})",
                    scientific_digits(t.position_error, 3),
                    scientific_digits(t.rotation_error, 3),
                    if t.met { "" } else { ", not met" }
                )
            })
            .collect();
        format!(
            "MultiIkResult(success={}, status='{}', targets={{{}}}, iterations={}, restarts={}, elapsed={:.1} us)",
            if r.success { "True" } else { "False" },
            r.status.name(),
            targets.join(", "),
            r.iterations,
            r.restarts,
            r.elapsed.as_secs_f64() * 1e6
        )
    }
}

/// The options of a multi-target solve: IkOptions' tolerances, budget,
/// damping, seed and collision model (with its min_distance); `max_iterations` and `max_step` keep the multi-target
/// defaults (200, 0.5) unless given (an infinite `max_step` keeps 0.5).
fn options(
    py: Python<'_>,
    given: Option<&PyIkOptions>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<MultiIkOptions> {
    let mut explicit_iterations = given.is_some();
    if let Some(kw) = overrides {
        for (k, _) in kw.iter() {
            let k = k.cast::<PyString>()?.to_cow()?.into_owned();
            if SINGLE_FRAME_FIELDS.contains(&k.as_str()) {
                return Err(raise(
                    py,
                    "InvalidParameterError",
                    format!(
                        "{k} does not apply with targets=: give each frame's mask in masks={{frame: \"position\"}} \
                         and its weight in weights={{frame: 2.0}}"
                    ),
                ));
            }
            explicit_iterations |= k == "max_iterations";
        }
    }
    let base = given.map(|o| o.settings.clone()).unwrap_or_default();
    let core = base.with(py, overrides)?.core;
    let defaults = MultiIkOptions::default();
    let o = MultiIkOptions {
        position_tolerance: core.position_tolerance,
        rotation_tolerance: core.rotation_tolerance,
        max_iterations: if explicit_iterations { core.max_iterations } else { defaults.max_iterations },
        max_restarts: core.max_restarts,
        damping: core.damping,
        damping_bias: core.damping_bias,
        max_step: if core.max_step.is_finite() { core.max_step } else { defaults.max_step },
        step_tolerance: core.step_tolerance,
        seed: core.seed,
        max_time: core.max_time,
        collision: core.collision,
        hold_com: None,
    };
    o.validate().py(py)?;
    Ok(o)
}

fn name_of(key: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    match key.cast::<PyString>() {
        Ok(s) => Ok(s.to_cow()?.into_owned()),
        Err(_) => Err(PyTypeError::new_err(format!("{what}: frame names are strings, got {}", key.get_type().name()?))),
    }
}

fn mask_of(py: Python<'_>, value: &Bound<'_, PyAny>, frame: &str) -> PyResult<Mask> {
    if let Ok(s) = value.cast::<PyString>() {
        return Mask::parse(&s.to_cow()?).py(py);
    }
    let items: Vec<Bound<'_, PyAny>> = value.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "masks['{frame}']: pass \"pose\", \"position\", \"orientation\" or 6 bools [x, y, z, rx, ry, rz]"
        ))
    })?;
    let bools = items.iter().map(|b| b.is_truthy()).collect::<PyResult<Vec<bool>>>()?;
    let array: [bool; 6] = bools.as_slice().try_into().map_err(|_| {
        raise(
            py,
            "ShapeError",
            format!("masks['{frame}']: expected 6 bools [x, y, z, rx, ry, rz], got {}", bools.len()),
        )
    })?;
    Ok(Mask(array))
}

/// The pose of `targets[name]`, a (4, 4) array.
fn pose_of(py: Python<'_>, value: &Bound<'_, PyAny>, name: &str) -> PyResult<diffik::SE3> {
    let what = format!("targets['{name}']");
    let a = f64_array(value, &what)?;
    let shape = shape_of(&a);
    if shape != [4, 4] {
        return Err(raise(
            py,
            "ShapeError",
            format!("expected {what} of shape (4, 4), got shape {}", shape_str(&shape)),
        ));
    }
    target_from_row_major(slice(&a)?, &what).py(py)
}

/// Names in `dict` that are not in `allowed` are an error naming them.
fn check_keys(py: Python<'_>, dict: &Bound<'_, PyDict>, allowed: &[String], what: &str) -> PyResult<()> {
    for (k, _) in dict.iter() {
        let name = name_of(&k, what)?;
        if !allowed.contains(&name) {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("{what}['{name}']: '{name}' is not one of the target (or fixed) frames {allowed:?}"),
            ));
        }
    }
    Ok(())
}

/// The target frames named `names` with their masks and weights, and the
/// fixed frames, from the keywords of :func:`diffik.ik` / ``IkSolver``.
struct Frames {
    names: Vec<String>,
    frames: Vec<TargetFrame>,
    fixed_names: Vec<String>,
    fixed: Vec<FixedFrame>,
    /// `"com"` among the fixed names (on a model with no frame of that
    /// name): the centre of mass held, in these axes.
    hold_com: Option<[bool; 3]>,
}

/// The axes of a held centre of mass: `masks["com"]` as "xy" (the default:
/// over the same ground point), "xyz" (or "position"), or three bools.
fn com_mask(py: Python<'_>, value: Option<Bound<'_, PyAny>>) -> PyResult<[bool; 3]> {
    let Some(v) = value else { return Ok([true, true, false]) };
    if let Ok(s) = v.cast::<PyString>() {
        return match s.to_cow()?.to_ascii_lowercase().as_str() {
            "xy" => Ok([true, true, false]),
            "xyz" | "position" => Ok([true; 3]),
            other => Err(raise(
                py,
                "InvalidParameterError",
                format!("masks['com']: '{other}' is not a mask of the centre of mass; pass \"xy\", \"xyz\" or 3 bools"),
            )),
        };
    }
    let bools: Vec<bool> = v
        .extract::<Vec<Bound<'_, PyAny>>>()
        .map_err(|_| PyTypeError::new_err("masks['com']: pass \"xy\", \"xyz\" or 3 bools [x, y, z]"))?
        .iter()
        .map(|b| b.is_truthy())
        .collect::<PyResult<_>>()?;
    bools
        .as_slice()
        .try_into()
        .map_err(|_| raise(py, "ShapeError", format!("masks['com']: expected 3 bools [x, y, z], got {}", bools.len())))
}

fn as_dict<'py>(obj: Option<&Bound<'py, PyAny>>, what: &str) -> PyResult<Option<Bound<'py, PyDict>>> {
    obj.map(|d| {
        d.cast::<PyDict>()
            .cloned()
            .map_err(|_| PyTypeError::new_err(format!("{what}: pass a dict {{frame name: ...}}")))
    })
    .transpose()
}

fn frames_of(
    py: Python<'_>,
    robot: &PyModel,
    names: Vec<String>,
    masks: Option<&Bound<'_, PyAny>>,
    weights: Option<&Bound<'_, PyAny>>,
    fixed: Option<&Bound<'_, PyAny>>,
) -> PyResult<Frames> {
    let masks = as_dict(masks, "masks")?;
    let weights = as_dict(weights, "weights")?;
    let mut fixed_names: Vec<String> = match fixed {
        None => Vec::new(),
        Some(f) if f.is_instance_of::<PyString>() => vec![name_of(f, "fixed")?],
        Some(f) => f.extract().map_err(|_| PyTypeError::new_err("fixed: pass a list of frame names"))?,
    };
    // "com" (unless the model has a frame of that name) holds the centre of mass
    let com_named = fixed_names.iter().any(|n| n == "com") && robot.inner.frame_id("com").is_err();
    let hold_com = if com_named {
        fixed_names.retain(|n| n != "com");
        let value = masks.as_ref().map(|m| m.get_item("com")).transpose()?.flatten();
        Some(com_mask(py, value)?)
    } else {
        None
    };
    let mut all: Vec<String> = names.iter().chain(&fixed_names).cloned().collect();
    if hold_com.is_some() {
        all.push("com".into());
    }
    if let Some(m) = &masks {
        check_keys(py, m, &all, "masks")?;
    }
    if let Some(w) = &weights {
        check_keys(py, w, &names, "weights")?;
    }
    let mask = |name: &str| -> PyResult<Mask> {
        // (names here are frames; "com" was taken out above)
        match masks.as_ref().map(|m| m.get_item(name)).transpose()?.flatten() {
            Some(v) => mask_of(py, &v, name),
            None => Ok(Mask::POSE),
        }
    };
    let mut frames = Vec::with_capacity(names.len());
    for name in &names {
        let frame: FrameId = robot.frame(py, Some(name))?;
        let weight = match weights.as_ref().map(|w| w.get_item(name)).transpose()?.flatten() {
            Some(w) => {
                w.extract::<f64>().map_err(|_| PyTypeError::new_err(format!("weights['{name}']: pass a float")))?
            }
            None => 1.0,
        };
        frames.push(TargetFrame { frame, mask: mask(name)?, weight });
    }
    let mut held = Vec::with_capacity(fixed_names.len());
    for name in &fixed_names {
        held.push(FixedFrame { frame: robot.frame(py, Some(name))?, mask: mask(name)? });
    }
    Ok(Frames { names, frames, fixed_names, fixed: held, hold_com })
}

/// :func:`diffik.ik` with ``targets=``.
#[allow(clippy::too_many_arguments)]
pub(crate) fn ik_targets(
    py: Python<'_>,
    robot: &PyModel,
    targets: &Bound<'_, PyAny>,
    q0: Option<&Bound<'_, PyAny>>,
    given: Option<&PyIkOptions>,
    overrides: Option<&Bound<'_, PyDict>>,
    masks: Option<&Bound<'_, PyAny>>,
    weights: Option<&Bound<'_, PyAny>>,
    fixed: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let mut o = options(py, given, overrides)?;
    let targets = targets
        .cast::<PyDict>()
        .map_err(|_| PyTypeError::new_err("targets: pass a dict {frame name: (4, 4) pose in the base frame}"))?;
    let mut names = Vec::new();
    for (k, _) in targets.iter() {
        names.push(name_of(&k, "targets")?);
    }
    let f = frames_of(py, robot, names, masks, weights, fixed)?;
    o.hold_com = f.hold_com;
    let mut specs = Vec::with_capacity(f.names.len());
    for ((k, v), t) in targets.iter().zip(&f.frames) {
        let name = name_of(&k, "targets")?;
        specs.push(TargetSpec { frame: t.frame, pose: pose_of(py, &v, &name)?, mask: t.mask, weight: t.weight });
    }
    let q0 = match q0 {
        None => None,
        Some(q) => Some(slice(&robot.one_configuration(q)?)?.to_vec()),
    };
    let model = robot.inner.clone();
    let long = o.max_time.is_none_or(|t| t > Duration::from_millis(100));
    let held = &f.fixed;
    let solve =
        |interrupted: &(dyn Fn() -> bool + Sync)| model.ik_targets_until(&specs, held, q0.as_deref(), &o, interrupted);
    let r = if long { interruptible(py, solve)? } else { py.detach(|| solve(&|| false)) };
    let inner = r.py(py)?;
    let (names, fixed_names) = (f.names, f.fixed_names);
    Ok(Py::new(py, PyMultiIkResult { inner, names, fixed_names, q: PyOnceLock::new() })?.into_any())
}

/// The multi-target form of ``IkSolver(robot, frames=[...], masks=, weights=, fixed=)``.
pub(crate) struct MultiSolver {
    solver: MultiIkSolver<Arc<Model>>,
    names: Vec<String>,
    fixed_names: Vec<String>,
}

impl MultiSolver {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        py: Python<'_>,
        robot: &PyModel,
        frames: &Bound<'_, PyAny>,
        masks: Option<&Bound<'_, PyAny>>,
        weights: Option<&Bound<'_, PyAny>>,
        fixed: Option<&Bound<'_, PyAny>>,
        given: Option<&PyIkOptions>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut o = options(py, given, overrides)?;
        let names: Vec<String> = if frames.is_instance_of::<PyString>() {
            vec![name_of(frames, "frames")?]
        } else {
            frames.extract().map_err(|_| PyTypeError::new_err("frames: pass a list of frame names"))?
        };
        let f = frames_of(py, robot, names, masks, weights, fixed)?;
        o.hold_com = f.hold_com;
        let solver = MultiIkSolver::new(robot.inner.clone(), &f.frames, &f.fixed, o).py(py)?;
        Ok(Self { solver, names: f.names, fixed_names: f.fixed_names })
    }

    /// The poses of one dict {frame: (4, 4)} in the solver's frame order.
    fn poses(&self, py: Python<'_>, targets: &Bound<'_, PyDict>, out: &mut Vec<diffik::SE3>) -> PyResult<()> {
        check_keys(py, targets, &self.names, "targets")?;
        for name in &self.names {
            let v = targets.get_item(name)?.ok_or_else(|| {
                raise(
                    py,
                    "InvalidParameterError",
                    format!("targets: no pose for '{name}'; give one (4, 4) pose for each of {:?}", self.names),
                )
            })?;
            out.push(pose_of(py, &v, name)?);
        }
        Ok(())
    }

    /// ``solve({frame: pose}, q0)`` -> MultiIkResult; ``solve([{...}, ...], q0)`` -> a list of them,
    /// spread over the cores (q0 (nq,) for all or (N, nq)).
    pub(crate) fn solve(
        &self,
        py: Python<'_>,
        robot: &PyModel,
        targets: &Bound<'_, PyAny>,
        q0: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let result = |inner: MultiIkResult| PyMultiIkResult {
            inner,
            names: self.names.clone(),
            fixed_names: self.fixed_names.clone(),
            q: PyOnceLock::new(),
        };
        let long = self.solver.options().max_time.is_none_or(|t| t > Duration::from_millis(100));
        if let Ok(one) = targets.cast::<PyDict>() {
            let mut poses = Vec::with_capacity(self.names.len());
            self.poses(py, one, &mut poses)?;
            let q0 = match q0 {
                None => None,
                Some(q) => Some(slice(&robot.one_configuration(q)?)?.to_vec()),
            };
            let solve =
                |interrupted: &(dyn Fn() -> bool + Sync)| self.solver.solve_until(&poses, q0.as_deref(), interrupted);
            let r = if long { interruptible(py, solve)? } else { py.detach(|| solve(&|| false)) };
            return Ok(Py::new(py, result(r.py(py)?))?.into_any());
        }
        let sets: Vec<Bound<'_, PyDict>> = targets
            .extract()
            .map_err(|_| PyTypeError::new_err("targets: pass a dict {frame name: (4, 4) pose} or a list of them"))?;
        let mut poses = Vec::new();
        poses.try_reserve_exact(sets.len() * self.names.len()).map_err(|_| {
            pyo3::exceptions::PyMemoryError::new_err(format!("cannot allocate {} target sets; solve fewer", sets.len()))
        })?;
        for set in &sets {
            self.poses(py, set, &mut poses)?;
        }
        let q0s = match q0 {
            None => None,
            Some(q) => Some(slice(&f64_array(q, "q0")?)?.to_vec()),
        };
        let solve =
            |interrupted: &(dyn Fn() -> bool + Sync)| self.solver.solve_batch(&poses, q0s.as_deref(), interrupted);
        let rs = interruptible(py, solve)?.py(py)?;
        let list = pyo3::types::PyList::empty(py);
        for r in rs {
            list.append(Py::new(py, result(r))?)?;
        }
        Ok(list.into_any().unbind())
    }

    pub(crate) fn describe(&self) -> String {
        format!("frames={:?}, fixed={:?}", self.names, self.fixed_names)
    }
}
