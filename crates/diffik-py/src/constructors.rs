//! Model constructors other than URDF: DH tables, screw axes, a builder,
//! and the built-in robots.

use diffik::{robots, DhConvention, DhRow, JointKind, Limits, Model, ModelBuilder, ScrewAxis};
use pyo3::prelude::*;

use crate::convert::{f64_array, shape_of, shape_str, slice};
use crate::errors::{raise, IntoPyResult};
use crate::model::{pose_from_numpy, PyModel};

fn kind_from_name(py: Python<'_>, name: &str, pitch: f64) -> PyResult<JointKind> {
    match name {
        "revolute" => Ok(JointKind::Revolute),
        "continuous" => Ok(JointKind::Continuous),
        "prismatic" => Ok(JointKind::Prismatic),
        "helical" => Ok(JointKind::Helical { pitch }),
        "free-flyer" => Ok(JointKind::FreeFlyer),
        "planar" => Ok(JointKind::Planar),
        "spherical" => Ok(JointKind::Spherical),
        other => Err(raise(
            py,
            "UnknownNameError",
            format!(
                "unknown joint kind '{other}'; valid names: revolute, continuous, prismatic, helical, free-flyer, \
                 planar, spherical"
            ),
        )),
    }
}

/// Reads an optional vector of `n` values.
fn optional_vector(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, what: &str, n: usize) -> PyResult<Option<Vec<f64>>> {
    let Some(obj) = obj else { return Ok(None) };
    let a = f64_array(obj, what)?;
    let v = slice(&a)?.to_vec();
    if v.len() != n {
        return Err(raise(py, "ShapeError", format!("expected {n} values for {what}, got {}", v.len())));
    }
    Ok(Some(v))
}

/// A model from a DH table of shape (n, 4), columns (a, alpha, d, theta).
#[pyfunction]
#[pyo3(signature = (table, convention="standard", kinds=None, lower=None, upper=None, tool=None, name="dh"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn from_dh(
    py: Python<'_>,
    table: &Bound<'_, PyAny>,
    convention: &str,
    kinds: Option<Vec<String>>,
    lower: Option<&Bound<'_, PyAny>>,
    upper: Option<&Bound<'_, PyAny>>,
    tool: Option<&Bound<'_, PyAny>>,
    name: &str,
) -> PyResult<PyModel> {
    let convention = match convention {
        "standard" => DhConvention::Standard,
        "modified" | "craig" => DhConvention::Modified,
        other => {
            return Err(raise(
                py,
                "UnknownNameError",
                format!("unknown DH convention '{other}'; valid names: standard, modified"),
            ))
        }
    };
    let a = f64_array(table, "table")?;
    let shape = shape_of(&a);
    let n = match shape.as_slice() {
        [n, 4] => *n,
        _ => {
            return Err(raise(
                py,
                "ShapeError",
                format!(
                    "expected a DH table of shape (n, 4) with columns a, alpha, d, theta; got shape {}",
                    shape_str(&shape)
                ),
            ))
        }
    };
    let values = slice(&a)?;
    if let Some(k) = &kinds {
        if k.len() != n {
            return Err(raise(py, "ShapeError", format!("expected {n} joint kinds, got {}", k.len())));
        }
    }
    let lower = optional_vector(py, lower, "lower", n)?;
    let upper = optional_vector(py, upper, "upper", n)?;
    let mut rows = Vec::with_capacity(n);
    for i in 0..n {
        let r = &values[4 * i..4 * i + 4];
        let kind = match &kinds {
            Some(k) => kind_from_name(py, &k[i], 0.0)?,
            None => JointKind::Revolute,
        };
        let mut row = match kind {
            JointKind::Prismatic => DhRow::prismatic(r[0], r[1], r[3]).with_offset(r[2]),
            _ => DhRow { kind, ..DhRow::revolute(r[0], r[1], r[2]).with_offset(r[3]) },
        };
        if let Some(l) = &lower {
            row.lower = l[i];
        }
        if let Some(u) = &upper {
            row.upper = u[i];
        }
        rows.push(row);
    }
    let tool = tool.map(|t| pose_from_numpy(t, "tool")).transpose()?;
    Model::from_dh(name, &rows, convention, tool).py(py).map(PyModel::new)
}

/// A model from screw axes (n, 6), rows (omega, v), and the home pose (4, 4).
#[pyfunction]
#[pyo3(signature = (home, screws, body=false, name="screws"))]
pub(crate) fn from_screws(
    py: Python<'_>,
    home: &Bound<'_, PyAny>,
    screws: &Bound<'_, PyAny>,
    body: bool,
    name: &str,
) -> PyResult<PyModel> {
    let home = pose_from_numpy(home, "home")?;
    let a = f64_array(screws, "screws")?;
    let shape = shape_of(&a);
    if shape.len() != 2 || shape[1] != 6 {
        return Err(raise(
            py,
            "ShapeError",
            format!("expected screws of shape (n, 6), rows (wx, wy, wz, vx, vy, vz); got shape {}", shape_str(&shape)),
        ));
    }
    let values = slice(&a)?;
    let axes: Vec<ScrewAxis> =
        values.chunks(6).map(|c| ScrewAxis::from_array([c[0], c[1], c[2], c[3], c[4], c[5]])).collect();
    let model =
        if body { Model::from_body_screws(name, home, &axes) } else { Model::from_space_screws(name, home, &axes) };
    model.py(py).map(PyModel::new)
}

