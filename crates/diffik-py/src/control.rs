//! `diffik.control`: the controllers (one Python base class over every Rust
//! controller), their options, the null-space objectives, and batched steps.

use std::sync::Arc;

use diffik::control::{
    step_batch, CartesianController, ControlOptions, ControlResult, Controller, Inverse, Law, MpcController,
    PriorityController, QpController, TaskMask,
};
use diffik::spatial::OrientationErrorKind;
use diffik::Model;
use nalgebra::Vector6;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::control_nullspace::{three, PyNullspaceTask};
use crate::control_result::PyControlResult;
use crate::convert::{f64_array, shape_of, shape_str, slice, to_numpy};
use crate::errors::{raise, IntoPyResult};
use crate::model::{pose_from_numpy, PyModel};

/// The options each law takes (the keyword names of the Python classes).
const LAW_OPTIONS: [(&str, &[&str]); 4] = [
    ("resolved_rate", &["inverse", "damping", "threshold", "joint_weights", "task", "velocity_limits", "nullspace"]),
    (
        "clik",
        &["gain", "inverse", "damping", "threshold", "joint_weights", "task", "error", "velocity_limits", "nullspace"],
    ),
    ("transpose", &["gain", "alpha", "task", "error", "velocity_limits", "nullspace"]),
    ("priority", &["tasks", "inverse", "damping", "threshold", "joint_weights", "velocity_limits"]),
];

fn mask(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<TaskMask> {
    if let Ok(name) = obj.extract::<String>() {
        return TaskMask::parse(&name).py(py);
    }
    match obj.extract::<Vec<bool>>() {
        Ok(v) if v.len() == 6 => TaskMask::new([v[0], v[1], v[2], v[3], v[4], v[5]]).py(py),
        _ => Err(raise(
            py,
            "InvalidParameterError",
            "task must be 'pose', 'position', 'orientation' or six booleans [x, y, z, rx, ry, rz]".into(),
        )),
    }
}

fn gain6(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 6]> {
    if let Ok(g) = obj.extract::<f64>() {
        return Ok([g; 6]);
    }
    let a = f64_array(obj, "gain")?;
    match (shape_of(&a).as_slice(), slice(&a)?) {
        ([6], &[a, b, c, d, e, f]) => Ok([a, b, c, d, e, f]),
        _ => Err(raise(py, "ShapeError", "gain must be a number or of shape (6,) (1/s)".into())),
    }
}

/// Builds the law and options from the keyword arguments given to a
/// controller class; unknown names are refused with the valid ones listed.
fn options(
    py: Python<'_>,
    model: &Model,
    law_name: &str,
    frame: Option<&str>,
    kwargs: &Bound<'_, PyDict>,
) -> PyResult<(Law, ControlOptions)> {
    let allowed = LAW_OPTIONS.iter().find(|(l, _)| *l == law_name).map(|(_, o)| *o).unwrap_or(&[]);
    for key in kwargs.keys() {
        let key: String = key.extract()?;
        if !allowed.contains(&key.as_str()) {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("unknown option '{key}' for this controller; valid options: {}", allowed.join(", ")),
            ));
        }
    }
    let get = |k: &str| kwargs.get_item(k).ok().flatten().filter(|v| !v.is_none());
    let float = |k: &str| get(k).map(|v| v.extract::<f64>()).transpose();
    let mut o = ControlOptions::default();
    if let Some(f) = frame {
        o.frame = Some(model.frame_id(f).py(py)?);
    }
    let n = model.nv();
    let weights = get("joint_weights").map(|w| f64_array(&w, "joint_weights").and_then(|a| Ok(slice(&a)?.to_vec())));
    let default_inverse = if law_name == "resolved_rate" { "pinv" } else { "dls" };
    let inverse_name = get("inverse").map(|v| v.extract::<String>()).transpose()?;
    o.inverse = Inverse::from_name(
        inverse_name.as_deref().unwrap_or(default_inverse),
        float("damping")?,
        float("threshold")?,
        weights.transpose()?,
        n,
    )
    .py(py)?;
    if let Some(t) = get("task") {
        o.mask = mask(py, &t)?;
    }
    if let Some(g) = get("gain") {
        o.gain = gain6(py, &g)?;
    }
    if let Some(e) = get("error") {
        o.error = OrientationErrorKind::parse(&e.extract::<String>()?).py(py)?;
    }
    if let Some(v) = get("velocity_limits") {
        let a = f64_array(&v, "velocity_limits")?;
        o.velocity_limits = Some(slice(&a)?.to_vec());
    }
    if let Some(list) = get("nullspace") {
        for item in list.try_iter()? {
            let item = item?;
            let task = item.cast::<PyNullspaceTask>().map_err(|_| {
                raise(py, "InvalidParameterError", "nullspace must be a list of dk.control.NullspaceTask".into())
            })?;
            o.nullspace.push(task.get().resolve(model).py(py)?);
        }
    }
    let law = match law_name {
        "resolved_rate" => Law::ResolvedRate,
        "clik" => Law::Clik,
        _ => Law::Transpose { alpha: float("alpha")? },
    };
    Ok((law, o))
}

