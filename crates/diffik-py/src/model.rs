//! `diffik.Model`: the robot model with forward kinematics and Jacobians.

use std::sync::{Arc, Mutex};

use diffik::spatial::EulerConvention;
use diffik::{Data, FloatingBase, FrameId, Model, Reference, UrdfOptions, SE3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use numpy::PyArrayMethods;

use crate::convert::{
    copy_jacobian, f64_array, filled_array, integer, mut_slice, numpy_zeros, shape_of, shape_str, slice, to_numpy, Int,
};
use crate::errors::{raise, IntoPyResult};

/// A robot: an immutable kinematic tree (a serial chain being one without branches) with named frames.
#[pyclass(name = "Model", module = "diffik", frozen)]
pub struct PyModel {
    pub(crate) inner: Arc<Model>,
    /// Workspace for single queries; a query that finds it busy uses a fresh one.
    data: Mutex<Data>,
    /// What the singularity analysis samples once per task of this model.
    pub(crate) structures: diffik::analysis::StructureCache,
    /// The analyzer of the last single `dk.analyze` call on this model, reused
    /// when the next one has the same task and options.
    pub(crate) last_analyzer: Mutex<Option<crate::analysis::LastAnalyzer>>,
    /// IK's pose libraries of this model (its starts without q0 and its
    /// restarts), built on first use and shared by every solve on it.
    pub(crate) libraries: Arc<diffik::ik::PoseLibraries>,
}

impl PyModel {
    pub(crate) fn new(model: Model) -> Self {
        let data = model.data();
        Self {
            inner: Arc::new(model),
            data: Mutex::new(data),
            structures: Default::default(),
            last_analyzer: Mutex::new(None),
            libraries: Arc::default(),
        }
    }

    pub(crate) fn with_data<R>(&self, f: impl FnOnce(&mut Data) -> R) -> R {
        match self.data.try_lock() {
            Ok(mut d) => f(&mut d),
            Err(_) => f(&mut self.inner.data()),
        }
    }

    pub(crate) fn frame(&self, py: Python<'_>, frame: Option<&str>) -> PyResult<FrameId> {
        match frame {
            None => self.inner.default_frame().py(py),
            Some(name) => self.inner.frame_id(name).py(py),
        }
    }

    /// One configuration `q` of shape (nq,); any other shape is a ShapeError.
    pub(crate) fn one_configuration<'py>(
        &self,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<numpy::PyReadonlyArrayDyn<'py, f64>> {
        let a = f64_array(q, "q")?;
        let shape = shape_of(&a);
        let nq = self.inner.nq();
        match shape.as_slice() {
            [n] if *n == nq => Ok(a),
            [n] => Err(raise(q.py(), "ShapeError", format!("expected {nq} joint values in q, got {n}"))),
            _ => Err(raise(
                q.py(),
                "ShapeError",
                format!("expected q of shape ({nq},) (one configuration), got shape {}", shape_str(&shape)),
            )),
        }
    }

    /// Splits `q` into (values, batch size or None for a single configuration).
    pub(crate) fn configurations<'py>(
        &self,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<(numpy::PyReadonlyArrayDyn<'py, f64>, Option<usize>)> {
        let py = q.py();
        let a = f64_array(q, "q")?;
        let shape = shape_of(&a);
        let nq = self.inner.nq();
        match shape.as_slice() {
            [_] => Ok((a, None)),
            [n, m] if *m == nq => Ok((a, Some(*n))),
            _ => Err(raise(
                py,
                "ShapeError",
                format!("expected q of shape ({nq},) or (N, {nq}), got shape {}", shape_str(&shape)),
            )),
        }
    }
}

