//! `diffik.collision`: shapes, the collision model of a robot, distances,
//! witness points and distance Jacobians. Conversion only; the geometry is
//! `diffik::collision`.

use std::sync::{Arc, Mutex};

use diffik::collision::{CollisionData, CollisionModel, CollisionUrdfOptions, Geometry, MeshMode};
use diffik::{Data, Error, Model, SE3};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert::{f64_array, shape_of, shape_str, slice, to_numpy, zeros};
use crate::errors::{raise, to_py, IntoPyResult};
use crate::model::{pose_from_numpy, pose_to_numpy, PyModel};

mod shapes;

use shapes::{PyBox, PyCapsule, PyConvexHull, PyHalfSpace, PyShape, PySphere};

/// The distances of one query, one entry per pair.
#[pyclass(name = "Distances", module = "diffik.collision", frozen)]
pub struct PyDistances {
    names: Vec<(String, String)>,
    values: Vec<f64>,
    points: Vec<f64>,
    computed: Vec<bool>,
}

#[pymethods]
impl PyDistances {
    /// (name of side a, name of side b) of each pair; side a is a robot geometry.
    #[getter]
    fn names(&self) -> Vec<(String, String)> {
        self.names.clone()
    }

    /// Signed distance (P,), m; negative = penetration depth. For a pair not computed (farther
    /// than max_distance by the bounding spheres) a lower bound above max_distance.
    #[getter]
    fn distance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, &[self.values.len()], self.values.clone())
    }

    /// Witness points on side a (P, 3), base frame, m (zero where not computed).
    #[getter]
    fn points_a<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.column(py, 0)
    }

    /// Witness points on side b (P, 3), base frame, m (zero where not computed).
    #[getter]
    fn points_b<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.column(py, 1)
    }

    /// Unit normals from a to b (P, 3); points_b - points_a = distance * normals (zero where not
    /// computed).
    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.column(py, 2)
    }

    /// Which pairs were computed, (P,) bool array; the others are farther than max_distance.
    #[getter]
    fn computed<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        numpy::PyArray1::from_vec(py, self.computed.clone()).into_any()
    }

    fn __len__(&self) -> usize {
        self.values.len()
    }

    fn __repr__(&self) -> String {
        let min = self.values.iter().copied().fold(f64::INFINITY, f64::min);
        format!("Distances({} pairs, min {min:.4} m)", self.values.len())
    }
}

impl PyDistances {
    fn column<'py>(&self, py: Python<'py>, which: usize) -> PyResult<Bound<'py, PyAny>> {
        let p = self.values.len();
        let mut out = zeros(3 * p)?;
        for i in 0..p {
            out[3 * i..3 * i + 3].copy_from_slice(&self.points[9 * i + 3 * which..9 * i + 3 * which + 3]);
        }
        to_numpy(py, &[p, 3], out)
    }
}

/// (name, frame, shape, placement) of a robot geometry, as Python objects.
type GeometryItem = (String, String, Py<PyAny>, Py<PyAny>);
/// (name, shape, pose) of an obstacle, as Python objects.
type ObstacleItem = (String, Py<PyAny>, Py<PyAny>);

struct State {
    cm: CollisionModel,
    cdata: CollisionData,
    data: Data,
}

/// The collision description of a robot: geometries on its frames, world obstacles, and the pairs
/// a query computes.
#[pyclass(name = "CollisionModel", module = "diffik.collision", frozen)]
pub struct PyCollisionModel {
    model: Arc<Model>,
    state: Mutex<State>,
}

impl PyCollisionModel {
    fn wrap(model: Arc<Model>, cm: CollisionModel) -> Self {
        let cdata = cm.data(&model);
        let data = model.data();
        Self { model, state: Mutex::new(State { cm, cdata, data }) }
    }

    /// A copy of the Rust collision model (for a controller's collision limit).
    pub(crate) fn snapshot(&self, py: Python<'_>) -> PyResult<CollisionModel> {
        self.with(py, |s| s.cm.clone())
    }

    fn with<R>(&self, py: Python<'_>, f: impl FnOnce(&mut State) -> R) -> PyResult<R> {
        match self.state.lock() {
            Ok(mut s) => Ok(f(&mut s)),
            Err(_) => Err(raise(py, "DiffikError", "internal error: the collision model's lock was poisoned".into())),
        }
    }

