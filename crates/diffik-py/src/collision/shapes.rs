//! The shape classes of `diffik.collision`: `Shape` and its subclasses
//! `Sphere`, `Capsule`, `Box`, `HalfSpace`, `ConvexHull`.

use diffik::collision::Shape;
use nalgebra::Vector3;
use pyo3::prelude::*;

use crate::convert::{f64_array, shape_of, shape_str, slice, to_numpy};
use crate::errors::{raise, IntoPyResult};

pub(super) fn three(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector3<f64>> {
    let a = f64_array(obj, what)?;
    let shape = shape_of(&a);
    match (shape.as_slice(), slice(&a)?) {
        ([3], &[x, y, z]) => Ok(Vector3::new(x, y, z)),
        _ => Err(raise(
            obj.py(),
            "ShapeError",
            format!("expected {what} of shape (3,), got shape {}", shape_str(&shape)),
        )),
    }
}

fn vec3<'py>(py: Python<'py>, v: &Vector3<f64>) -> PyResult<Bound<'py, PyAny>> {
    to_numpy(py, &[3], vec![v.x, v.y, v.z])
}

/// A collision shape in its own frame (m); made by one of the subclasses.
#[pyclass(name = "Shape", module = "diffik.collision", subclass, frozen)]
pub struct PyShape {
    pub(crate) inner: Shape,
}

#[pymethods]
impl PyShape {
    /// "sphere", "capsule", "box", "half-space" or "convex hull".
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind().name()
    }

    fn __repr__(&self) -> String {
        match &self.inner {
            Shape::Sphere { radius } => format!("Sphere(radius={radius})"),
            Shape::Capsule { a, b, radius } => {
                format!("Capsule(radius={radius}, a=[{}, {}, {}], b=[{}, {}, {}])", a.x, a.y, a.z, b.x, b.y, b.z)
            }
            Shape::Box { half_extents: h } => format!("Box(half_extents=[{}, {}, {}])", h.x, h.y, h.z),
            Shape::HalfSpace { normal: n, offset } => {
                format!("HalfSpace(normal=[{}, {}, {}], offset={offset})", n.x, n.y, n.z)
            }
            Shape::ConvexHull(h) => format!("ConvexHull({} vertices)", h.vertices().len()),
        }
    }
}

fn base(py: Python<'_>, shape: diffik::Result<Shape>) -> PyResult<PyShape> {
    Ok(PyShape { inner: shape.py(py)? })
}

/// A ball of `radius` (m) about the frame's origin.
#[pyclass(name = "Sphere", module = "diffik.collision", extends = PyShape, frozen)]
pub struct PySphere;

#[pymethods]
impl PySphere {
    #[new]
    fn new(py: Python<'_>, radius: f64) -> PyResult<PyClassInitializer<Self>> {
        Ok(PyClassInitializer::from(base(py, Shape::sphere(radius))?).add_subclass(PySphere))
    }

    /// Radius, m.
    #[getter]
    fn radius(slf: PyRef<'_, Self>) -> f64 {
        match slf.as_super().inner {
            Shape::Sphere { radius } => radius,
            _ => 0.0,
        }
    }
}

/// A capsule of `radius` (m): along z, centred, with `length` between the centres of its end caps
/// (the whole is `length + 2 radius` long), or around the segment from `a` to `b` (m).
#[pyclass(name = "Capsule", module = "diffik.collision", extends = PyShape, frozen)]
pub struct PyCapsule;

#[pymethods]
impl PyCapsule {
    #[new]
    #[pyo3(signature = (radius, length=None, *, a=None, b=None))]
    fn new(
        py: Python<'_>,
        radius: f64,
        length: Option<f64>,
        a: Option<&Bound<'_, PyAny>>,
        b: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let shape = match (length, a, b) {
            (Some(l), None, None) => Shape::capsule(radius, l),
            (None, Some(a), Some(b)) => Shape::capsule_between(three(a, "a")?, three(b, "b")?, radius),
            _ => {
                return Err(raise(
                    py,
                    "InvalidParameterError",
                    "give a capsule either length= (along z, centred) or both a= and b= (the segment's ends), \
                     not both"
                        .into(),
                ))
            }
        };
        Ok(PyClassInitializer::from(base(py, shape)?).add_subclass(PyCapsule))
    }

    /// Radius, m.
    #[getter]
    fn radius(slf: PyRef<'_, Self>) -> f64 {
        match slf.as_super().inner {
            Shape::Capsule { radius, .. } => radius,
            _ => 0.0,
        }
    }