/// A user's (4, 4) pose, checked to be a rigid transform (finite, bottom row
/// `[0, 0, 0, 1]`, a proper rotation within `POSE_ROTATION_TOLERANCE`, then
/// made exactly orthonormal).
pub(crate) fn pose_from_numpy(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<SE3> {
    let py = obj.py();
    let a = f64_array(obj, what)?;
    let shape = shape_of(&a);
    if shape != [4, 4] {
        return Err(raise(
            py,
            "ShapeError",
            format!("expected {what} of shape (4, 4), got shape {}", shape_str(&shape)),
        ));
    }
    diffik::spatial::pose_from_row_major(slice(&a)?, what).py(py)
}

pub(crate) fn pose_to_numpy<'py>(py: Python<'py>, pose: &SE3) -> PyResult<Bound<'py, PyAny>> {
    let mut out = vec![0.0; 16];
    pose.write_row_major(&mut out);
    to_numpy(py, &[4, 4], out)
}

/// The URDF loader's options from the Python arguments.
fn urdf_options(
    py: Python<'_>,
    base: Option<String>,
    tip: Option<String>,
    floating_base: Option<&str>,
    mimic: bool,
) -> PyResult<UrdfOptions> {
    let floating_base = match floating_base {
        None => None,
        Some("free") => Some(FloatingBase::Free),
        Some("planar") => Some(FloatingBase::Planar),
        Some(other) => {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("floating_base={other:?} is not a base; pass None (fixed), \"free\" or \"planar\""),
            ))
        }
    };
    Ok(UrdfOptions { base, tip, floating_base, mimic })
}

fn reference(py: Python<'_>, name: &str) -> PyResult<Reference> {
    Reference::parse(name).py(py)
}

#[pymethods]
impl PyModel {
    /// Loads a URDF file: the whole tree below `base` (the root link when None), or the chain
    /// from `base` to `tip` when a tip is given. `floating_base`: None (fixed), "free" (a
    /// free-flyer, nq 7 / nv 6) or "planar" (x, y, yaw); `mimic`: mimic joints follow their
    /// master (no entry in q), or are joints of their own when False.
    #[staticmethod]
    #[pyo3(signature = (path, base=None, tip=None, *, floating_base=None, mimic=true))]
    fn from_urdf(
        py: Python<'_>,
        path: std::path::PathBuf,
        base: Option<String>,
        tip: Option<String>,
        floating_base: Option<&str>,
        mimic: bool,
    ) -> PyResult<Self> {
        let options = urdf_options(py, base, tip, floating_base, mimic)?;
        Model::from_urdf_file(&path, &options).py(py).map(Self::new)
    }

    /// Loads URDF text: the whole tree below `base`, or the chain from `base` to `tip` (see
    /// from_urdf).
    #[staticmethod]
    #[pyo3(signature = (text, base=None, tip=None, *, floating_base=None, mimic=true))]
    fn from_urdf_string(
        py: Python<'_>,
        text: &str,
        base: Option<String>,
        tip: Option<String>,
        floating_base: Option<&str>,
        mimic: bool,
    ) -> PyResult<Self> {
        let options = urdf_options(py, base, tip, floating_base, mimic)?;
        Model::from_urdf_str(text, &options).py(py).map(Self::new)
    }

    /// The index of the joint named `name` (joint order; joint_names[index] is it).
    fn joint_id(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        self.inner.joint_id(name).py(py)
    }

    /// Where joint `name`'s values start in q (Pinocchio's idx_q); a mimic joint's master's.
    fn idx_q(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        let j = self.inner.joint_id(name).py(py)?;
        Ok(self.inner.idx_q(j).unwrap_or(0))
    }

    /// Where joint `name`'s velocities start in v and in a Jacobian's columns (Pinocchio's idx_v).
    fn idx_v(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        let j = self.inner.joint_id(name).py(py)?;
        Ok(self.inner.idx_v(j).unwrap_or(0))
    }

    /// True when every joint has one value of its own (q[i], v[i] are joint i's): no mimic,
    /// free-flyer, planar or spherical joint.
    #[getter]
    fn has_one_value_joints(&self) -> bool {
        self.inner.has_one_value_joints()
    }