/// Every Rust controller behind the one Python base class (one per Python
/// object, so their sizes need no boxing).
#[allow(clippy::large_enum_variant)]
#[derive(Clone)]
pub(crate) enum Inner {
    Cartesian(CartesianController),
    Qp(QpController),
    Priority(PriorityController),
    Mpc(MpcController),
}

impl Inner {
    pub(crate) fn get(&mut self) -> &mut dyn Controller {
        match self {
            Inner::Cartesian(c) => c,
            Inner::Qp(c) => c,
            Inner::Priority(c) => c,
            Inner::Mpc(c) => c,
        }
    }
}

/// So that a batch steps a slice of them (`step_batch`).
impl Controller for Inner {
    fn model(&self) -> &Model {
        match self {
            Inner::Cartesian(c) => c.model(),
            Inner::Qp(c) => c.model(),
            Inner::Priority(c) => c.model(),
            Inner::Mpc(c) => c.model(),
        }
    }
    fn set_target(&mut self, pose: diffik::SE3, twist: Vector6<f64>) {
        self.get().set_target(pose, twist);
    }
    fn compute(&mut self, q: &[f64], dt: f64, analyse: bool) -> diffik::Result<&ControlResult> {
        self.get().compute(q, dt, analyse)
    }
}

/// Base class of the controllers: `step` and `solve` for any of them.
#[pyclass(name = "Controller", module = "diffik.control", subclass)]
pub struct PyController {
    /// The controller of single steps (and of `track`).
    pub(crate) inner: Inner,
    pub(crate) robot: Py<PyModel>,
    /// One copy per robot of the batch, made from `inner` by the first
    /// batched step (empty until then, or after `reset_batch()`).
    batch: Vec<Inner>,
    /// The QP's task handles that carry a target, read before each step.
    links: Vec<Link>,
    /// The QP's task names (frame, "com", "posture"; empty for the others), in task order.
    names: Vec<String>,
}

/// A QP task built from a handle: the task's place, the handle's target and the version of it the
/// controller holds.
struct Link {
    index: usize,
    cell: std::sync::Arc<crate::qp_wholebody::TargetCell>,
    seen: u64,
}

