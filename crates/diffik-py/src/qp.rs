//! `diffik.control` QP pieces: the soft tasks and hard limits given to `QP`,
//! kept with frame names until the robot resolves them.

use diffik::control::{
    CollisionLimit, FrameTask, MpcOptions, MpcSolver, QpLimit, QpOptions, QpTask, DEFAULT_QP_DAMPING,
};
use diffik::spatial::OrientationErrorKind;
use diffik::Model;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use std::sync::Arc;

use diffik::control::QpConstraints;

use crate::convert::{f64_array, shape_of, slice};
use crate::errors::{raise, IntoPyResult};
use crate::qp_wholebody::{pose_target, GivenTarget, TargetCell};

fn three_costs(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 3]> {
    if let Ok(c) = obj.extract::<f64>() {
        return Ok([c; 3]);
    }
    let a = f64_array(obj, what)?;
    match (shape_of(&a).as_slice(), slice(&a)?) {
        ([3], &[x, y, z]) => Ok([x, y, z]),
        _ => Err(raise(py, "ShapeError", format!("{what} must be a number or of shape (3,)"))),
    }
}

/// A frame following a target: cost `position_cost |J_v q_dot - v_d - K e_p|^2 + orientation_cost |...|^2`.
#[pyclass(name = "FrameTask", module = "diffik.control", frozen)]
#[derive(Clone)]
pub struct PyFrameTask {
    frame: Option<String>,
    cost: [f64; 6],
    gain: f64,
    error: OrientationErrorKind,
    cell: Arc<TargetCell>,
}

#[pymethods]
impl PyFrameTask {
    #[new]
    #[pyo3(signature = (frame=None, position_cost=None, orientation_cost=None, gain=10.0, error="axis_angle", target=None))]
    fn new(
        py: Python<'_>,
        frame: Option<String>,
        position_cost: Option<&Bound<'_, PyAny>>,
        orientation_cost: Option<&Bound<'_, PyAny>>,
        gain: f64,
        error: &str,
        target: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let cost = |obj: Option<&Bound<'_, PyAny>>, what| obj.map_or(Ok([1.0; 3]), |c| three_costs(py, c, what));
        let (p, o) = (cost(position_cost, "position_cost")?, cost(orientation_cost, "orientation_cost")?);
        let error = OrientationErrorKind::parse(error).py(py)?;
        let given = target.filter(|t| !t.is_none()).map(|t| pose_target(t, None)).transpose()?;
        Ok(Self { frame, cost: [p[0], p[1], p[2], o[0], o[1], o[2]], gain, error, cell: TargetCell::with(given) })
    }
    /// Sets the target pose (4, 4, world) and twist (6,); every QP built with this task takes it at
    /// its next step.
    #[pyo3(signature = (target, twist=None))]
    fn set_target(&self, target: &Bound<'_, PyAny>, twist: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        self.cell.set(pose_target(target, twist)?);
        Ok(())
    }
    fn __repr__(&self) -> String {
        format!("FrameTask({:?}, cost={:?}, gain={})", self.frame.as_deref().unwrap_or("tip"), self.cost, self.gain)
    }
}

/// `cost |q_dot - gain (q_ref - q)|^2`; `q_ref=None` is the neutral pose.
#[pyclass(name = "PostureTask", module = "diffik.control", frozen)]
#[derive(Clone)]
pub struct PyPostureTask {
    cost: f64,
    gain: f64,
    joints: Option<Vec<String>>,
    cell: Arc<TargetCell>,
}

#[pymethods]
impl PyPostureTask {
    #[new]
    #[pyo3(signature = (q_ref=None, cost=1e-3, gain=1.0, joints=None))]
    fn new(q_ref: Option<&Bound<'_, PyAny>>, cost: f64, gain: f64, joints: Option<Vec<String>>) -> PyResult<Self> {
        let q_ref = q_ref.map(|q| f64_array(q, "q_ref").and_then(|a| Ok(slice(&a)?.to_vec()))).transpose()?;
        Ok(Self { cost, gain, joints, cell: TargetCell::with(q_ref.map(GivenTarget::Posture)) })
    }
    /// Sets the reference configuration (nq,); every QP built with this task takes it at its next step.
    fn set_target(&self, q_ref: &Bound<'_, PyAny>) -> PyResult<()> {
        let q = slice(&f64_array(q_ref, "q_ref")?)?.to_vec();
        self.cell.set(GivenTarget::Posture(q));
        Ok(())
    }
}

