//! Secondary objectives for the null space of a task: each gives a joint
//! velocity `z` (the descent direction of a cost `H(q)`, or ascent of a
//! merit), which a controller projects through `I - J^+ J` so that the task
//! motion is unchanged: `q_dot = J# v + (I - J^+ J) z`. This is the notes'
//! "use the null-space freedom for something else", e.g. move the elbow
//! away from a collision or raise the manipulability.

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector3};

use crate::dense::cholesky::{cholesky_in_place, cholesky_solve};
use crate::error::{check_finite, readable, Error, Result};
use crate::jacobian::world_jacobian_derivative;
use crate::model::FrameId;
use crate::{Data, Model};

/// One secondary objective. Gains are in 1/s: `z` has the units of `q_dot`.
#[derive(Debug, Clone, PartialEq)]
pub enum NullspaceTask {
    /// `z = -gain (q - q_rest)`: a posture to return to (n values).
    Posture {
        /// The rest configuration.
        q_rest: Vec<f64>,
        /// 1/s.
        gain: f64,
    },
    /// `z = -gain dH/dq` with `H = 1/(2n) sum_i ((q_i - c_i) / (u_i - l_i))^2`
    /// (Liegeois), `c` the middle of the limits: away from the limits.
    /// Joints without finite limits are left alone.
    JointLimits {
        /// 1/s.
        gain: f64,
    },
    /// `z = gain dw/dq`: ascent of the manipulability `w = sqrt(det(J J^T))`
    /// of the task rows, with the analytic gradient
    /// `dw/dq_k = w trace(J^+ dJ/dq_k)`.
    Manipulability {
        /// Step per unit of gradient.
        gain: f64,
    },
    /// Keeps a point fixed on a link away from an obstacle point: while the
    /// distance `d = |p - o|` is below `influence`,
    /// `z = gain (influence - d) / influence J_p^T n`, `n = (p - o) / d`,
    /// which pushes the point straight away; zero beyond.
    AvoidPoint {
        /// The link (or any frame) the point is fixed to.
        frame: FrameId,
        /// The point, in the frame's axes relative to its origin (m).
        point: Vector3<f64>,
        /// The obstacle point, base frame (m).
        obstacle: Vector3<f64>,
        /// Distance within which the task acts (m, > 0).
        influence: f64,
        /// m/s per unit of `J_p^T n`.
        gain: f64,
    },
}

impl NullspaceTask {
    /// Checks the parameters against the model.
    pub fn check(&self, model: &Model) -> Result<()> {
        let gain_ok = |g: f64| {
            if g.is_finite() && g >= 0.0 {
                Ok(())
            } else {
                Err(Error::invalid("gain", format!("a null-space gain must be finite and >= 0, got {}", readable(g))))
            }
        };
        match self {
            Self::Posture { q_rest, gain } => {
                model.check_configuration(q_rest)?;
                gain_ok(*gain)
            }
            Self::JointLimits { gain } | Self::Manipulability { gain } => gain_ok(*gain),
            Self::AvoidPoint { frame, point, obstacle, influence, gain } => {
                model.frame(*frame)?;
                check_finite("point", point.as_slice())?;
                check_finite("obstacle", obstacle.as_slice())?;
                if !(influence.is_finite() && *influence > 0.0) {
                    return Err(Error::invalid("influence", format!("must be > 0 (m), got {}", readable(*influence))));
                }
                gain_ok(*gain)
            }
        }
    }
}

/// Buffers for [`Objectives::direction`]; sized once per controller.
#[derive(Debug, Clone)]
pub(crate) struct Objectives {
    tasks: Vec<NullspaceTask>,
    /// `dJ/dq_k` (6 x n), the `m x m` Gram matrix and `A^-1 J` (m x n).
    dj: Matrix6xX<f64>,
    gram: DMatrix<f64>,
    pinv_t: DMatrix<f64>,
    jp: nalgebra::Matrix3xX<f64>,
}