fn twist(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vector6<f64>> {
    match obj {
        None => Ok(Vector6::zeros()),
        Some(o) if o.is_none() => Ok(Vector6::zeros()),
        Some(o) => {
            let a = f64_array(o, "target_twist")?;
            if shape_of(&a) != [6] {
                return Err(raise(py, "ShapeError", "expected target_twist of shape (6,): [v; w] in base axes".into()));
            }
            crate::exclusive::finite_twists(py, slice(&a)?)?;
            Ok(Vector6::from_column_slice(slice(&a)?))
        }
    }
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (law, robot, frame=None, options=None))]
    fn new(
        py: Python<'_>,
        law: &str,
        robot: Py<PyModel>,
        frame: Option<String>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let model: Arc<Model> = robot.borrow(py).inner.clone();
        diffik::control::controller::check_has_velocities(&model).py(py)?;
        let empty = PyDict::new(py);
        let kwargs = options.unwrap_or(&empty);
        let (mut links, mut names) = (Vec::new(), Vec::new());
        let inner = match law {
            "resolved_rate" | "clik" | "transpose" => {
                let (law, o) = self::options(py, &model, law, frame.as_deref(), kwargs)?;
                Inner::Cartesian(CartesianController::new(model, law, o).py(py)?)
            }
            "qp" => {
                if frame.is_some() {
                    return Err(raise(
                        py,
                        "InvalidParameterError",
                        "QP takes its frames in its tasks (FrameTask(frame))".into(),
                    ));
                }
                let setup = crate::qp::qp_setup(py, &model, kwargs)?;
                let qp = QpController::with_constraints(model.clone(), setup.options, setup.constraints).py(py)?;
                for (index, (cell, name)) in setup.handles.into_iter().enumerate() {
                    names.push(name);
                    if let Some(cell) = cell {
                        // the target the handle had when the controller was built is the controller's already
                        let seen = cell.version();
                        links.push(Link { index, cell, seen });
                    }
                }
                Inner::Qp(qp)
            }
            "priority" => {
                let (_, o) = self::options(py, &model, "priority", None, kwargs)?;
                let tasks = match kwargs.get_item("tasks")? {
                    Some(t) if !t.is_none() => crate::qp::priority_tasks(py, &model, &t)?,
                    _ => {
                        return Err(raise(
                            py,
                            "InvalidParameterError",
                            "TaskPriority needs tasks=[FrameTask, ...]".into(),
                        ))
                    }
                };
                Inner::Priority(PriorityController::new(model, tasks, o.inverse, o.velocity_limits).py(py)?)
            }
            "mpc" => {
                if frame.is_some() {
                    return Err(raise(
                        py,
                        "InvalidParameterError",
                        "MPC takes its frames in its tasks (FrameTask(frame))".into(),
                    ));
                }
                Inner::Mpc(MpcController::new(model.clone(), crate::qp::mpc_options(py, &model, kwargs)?).py(py)?)
            }
            _ => {
                return Err(raise(
                    py,
                    "InvalidParameterError",
                    format!("unknown controller law '{law}'; valid: resolved_rate, clik, transpose, qp, priority, mpc"),
                ))
            }
        };
        Ok(Self { inner, robot, batch: Vec::new(), links, names })
    }

    /// The robot this controller drives.
    #[getter]
    fn robot(slf: &Bound<'_, Self>) -> PyResult<Py<PyModel>> {
        Ok(crate::exclusive::shared(slf)?.robot.clone_ref(slf.py()))
    }

    /// Joint rates for `q` (n,) toward `target` (4, 4) moving with `target_twist` (6,), over
    /// the control period `dt` (s): shape (n,). With `q` of shape (N, n) and `target` (4, 4) or
    /// (N, 4, 4), and `target_twist` (N, 6), steps N robots at once on all cores: shape (N, n),
    /// each row by its own copy of the controller, kept from call to call.
    #[pyo3(signature = (q, target=None, target_twist=None, *, dt))]
    fn step<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        target: Option<&Bound<'py, PyAny>>,
        target_twist: Option<&Bound<'py, PyAny>>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut this = crate::exclusive::exclusive(slf)?;
        let this = &mut *this;
        let qa = f64_array(q, "q")?;
        let shape = shape_of(&qa);
        let (nq, n) = (this.inner.get().model().nq(), this.inner.get().model().nv());
        this.sync_targets(py)?;
        match shape.as_slice() {
            [m] if *m == nq => {
                this.set_given_target(py, target, target_twist)?;
                let q_dot = this.inner.get().step(slice(&qa)?, dt).py(py)?;
                to_numpy(py, &[n], q_dot.as_slice().to_vec())
            }
            [rows, m] if *m == nq => {
                let Some(target) = target.filter(|t| !t.is_none()) else {
                    return Err(raise(
                        py,
                        "InvalidParameterError",
                        "a batched step takes a target (4, 4) or (N, 4, 4)".into(),
                    ));
                };
                this.step_many(py, slice(&qa)?, *rows, target, target_twist, dt)
            }
            _ => Err(raise(
                py,
                "ShapeError",
                format!("expected q of shape ({nq},) or (N, {nq}) (nq), got shape {}", shape_str(&shape)),
            )),
        }
    }

    /// Moves obstacle `name` of the QP's collision limit to `pose` (4, 4) for the next steps
    /// (of every robot of a batch).
    fn set_obstacle_pose(&mut self, py: Python<'_>, name: &str, pose: &Bound<'_, PyAny>) -> PyResult<()> {
        let pose = pose_from_numpy(pose, "pose")?;
        self.each(|inner| match inner {
            Inner::Qp(c) => match c.collision_mut() {
                Some(cm) => cm.set_obstacle_pose(name, pose).py(py),
                None => Err(raise(py, "InvalidParameterError", "this QP has no CollisionLimit".into())),
            },
            Inner::Mpc(c) => match c.collision_mut() {
                Some(cm) => cm.set_obstacle_pose(name, pose).py(py),
                None => Err(raise(py, "InvalidParameterError", "this MPC has no CollisionLimit".into())),
            },
            _ => Err(raise(
                py,
                "InvalidParameterError",
                "only a QP or an MPC with a CollisionLimit has obstacles".into(),
            )),
        })
    }

    /// How many robots a batched `step` keeps the state of (0 before the first batched step).
    #[getter]
    fn batch_size(slf: &Bound<'_, Self>) -> PyResult<usize> {
        Ok(crate::exclusive::shared(slf)?.batch.len())
    }

    /// Forgets the batch's per-robot states (`rows=None`: the next batched step starts a new batch
    /// of any size from this controller's state), or starts `rows` (row indices) over from it.
    #[pyo3(signature = (rows=None))]
    fn reset_batch(slf: &Bound<'_, Self>, py: Python<'_>, rows: Option<Vec<usize>>) -> PyResult<()> {
        let mut this = crate::exclusive::exclusive(slf)?;
        let this = &mut *this;
        match rows {
            None => this.batch = Vec::new(),
            Some(rows) => {
                let size = this.batch.len();
                if let Some(bad) = rows.iter().find(|&&r| r >= size) {
                    return Err(raise(
                        py,
                        "InvalidParameterError",
                        format!("reset_batch: row {bad} is not in the batch of {size} robots (rows 0..{size})"),
                    ));
                }
                for r in rows {
                    this.batch[r] = this.inner.clone();
                }
            }
        }
        Ok(())
    }

    /// Sets the target of frame task `k`: of a TaskPriority (0 is the highest), of a QP (its frame tasks
    /// over every level, in order) or of an MPC (task 0 follows the reference; the others hold theirs).
    /// `step` and `solve` set task 0's.
    #[pyo3(signature = (k, pose, twist=None))]
    fn set_task_target(
        &mut self,
        py: Python<'_>,
        k: &Bound<'_, PyAny>,
        pose: &Bound<'_, PyAny>,
        twist: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        if let Ok(name) = k.extract::<String>() {
            return self.set_named_target(py, &name, pose, twist);
        }
        let k: usize = k.extract()?;
        let pose = pose_from_numpy(pose, "pose")?;
        let tw = self::twist(py, twist)?;
        self.each(|inner| match inner {
            Inner::Priority(c) => c.set_task_target(k, pose, tw).py(py),
            Inner::Qp(c) => c.set_task_target(k, pose, tw).py(py),
            Inner::Mpc(c) => c.set_task_target(k, pose, tw).py(py),
            _ => Err(raise(
                py,
                "InvalidParameterError",
                "this controller has one frame task: set its target with step/solve".into(),
            )),
        })
    }

    /// Advances the QP's task handles' shared targets into this controller now (`step`/`solve` do
    /// it themselves).
    fn _sync_targets(&mut self, py: Python<'_>) -> PyResult<()> {
        self.sync_targets(py)
    }

    /// Smallest distance of the last step's collision query (m; inf without a collision limit).
    #[getter]
    fn min_distance(&self) -> f64 {
        match &self.inner {
            Inner::Qp(c) => c.min_distance(),
            Inner::Mpc(c) => c.min_distance(),
            _ => f64::INFINITY,
        }
    }

    /// MPC: predict obstacle `name` moving at `velocity` (3,) m/s (base frame) over the horizon.
    fn set_obstacle_velocity(&mut self, py: Python<'_>, name: &str, velocity: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = three(velocity, "velocity")?;
        self.each(|inner| match inner {
            Inner::Mpc(c) => c.set_obstacle_velocity(name, v).py(py),
            _ => Err(raise(py, "InvalidParameterError", "only an MPC predicts moving obstacles".into())),
        })
    }

    /// MPC: follow `trajectory` from time `t0` (s), previewing it over the horizon.
    #[pyo3(signature = (trajectory, t0=0.0))]
    fn set_reference(
        &mut self,
        py: Python<'_>,
        trajectory: &Bound<'_, crate::trajectory::PyTrajectory>,
        t0: f64,
    ) -> PyResult<()> {
        let shared = trajectory.get().shared();
        self.each(|inner| match inner {
            Inner::Mpc(c) => c.set_reference(shared.clone(), t0).py(py),
            _ => Err(raise(py, "InvalidParameterError", "only an MPC previews a trajectory".into())),
        })
    }

    /// MPC: back to the target given to `step`.
    fn clear_reference(&mut self, py: Python<'_>) -> PyResult<()> {
        self.each(|inner| match inner {
            Inner::Mpc(c) => {
                c.clear_reference();
                Ok(())
            }
            _ => Err(raise(py, "InvalidParameterError", "only an MPC has a reference trajectory".into())),
        })
    }

    /// MPC: one more QP on the last step's problem, linearised at the current plan.
    fn refine(&mut self, py: Python<'_>) -> PyResult<PyControlResult> {
        match &mut self.inner {
            Inner::Mpc(c) => Ok(PyControlResult::new(c.refine().py(py)?.clone())),
            _ => Err(raise(py, "InvalidParameterError", "only an MPC refines its plan".into())),
        }
    }

    /// MPC: the last step's QP solves, their solver iterations, and whether it stopped at the cap.
    fn _solver_iterations(&self, py: Python<'_>) -> PyResult<(usize, usize, bool)> {
        match &self.inner {
            Inner::Mpc(c) => {
                let (solves, iterations) = c.solver_iterations();
                Ok((solves, iterations, c.capped()))
            }
            _ => Err(raise(py, "InvalidParameterError", "only an MPC counts its solver's iterations".into())),
        }
    }

    /// MPC: the cap on a step's band-solver iterations (None: none).
    fn _max_iterations(&self, py: Python<'_>) -> PyResult<Option<usize>> {
        match &self.inner {
            Inner::Mpc(c) => Ok(c.max_iterations()),
            _ => Err(raise(py, "InvalidParameterError", "only an MPC has an iteration cap".into())),
        }
    }

    /// MPC: sets the cap on a step's band-solver iterations (of every robot of a batch).
    fn _set_max_iterations(&mut self, py: Python<'_>, cap: &Bound<'_, PyAny>) -> PyResult<()> {
        let most = diffik::control::mpc::MAX_ITERATIONS_CAP;
        let cap = match cap.extract::<usize>() {
            _ if cap.is_none() => None,
            Ok(c) if (1..=most).contains(&c) && !cap.is_instance_of::<pyo3::types::PyBool>() => Some(c),
            _ => {
                let shown = cap.repr().map(|r| r.to_string()).unwrap_or_default();
                let shown: String = shown.chars().take(40).collect();
                return Err(raise(
                    py,
                    "InvalidParameterError",
                    format!(
                        "max_iterations must be None (no cap) or an integer from 1 to {most} (interior-point \
                         iterations per step; {} keeps the Panda's step at horizon 20 within 1 ms), got {shown}",
                        diffik::control::mpc::REAL_TIME_MAX_ITERATIONS
                    ),
                ));
            }
        };
        self.each(|inner| match inner {
            Inner::Mpc(c) => c.set_max_iterations(cap).py(py),
            _ => Err(raise(py, "InvalidParameterError", "only an MPC has an iteration cap".into())),
        })
    }

    /// MPC: the last plan as (q (N+1, n), u (N, n), tip (N+1, 3), dt).
    #[allow(clippy::type_complexity)]
    fn _plan<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, f64)> {
        match &self.inner {
            Inner::Mpc(c) => {
                let plan = c.plan().py(py)?;
                let (n, steps) = (plan.nv, plan.u.len() / plan.nv.max(1));
                let tip: Vec<f64> = plan.tip.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
                Ok((
                    to_numpy(py, &[steps + 1, n], plan.q)?,
                    to_numpy(py, &[steps, n], plan.u)?,
                    to_numpy(py, &[steps + 1, 3], tip)?,
                    plan.dt,
                ))
            }
            _ => Err(raise(py, "InvalidParameterError", "only an MPC has a plan".into())),
        }
    }

    /// MPC: the last step's QP in the predicted configurations, as a dict of arrays (P, q, A, l, u,
    /// z), or None when the band solver did not answer it.
    fn last_qp<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Inner::Mpc(c) = &self.inner else {
            return Err(raise(py, "InvalidParameterError", "only an MPC has a horizon QP".into()));
        };
        let Some(qp) = c.last_qp() else { return Ok(None) };
        let (m, nn) = (qp.a.nrows(), qp.h.nrows());
        let d = PyDict::new(py);
        // nalgebra is column-major: transpose into row-major arrays
        d.set_item("P", to_numpy(py, &[nn, nn], qp.h.transpose().as_slice().to_vec())?)?;
        d.set_item("q", to_numpy(py, &[nn], qp.g.as_slice().to_vec())?)?;
        d.set_item("A", to_numpy(py, &[m, nn], qp.a.transpose().as_slice().to_vec())?)?;
        d.set_item("l", to_numpy(py, &[m], qp.lower)?)?;
        d.set_item("u", to_numpy(py, &[m], qp.upper)?)?;
        d.set_item("z", to_numpy(py, &[nn], qp.solution)?)?;
        Ok(Some(d))
    }

    /// The full result of one step: rates, error, sigma_min, scale, status, active constraints.
    #[pyo3(signature = (q, target=None, target_twist=None, *, dt))]
    fn solve(
        slf: &Bound<'_, Self>,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        target: Option<&Bound<'_, PyAny>>,
        target_twist: Option<&Bound<'_, PyAny>>,
        dt: f64,
    ) -> PyResult<PyControlResult> {
        let mut this = crate::exclusive::exclusive(slf)?;
        let this = &mut *this;
        let qa = f64_array(q, "q")?;
        let nq = this.inner.get().model().nq();
        if shape_of(&qa) != [nq] {
            return Err(raise(py, "ShapeError", format!("expected q of shape ({nq},) (nq); batches go to step()")));
        }
        this.sync_targets(py)?;
        this.set_given_target(py, target, target_twist)?;
        let r = this.inner.get().solve(slice(&qa)?, dt).py(py)?;
        Ok(PyControlResult::new(r.clone()))
    }
}

