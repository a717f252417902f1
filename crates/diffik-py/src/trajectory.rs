//! `diffik.Trajectory`: Cartesian paths timed in seconds, sampled at one or
//! many times.

use diffik::control::{Path, TimeScaling, Timed, Trajectory, Waypoints};
use nalgebra::Vector3;
use pyo3::prelude::*;

use crate::convert::{f64_array, shape_of, slice, to_numpy, zeros};
use crate::errors::{raise, IntoPyResult};
use crate::model::pose_from_numpy;

/// A straight line or a circle followed with a trapezoidal or quintic profile, or
/// straight segments through via points.
#[pyclass(name = "Trajectory", module = "diffik", frozen)]
pub struct PyTrajectory {
    inner: Inner,
}

enum Inner {
    One(Trajectory),
    Through(Waypoints),
}

fn three(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector3<f64>> {
    let a = f64_array(obj, what)?;
    match (shape_of(&a).as_slice(), slice(&a)?) {
        ([3], &[x, y, z]) => Ok(Vector3::new(x, y, z)),
        _ => Err(raise(obj.py(), "ShapeError", format!("expected {what} of shape (3,)"))),
    }
}

fn timing(
    py: Python<'_>,
    duration: Option<f64>,
    v_max: Option<f64>,
    a_max: Option<f64>,
    w_max: Option<f64>,
    alpha_max: Option<f64>,
) -> PyResult<TimeScaling> {
    match (duration, v_max, a_max) {
        (Some(duration), None, None) if w_max.is_none() && alpha_max.is_none() => Ok(TimeScaling::Quintic { duration }),
        (None, Some(v_max), Some(a_max)) => Ok(TimeScaling::Trapezoidal {
            v_max,
            a_max,
            w_max: w_max.unwrap_or(f64::MAX),
            alpha_max: alpha_max.unwrap_or(f64::MAX),
        }),
        _ => Err(raise(
            py,
            "InvalidParameterError",
            "give either duration= (a quintic profile) or v_max= and a_max= (a trapezoid; w_max= and alpha_max= \
             bound the rotation too), not both"
                .into(),
        )),
    }
}

impl PyTrajectory {
    pub(crate) fn timed(&self) -> &dyn Timed {
        match &self.inner {
            Inner::One(t) => t,
            Inner::Through(w) => w,
        }
    }

    /// A copy an MPC can keep as its reference.
    pub(crate) fn shared(&self) -> std::sync::Arc<dyn Timed + Send> {
        match &self.inner {
            Inner::One(t) => std::sync::Arc::new(*t),
            Inner::Through(w) => std::sync::Arc::new(w.clone()),
        }
    }
}

#[pymethods]
impl PyTrajectory {
    /// A straight line from pose `start` to pose `end` (both (4, 4), base frame), the
    /// orientation by slerp.
    #[staticmethod]
    #[pyo3(signature = (start, end, *, duration=None, v_max=None, a_max=None, w_max=None, alpha_max=None))]
    #[allow(clippy::too_many_arguments)]
    fn line(
        py: Python<'_>,
        start: &Bound<'_, PyAny>,
        end: &Bound<'_, PyAny>,
        duration: Option<f64>,
        v_max: Option<f64>,
        a_max: Option<f64>,
        w_max: Option<f64>,
        alpha_max: Option<f64>,
    ) -> PyResult<Self> {
        let path = Path::Line { start: pose_from_numpy(start, "start")?, end: pose_from_numpy(end, "end")? };
        let timing = timing(py, duration, v_max, a_max, w_max, alpha_max)?;
        Ok(Self { inner: Inner::One(Trajectory::new(path, timing).py(py)?) })
    }

    /// An arc from pose `start` about the axis through `center` (3,) along `axis` (3,),
    /// through `angle` rad (default a full turn), at the start's orientation.
    #[staticmethod]
    #[pyo3(signature = (start, center, axis, angle=std::f64::consts::TAU, *, duration=None, v_max=None, a_max=None))]
    #[allow(clippy::too_many_arguments)]
    fn circle(
        py: Python<'_>,
        start: &Bound<'_, PyAny>,
        center: &Bound<'_, PyAny>,
        axis: &Bound<'_, PyAny>,
        angle: f64,
        duration: Option<f64>,
        v_max: Option<f64>,
        a_max: Option<f64>,
    ) -> PyResult<Self> {
        let path = Path::Circle {
            start: pose_from_numpy(start, "start")?,
            center: three(center, "center")?,
            axis: three(axis, "axis")?,
            angle,
        };
        let timing = timing(py, duration, v_max, a_max, None, None)?;
        Ok(Self { inner: Inner::One(Trajectory::new(path, timing).py(py)?) })
    }

    /// Straight segments through `poses` (K, 4, 4), K >= 2, the orientation by slerp on
    /// each; every segment is timed on its own (a quintic of `duration` s, or a trapezoid),
    /// so the tool comes to rest at each via point.
    #[staticmethod]
    #[pyo3(signature = (poses, *, duration=None, v_max=None, a_max=None, w_max=None, alpha_max=None))]
    #[allow(clippy::too_many_arguments)]
    fn waypoints(
        py: Python<'_>,
        poses: &Bound<'_, PyAny>,
        duration: Option<f64>,
        v_max: Option<f64>,
        a_max: Option<f64>,
        w_max: Option<f64>,
        alpha_max: Option<f64>,
    ) -> PyResult<Self> {
        let a = f64_array(poses, "poses")?;
        let shape = shape_of(&a);
        let k = match shape.as_slice() {
            [k, 4, 4] => *k,
            _ => return Err(raise(py, "ShapeError", "expected poses of shape (K, 4, 4)".into())),
        };
        let v = slice(&a)?;
        let list = (0..k)
            .map(|i| diffik::spatial::pose_from_row_major(&v[16 * i..16 * i + 16], "poses").py(py))
            .collect::<PyResult<Vec<_>>>()?;
        let timing = timing(py, duration, v_max, a_max, w_max, alpha_max)?;
        Ok(Self { inner: Inner::Through(Waypoints::new(&list, timing).py(py)?) })
    }

    /// Time from start to end, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.timed().duration()
    }

    /// (pose, twist, acceleration) at `t`: a number gives (4, 4), (6,), (6,); an array
    /// (K,) gives (K, 4, 4), (K, 6), (K, 6). Twists are [v; w] in base axes.
    fn sample<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        // numpy.ndim: 0 for a number (ascontiguousarray would make it (1,))
        let scalar = py.import("numpy")?.call_method1("ndim", (t,))?.extract::<usize>()? == 0;
        let a = f64_array(t, "t")?;
        let shape = if scalar { vec![] } else { shape_of(&a) };
        let times = slice(&a)?;
        if shape.len() > 1 {
            return Err(raise(py, "ShapeError", "expected t as a number or of shape (K,)".into()));
        }
        let k = times.len();
        let (mut poses, mut twists, mut accs) = (zeros(16 * k)?, zeros(6 * k)?, zeros(6 * k)?);
        for (i, &ti) in times.iter().enumerate() {
            let s = self.timed().sample(ti).py(py)?;
            s.pose.write_row_major(&mut poses[16 * i..16 * i + 16]);
            twists[6 * i..6 * i + 6].copy_from_slice(s.twist.as_slice());
            accs[6 * i..6 * i + 6].copy_from_slice(s.acceleration.as_slice());
        }
        let (ps, vs): (Vec<usize>, Vec<usize>) =
            if shape.is_empty() { (vec![4, 4], vec![6]) } else { (vec![k, 4, 4], vec![k, 6]) };
        Ok((to_numpy(py, &ps, poses)?, to_numpy(py, &vs, twists)?, to_numpy(py, &vs, accs)?))
    }

    fn __repr__(&self) -> String {
        let kind = match &self.inner {
            Inner::One(t) => match t.path() {
                Path::Line { .. } => "line".to_string(),
                Path::Circle { .. } => "circle".to_string(),
            },
            Inner::Through(w) => format!("{} segments through via points", w.segments().len()),
        };
        format!("Trajectory({kind}, duration={:.6} s)", self.timed().duration())
    }
}
