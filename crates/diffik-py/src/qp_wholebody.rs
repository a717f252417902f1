//! `diffik.control` whole-body pieces of the QP: the centre-of-mass and
//! relative frame tasks, fixed frames and the support polygon, and the
//! targets a task handle carries (`task.set_target(...)`), shared with every
//! controller built from the handle: each one picks a new target up at its
//! next step.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use diffik::control::{ComTask, FixedFrame, FrameTask, QpTask, RelativeTask, SupportPolygon, TaskMask, TaskTarget};
use diffik::spatial::OrientationErrorKind;
use diffik::Model;
use nalgebra::{Vector3, Vector6};
use pyo3::prelude::*;

use crate::convert::{f64_array, shape_of, shape_str, slice};
use crate::errors::{raise, IntoPyResult};
use crate::model::pose_from_numpy;

/// A target as given to a task handle, before a model checks it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum GivenTarget {
    /// A pose (4, 4) and twist (6,).
    Pose(diffik::SE3, Vector6<f64>),
    /// A centre of mass (3,), or its ground projection (2,) (`z` kept), and its velocity.
    Com([f64; 3], bool, Vector3<f64>),
    /// A configuration.
    Posture(Vec<f64>),
}

impl GivenTarget {
    /// The Rust target, the CoM's height taken from `current` for a (2,) target.
    pub(crate) fn resolve(&self, current_z: f64) -> TaskTarget {
        match self {
            Self::Pose(p, t) => TaskTarget::Pose(*p, *t),
            Self::Com(c, full, v) => {
                TaskTarget::Com(Vector3::new(c[0], c[1], if *full { c[2] } else { current_z }), *v)
            }
            Self::Posture(q) => TaskTarget::Posture(q.clone()),
        }
    }
}

/// A task handle's target, shared by the controllers built from it.
#[derive(Debug, Default)]
pub(crate) struct TargetCell {
    version: AtomicU64,
    value: Mutex<Option<GivenTarget>>,
}

impl TargetCell {
    pub(crate) fn with(value: Option<GivenTarget>) -> Arc<Self> {
        let version = AtomicU64::new(u64::from(value.is_some()));
        Arc::new(Self { version, value: Mutex::new(value) })
    }
    pub(crate) fn set(&self, value: GivenTarget) {
        if let Ok(mut v) = self.value.lock() {
            *v = Some(value);
        }
        self.version.fetch_add(1, Ordering::AcqRel);
    }
    pub(crate) fn version(&self) -> u64 {
        self.version.load(Ordering::Acquire)
    }
    pub(crate) fn get(&self) -> Option<GivenTarget> {
        self.value.lock().ok().and_then(|v| v.clone())
    }
}

/// A pose (4, 4) and optional twist (6,).
pub(crate) fn pose_target(target: &Bound<'_, PyAny>, twist: Option<&Bound<'_, PyAny>>) -> PyResult<GivenTarget> {
    let pose = pose_from_numpy(target, "target")?;
    let tw = match twist {
        Some(t) if !t.is_none() => {
            let a = f64_array(t, "twist")?;
            if shape_of(&a) != [6] {
                return Err(raise(t.py(), "ShapeError", "expected twist of shape (6,): [v; w]".into()));
            }
            crate::exclusive::finite_twists(t.py(), slice(&a)?)?;
            Vector6::from_column_slice(slice(&a)?)
        }
        _ => Vector6::zeros(),
    };
    Ok(GivenTarget::Pose(pose, tw))
}

/// A centre of mass (3,) or its ground projection (2,), and a velocity of the same size.
pub(crate) fn com_target(target: &Bound<'_, PyAny>, velocity: Option<&Bound<'_, PyAny>>) -> PyResult<GivenTarget> {
    let py = target.py();
    let a = f64_array(target, "target")?;
    let values = slice(&a)?;
    let full = match shape_of(&a).as_slice() {
        [3] => true,
        [2] => false,
        s => {
            return Err(raise(
                py,
                "ShapeError",
                format!("expected a CoM target of shape (3,) (m, world) or (2,) (x, y only), got {}", shape_str(s)),
            ))
        }
    };
    if values.iter().any(|x| !x.is_finite()) {
        return Err(raise(py, "InvalidParameterError", "the CoM target must be finite (m)".into()));
    }
    let mut c = [0.0; 3];
    c[..values.len()].copy_from_slice(values);
    let mut v = Vector3::zeros();
    if let Some(vel) = velocity.filter(|v| !v.is_none()) {
        let b = f64_array(vel, "velocity")?;
        let vs = slice(&b)?;
        if vs.len() != values.len() || vs.iter().any(|x| !x.is_finite()) {
            return Err(raise(
                py,
                "ShapeError",
                format!("expected a finite velocity of shape ({},), m/s", values.len()),
            ));
        }
        v.as_mut_slice()[..vs.len()].copy_from_slice(vs);
    }
    Ok(GivenTarget::Com(c, full, v))
}