impl PyController {
    /// Sets the target given to `step`/`solve` (task 0's); without one, the tasks keep theirs
    /// (a QP's, an MPC's or a TaskPriority's; the simple controllers need one).
    fn set_given_target(
        &mut self,
        py: Python<'_>,
        target: Option<&Bound<'_, PyAny>>,
        target_twist: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        match target.filter(|t| !t.is_none()) {
            Some(t) => {
                let pose = pose_from_numpy(t, "target")?;
                let tw = twist(py, target_twist)?;
                self.inner.get().set_target(pose, tw);
                Ok(())
            }
            None if matches!(self.inner, Inner::Cartesian(_)) => Err(raise(
                py,
                "InvalidParameterError",
                "this controller follows the target given to each step: pass target (4, 4)".into(),
            )),
            None => Ok(()),
        }
    }

    /// Gives the QP (and every copy of a batch) the targets its task handles were set to since
    /// its last step.
    pub(crate) fn sync_targets(&mut self, py: Python<'_>) -> PyResult<()> {
        for k in 0..self.links.len() {
            let version = self.links[k].cell.version();
            if version == self.links[k].seen {
                continue;
            }
            let Some(given) = self.links[k].cell.get() else { continue };
            let index = self.links[k].index;
            self.retarget(py, index, &given)?;
            self.links[k].seen = version;
        }
        Ok(())
    }