    /// The configuration reached from q (nq,) after the velocity v (nv,) for one unit of time
    /// (pass v * dt): q + v for one-value joints, the exponential for a free-flyer, planar or
    /// spherical joint (quaternions stay unit). (nq,).
    fn integrate<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let a = self.one_configuration(q)?;
        let b = f64_array(v, "v")?;
        let out = self.inner.integrate(slice(&a)?, slice(&b)?).py(py)?;
        to_numpy(py, &[self.inner.nq()], out)
    }

    /// The velocity v (nv,) with integrate(q0, v) == q1.
    fn difference<'py>(
        &self,
        py: Python<'py>,
        q0: &Bound<'py, PyAny>,
        q1: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let a = self.one_configuration(q0)?;
        let b = self.one_configuration(q1)?;
        let out = self.inner.difference(slice(&a)?, slice(&b)?).py(py)?;
        to_numpy(py, &[self.inner.nv()], out)
    }

    /// The configuration a fraction t in [0, 1] of the way from q0 to q1 (nq,).
    fn interpolate<'py>(
        &self,
        py: Python<'py>,
        q0: &Bound<'py, PyAny>,
        q1: &Bound<'py, PyAny>,
        t: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let a = self.one_configuration(q0)?;
        let b = self.one_configuration(q1)?;
        let out = self.inner.interpolate(slice(&a)?, slice(&b)?, t).py(py)?;
        to_numpy(py, &[self.inner.nq()], out)
    }

    /// q (nq,) with every quaternion scaled to unit length.
    fn normalize<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let a = f64_array(q, "q")?;
        let out = self.inner.normalize(slice(&a)?).py(py)?;
        to_numpy(py, &[self.inner.nq()], out)
    }

    /// Robot name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// Number of joint values.
    #[getter]
    fn nq(&self) -> usize {
        self.inner.nq()
    }

    /// Number of joint velocities (the length of v and of a Jacobian's rows; nq on an arm,
    /// nq - 1 with a free-flyer, whose quaternion has four values and three velocities).
    #[getter]
    fn nv(&self) -> usize {
        self.inner.nv()
    }

    /// Joint names, in joint order (Pinocchio's for the same URDF).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joint_names()
    }

    /// A name per entry of v (nv): a one-value joint's own name; a free-flyer's `name.vx` ...
    /// `name.wz` (body axes); a planar joint's `name.vx`, `name.vy`, `name.wz`; a ball joint's
    /// `name.wx` ... `name.wz`. Mimic joints have none. The joint names on an arm.
    #[getter]
    fn velocity_names(&self) -> Vec<String> {
        self.inner.velocity_names()
    }

    /// For each joint (joint order), the index of the joint it hangs from, or None for the
    /// joints on the base; a parent always comes before its children.
    #[getter]
    fn parents(&self) -> Vec<Option<usize>> {
        self.inner.parents().to_vec()
    }

    /// True when the joints form one serial chain, False for a tree with branches.
    #[getter]
    fn is_chain(&self) -> bool {
        self.inner.is_chain()
    }

    /// The indices of the joints that move `frame` (the model's tip when None), ascending: its
    /// path from the base. q[model.support(frame)] are the values its pose depends on.
    #[pyo3(signature = (frame=None))]
    fn support(&self, py: Python<'_>, frame: Option<&str>) -> PyResult<Vec<usize>> {
        let id = self.frame(py, frame)?;
        Ok(self.inner.frame_support(id).to_vec())
    }

    /// Total mass of the links, kg (0 when the URDF gives no <inertial>).
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass()
    }

    /// Centre of mass at q, (3,), m, world frame.
    fn com<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        crate::whole::com(self, py, q)
    }

    /// Jacobian of the centre of mass at q, (3, nv): c_dot = J v. With with_com=True, the
    /// pair (com (3,), J (3, nv)) from the same pass (the centre of mass is computed with J).
    #[pyo3(signature = (q, with_com=false))]
    fn com_jacobian<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, with_com: bool) -> PyResult<Bound<'py, PyAny>> {
        crate::whole::com_jacobian(self, py, q, with_com)
    }

    /// (pose (4, 4), J (6, nv)): the pose of `frame` in `relative_to` and its Jacobian, rows
    /// [p_dot; w] of frame relative to relative_to, in relative_to's axes.
    fn relative_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
        relative_to: &str,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        crate::whole::relative(self, py, q, frame, relative_to)
    }

    /// Jacobians of several frames from one forward pass, (len(frames), 6, nv).
    #[pyo3(signature = (q, frames, reference="world"))]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frames: Vec<String>,
        reference: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let reference = Reference::parse(reference).py(py)?;
        crate::whole::jacobians(self, py, q, frames, reference)
    }

    /// This model with the joints of `lock` fixed at the given values ({name: value}; an array
    /// of the joint's nq values for a free-flyer, planar or spherical joint), as Pinocchio's
    /// buildReducedModel: every frame keeps its name and pose.
    fn reduced(&self, py: Python<'_>, lock: &Bound<'_, PyDict>) -> PyResult<Self> {
        crate::whole::reduced(self, py, lock)
    }

    /// The joints of the chain from frame `base` to frame `tip`, in joint order (indices into
    /// this model's q): q[model.chain_joints(base, tip)] is the chain's configuration.
    fn chain_joints(&self, py: Python<'_>, base: &str, tip: &str) -> PyResult<Vec<usize>> {
        self.inner.chain_joints(base, tip).py(py)
    }

    /// The serial chain from frame `base` to frame `tip` as a model of its own: its joints are
    /// chain_joints(base, tip), its base frame `base` (poses in that frame), its tip `tip`.
    fn chain(&self, py: Python<'_>, base: &str, tip: &str) -> PyResult<Self> {
        self.inner.chain(base, tip).py(py).map(Self::new)
    }

    /// Joint kinds: "revolute", "continuous", "prismatic", "helical", "free-flyer", "planar"
    /// or "spherical"; a mimic joint's is its own kind.
    #[getter]
    fn joint_kinds(&self) -> Vec<&'static str> {
        self.inner.joints().iter().map(|j| j.kind.name()).collect()
    }

    /// Every frame name: the base first, then link and tool frames.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.inner.frame_names()
    }

    /// (nq, 4, 4): placement of each joint's internal frame (z along its axis) in its parent
    /// joint's (the base frame's for a joint on the base); joint i's pose is the product of
    /// placement_k M(q_k) over its support k, M a rotation about or translation along z.
    #[getter]
    fn joint_placements<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let placements = self.inner.joint_placements();
        let mut out = vec![0.0; 16 * placements.len()];
        for (chunk, p) in out.chunks_exact_mut(16).zip(placements) {
            p.write_row_major(chunk);
        }
        to_numpy(py, &[placements.len(), 4, 4], out)
    }

    /// For each frame (frame_names order): the index of the last joint that moves it, or None
    /// for the frames fixed to the base.
    #[getter]
    fn frame_parents(&self) -> Vec<Option<usize>> {
        self.inner.frames().iter().map(|f| f.parent_joint).collect()
    }

    /// (frames, 4, 4): placement of each frame in its parent joint's internal frame (see
    /// joint_placements), or in the base frame when it has none.
    #[getter]
    fn frame_placements<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let frames = self.inner.frames();
        let mut out = vec![0.0; 16 * frames.len()];
        for (chunk, f) in out.chunks_exact_mut(16).zip(frames) {
            f.placement().write_row_major(chunk);
        }
        to_numpy(py, &[frames.len(), 4, 4], out)
    }

    /// Name of the tip frame that fk and jacobian use by default.
    #[getter]
    fn tip(&self) -> String {
        self.inner.tip_frame().name.clone()
    }

    /// Name of the base frame.
    #[getter]
    fn base(&self) -> String {
        self.inner.base_frame().name.clone()
    }

    /// Lower position limits, (nq,), rad or m; -inf for continuous joints.
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.inner.nq()], self.inner.lower())
    }

    /// Upper position limits, (nq,), rad or m; +inf for continuous joints.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.inner.nq()], self.inner.upper())
    }

    /// Velocity limits, (nq,), rad/s or m/s; +inf where none is given.
    #[getter]
    fn velocity_limit<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.inner.nv()], self.inner.velocity_limit())
    }

    /// Effort limits, (nq,), N·m or N; +inf where none is given.
    #[getter]
    fn effort_limit<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.inner.nv()], self.inner.effort_limit())
    }

    /// A sphere holding every position `frame` (default: the tip) can reach:
    /// (centre (3,) in the base frame, radius), m.
    #[pyo3(signature = (frame=None))]
    fn reach<'py>(&self, py: Python<'py>, frame: Option<&str>) -> PyResult<(Bound<'py, PyAny>, f64)> {
        let frame = self.frame(py, frame)?;
        let (centre, radius) = self.inner.reach(frame).py(py)?;
        Ok((to_numpy(py, &[3], centre.as_slice().to_vec())?, radius))
    }

    /// (offset (3,), centre (3,), radius), m: the last joint moving `frame` has its origin at
    /// `p + R @ offset` for a pose (R, p) of `frame`, and that origin stays within `radius` of `centre`.
    #[pyo3(signature = (frame=None))]
    fn wrist_reach<'py>(
        &self,
        py: Python<'py>,
        frame: Option<&str>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, f64)> {
        let id = self.frame(py, frame)?;
        let (offset, centre, radius) = self.inner.wrist_reach(id).py(py)?;
        Ok((to_numpy(py, &[3], offset.as_slice().to_vec())?, to_numpy(py, &[3], centre.as_slice().to_vec())?, radius))
    }

    /// (axis (3,), along, rho, radius) or None: for a pose (R, p) of `frame` the joint before the last
    /// has its origin on the circle of centre `p + R @ offset + along R @ axis` (offset of wrist_reach),
    /// axis `R @ axis` and radius `rho`, within `radius` of the centre of wrist_reach. None when the
    /// last joint slides or is the first.
    #[pyo3(signature = (frame=None))]
    #[allow(clippy::type_complexity)]
    fn elbow_reach<'py>(
        &self,
        py: Python<'py>,
        frame: Option<&str>,
    ) -> PyResult<Option<(Bound<'py, PyAny>, f64, f64, f64)>> {
        let id = self.frame(py, frame)?;
        match self.inner.elbow_reach(id).py(py)? {
            None => Ok(None),
            Some((axis, along, rho, radius)) => {
                Ok(Some((to_numpy(py, &[3], axis.as_slice().to_vec())?, along, rho, radius)))
            }
        }
    }

    /// The neutral configuration, (nq,).
    fn neutral<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.inner.nq()], self.inner.neutral())
    }

    /// `n` configurations drawn uniformly within the limits, (n, nq).
    #[pyo3(signature = (n, seed=Int(Some(0))))]
    fn random_configurations<'py>(&self, py: Python<'py>, n: Int, seed: Int) -> PyResult<Bound<'py, PyAny>> {
        let n: usize = integer(py, "n", &n)?;
        let seed: u64 = integer(py, "seed", &seed)?;
        let model = &self.inner;
        let values = py.detach(|| model.random_configurations(n, seed)).py(py)?;
        to_numpy(py, &[n, self.inner.nq()], values)
    }

    /// True when every value of q (nq,) is within the limits; for a batch
    /// (N, nq), a bool array (N,).
    fn within_limits<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (a, batch) = self.configurations(q)?;
        let values = slice(&a)?;
        let nq = self.inner.nq();
        if batch.is_none() && values.len() != nq {
            return Err(raise(py, "ShapeError", format!("expected {nq} joint values in q, got {}", values.len())));
        }
        match batch {
            None => Ok(pyo3::types::PyBool::new(py, self.inner.within_limits(values)).to_owned().into_any()),
            Some(_) => {
                let flags: Vec<bool> =
                    values.chunks_exact(nq.max(1)).map(|row| self.inner.within_limits(row)).collect();
                Ok(numpy::PyArray1::from_vec(py, flags).into_any())
            }
        }
    }

    /// Pose of `frame` (default: the tip) in the base frame.
    #[pyo3(signature = (q, frame=None))]
    fn fk<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, frame: Option<&str>) -> PyResult<Bound<'py, PyAny>> {
        let frame = self.frame(py, frame)?;
        let (a, batch) = self.configurations(q)?;
        let values = slice(&a)?;
        match batch {
            None => {
                let pose = self.with_data(|d| self.inner.fk_frame(d, values, frame)).py(py)?;
                pose_to_numpy(py, &pose)
            }
            Some(n) => {
                let model = &self.inner;
                filled_array(py, &[n, 4, 4], |out| model.fk_batch(values, frame, out))?.py(py)
            }
        }
    }

    /// Poses of every frame at q, (n_frames, 4, 4) in `frame_names` order (base frame, m):
    /// one forward pass, each frame placed once.
    fn fk_all<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let a = self.one_configuration(q)?;
        let values = slice(&a)?;
        let array = numpy_zeros(py, &[self.inner.frames().len(), 4, 4])?;
        {
            let mut rw = array.try_readwrite()?;
            let out = mut_slice(&mut rw)?;
            self.with_data(|d| self.inner.fk_all_row_major(d, values, out)).py(py)?;
        }
        Ok(array.into_any())
    }

    /// Geometric Jacobian of `frame` (default: the tip), (6, nv) or (N, 6, nv).
    #[pyo3(signature = (q, frame=None, reference="world"))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: Option<&str>,
        reference: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let reference = self::reference(py, reference)?;
        let frame = self.frame(py, frame)?;
        let (a, batch) = self.configurations(q)?;
        let values = slice(&a)?;
        let nv = self.inner.nv();
        let model = &self.inner;
        match batch {
            None => {
                let array = numpy_zeros(py, &[6, nv])?;
                {
                    let mut rw = array.try_readwrite()?;
                    let out = mut_slice(&mut rw)?;
                    self.with_data(|d| {
                        model.frame_jacobian(d, values, frame, reference)?;
                        copy_jacobian(d, out);
                        Ok(())
                    })
                    .py(py)?;
                }
                Ok(array.into_any())
            }
            Some(n) => filled_array(py, &[n, 6, nv], |out| model.jacobian_batch(values, frame, reference, out))?.py(py),
        }
    }

    /// Pose and Jacobian together: ((4, 4), (6, nv)) or ((N, 4, 4), (N, 6, nv)).
    #[pyo3(signature = (q, frame=None, reference="world"))]
    fn fk_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: Option<&str>,
        reference: &str,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let reference = self::reference(py, reference)?;
        let frame = self.frame(py, frame)?;
        let (a, batch) = self.configurations(q)?;
        let values = slice(&a)?;
        let nv = self.inner.nv();
        let model = &self.inner;
        let (shape_t, shape_j): (Vec<usize>, Vec<usize>) = match batch {
            None => {
                model.check_configuration(values).py(py)?;
                (vec![4, 4], vec![6, nv])
            }
            Some(n) => (vec![n, 4, 4], vec![n, 6, nv]),
        };
        let poses = numpy_zeros(py, &shape_t)?;
        let jacs = numpy_zeros(py, &shape_j)?;
        {
            let (mut p, mut j) = (poses.try_readwrite()?, jacs.try_readwrite()?);
            let (p, j) = (mut_slice(&mut p)?, mut_slice(&mut j)?);
            py.detach(|| model.fk_jacobian_batch(values, frame, reference, p, j)).py(py)?;
        }
        Ok((poses.into_any(), jacs.into_any()))
    }

    /// Position rows of the world Jacobian, (3, nv).
    #[pyo3(signature = (q, frame=None))]
    fn position_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: Option<&str>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let frame = self.frame(py, frame)?;
        let a = self.one_configuration(q)?;
        let values = slice(&a)?;
        let nv = self.inner.nv();
        let mut out = vec![0.0; 6 * nv];
        self.with_data(|d| {
            self.inner.frame_jacobian(d, values, frame, Reference::World)?;
            copy_jacobian(d, &mut out);
            Ok(())
        })
        .py(py)?;
        out.truncate(3 * nv);
        to_numpy(py, &[3, nv], out)
    }

    /// Analytical Jacobian for Euler-angle rates, (6, nv): rows [p_dot; a_dot]
    /// with a the "zyz" or "rpy" angles of the frame. Raises SingularError
    /// at gimbal lock.
    #[pyo3(signature = (q, euler="zyz", frame=None))]
    fn analytical_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        euler: &str,
        frame: Option<&str>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let convention = EulerConvention::parse(euler).py(py)?;
        let frame = self.frame(py, frame)?;
        let a = self.one_configuration(q)?;
        let values = slice(&a)?;
        let nv = self.inner.nv();
        let mut out = vec![0.0; 6 * nv];
        self.with_data(|d| {
            self.inner.analytical_jacobian(d, values, frame, convention)?;
            copy_jacobian(d, &mut out);
            Ok(())
        })
        .py(py)?;
        to_numpy(py, &[6, nv], out)
    }

    /// A copy whose tip is the current tip followed by the fixed (4, 4) `tool`.
    #[pyo3(signature = (tool, name="tool"))]
    fn with_tool(&self, py: Python<'_>, tool: &Bound<'_, PyAny>, name: &str) -> PyResult<Self> {
        let t = pose_from_numpy(tool, "tool")?;
        self.inner.with_tool(name, t).py(py).map(Self::new)
    }

    /// A copy with another frame as its tip.
    fn with_tip(&self, py: Python<'_>, frame: &str) -> PyResult<Self> {
        self.inner.with_tip(frame).py(py).map(Self::new)
    }

    /// A copy with `joint`'s position limits [lower, upper] (rad or m; -inf/inf for none); for a
    /// free-flyer or planar joint the range of each of its translations (m): a floating base is
    /// unbounded until given limits, and random_configurations then draws it within them.
    fn with_joint_limits(&self, py: Python<'_>, joint: &str, lower: f64, upper: f64) -> PyResult<Self> {
        self.inner.with_joint_limits(joint, lower, upper).py(py).map(Self::new)
    }

    /// The model as bytes (name, joints, placements, limits, frames, tip; every number exact):
    /// `Model.from_bytes` rebuilds it in any process.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, pyo3::types::PyBytes> {
        pyo3::types::PyBytes::new(py, &self.inner.to_bytes())
    }

    /// A model from `Model.to_bytes`; bytes that are cut short or invalid raise InvalidParameterError.
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        Model::from_bytes(data).py(py).map(Self::new)
    }

    /// Pickling (multiprocessing, Ray): the model travels as its bytes.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, pyo3::types::PyBytes>,))> {
        let py = slf.py();
        let rebuild = slf.get_type().getattr("from_bytes")?;
        Ok((rebuild, (slf.get().to_bytes(py),)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(name='{}', nq={}, base='{}', tip='{}')",
            self.inner.name(),
            self.inner.nq(),
            self.base(),
            self.tip()
        )
    }
}