impl Objectives {
    pub fn new(model: &Model, tasks: Vec<NullspaceTask>, rows: usize) -> Result<Self> {
        for t in &tasks {
            t.check(model)?;
        }
        let n = model.nv();
        Ok(Self {
            tasks,
            dj: Matrix6xX::zeros(n),
            gram: DMatrix::zeros(rows, rows),
            pinv_t: DMatrix::zeros(rows, n),
            jp: nalgebra::Matrix3xX::zeros(n),
        })
    }

    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    /// The sum of every objective's `z` at `q` into `z`. `data` holds the
    /// joint poses at `q`; `j6` is the task frame's world Jacobian and `mask`
    /// its selected rows.
    pub fn direction(
        &mut self,
        model: &Model,
        data: &Data,
        q: &[f64],
        j6: &Matrix6xX<f64>,
        mask: &[bool; 6],
        z: &mut DVector<f64>,
    ) -> Result<()> {
        z.fill(0.0);
        for t in 0..self.tasks.len() {
            match &self.tasks[t] {
                NullspaceTask::Posture { q_rest, gain } => {
                    for i in 0..z.len() {
                        z[i] -= gain * (q[i] - q_rest[i]);
                    }
                }
                NullspaceTask::JointLimits { gain } => {
                    let n = z.len() as f64;
                    for (i, joint) in model.joints().iter().enumerate() {
                        let range = joint.upper - joint.lower;
                        if range.is_finite() && range > 0.0 {
                            let mid = 0.5 * (joint.upper + joint.lower);
                            z[i] -= gain * (q[i] - mid) / (n * range * range);
                        }
                    }
                }
                NullspaceTask::Manipulability { gain } => {
                    manipulability_gradient_into(j6, mask, &mut self.gram, &mut self.pinv_t, &mut self.dj, z, *gain)?;
                }
                NullspaceTask::AvoidPoint { frame, point, obstacle, influence, gain } => {
                    let p = model.frame_pose(data, *frame)?.transform_point(point);
                    let d_vec = p - obstacle;
                    let d = d_vec.norm();
                    if d < *influence && d > 0.0 {
                        model.point_jacobian_unchecked(data, *frame, &p, &mut self.jp);
                        let push = gain * (influence - d) / influence / d;
                        z.gemv_tr(push, &self.jp, &d_vec, 1.0);
                    }
                }
            }
        }
        Ok(())
    }
}

/// `out += scale dw/dq` (n) for the rows of the world Jacobian `j6`
/// selected by `mask` (m of them), `w = sqrt(det(J_s J_s^T))`; returns `w`.
/// Buffers: `gram` (m x m), `pinv_t` (m x n), `dj` (6 x n). Adds nothing and
/// returns 0 when `J_s J_s^T` is singular.
pub(crate) fn manipulability_gradient_into(
    j6: &Matrix6xX<f64>,
    mask: &[bool; 6],
    gram: &mut DMatrix<f64>,
    pinv_t: &mut DMatrix<f64>,
    dj: &mut Matrix6xX<f64>,
    out: &mut DVector<f64>,
    scale: f64,
) -> Result<f64> {
    let n = j6.ncols();
    let m = gram.nrows();
    // selected row indices, on the stack
    let mut sel = [0usize; 6];
    let mut count = 0;
    for (i, &on) in mask.iter().enumerate() {
        if on {
            sel[count] = i;
            count += 1;
        }
    }
    if count != m {
        return Err(Error::SizeMismatch { what: "selected task rows".into(), expected: m, got: count });
    }
    for a in 0..m {
        for b in 0..=a {
            let v = j6.row(sel[a]).dot(&j6.row(sel[b]));
            gram[(a, b)] = v;
            gram[(b, a)] = v;
        }
    }
    if !cholesky_in_place(gram) {
        return Ok(0.0);
    }
    let mut det = 1.0;
    for a in 0..m {
        det *= gram[(a, a)];
    }
    let w = det; // product of the Cholesky diagonal = sqrt(det(A))
                 // pinv_t = A^-1 J_s, column by column
    let mut col = [0.0; 6];
    for c in 0..n {
        for a in 0..m {
            col[a] = j6[(sel[a], c)];
        }
        cholesky_solve(gram, &mut col[..m]);
        for a in 0..m {
            pinv_t[(a, c)] = col[a];
        }
    }
    for k in 0..n {
        world_jacobian_derivative(j6, k, dj)?;
        let mut trace = 0.0;
        for a in 0..m {
            for c in 0..n {
                trace += pinv_t[(a, c)] * dj[(sel[a], c)];
            }
        }
        out[k] += scale * w * trace;
    }
    Ok(w)
}

/// The manipulability `w = sqrt(det(J_s J_s^T))` of the rows `mask` of
/// `frame`'s world Jacobian at `q`, and its gradient `dw/dq` (n), from the
/// analytic `dw/dq_k = w trace(J_s^+ dJ_s/dq_k)` (see
/// [`world_jacobian_derivative`]). The gradient is zero where `w = 0`, at
/// which `w` is not differentiable.
pub fn manipulability_gradient(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    frame: FrameId,
    mask: &super::TaskMask,
) -> Result<(f64, DVector<f64>)> {
    let j6 = model.frame_jacobian(data, q, frame, crate::Reference::World)?.clone();
    let (n, m) = (model.nv(), mask.rows());
    let mut out = DVector::zeros(n);
    let w = manipulability_gradient_into(
        &j6,
        &mask.0,
        &mut DMatrix::zeros(m, m),
        &mut DMatrix::zeros(m, n),
        &mut Matrix6xX::zeros(n),
        &mut out,
        1.0,
    )?;
    Ok((w, out))
}