/// `cost |q_dot|^2`.
#[pyclass(name = "DampingTask", module = "diffik.control", frozen)]
#[derive(Clone)]
pub struct PyDampingTask {
    cost: f64,
}

#[pymethods]
impl PyDampingTask {
    #[new]
    #[pyo3(signature = (cost=1e-2))]
    fn new(cost: f64) -> Self {
        Self { cost }
    }
}

/// A linear term `-gain dw/dq . q_dot` that raises the manipulability of `frame` (NEO).
#[pyclass(name = "ManipulabilityTask", module = "diffik.control", frozen)]
#[derive(Clone)]
pub struct PyManipulabilityTask {
    frame: Option<String>,
    gain: f64,
}

#[pymethods]
impl PyManipulabilityTask {
    #[new]
    #[pyo3(signature = (frame=None, gain=0.01))]
    fn new(frame: Option<String>, gain: f64) -> Self {
        Self { frame, gain }
    }
}

/// Hard limit: joint positions, as rates covering at most `gain` of the distance to a limit per step.
#[pyclass(name = "PositionLimit", module = "diffik.control", frozen)]
#[derive(Clone)]
pub struct PyPositionLimit {
    gain: f64,
}

#[pymethods]
impl PyPositionLimit {
    #[new]
    #[pyo3(signature = (gain=0.5))]
    fn new(gain: f64) -> Self {
        Self { gain }
    }
}

/// Hard limit: `|q_dot_i| <= limits_i`; `limits=None` takes the model's.
#[pyclass(name = "VelocityLimit", module = "diffik.control", frozen)]
#[derive(Clone)]
pub struct PyVelocityLimit {
    limits: Option<Vec<f64>>,
}

#[pymethods]
impl PyVelocityLimit {
    #[new]
    #[pyo3(signature = (limits=None))]
    fn new(limits: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let limits = limits.map(|l| f64_array(l, "limits").and_then(|a| Ok(slice(&a)?.to_vec()))).transpose()?;
        Ok(Self { limits })
    }
}

/// Hard limit: `|q_dot_i - q_dot_prev_i| <= limits_i dt` (rad/s^2 or m/s^2).
#[pyclass(name = "AccelerationLimit", module = "diffik.control", frozen)]
#[derive(Clone)]
pub struct PyAccelerationLimit {
    limits: Vec<f64>,
}

#[pymethods]
impl PyAccelerationLimit {
    #[new]
    fn new(limits: &Bound<'_, PyAny>) -> PyResult<Self> {
        let py = limits.py();
        let limits = slice(&f64_array(limits, "limits")?)?.to_vec();
        if let Some(a) = limits.iter().find(|a| a.is_nan() || **a <= 0.0) {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("acceleration limits: each must be > 0 (rad/s^2 or m/s^2; inf for none), got {a}"),
            ));
        }
        Ok(Self { limits })
    }
}

/// Hard limit: velocity dampers `d_dot >= -gain (d - safety) / (influence - safety)` for every
/// pair of `collision` closer than `influence` (m). The model is copied: move its obstacles
/// through the controller (`QP.set_obstacle_pose`).
#[pyclass(name = "CollisionLimit", module = "diffik.control", frozen)]
pub struct PyCollisionLimit {
    collision: diffik::collision::CollisionModel,
    influence: f64,
    safety: f64,
    gain: f64,
}

#[pymethods]
impl PyCollisionLimit {
    #[new]
    #[pyo3(signature = (collision, influence=0.1, safety=0.02, gain=0.5))]
    fn new(
        py: Python<'_>,
        collision: &Bound<'_, crate::collision::PyCollisionModel>,
        influence: f64,
        safety: f64,
        gain: f64,
    ) -> PyResult<Self> {
        Ok(Self { collision: collision.get().snapshot(py)?, influence, safety, gain })
    }
    fn __repr__(&self) -> String {
        format!("CollisionLimit(influence={} m, safety={} m, gain={} m/s)", self.influence, self.safety, self.gain)
    }
}

fn frame_id(py: Python<'_>, model: &Model, frame: &Option<String>) -> PyResult<diffik::FrameId> {
    match frame {
        None => model.default_frame().py(py),
        Some(f) => model.frame_id(f).py(py),
    }
}

/// A task resolved against `model`, the handle's target cell (if it carries one) and the name
/// `set_task_target` finds it by (the frame, "com" or "posture").
pub(crate) struct Resolved {
    pub task: QpTask,
    pub cell: Option<Arc<TargetCell>>,
    pub name: String,
}

