//! `diffik.control.NullspaceTask`: the secondary objectives a controller
//! follows in the null space of its task.

use diffik::control::NullspaceTask;
use diffik::Model;
use nalgebra::Vector3;
use pyo3::prelude::*;

use crate::convert::{f64_array, shape_of, slice};
use crate::errors::raise;

/// A secondary objective for the null space of a controller's task.
#[pyclass(name = "NullspaceTask", module = "diffik.control", frozen)]
#[derive(Clone)]
pub struct PyNullspaceTask {
    kind: NullKind,
}

#[derive(Clone)]
enum NullKind {
    Posture(Vec<f64>, f64),
    JointLimits(f64),
    Manipulability(f64),
    AvoidPoint { frame: String, point: Vector3<f64>, obstacle: Vector3<f64>, influence: f64, gain: f64 },
}

pub(crate) fn three(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector3<f64>> {
    let a = f64_array(obj, what)?;
    match (shape_of(&a).as_slice(), slice(&a)?) {
        ([3], &[x, y, z]) => Ok(Vector3::new(x, y, z)),
        _ => Err(raise(obj.py(), "ShapeError", format!("expected {what} of shape (3,)"))),
    }
}

#[pymethods]
impl PyNullspaceTask {
    /// `z = -gain (q - q_ref)`: return to a rest posture `q_ref` (n,), the name `PostureTask` uses;
    /// `q_rest=` (its old name) is taken with a DeprecationWarning.
    #[staticmethod]
    #[pyo3(signature = (q_ref=None, gain=1.0, *, q_rest=None))]
    fn posture(
        py: Python<'_>,
        q_ref: Option<&Bound<'_, PyAny>>,
        gain: f64,
        q_rest: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let q = match (q_ref, q_rest) {
            (Some(q), None) => q,
            (None, Some(q)) => {
                let category = py.get_type::<pyo3::exceptions::PyDeprecationWarning>();
                PyErr::warn(
                    py,
                    &category,
                    c"NullspaceTask.posture(q_rest=...) is now NullspaceTask.posture(q_ref=...), the name PostureTask \
                      uses; q_rest will be removed",
                    1,
                )?;
                q
            }
            (Some(_), Some(_)) => {
                return Err(raise(
                    py,
                    "InvalidParameterError",
                    "give the rest posture once, as q_ref (q_rest is its old name)".into(),
                ))
            }
            (None, None) => {
                return Err(raise(
                    py,
                    "InvalidParameterError",
                    "NullspaceTask.posture needs q_ref, the rest posture (n,)".into(),
                ))
            }
        };
        Ok(Self { kind: NullKind::Posture(slice(&f64_array(q, "q_ref")?)?.to_vec(), gain) })
    }

    /// Away from the joint limits (Liegeois' cost); joints without limits are left alone.
    #[staticmethod]
    #[pyo3(signature = (gain=1.0))]
    fn joint_limits(gain: f64) -> Self {
        Self { kind: NullKind::JointLimits(gain) }
    }

    /// Ascent of the manipulability of the task rows (analytic gradient).
    #[staticmethod]
    #[pyo3(signature = (gain=1.0))]
    fn manipulability(gain: f64) -> Self {
        Self { kind: NullKind::Manipulability(gain) }
    }

    /// Pushes `point` (3,), fixed on `frame` (its axes, m), away from `obstacle` (3,, base
    /// frame, m) while closer than `influence` (m).
    #[staticmethod]
    #[pyo3(signature = (frame, obstacle, point=None, influence=0.2, gain=1.0))]
    fn avoid_point(
        frame: String,
        obstacle: &Bound<'_, PyAny>,
        point: Option<&Bound<'_, PyAny>>,
        influence: f64,
        gain: f64,
    ) -> PyResult<Self> {
        let point = match point {
            Some(p) => three(p, "point")?,
            None => Vector3::zeros(),
        };
        Ok(Self {
            kind: NullKind::AvoidPoint { frame, point, obstacle: three(obstacle, "obstacle")?, influence, gain },
        })
    }

    fn __repr__(&self) -> String {
        match &self.kind {
            NullKind::Posture(_, g) => format!("NullspaceTask.posture(gain={g})"),
            NullKind::JointLimits(g) => format!("NullspaceTask.joint_limits(gain={g})"),
            NullKind::Manipulability(g) => format!("NullspaceTask.manipulability(gain={g})"),
            NullKind::AvoidPoint { frame, influence, gain, .. } => {
                format!("NullspaceTask.avoid_point('{frame}', influence={influence}, gain={gain})")
            }
        }
    }
}

impl PyNullspaceTask {
    pub(crate) fn resolve(&self, model: &Model) -> diffik::Result<NullspaceTask> {
        Ok(match &self.kind {
            NullKind::Posture(q, g) => NullspaceTask::Posture { q_rest: q.clone(), gain: *g },
            NullKind::JointLimits(g) => NullspaceTask::JointLimits { gain: *g },
            NullKind::Manipulability(g) => NullspaceTask::Manipulability { gain: *g },
            NullKind::AvoidPoint { frame, point, obstacle, influence, gain } => NullspaceTask::AvoidPoint {
                frame: model.frame_id(frame)?,
                point: *point,
                obstacle: *obstacle,
                influence: *influence,
                gain: *gain,
            },
        })
    }
}