    /// One end of the segment (3,), m.
    #[getter]
    fn a<'py>(slf: PyRef<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let v = match slf.as_super().inner {
            Shape::Capsule { a, .. } => a,
            _ => Vector3::zeros(),
        };
        vec3(slf.py(), &v)
    }

    /// The other end of the segment (3,), m.
    #[getter]
    fn b<'py>(slf: PyRef<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let v = match slf.as_super().inner {
            Shape::Capsule { b, .. } => b,
            _ => Vector3::zeros(),
        };
        vec3(slf.py(), &v)
    }

    /// Length of the segment between the end-cap centres, m.
    #[getter]
    fn length(slf: PyRef<'_, Self>) -> f64 {
        match slf.as_super().inner {
            Shape::Capsule { a, b, .. } => (b - a).norm(),
            _ => 0.0,
        }
    }
}

/// A box centred on the frame's origin with these half side lengths (3,), m.
#[pyclass(name = "Box", module = "diffik.collision", extends = PyShape, frozen)]
pub struct PyBox;

#[pymethods]
impl PyBox {
    #[new]
    fn new(py: Python<'_>, half_extents: &Bound<'_, PyAny>) -> PyResult<PyClassInitializer<Self>> {
        let shape = Shape::cuboid(three(half_extents, "half_extents")?);
        Ok(PyClassInitializer::from(base(py, shape)?).add_subclass(PyBox))
    }

    /// Half side lengths (3,), m.
    #[getter]
    fn half_extents<'py>(slf: PyRef<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let v = match slf.as_super().inner {
            Shape::Box { half_extents } => half_extents,
            _ => Vector3::zeros(),
        };
        vec3(slf.py(), &v)
    }
}

/// The points x with `normal . x <= offset` (m): `normal` points out of the solid side (a floor
/// is `HalfSpace([0, 0, 1], 0)`). Only for obstacles.
#[pyclass(name = "HalfSpace", module = "diffik.collision", extends = PyShape, frozen)]
pub struct PyHalfSpace;

#[pymethods]
impl PyHalfSpace {
    #[new]
    #[pyo3(signature = (normal, offset=0.0))]
    fn new(py: Python<'_>, normal: &Bound<'_, PyAny>, offset: f64) -> PyResult<PyClassInitializer<Self>> {
        Ok(PyClassInitializer::from(base(py, Shape::half_space(three(normal, "normal")?, offset))?)
            .add_subclass(PyHalfSpace))
    }

    /// Outward unit normal (3,).
    #[getter]
    fn normal<'py>(slf: PyRef<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let v = match slf.as_super().inner {
            Shape::HalfSpace { normal, .. } => normal,
            _ => Vector3::zeros(),
        };
        vec3(slf.py(), &v)
    }

    /// Offset along the normal, m.
    #[getter]
    fn offset(slf: PyRef<'_, Self>) -> f64 {
        match slf.as_super().inner {
            Shape::HalfSpace { offset, .. } => offset,
            _ => 0.0,
        }
    }
}

/// The convex hull of `points` (k, 3), m; they must span a volume.
#[pyclass(name = "ConvexHull", module = "diffik.collision", extends = PyShape, frozen)]
pub struct PyConvexHull;

#[pymethods]
impl PyConvexHull {
    #[new]
    fn new(py: Python<'_>, points: &Bound<'_, PyAny>) -> PyResult<PyClassInitializer<Self>> {
        let a = f64_array(points, "points")?;
        let shape = shape_of(&a);
        if shape.len() != 2 || shape[1] != 3 {
            return Err(raise(
                py,
                "ShapeError",
                format!("expected points of shape (k, 3), got shape {}", shape_str(&shape)),
            ));
        }
        let pts: Vec<Vector3<f64>> = slice(&a)?.chunks_exact(3).map(|p| Vector3::new(p[0], p[1], p[2])).collect();
        let hull = py.detach(|| Shape::convex_hull(&pts));
        Ok(PyClassInitializer::from(base(py, hull)?).add_subclass(PyConvexHull))
    }

    /// The hull's vertices (m, 3), m.
    #[getter]
    fn vertices<'py>(slf: PyRef<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<f64> = match &slf.as_super().inner {
            Shape::ConvexHull(h) => h.vertices().iter().flat_map(|p| [p.x, p.y, p.z]).collect(),
            _ => Vec::new(),
        };
        let n = v.len() / 3;
        to_numpy(slf.py(), &[n, 3], v)
    }
}

/// The Python object of a shape: an instance of its subclass (Sphere, Capsule, ...).
pub(super) fn to_python(py: Python<'_>, shape: &Shape) -> PyResult<Py<PyAny>> {
    let init = PyClassInitializer::from(PyShape { inner: shape.clone() });
    Ok(match shape {
        Shape::Sphere { .. } => Py::new(py, init.add_subclass(PySphere))?.into_any(),
        Shape::Capsule { .. } => Py::new(py, init.add_subclass(PyCapsule))?.into_any(),
        Shape::Box { .. } => Py::new(py, init.add_subclass(PyBox))?.into_any(),
        Shape::HalfSpace { .. } => Py::new(py, init.add_subclass(PyHalfSpace))?.into_any(),
        Shape::ConvexHull(_) => Py::new(py, init.add_subclass(PyConvexHull))?.into_any(),
    })
}
