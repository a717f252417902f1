//! What every controller answers with, and the [`Controller`] trait that
//! [`track`](super::track), the batches and the bindings drive: one result
//! type for the notes' controllers, the QP and the MPC.

use nalgebra::{DVector, Vector6};

use crate::error::{readable, Error, Result};
use crate::spatial::SE3;
use crate::Model;

/// How a control step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControlStatus {
    /// The rates were computed and meet every limit unchanged.
    #[default]
    Ok,
    /// The rates were scaled down uniformly to meet the velocity limits
    /// ([`ControlResult::scale`] < 1): the tip keeps its direction, slower.
    Scaled,
    /// The hard constraints could not all be met. Position and speed limits
    /// are kept; what gave way is listed in [`ControlResult::active`]: an
    /// acceleration limit (a joint already moving faster than it can stop,
    /// or collision rows that cannot be met within it), or, in the QP, the
    /// collision rows themselves (broken least by the elastic solve, where
    /// they conflict with the position and speed limits); in the MPC, the
    /// plan's rows or a start in collision it leaves through the one-step QP.
    /// A QP's fixed frames are kept in every status: where their equalities
    /// conflict with the joint limits, the limits give way (the position
    /// limits first, listed with the fixed frames as
    /// [`ConstraintKind::FixedFrame`]).
    Infeasible,
    /// The solver stopped at its iteration limit. The rates still keep the
    /// position, speed and acceleration limits (the QP: its last iterate
    /// when that meets every bound and collision row, else the elastic
    /// solve's, else the rates nearest zero within the bounds; the MPC: its
    /// first step is boxed by those limits in every status, and at its
    /// `max_iterations` cap the rates are the first step of the solver's
    /// last iterate, boxed so).
    IterationLimit,
}

impl ControlStatus {
    /// "ok", "scaled", "infeasible" or "iteration_limit".
    pub fn name(&self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Scaled => "scaled",
            Self::Infeasible => "infeasible",
            Self::IterationLimit => "iteration_limit",
        }
    }
}

/// One constraint that holds with equality at the answer (QP controllers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ActiveConstraint {
    /// What kind of limit.
    pub kind: ConstraintKind,
    /// What it concerns: the entry of `v` of a joint limit (the joint's
    /// index on a serial arm), the collision pair, the fixed frame, the
    /// support polygon's edge, or the entry of `q` of a base's limit.
    pub index: usize,
}

/// The limits a QP controller keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstraintKind {
    /// A joint position limit (as a rate bound over the step).
    PositionLower,
    /// A joint position limit from above.
    PositionUpper,
    /// A joint speed limit.
    Velocity,
    /// A joint acceleration limit (from the previous step's rates).
    Acceleration,
    /// A velocity damper between a collision pair.
    Collision,
    /// A fixed frame (its index among the fixed frames) whose equalities
    /// conflicted with the other hard limits: it was kept, they gave way.
    FixedFrame,
    /// An edge of the support polygon holding the centre of mass back.
    SupportPolygon,
    /// A position limit of a floating base's translation (its entry of `q`).
    BasePosition,
}

impl ConstraintKind {
    /// Short name for messages and Python.
    pub fn name(&self) -> &'static str {
        match self {
            Self::PositionLower => "position_lower",
            Self::PositionUpper => "position_upper",
            Self::Velocity => "velocity",
            Self::Acceleration => "acceleration",
            Self::Collision => "collision",
            Self::FixedFrame => "fixed_frame",
            Self::SupportPolygon => "support_polygon",
            Self::BasePosition => "base_position",
        }
    }
}