fn cost6(obj: Option<&Bound<'_, PyAny>>) -> PyResult<[f64; 6]> {
    let Some(obj) = obj else { return Ok([1.0; 6]) };
    if let Ok(c) = obj.extract::<f64>() {
        return Ok([c; 6]);
    }
    let a = f64_array(obj, "cost")?;
    match (shape_of(&a).as_slice(), slice(&a)?) {
        ([6], &[a, b, c, d, e, f]) => Ok([a, b, c, d, e, f]),
        _ => Err(raise(obj.py(), "ShapeError", "cost must be a number or of shape (6,) [x, y, z, rx, ry, rz]".into())),
    }
}

/// The centre of mass (3,) following a target: rows `sqrt(cost) J_com` (3 x nv), values
/// `gain (c_d - c)`; a (2,) target (or `mask`) controls the ground projection (x, y) only.
#[pyclass(name = "ComTask", module = "diffik.control", frozen)]
pub struct PyComTask {
    cost: [f64; 3],
    gain: f64,
    pub(crate) cell: Arc<TargetCell>,
}

#[pymethods]
impl PyComTask {
    #[new]
    #[pyo3(signature = (cost=1.0, gain=1.0, target=None, mask=None))]
    fn new(cost: f64, gain: f64, target: Option<&Bound<'_, PyAny>>, mask: Option<Vec<bool>>) -> PyResult<Self> {
        let given = target.filter(|t| !t.is_none()).map(|t| com_target(t, None)).transpose()?;
        let mut costs = [cost; 3];
        if let Some(GivenTarget::Com(_, false, _)) = &given {
            costs[2] = 0.0;
        }
        if let Some(m) = mask {
            if m.len() != 3 {
                return Err(PyErr::new::<pyo3::exceptions::PyValueError, _>("mask must be three booleans [x, y, z]"));
            }
            for (c, on) in costs.iter_mut().zip(m) {
                if !on {
                    *c = 0.0;
                }
            }
        }
        Ok(Self { cost: costs, gain, cell: TargetCell::with(given) })
    }
    /// Sets the CoM target (3,) or (2,) (x, y; the height target kept) and its velocity (m/s);
    /// every controller built with this task takes it at its next step.
    #[pyo3(signature = (target, velocity=None))]
    fn set_target(&self, target: &Bound<'_, PyAny>, velocity: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        self.cell.set(com_target(target, velocity)?);
        Ok(())
    }
    fn __repr__(&self) -> String {
        format!("ComTask(cost={:?}, gain={})", self.cost, self.gain)
    }
}

impl PyComTask {
    /// The Rust task; its target is the cell's (`None`: the CoM at the first step).
    pub(crate) fn resolve(&self) -> QpTask {
        let mut t = ComTask::new(0.0, self.gain);
        t.cost = self.cost;
        if let Some(TaskTarget::Com(c, v)) = self.cell.get().map(|g| g.resolve(0.0)) {
            t.target = Some(c);
            t.target_velocity = v;
        }
        QpTask::Com(t)
    }
}

/// `frame`'s pose in `root`'s frame following a target: rows `sqrt(cost) J_rel` (6 x nv, root's
/// axes), values `x_dot_d + K e`; `target=None` is the relative pose at the neutral configuration.
#[pyclass(name = "RelativeFrameTask", module = "diffik.control", frozen)]
pub struct PyRelativeFrameTask {
    frame: String,
    root: String,
    cost: [f64; 6],
    gain: f64,
    error: OrientationErrorKind,
    pub(crate) cell: Arc<TargetCell>,
}

#[pymethods]
impl PyRelativeFrameTask {
    #[new]
    #[pyo3(signature = (frame, root, cost=None, gain=10.0, target=None, error="axis_angle"))]
    fn new(
        py: Python<'_>,
        frame: String,
        root: String,
        cost: Option<&Bound<'_, PyAny>>,
        gain: f64,
        target: Option<&Bound<'_, PyAny>>,
        error: &str,
    ) -> PyResult<Self> {
        let given = target.filter(|t| !t.is_none()).map(|t| pose_target(t, None)).transpose()?;
        let error = OrientationErrorKind::parse(error).py(py)?;
        Ok(Self { frame, root, cost: cost6(cost)?, gain, error, cell: TargetCell::with(given) })
    }
    /// Sets the target pose (4, 4) of `frame` in `root` and its twist (6,) (root's axes).
    #[pyo3(signature = (target, twist=None))]
    fn set_target(&self, target: &Bound<'_, PyAny>, twist: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        self.cell.set(pose_target(target, twist)?);
        Ok(())
    }
    fn __repr__(&self) -> String {
        format!("RelativeFrameTask({:?} in {:?}, cost={:?}, gain={})", self.frame, self.root, self.cost, self.gain)
    }
}

impl PyRelativeFrameTask {
    pub(crate) fn frame_name(&self) -> &str {
        &self.frame
    }
    pub(crate) fn resolve(&self, py: Python<'_>, model: &Model) -> PyResult<QpTask> {
        let (frame, root) = (model.frame_id(&self.frame).py(py)?, model.frame_id(&self.root).py(py)?);
        let neutral = model.neutral();
        let mut data = model.data();
        let relative = model
            .fk_frame(&mut data, &neutral, root)
            .py(py)?
            .inverse()
            .mul(&model.fk_frame(&mut data, &neutral, frame).py(py)?);
        let mut task = FrameTask::new(frame, relative, self.gain);
        task.error = self.error;
        if let Some(TaskTarget::Pose(p, t)) = self.cell.get().map(|g| g.resolve(0.0)) {
            task.target = p;
            task.target_twist = t;
        }
        Ok(QpTask::Relative(RelativeTask { task, root, cost: self.cost }))
    }
}