fn task(py: Python<'_>, model: &Model, obj: &Bound<'_, PyAny>) -> PyResult<QpTask> {
    Ok(resolve_task(py, model, obj)?.task)
}

pub(crate) fn resolve_task(py: Python<'_>, model: &Model, obj: &Bound<'_, PyAny>) -> PyResult<Resolved> {
    let plain = |task| Ok(Resolved { task, cell: None, name: String::new() });
    if let Ok(t) = obj.cast::<PyFrameTask>() {
        let t = t.get();
        let frame = frame_id(py, model, &t.frame)?;
        let mut target = model.fk_frame(&mut model.data(), &model.neutral(), frame).py(py)?;
        let mut twist = nalgebra::Vector6::zeros();
        if let Some(GivenTarget::Pose(p, w)) = t.cell.get() {
            (target, twist) = (p, w);
        }
        let mut task = FrameTask::new(frame, target, t.gain);
        task.error = t.error;
        task.target_twist = twist;
        let name = model.frame(frame).py(py)?.name.clone();
        return Ok(Resolved { task: QpTask::Frame { task, cost: t.cost }, cell: Some(t.cell.clone()), name });
    }
    if let Ok(t) = obj.cast::<PyPostureTask>() {
        let t = t.get();
        let q_ref = match t.cell.get() {
            Some(GivenTarget::Posture(q)) => q,
            _ => model.neutral(),
        };
        let task = match &t.joints {
            None => QpTask::Posture { q_ref, cost: t.cost, gain: t.gain },
            Some(names) => {
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                QpTask::posture_of(model, &names, q_ref, t.cost, t.gain).py(py)?
            }
        };
        return Ok(Resolved { task, cell: Some(t.cell.clone()), name: "posture".into() });
    }
    if let Ok(t) = obj.cast::<crate::qp_wholebody::PyComTask>() {
        let t = t.get();
        return Ok(Resolved { task: t.resolve(), cell: Some(t.cell.clone()), name: "com".into() });
    }
    if let Ok(t) = obj.cast::<crate::qp_wholebody::PyRelativeFrameTask>() {
        let t = t.get();
        let name = t.frame_name().to_string();
        return Ok(Resolved { task: t.resolve(py, model)?, cell: Some(t.cell.clone()), name });
    }
    if let Ok(t) = obj.cast::<PyDampingTask>() {
        return plain(QpTask::Damping { cost: t.get().cost });
    }
    if let Ok(t) = obj.cast::<PyManipulabilityTask>() {
        let t = t.get();
        return plain(QpTask::Manipulability { frame: frame_id(py, model, &t.frame)?, gain: t.gain });
    }
    Err(raise(
        py,
        "InvalidParameterError",
        "tasks must be FrameTask, PostureTask, ComTask, RelativeFrameTask, DampingTask or ManipulabilityTask (or \
         lists of them, one per priority level)"
            .into(),
    ))
}

fn limit(py: Python<'_>, model: &Model, obj: &Bound<'_, PyAny>) -> PyResult<QpLimit> {
    if let Ok(l) = obj.cast::<PyPositionLimit>() {
        return Ok(QpLimit::Position { gain: l.get().gain });
    }
    if let Ok(l) = obj.cast::<PyVelocityLimit>() {
        return Ok(QpLimit::Velocity { limits: l.get().limits.clone().unwrap_or_else(|| model.velocity_limit()) });
    }
    if let Ok(l) = obj.cast::<PyAccelerationLimit>() {
        return Ok(QpLimit::Acceleration { limits: l.get().limits.clone() });
    }
    Err(raise(
        py,
        "InvalidParameterError",
        "limits must be PositionLimit, VelocityLimit, AccelerationLimit, CollisionLimit, FixedFrame or \
         SupportPolygonLimit"
            .into(),
    ))
}

/// The QP options from `QP(robot, tasks=..., limits=..., damping=...)`: `tasks` a list of
/// tasks (one level) or a list of lists (levels, highest first); `None` takes the defaults.
pub(crate) fn qp_options(py: Python<'_>, model: &Model, kwargs: &Bound<'_, PyDict>) -> PyResult<QpOptions> {
    let setup = qp_setup(py, model, kwargs)?;
    if !setup.constraints.fixed.is_empty() || setup.constraints.support.is_some() {
        return Err(raise(
            py,
            "InvalidParameterError",
            "FixedFrame and SupportPolygonLimit are limits of the QP controller (QP); the MPC does not take them yet"
                .into(),
        ));
    }
    Ok(setup.options)
}

