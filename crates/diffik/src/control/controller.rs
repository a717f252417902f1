//! The notes' controllers, one struct with a [`Law`]: resolved rate
//! (open loop), closed-loop IK (CLIK) and Jacobian transpose. Each step is
//! `desired pose -> error -> J# -> joint rates`, with the velocity limits met
//! by one uniform scale (the tip keeps its direction), and the null-space
//! objectives added through `I - J^+ J`. Nothing is allocated per step.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector6};

use super::inverse::Inverse;
use super::nullspace::{NullspaceTask, Objectives};
use super::result::{ControlResult, ControlStatus, Controller};
use super::task::{check_gain, select_rows, FrameTask, TaskMask};
use crate::error::{check_finite, readable, short, Error, Result};
use crate::linalg::{LinalgWorkspace, DEFAULT_RCOND};
use crate::model::FrameId;
use crate::spatial::{OrientationErrorKind, SE3};
use crate::{Data, Model};

/// Default error gain `K` of CLIK and the transpose law (1/s): the error
/// decays as `exp(-K t)`; keep `K dt` well below 1.
pub const DEFAULT_GAIN: f64 = 10.0;

/// How a controller turns the task into joint rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// `q_dot = J# x_dot_d`: open loop; the Euler-integrated pose drifts.
    ResolvedRate,
    /// `q_dot = J# (x_dot_d + K e)`: the error is fed back and decays.
    Clik,
    /// `q_dot = alpha J^T (x_dot_d + K e)`; `alpha` fixed, or (`None`) the
    /// step that best matches the commanded velocity along `J^T v`:
    /// `alpha = (v . J J^T v) / |J J^T v|^2`.
    Transpose {
        /// A fixed step, or `None` for the rule above.
        alpha: Option<f64>,
    },
}

impl Law {
    /// "resolved_rate", "clik" or "transpose".
    pub fn name(&self) -> &'static str {
        match self {
            Self::ResolvedRate => "resolved_rate",
            Self::Clik => "clik",
            Self::Transpose { .. } => "transpose",
        }
    }
}

/// Everything a controller is built with, validated once by
/// [`CartesianController::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOptions {
    /// The controlled frame; `None` is the model's tip.
    pub frame: Option<FrameId>,
    /// `J#` (ignored by the transpose law).
    pub inverse: Inverse,
    /// The controlled components.
    pub mask: TaskMask,
    /// `K` per component (1/s; ignored by resolved rate).
    pub gain: [f64; 6],
    /// Orientation error measure.
    pub error: OrientationErrorKind,
    /// Joint speed limits (rad/s or m/s, n values, each > 0, may be inf);
    /// `None` takes the model's.
    pub velocity_limits: Option<Vec<f64>>,
    /// Secondary objectives in the null space of the task.
    pub nullspace: Vec<NullspaceTask>,
}

impl Default for ControlOptions {
    fn default() -> Self {
        Self {
            frame: None,
            inverse: Inverse::default(),
            mask: TaskMask::default(),
            gain: [DEFAULT_GAIN; 6],
            error: OrientationErrorKind::AxisAngle,
            velocity_limits: None,
            nullspace: Vec::new(),
        }
    }
}

/// Checks `limits` (n values, each > 0; inf is no limit).
pub(crate) fn check_velocity_limits(limits: &[f64], nv: usize) -> Result<()> {
    check_rate_limits("velocity_limits", "rad/s or m/s", limits, nv)
}

/// Checks per-joint limits called `name` in messages (`unit` their unit): n
/// values, each > 0 (inf is no limit). The velocity and acceleration limits.
pub fn check_rate_limits(name: &str, unit: &str, limits: &[f64], nv: usize) -> Result<()> {
    if limits.len() != nv {
        return Err(Error::SizeMismatch {
            what: format!("{} (one per joint)", name.replace('_', " ")),
            expected: nv,
            got: limits.len(),
        });
    }
    match limits.iter().find(|v| v.is_nan() || **v <= 0.0) {
        Some(v) => {
            Err(Error::invalid(name, format!("each limit must be > 0 ({unit}; inf for none), got {}", readable(*v))))
        }
        None => Ok(()),
    }
}

/// Refuses a model without joints, and one whose joints are not all
/// one-value joints: the resolved-rate, CLIK, transpose and priority
/// controllers and the MPC take serial layouts (`q[i]`, `v[i]` joint `i`'s)
/// only; the QP controller ([`check_has_velocities`]) takes any model.
pub fn check_has_joints(model: &Model) -> Result<()> {
    check_has_velocities(model)?;
    model.require_one_value_joints(
        "this controller (ResolvedRate, CLIK, JacobianTranspose, TaskPriority, MPC; the QP controller drives whole \
         robots)",
    )
}

/// Refuses a model without joints: a controller has no rate to give it.
/// Any layout is taken (floating bases, mimic and ball joints): the rates
/// are the velocity `v` (`nv`).
pub fn check_has_velocities(model: &Model) -> Result<()> {
    if model.nv() == 0 {
        return Err(Error::invalid(
            "model",
            format!(
                "'{}' has no joints, so a controller has nothing to move; load a chain with movable joints",
                short(model.name())
            ),
        ));
    }
    Ok(())
}