fn mask6(py: Python<'_>, mask: Option<&Bound<'_, PyAny>>) -> PyResult<TaskMask> {
    let Some(m) = mask.filter(|m| !m.is_none()) else { return Ok(TaskMask::default()) };
    if let Ok(name) = m.extract::<String>() {
        return TaskMask::parse(&name).py(py);
    }
    match m.extract::<Vec<bool>>() {
        Ok(v) if v.len() == 6 => TaskMask::new([v[0], v[1], v[2], v[3], v[4], v[5]]).py(py),
        _ => Err(raise(
            py,
            "InvalidParameterError",
            "mask must be 'pose', 'position' (a point contact), 'orientation' or six booleans".into(),
        )),
    }
}

/// Hard limit: `frame`'s twist is zero (the selected rows of its world Jacobian, 6 x nv, are
/// equalities of every level); `mask="position"` for a point contact. `gain` in [0, 1] feeds the
/// drift from its first pose back per step (0: `J v = 0` exactly).
#[pyclass(name = "FixedFrame", module = "diffik.control", frozen)]
pub struct PyFixedFrame {
    frame: String,
    mask: TaskMask,
    gain: f64,
}

#[pymethods]
impl PyFixedFrame {
    #[new]
    #[pyo3(signature = (frame, mask=None, gain=0.0))]
    fn new(py: Python<'_>, frame: String, mask: Option<&Bound<'_, PyAny>>, gain: f64) -> PyResult<Self> {
        Ok(Self { frame, mask: mask6(py, mask)?, gain })
    }
    fn __repr__(&self) -> String {
        format!("FixedFrame({:?}, mask={:?}, gain={})", self.frame, self.mask.0, self.gain)
    }
}

impl PyFixedFrame {
    pub(crate) fn resolve(&self, py: Python<'_>, model: &Model) -> PyResult<FixedFrame> {
        let mut f = FixedFrame::new(model.frame_id(&self.frame).py(py)?);
        f.mask = self.mask;
        f.gain = self.gain;
        f.check(model).py(py)?;
        Ok(f)
    }
}

/// Hard limit: the CoM's ground projection (x, y) stays inside the convex hull of the soles of
/// `frames` shrunk by `margin` (m), as velocity dampers on the CoM Jacobian. `polygon` gives each
/// frame's sole as corners (x, y) in the frame's own axes (m): one (K, 2) array per frame, or one
/// for all; `None` is a square of half-side 0.05 m.
#[pyclass(name = "SupportPolygonLimit", module = "diffik.control", frozen)]
pub struct PySupportPolygonLimit {
    frames: Vec<String>,
    margin: f64,
    polygon: Vec<Vec<[f64; 2]>>,
    gain: f64,
}

fn corners(obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
    let a = f64_array(obj, "polygon")?;
    match shape_of(&a).as_slice() {
        [_, 2] => Ok(slice(&a)?.chunks(2).map(|c| [c[0], c[1]]).collect()),
        s => Err(raise(
            obj.py(),
            "ShapeError",
            format!("a sole polygon must be of shape (K, 2) (m), got {}", shape_str(s)),
        )),
    }
}

#[pymethods]
impl PySupportPolygonLimit {
    #[new]
    #[pyo3(signature = (frames, margin=0.01, polygon=None, gain=0.5))]
    fn new(frames: Vec<String>, margin: f64, polygon: Option<&Bound<'_, PyAny>>, gain: f64) -> PyResult<Self> {
        let mut soles = Vec::new();
        if let Some(p) = polygon.filter(|p| !p.is_none()) {
            match corners(p) {
                Ok(one) => soles = vec![one; frames.len()],
                Err(_) => {
                    for item in p.try_iter()? {
                        soles.push(corners(&item?)?);
                    }
                }
            }
        }
        Ok(Self { frames, margin, polygon: soles, gain })
    }
    fn __repr__(&self) -> String {
        format!("SupportPolygonLimit({:?}, margin={} m)", self.frames, self.margin)
    }
}

impl PySupportPolygonLimit {
    pub(crate) fn resolve(&self, py: Python<'_>, model: &Model) -> PyResult<SupportPolygon> {
        let frames = self.frames.iter().map(|f| model.frame_id(f)).collect::<diffik::Result<Vec<_>>>().py(py)?;
        let s = SupportPolygon { frames, soles: self.polygon.clone(), margin: self.margin, gain: self.gain };
        s.check(model).py(py)?;
        Ok(s)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyComTask>()?;
    m.add_class::<PyRelativeFrameTask>()?;
    m.add_class::<PyFixedFrame>()?;
    m.add_class::<PySupportPolygonLimit>()
}