/// Everything `QP(robot, tasks=..., limits=..., damping=...)` is built from.
pub(crate) struct QpSetup {
    pub options: QpOptions,
    pub constraints: QpConstraints,
    /// Per task (levels in order): its handle's target cell and its name.
    pub handles: Vec<(Option<Arc<TargetCell>>, String)>,
}

/// The QP's options, hard constraints and task handles from its keyword arguments.
pub(crate) fn qp_setup(py: Python<'_>, model: &Model, kwargs: &Bound<'_, PyDict>) -> PyResult<QpSetup> {
    for key in kwargs.keys() {
        let key: String = key.extract()?;
        if !["tasks", "limits", "damping"].contains(&key.as_str()) {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("unknown option '{key}' for QP; valid options: tasks, limits, damping"),
            ));
        }
    }
    let mut o = QpOptions::defaults(model).py(py)?;
    let mut constraints = QpConstraints::default();
    let get = |k: &str| kwargs.get_item(k).ok().flatten().filter(|v| !v.is_none());
    let mut handles = Vec::new();
    if let Some(tasks) = get("tasks") {
        let items: Vec<Bound<'_, PyAny>> = tasks.try_iter()?.collect::<PyResult<_>>()?;
        let nested =
            items.iter().any(|i| i.cast::<pyo3::types::PyList>().is_ok() || i.cast::<pyo3::types::PyTuple>().is_ok());
        let levels: Vec<Vec<Resolved>> = if nested {
            items
                .iter()
                .map(|level| level.try_iter()?.map(|t| resolve_task(py, model, &t?)).collect::<PyResult<Vec<_>>>())
                .collect::<PyResult<_>>()?
        } else {
            vec![items.iter().map(|t| resolve_task(py, model, t)).collect::<PyResult<_>>()?]
        };
        o.levels = levels
            .into_iter()
            .map(|level| {
                level
                    .into_iter()
                    .map(|r| {
                        handles.push((r.cell, r.name));
                        r.task
                    })
                    .collect()
            })
            .collect();
    } else {
        handles = vec![(None, String::new()); o.levels.iter().map(Vec::len).sum()];
    }
    if let Some(limits) = get("limits") {
        o.limits.clear();
        for l in limits.try_iter()? {
            let l = l?;
            if let Ok(c) = l.cast::<PyCollisionLimit>() {
                if o.collision.is_some() {
                    return Err(raise(py, "InvalidParameterError", "give at most one CollisionLimit".into()));
                }
                let c = c.get();
                o.collision = Some(CollisionLimit {
                    collision: c.collision.clone(),
                    influence: c.influence,
                    safety: c.safety,
                    gain: c.gain,
                });
            } else if let Ok(f) = l.cast::<crate::qp_wholebody::PyFixedFrame>() {
                constraints.fixed.push(f.get().resolve(py, model)?);
            } else if let Ok(p) = l.cast::<crate::qp_wholebody::PySupportPolygonLimit>() {
                if constraints.support.is_some() {
                    return Err(raise(py, "InvalidParameterError", "give at most one SupportPolygonLimit".into()));
                }
                constraints.support = Some(p.get().resolve(py, model)?);
            } else {
                o.limits.push(limit(py, model, &l)?);
            }
        }
    }
    o.damping = get("damping").map(|d| d.extract::<f64>()).transpose()?.unwrap_or(DEFAULT_QP_DAMPING);
    Ok(QpSetup { options: o, constraints, handles })
}