/// A resolved-rate, CLIK or transpose controller for one frame.
#[derive(Debug, Clone)]
pub struct CartesianController {
    model: Arc<Model>,
    law: Law,
    inverse: Inverse,
    task: FrameTask,
    velocity_limits: Vec<f64>,
    objectives: Objectives,
    data: Data,
    ws: LinalgWorkspace,
    j6: Matrix6xX<f64>,
    js: DMatrix<f64>,
    vs: DVector<f64>,
    z: DVector<f64>,
    zp: DVector<f64>,
    ones: Vec<f64>,
    result: ControlResult,
}

impl CartesianController {
    /// A controller of `law` for `model` with `options` (all checked here).
    /// The target starts at the frame's neutral pose; set it with
    /// [`Controller::set_target`] or pass it to [`Controller::solve`].
    pub fn new(model: Arc<Model>, law: Law, options: ControlOptions) -> Result<Self> {
        let n = model.nv();
        check_has_joints(&model)?;
        let frame = match options.frame {
            Some(f) => f,
            None => model.default_frame()?,
        };
        model.frame(frame)?;
        options.inverse.check(n)?;
        let mut gain = options.gain;
        check_gain(&gain)?;
        if law == Law::ResolvedRate {
            gain = [0.0; 6];
        }
        if let Law::Transpose { alpha: Some(a) } = law {
            if !(a.is_finite() && a > 0.0) {
                return Err(Error::invalid("alpha", format!("the transpose step must be > 0, got {}", readable(a))));
            }
        }
        let velocity_limits = options.velocity_limits.unwrap_or_else(|| model.velocity_limit());
        check_velocity_limits(&velocity_limits, n)?;
        let m = options.mask.rows();
        let mut data = model.data();
        let target = model.fk_frame(&mut data, &model.neutral(), frame)?;
        let task =
            FrameTask { frame, target, target_twist: Vector6::zeros(), gain, error: options.error, mask: options.mask };
        let objectives = Objectives::new(&model, options.nullspace, m)?;
        Ok(Self {
            law,
            inverse: options.inverse,
            task,
            velocity_limits,
            objectives,
            data,
            ws: LinalgWorkspace::new(m, n),
            j6: Matrix6xX::zeros(n),
            js: DMatrix::zeros(m, n),
            vs: DVector::zeros(m),
            z: DVector::zeros(n),
            zp: DVector::zeros(n),
            ones: vec![1.0; 6],
            result: ControlResult::new(n),
            model,
        })
    }

    /// The law.
    pub fn law(&self) -> Law {
        self.law
    }

    /// The frame task (target, gains, mask).
    pub fn task(&self) -> &FrameTask {
        &self.task
    }

    /// The inverse in use.
    pub fn inverse(&self) -> &Inverse {
        &self.inverse
    }

    fn transpose_rates(&mut self, alpha: Option<f64>) {
        // q_dot = alpha J^T v
        let q_dot = &mut self.result.q_dot;
        self.js.tr_mul_to(&self.vs, q_dot);
        let alpha = match alpha {
            Some(a) => a,
            None => {
                // J J^T v = J q_dot (with q_dot = J^T v); alpha = v.(JJ^T v) / |JJ^T v|^2
                let (mut num, mut den) = (0.0, 0.0);
                for r in 0..self.js.nrows() {
                    let jj = self.js.row(r).dot(&q_dot.transpose());
                    num += self.vs[r] * jj;
                    den += jj * jj;
                }
                if den > 0.0 && num.is_finite() && den.is_finite() {
                    num / den
                } else {
                    0.0
                }
            }
        };
        *q_dot *= alpha;
    }
}

impl Controller for CartesianController {
    fn model(&self) -> &Model {
        &self.model
    }

    fn set_target(&mut self, pose: SE3, twist: Vector6<f64>) {
        self.task.target = pose;
        self.task.target_twist = twist;
    }

    fn compute(&mut self, q: &[f64], dt: f64, analyse: bool) -> Result<&ControlResult> {
        super::result::check_dt(dt)?;
        check_finite("target twist", self.task.target_twist.as_slice())?;
        let state = self.task.evaluate(&self.model, &mut self.data, q, &mut self.j6)?;
        select_rows(&self.task.mask, &self.j6, &state.velocity, &mut self.js, &mut self.vs);
        let damping = match self.law {
            Law::Transpose { alpha } => {
                self.transpose_rates(alpha);
                0.0
            }
            _ => self.inverse.apply(&mut self.ws, &self.js, &mut self.vs, dt, &self.ones, &mut self.result.q_dot)?,
        };
        if !self.objectives.is_empty() {
            self.objectives.direction(&self.model, &self.data, q, &self.j6, &self.task.mask.0, &mut self.z)?;
            self.ws.project_nullspace(&self.js, &self.z, DEFAULT_RCOND, &mut self.zp)?;
            self.result.q_dot += &self.zp;
        }
        let r = &mut self.result;
        r.scale = super::result::velocity_scale(&r.q_dot, &self.velocity_limits);
        if r.scale < 1.0 {
            r.q_dot *= r.scale;
            // rounding of the product may pass a limit by one ulp: clamp to it
            for (v, l) in r.q_dot.iter_mut().zip(&self.velocity_limits) {
                *v = v.clamp(-l, *l);
            }
        }
        r.status = if r.scale < 1.0 { ControlStatus::Scaled } else { ControlStatus::Ok };
        r.pose = state.pose;
        r.error = state.error;
        r.damping = damping;
        r.active.clear();
        if analyse {
            self.ws.svd(&self.js)?;
            r.set_singular_values(self.ws.singular_values(), self.js.nrows());
        }
        Ok(&self.result)
    }
}