/// A built-in robot by name, with optional link lengths for the planar and
/// three-link arms.
#[pyfunction]
#[pyo3(signature = (name, lengths=None))]
pub(crate) fn robot(py: Python<'_>, name: &str, lengths: Option<Vec<f64>>) -> PyResult<PyModel> {
    let model = match (name, lengths.as_deref()) {
        (_, None) => robots::by_name(name),
        ("planar2", Some([l1, l2])) => robots::planar2(*l1, *l2),
        ("planar3", Some([l1, l2, l3])) => robots::planar3(*l1, *l2, *l3),
        ("three_link", Some([l1, l2, l3])) => robots::three_link(*l1, *l2, *l3),
        (_, Some(l)) => {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!(
                    "robot '{name}' does not take {} link lengths; planar2 takes 2, planar3 and three_link take 3",
                    l.len()
                ),
            ))
        }
    };
    model.py(py).map(PyModel::new)
}

/// Names of the built-in robots.
#[pyfunction]
pub(crate) fn robot_names() -> Vec<&'static str> {
    robots::NAMES.to_vec()
}

/// Builds a model joint by joint, with URDF semantics.
#[pyclass(name = "ModelBuilder", module = "diffik")]
pub(crate) struct PyBuilder {
    inner: ModelBuilder,
}

#[pymethods]
impl PyBuilder {
    #[new]
    #[pyo3(signature = (name="robot", base="base"))]
    fn new(name: &str, base: &str) -> Self {
        Self { inner: ModelBuilder::new(name, base) }
    }

    /// Adds a moving joint hanging from `parent` (any link added so far: the last continues a
    /// chain, an earlier one starts a branch). "free-flyer", "planar" and "spherical" joints take
    /// no axis; their lower/upper bound the translations (m).
    #[pyo3(signature = (name, kind, parent, child, origin=None, axis=None, lower=f64::NEG_INFINITY,
                        upper=f64::INFINITY, velocity=f64::INFINITY, effort=f64::INFINITY, pitch=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn joint<'a>(
        mut slf: PyRefMut<'a, Self>,
        py: Python<'_>,
        name: &str,
        kind: &str,
        parent: &str,
        child: &str,
        origin: Option<&Bound<'_, PyAny>>,
        axis: Option<&Bound<'_, PyAny>>,
        lower: f64,
        upper: f64,
        velocity: f64,
        effort: f64,
        pitch: f64,
    ) -> PyResult<PyRefMut<'a, Self>> {
        let kind = kind_from_name(py, kind, pitch)?;
        let origin = origin.map(|o| pose_from_numpy(o, "origin")).transpose()?.unwrap_or_default();
        let axis = match axis {
            None => [0.0, 0.0, 1.0],
            Some(a) => three(a, "axis")?,
        };
        let limits = Limits { lower, upper, velocity, effort };
        if kind.is_one_value() {
            slf.inner.joint(name, kind, parent, child, origin, axis, limits).py(py)?;
        } else {
            slf.inner.base_joint(name, kind, parent, child, origin, limits).py(py)?;
        }
        Ok(slf)
    }

    /// Makes joint `joint` follow joint `master`: q_joint = multiplier q_master + offset (URDF
    /// <mimic>); it then has no entry of its own in q.
    #[pyo3(signature = (joint, master, multiplier=1.0, offset=0.0))]
    fn mimic<'a>(
        mut slf: PyRefMut<'a, Self>,
        joint: &str,
        master: &str,
        multiplier: f64,
        offset: f64,
    ) -> PyResult<PyRefMut<'a, Self>> {
        slf.inner.mimic(joint, master, multiplier, offset);
        Ok(slf)
    }

    /// Adds a frame fixed to `parent` at `offset` (4, 4).
    #[pyo3(signature = (name, parent, offset=None))]
    fn frame<'a>(
        mut slf: PyRefMut<'a, Self>,
        py: Python<'_>,
        name: &str,
        parent: &str,
        offset: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyRefMut<'a, Self>> {
        let offset = offset.map(|o| pose_from_numpy(o, "offset")).transpose()?.unwrap_or_default();
        slf.inner.frame(name, parent, offset).py(py)?;
        Ok(slf)
    }

    /// The model, with `tip` as its end-effector frame.
    fn build(&self, py: Python<'_>, tip: &str) -> PyResult<PyModel> {
        self.inner.build(tip).py(py).map(PyModel::new)
    }
}

/// Three values of shape (3,) from an array-like (a tuple, list or array).
fn three(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 3]> {
    let a = f64_array(obj, what)?;
    let shape = shape_of(&a);
    match (shape.as_slice(), slice(&a)?) {
        ([3], &[x, y, z]) => Ok([x, y, z]),
        _ => Err(raise(
            obj.py(),
            "ShapeError",
            format!("expected {what} of shape (3,), got shape {}", shape_str(&shape)),
        )),
    }
}