/// The answer of one control step.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlResult {
    /// Joint rates to apply (nv; rad/s or m/s): the velocity `v` of each
    /// joint (a free-flyer's `[v; w]` of its body in its own axes); move `q`
    /// with `Model::integrate(q, dt q_dot)`.
    pub q_dot: DVector<f64>,
    /// The frame's pose at `q`.
    pub pose: SE3,
    /// `e = [p_d - p; e_o]` at `q` (m; rad for axis-angle), base axes.
    pub error: Vector6<f64>,
    /// Smallest singular value of the rows the task controls (its mask; for
    /// the QP and the MPC the first frame task's components of non-zero
    /// cost), 0 when they are rank-deficient.
    pub sigma_min: f64,
    /// `sqrt(det(J J^T))` of the task rows (Yoshikawa).
    pub manipulability: f64,
    /// The uniform factor (0, 1] the resolved-rate, CLIK, transpose and
    /// priority controllers applied to meet the velocity limits; always 1
    /// for the QP and the MPC, whose speed limits are bounds per joint (see
    /// `active` for the joints at theirs).
    pub scale: f64,
    /// Damping `lambda` (0 when undamped): the inverse's; for the QP the
    /// square root of the weight of `|q_dot|^2` it used this step (its
    /// `damping`, raised where a step would undo the last), for the MPC
    /// `sqrt(input_cost)`.
    pub damping: f64,
    /// How the step ended.
    pub status: ControlStatus,
    /// Constraints active at the answer (QP controllers; empty otherwise).
    pub active: Vec<ActiveConstraint>,
}

impl ControlResult {
    /// A zero result for `n` joints (room for the active set reserved).
    pub fn new(n: usize) -> Self {
        Self {
            q_dot: DVector::zeros(n),
            pose: SE3::identity(),
            error: Vector6::zeros(),
            sigma_min: 0.0,
            manipulability: 0.0,
            scale: 1.0,
            damping: 0.0,
            status: ControlStatus::Ok,
            active: Vec::with_capacity(4 * n),
        }
    }

    /// `|p_d - p|` (m).
    pub fn position_error(&self) -> f64 {
        self.error.fixed_rows::<3>(0).norm()
    }

    /// `|e_o|` (rad for axis-angle).
    pub fn orientation_error(&self) -> f64 {
        self.error.fixed_rows::<3>(3).norm()
    }

    /// Fills `sigma_min` and `manipulability` from the singular values of
    /// an `rows x n` task Jacobian.
    pub(crate) fn set_singular_values(&mut self, sigma: &DVector<f64>, rows: usize) {
        let full = sigma.len() == rows;
        self.sigma_min = if full { sigma.iter().copied().fold(f64::INFINITY, f64::min) } else { 0.0 };
        self.manipulability = if full { sigma.iter().product() } else { 0.0 };
    }
}

/// A controller stepped at a fixed period: built once, then given a target
/// and the measured `q` each step. Implemented by the resolved-rate, CLIK
/// and transpose controllers, the QP controller and the MPC.
pub trait Controller: Send {
    /// The robot.
    fn model(&self) -> &Model;
    /// Sets the target pose (base frame) and twist `[v; w]` (m/s, rad/s,
    /// base axes) of the controlled frame; the caller checks the pose.
    fn set_target(&mut self, pose: SE3, twist: Vector6<f64>);
    /// One step at `q` with period `dt` (s). With `analyse`, also the
    /// singular values (`sigma_min`, `manipulability`); without, those two
    /// keep their last values.
    fn compute(&mut self, q: &[f64], dt: f64, analyse: bool) -> Result<&ControlResult>;

    /// The full result of one step.
    fn solve(&mut self, q: &[f64], dt: f64) -> Result<&ControlResult> {
        self.compute(q, dt, true)
    }

    /// The joint rates of one step, without the singular values.
    fn step(&mut self, q: &[f64], dt: f64) -> Result<&DVector<f64>> {
        Ok(&self.compute(q, dt, false)?.q_dot)
    }
}

/// Checks the control period.
pub(crate) fn check_dt(dt: f64) -> Result<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid("dt", format!("the control period must be finite and > 0 (s), got {}", readable(dt))))
    }
}

/// The largest `s` in (0, 1] with `|s q_dot_i| <= limit_i` for every joint.
pub(crate) fn velocity_scale(q_dot: &DVector<f64>, limits: &[f64]) -> f64 {
    let mut scale: f64 = 1.0;
    for (v, l) in q_dot.iter().zip(limits) {
        let a = v.abs();
        if a * scale > *l {
            scale = l / a;
        }
    }
    scale
}