/// The MPC options from `MPC(robot, tasks=..., limits=..., horizon=..., dt=..., ...)`: the tasks
/// (one level) and limits as for QP; `None` takes the MPC's defaults.
pub(crate) fn mpc_options(py: Python<'_>, model: &Model, kwargs: &Bound<'_, PyDict>) -> PyResult<MpcOptions> {
    const KEYS: [&str; 11] = [
        "tasks",
        "limits",
        "horizon",
        "dt",
        "input_cost",
        "rate_cost",
        "terminal_weight",
        "clearance_cost",
        "iterations",
        "max_iterations",
        "solver",
    ];
    for key in kwargs.keys() {
        let key: String = key.extract()?;
        if !KEYS.contains(&key.as_str()) {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("unknown option '{key}' for MPC; valid options: {}", KEYS.join(", ")),
            ));
        }
    }
    let mut o = MpcOptions::defaults(model).py(py)?;
    let get = |k: &str| kwargs.get_item(k).ok().flatten().filter(|v| !v.is_none());
    let shared = PyDict::new(py);
    for k in ["tasks", "limits"] {
        if let Some(v) = get(k) {
            shared.set_item(k, v)?;
        }
    }
    let qp = qp_options(py, model, &shared)?;
    if qp.levels.iter().flatten().any(|t| matches!(t, QpTask::Com(_) | QpTask::Relative(_) | QpTask::PostureOf { .. }))
    {
        return Err(raise(
            py,
            "InvalidParameterError",
            "ComTask, RelativeFrameTask and PostureTask(joints=...) are tasks of the QP controller (QP); the MPC \
             does not take them yet"
                .into(),
        ));
    }
    if get("tasks").is_some() {
        let mut levels = qp.levels;
        if levels.len() != 1 {
            return Err(raise(
                py,
                "InvalidParameterError",
                "the MPC takes one list of tasks (no priority levels: the horizon weighs them together)".into(),
            ));
        }
        o.tasks = levels.remove(0);
    }
    if get("limits").is_some() {
        o.limits = qp.limits;
        o.collision = qp.collision;
    }
    // counts given as any integer: out of range is this error, not OverflowError
    let count = |k: &str, most: usize, what: &str| -> PyResult<Option<usize>> {
        let Some(v) = get(k) else { return Ok(None) };
        match v.extract::<usize>() {
            Ok(x) if (1..=most).contains(&x) && !v.is_instance_of::<pyo3::types::PyBool>() => Ok(Some(x)),
            _ => {
                let shown = v.repr().map(|r| r.to_string()).unwrap_or_default();
                let shown = if shown.chars().count() > 40 {
                    format!("{}... ({} characters)", shown.chars().take(40).collect::<String>(), shown.chars().count())
                } else {
                    shown
                };
                Err(raise(py, "InvalidParameterError", format!("{k} must be 1 to {most} {what}, got {shown}")))
            }
        }
    };
    if let Some(h) = count("horizon", diffik::control::mpc::MAX_HORIZON, "steps")? {
        o.horizon = h;
    }
    let float = |k: &str, into: &mut f64| -> PyResult<()> {
        if let Some(v) = get(k) {
            *into = v.extract()?;
        }
        Ok(())
    };
    float("dt", &mut o.dt)?;
    float("input_cost", &mut o.input_cost)?;
    float("rate_cost", &mut o.rate_cost)?;
    float("terminal_weight", &mut o.terminal_weight)?;
    float("clearance_cost", &mut o.clearance_cost)?;
    if let Some(i) = count("iterations", 100, "QPs per step")? {
        o.iterations = i;
    }
    let most = diffik::control::mpc::MAX_ITERATIONS_CAP;
    if let Some(i) = count("max_iterations", most, "interior-point iterations per step (the bound on a step's time)")? {
        o.max_iterations = Some(i);
    }
    if let Some(v) = get("solver") {
        let name: String = v.extract()?;
        o.solver = match name.as_str() {
            "auto" => MpcSolver::Auto,
            "banded" => MpcSolver::Banded,
            "dense" => MpcSolver::Dense,
            _ => {
                return Err(raise(
                    py,
                    "InvalidParameterError",
                    format!("unknown MPC solver '{name}'; valid: auto, banded, dense"),
                ))
            }
        };
    }
    Ok(o)
}

/// The frame tasks of `TaskPriority(robot, tasks=[FrameTask, ...])`, highest first: a
/// component with cost 0 is left out of the task, the other costs are not weights here.
pub(crate) fn priority_tasks(py: Python<'_>, model: &Model, tasks: &Bound<'_, PyAny>) -> PyResult<Vec<FrameTask>> {
    let mut out = Vec::new();
    for item in tasks.try_iter()? {
        let item = item?;
        match task(py, model, &item)? {
            QpTask::Frame { mut task, cost } => {
                task.mask = diffik::control::TaskMask::new(cost.map(|c| c > 0.0)).py(py)?;
                out.push(task);
            }
            _ => {
                return Err(raise(py, "InvalidParameterError", "TaskPriority takes FrameTask objects only".into()));
            }
        }
    }
    Ok(out)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFrameTask>()?;
    m.add_class::<PyPostureTask>()?;
    m.add_class::<PyDampingTask>()?;
    m.add_class::<PyManipulabilityTask>()?;
    m.add_class::<PyPositionLimit>()?;
    m.add_class::<PyVelocityLimit>()?;
    m.add_class::<PyAccelerationLimit>()?;
    m.add_class::<PyCollisionLimit>()
}