    /// FK at q and every pair's distance, with the GIL released.
    fn query(&self, py: Python<'_>, q: &Bound<'_, PyAny>, max_distance: f64, jacobians: bool) -> PyResult<Output> {
        let qa = self.one_q(q)?;
        let qv = slice(&qa)?.to_vec();
        let model = self.model.clone();
        let out = py.detach(|| -> diffik::Result<Output> {
            let mut guard = self.state.lock().map_err(|_| Error::InvalidParameter {
                name: "collision model".into(),
                reason: "internal error: its lock was poisoned".into(),
            })?;
            let State { cm, cdata, data } = &mut *guard;
            model.forward_kinematics(data, &qv)?;
            cm.compute(&model, data, cdata, max_distance)?;
            let mut out = Output::default();
            if jacobians {
                cm.compute_jacobians(&model, data, cdata, f64::INFINITY)?;
                out.jacobians = cdata.jacobians().to_vec();
            }
            for r in cdata.results() {
                out.values.push(r.distance);
                out.points.extend(r.point_a.iter().chain(r.point_b.iter()).chain(r.normal.iter()));
                out.computed.push(r.computed);
            }
            out.min = cdata.min_distance();
            out.in_collision = cdata.in_collision();
            Ok(out)
        });
        out.py(py)
    }

    fn one_q<'py>(&self, q: &Bound<'py, PyAny>) -> PyResult<numpy::PyReadonlyArrayDyn<'py, f64>> {
        let a = f64_array(q, "q")?;
        let shape = shape_of(&a);
        let nq = self.model.nq();
        if shape.as_slice() != [nq] {
            return Err(raise(
                q.py(),
                "ShapeError",
                format!("expected q of shape ({nq},) (one configuration), got shape {}", shape_str(&shape)),
            ));
        }
        Ok(a)
    }

    fn pair_names(cm: &CollisionModel) -> Vec<(String, String)> {
        (0..cm.pairs().len()).filter_map(|i| cm.pair_names(i)).map(|(a, b)| (a.to_string(), b.to_string())).collect()
    }
}

#[derive(Default)]
struct Output {
    values: Vec<f64>,
    points: Vec<f64>,
    computed: Vec<bool>,
    jacobians: Vec<f64>,
    min: f64,
    in_collision: bool,
}

fn check_max_distance(py: Python<'_>, max_distance: f64) -> PyResult<()> {
    if max_distance.is_nan() {
        return Err(to_py(
            py,
            Error::InvalidParameter {
                name: "max_distance".into(),
                reason: "got nan; give a distance in m, or inf for every pair".into(),
            },
        ));
    }
    Ok(())
}

/// `(frame, shape)` or `(frame, shape, pose)` items into geometries named `FRAME_K`.
fn geometries(py: Python<'_>, model: &Model, items: &Bound<'_, PyAny>) -> PyResult<Vec<Geometry>> {
    let mut out: Vec<Geometry> = Vec::new();
    for (i, item) in items.try_iter()?.enumerate() {
        let item = item?;
        let bad = || {
            raise(
                py,
                "InvalidParameterError",
                format!(
                    "geometries[{i}] must be a tuple (frame name, shape) or (frame name, shape, pose (4, 4)), got {}",
                    item.repr().map(|r| r.to_string()).unwrap_or_default()
                ),
            )
        };
        let tuple = item.cast::<PyTuple>().map_err(|_| bad())?;
        if !(tuple.len() == 2 || tuple.len() == 3) {
            return Err(bad());
        }
        let frame_name: String = tuple.get_item(0)?.extract().map_err(|_| bad())?;
        let shape: PyRef<'_, PyShape> = tuple.get_item(1)?.extract().map_err(|_| bad())?;
        let placement = match tuple.len() {
            3 => pose_from_numpy(&tuple.get_item(2)?, &format!("geometries[{i}] pose"))?,
            _ => SE3::identity(),
        };
        let frame = model.frame_id(&frame_name).py(py)?;
        let k = out.iter().filter(|g| g.frame == frame).count();
        out.push(Geometry { name: format!("{frame_name}_{k}"), frame, placement, shape: shape.inner.clone() });
    }
    Ok(out)
}