    /// Sets QP task `index`'s target (of every copy of a batch too).
    fn retarget(&mut self, py: Python<'_>, index: usize, given: &crate::qp_wholebody::GivenTarget) -> PyResult<()> {
        self.each(|inner| match inner {
            Inner::Qp(c) => {
                let z = c
                    .levels()
                    .flat_map(|l| l.iter())
                    .nth(index)
                    .and_then(|t| match t {
                        diffik::control::QpTask::Com(ct) => ct.target.map(|c| c.z),
                        _ => None,
                    })
                    .unwrap_or(0.0);
                c.set_target_of(index, given.resolve(z)).py(py)
            }
            _ => Err(raise(py, "InvalidParameterError", "only a QP's tasks take targets by name".into())),
        })
    }

    /// Applies a setting to the controller and to every robot's copy of a batch (the original
    /// first: an error leaves the copies as they were).
    fn each(&mut self, mut set: impl FnMut(&mut Inner) -> PyResult<()>) -> PyResult<()> {
        set(&mut self.inner)?;
        self.batch.iter_mut().try_for_each(set)
    }

    /// A QP's task by name: a frame task's or relative frame task's frame (a pose (4, 4)), "com"
    /// (a position (3,) or (2,)), "posture" (a configuration (nq,)).
    fn set_named_target(
        &mut self,
        py: Python<'_>,
        name: &str,
        target: &Bound<'_, PyAny>,
        twist: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        if !matches!(self.inner, Inner::Qp(_)) {
            return Err(raise(py, "InvalidParameterError", "only a QP finds its tasks by name; pass the index".into()));
        }
        let Some(index) = self.names.iter().position(|n| n == name) else {
            let named: Vec<&str> = self.names.iter().filter(|n| !n.is_empty()).map(String::as_str).collect();
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("no task of this QP is named '{name}'; its tasks are named: {}", named.join(", ")),
            ));
        };
        let given = match name {
            "com" => crate::qp_wholebody::com_target(target, twist)?,
            "posture" => crate::qp_wholebody::GivenTarget::Posture(slice(&f64_array(target, "q_ref")?)?.to_vec()),
            _ => crate::qp_wholebody::pose_target(target, twist)?,
        };
        self.retarget(py, index, &given)
    }

    fn step_many<'py>(
        &mut self,
        py: Python<'py>,
        qs: &[f64],
        rows: usize,
        target: &Bound<'py, PyAny>,
        target_twist: Option<&Bound<'py, PyAny>>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let ta = f64_array(target, "target")?;
        let tshape = shape_of(&ta);
        let raw = slice(&ta)?;
        match tshape.as_slice() {
            [4, 4] => {}
            [k, 4, 4] if *k == rows => {}
            _ => {
                return Err(raise(
                    py,
                    "ShapeError",
                    format!("expected target of shape (4, 4) or ({rows}, 4, 4), got {}", shape_str(&tshape)),
                ))
            }
        }
        let twist_array = match target_twist {
            Some(t) if !t.is_none() => {
                let a = f64_array(t, "target_twist")?;
                if shape_of(&a) != [rows, 6] {
                    return Err(raise(py, "ShapeError", format!("expected target_twist of shape ({rows}, 6)")));
                }
                Some(a)
            }
            _ => None,
        };
        let twists: &[f64] = match &twist_array {
            Some(a) => slice(a)?,
            None => &[],
        };
        crate::exclusive::finite_twists(py, twists)?;
        let (n, nq) = (self.inner.get().model().nv(), self.inner.get().model().nq());
        if rows == 0 {
            return to_numpy(py, &[0, n], Vec::new());
        }
        if self.batch.is_empty() {
            self.batch = crate::clones::clones(py, &self.inner, rows)?;
        } else if self.batch.len() != rows {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!(
                    "this controller keeps the state of a batch of {} robots (made by its first batched step) and \
                     was given {rows}: call reset_batch() first to start a batch of another size, or use one \
                     controller per batch",
                    self.batch.len()
                ),
            ));
        }
        let mut batch = self.batch.as_mut_slice();
        let shared = tshape.len() == 2;
        // each target is checked (rigid, orthonormalised) on the worker that steps it
        let target = |r: usize| {
            let at = if shared { 0 } else { 16 * r };
            diffik::spatial::pose_from_row_major(&raw[at..at + 16], "target")
        };
        // in blocks of rows, Ctrl-C checked between them
        // the blocks come in order: each takes the next rows' controllers
        crate::exclusive::filled_rows(py, rows, n, |r: std::ops::Range<usize>, out: &mut [f64]| {
            let (qs, start) = (&qs[r.start * nq..r.end * nq], r.start);
            let twists = if twists.is_empty() { twists } else { &twists[r.start * 6..r.end * 6] };
            let target = |k: usize| target(start + k);
            let (block, rest) = std::mem::take(&mut batch).split_at_mut(r.len());
            batch = rest;
            step_batch(block, qs, &target, twists, dt, out)
        })?
        .py(py)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyController>()?;
    m.add_class::<PyControlResult>()?;
    m.add_class::<PyNullspaceTask>()?;
    crate::qp::register(m)?;
    crate::track::register(m)
}