fn pair_list(py: Python<'_>, pairs: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Vec<(String, String)>>> {
    let Some(pairs) = pairs else { return Ok(None) };
    let mut out = Vec::new();
    for (i, p) in pairs.try_iter()?.enumerate() {
        let p = p?;
        let pair: (String, String) = p.extract().map_err(|_| {
            raise(py, "InvalidParameterError", format!("pairs[{i}] must be a pair of geometry names (str, str)"))
        })?;
        out.push(pair);
    }
    Ok(Some(out))
}

#[pymethods]
impl PyCollisionModel {
    #[new]
    #[pyo3(signature = (robot, geometries=None, urdf=None, package_dirs=None, pairs=None, mesh="hull"))]
    fn new(
        py: Python<'_>,
        robot: PyRef<'_, PyModel>,
        geometries: Option<&Bound<'_, PyAny>>,
        urdf: Option<std::path::PathBuf>,
        package_dirs: Option<Vec<std::path::PathBuf>>,
        pairs: Option<&Bound<'_, PyAny>>,
        mesh: &str,
    ) -> PyResult<Self> {
        let model = robot.inner.clone();
        let mesh = MeshMode::parse(mesh).py(py)?;
        let pairs = pair_list(py, pairs)?;
        let cm = match (geometries, urdf) {
            (Some(items), None) => {
                let geoms = self::geometries(py, &model, items)?;
                py.detach(|| CollisionModel::new(&model, geoms, pairs.as_deref())).py(py)?
            }
            (None, Some(path)) => {
                let options = CollisionUrdfOptions {
                    package_dirs: package_dirs.unwrap_or_default(),
                    base_dir: None,
                    mesh,
                    pairs,
                };
                py.detach(|| CollisionModel::from_urdf_file(&model, &path, &options)).py(py)?
            }
            _ => {
                return Err(raise(
                    py,
                    "InvalidParameterError",
                    "give either geometries=[(frame, shape, pose), ...] or urdf=path, not both \
                     (CollisionModel.builtin(robot) has capsules for the built-in arms)"
                        .into(),
                ))
            }
        };
        Ok(Self::wrap(model, cm))
    }

    /// The built-in capsule set of a built-in robot ("panda", "ur5", "iiwa14").
    #[staticmethod]
    fn builtin(py: Python<'_>, robot: PyRef<'_, PyModel>) -> PyResult<Self> {
        let model = robot.inner.clone();
        let cm = CollisionModel::builtin(&model).py(py)?;
        Ok(Self::wrap(model, cm))
    }

    /// Adds an obstacle fixed in the base frame at `pose` (4, 4) (identity when None), paired with
    /// every robot geometry.
    #[pyo3(signature = (name, shape, pose=None))]
    fn add_obstacle(
        &self,
        py: Python<'_>,
        name: &str,
        shape: PyRef<'_, PyShape>,
        pose: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let pose = match pose {
            Some(p) => pose_from_numpy(p, "pose")?,
            None => SE3::identity(),
        };
        let model = self.model.clone();
        self.with(py, |s| {
            s.cm.add_obstacle(name, shape.inner.clone(), pose)?;
            s.cdata = s.cm.data(&model);
            Ok(())
        })?
        .py(py)
    }

    /// Moves obstacle `name` to `pose` (4, 4), base frame.
    fn set_obstacle_pose(&self, py: Python<'_>, name: &str, pose: &Bound<'_, PyAny>) -> PyResult<()> {
        let pose = pose_from_numpy(pose, "pose")?;
        self.with(py, |s| s.cm.set_obstacle_pose(name, pose))?.py(py)
    }

    /// Distances of every pair at q (nq,): names, distance (P,), points_a, points_b, normals (P, 3)
    /// and computed (P,). Pairs whose bounding spheres are farther apart than max_distance (m) are
    /// skipped (computed False).
    #[pyo3(signature = (q, max_distance=f64::INFINITY))]
    fn distances(&self, py: Python<'_>, q: &Bound<'_, PyAny>, max_distance: f64) -> PyResult<PyDistances> {
        check_max_distance(py, max_distance)?;
        let out = self.query(py, q, max_distance, false)?;
        let names = self.with(py, |s| Self::pair_names(&s.cm))?;
        Ok(PyDistances { names, values: out.values, points: out.points, computed: out.computed })
    }

    /// The smallest signed distance over the pairs at q, m (inf without pairs).
    fn min_distance(&self, py: Python<'_>, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        Ok(self.query(py, q, f64::INFINITY, false)?.min)
    }

    /// True when a pair touches or overlaps at q (distance <= 0).
    fn in_collision(&self, py: Python<'_>, q: &Bound<'_, PyAny>) -> PyResult<bool> {
        Ok(self.query(py, q, 0.0, false)?.in_collision)
    }

    /// Distance Jacobians at q: (P, nv), row p is d(distance_p)/dq = n^T (J_b(p_b) - J_a(p_a));
    /// rows of pairs farther than max_distance are zero.
    #[pyo3(signature = (q, max_distance=f64::INFINITY))]
    fn distance_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        max_distance: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        check_max_distance(py, max_distance)?;
        let out = self.query(py, q, max_distance, true)?;
        to_numpy(py, &[out.values.len(), self.model.nv()], out.jacobians)
    }

    /// (name a, name b) of each pair, in the order of the results.
    #[getter]
    fn pairs(&self, py: Python<'_>) -> PyResult<Vec<(String, String)>> {
        self.with(py, |s| Self::pair_names(&s.cm))
    }

    /// Self-collision pairs left out because they are closer than 5 mm at the neutral
    /// configuration: (name a, name b, distance there, m).
    #[getter]
    fn excluded_pairs(&self, py: Python<'_>) -> PyResult<Vec<(String, String, f64)>> {
        self.with(py, |s| {
            let g = s.cm.geometries();
            s.cm.excluded_pairs().iter().map(|e| (g[e.a].name.clone(), g[e.b].name.clone(), e.distance)).collect()
        })
    }

    /// Names of the robot geometries.
    #[getter]
    fn geometry_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.with(py, |s| s.cm.geometries().iter().map(|g| g.name.clone()).collect())
    }

    /// The robot geometries: (name, frame, shape, placement (4, 4) of the shape in the frame, m).
    #[getter]
    fn geometries(&self, py: Python<'_>) -> PyResult<Vec<GeometryItem>> {
        let items = self.with(py, |s| s.cm.geometries().to_vec())?;
        let mut out = Vec::with_capacity(items.len());
        for g in items {
            let frame = self.model.frame(g.frame).py(py)?.name.clone();
            out.push((g.name, frame, shapes::to_python(py, &g.shape)?, pose_to_numpy(py, &g.placement)?.unbind()));
        }
        Ok(out)
    }

    /// The obstacles: (name, shape, pose (4, 4) in the base frame, m).
    #[getter]
    fn obstacles(&self, py: Python<'_>) -> PyResult<Vec<ObstacleItem>> {
        let items = self.with(py, |s| s.cm.obstacles().to_vec())?;
        let mut out = Vec::with_capacity(items.len());
        for o in items {
            out.push((o.name, shapes::to_python(py, &o.shape)?, pose_to_numpy(py, &o.pose)?.unbind()));
        }
        Ok(out)
    }

    /// Names of the obstacles.
    #[getter]
    fn obstacle_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.with(py, |s| s.cm.obstacles().iter().map(|o| o.name.clone()).collect())
    }

    /// URDF links whose collision elements were skipped (not frames of the robot).
    #[getter]
    fn skipped_links(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.with(py, |s| s.cm.skipped_links().to_vec())
    }

    fn __repr__(&self) -> String {
        match self.state.lock() {
            Ok(s) => format!(
                "CollisionModel('{}': {} geometries, {} obstacles, {} pairs)",
                self.model.name(),
                s.cm.geometries().len(),
                s.cm.obstacles().len(),
                s.cm.pairs().len()
            ),
            Err(_) => "CollisionModel()".into(),
        }
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyShape>()?;
    m.add_class::<PySphere>()?;
    m.add_class::<PyCapsule>()?;
    m.add_class::<PyBox>()?;
    m.add_class::<PyHalfSpace>()?;
    m.add_class::<PyConvexHull>()?;
    m.add_class::<PyDistances>()?;
    m.add_class::<PyCollisionModel>()?;
    Ok(())
}
