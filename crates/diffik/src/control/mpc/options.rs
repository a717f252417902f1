//! What an MPC is built with ([`MpcOptions`], [`MpcSolver`]) and what it
//! gives back besides the step's result ([`MpcPlan`], [`MpcQp`]).

use nalgebra::{DMatrix, DVector, Vector3};

use super::super::collision_limit::CollisionLimit;
use super::super::limits::QpLimit;
use super::super::qp_tasks::QpTask;
use super::super::task::FrameTask;
use crate::error::Result;
use crate::Model;

/// Default number of steps of the horizon.
pub const DEFAULT_HORIZON: usize = 20;
/// Default step of the horizon (s).
pub const DEFAULT_MPC_DT: f64 = 0.01;
/// Most steps a horizon may have.
pub const MAX_HORIZON: usize = 200;
/// A cap of [`MpcOptions::max_iterations`] that keeps a step of the Panda
/// at horizon 20 within 1 ms (docs/benchmarks.md, "MPC step time per
/// scenario"): the real-time setting.
pub const REAL_TIME_MAX_ITERATIONS: usize = 8;
/// Largest [`MpcOptions::max_iterations`].
pub const MAX_ITERATIONS_CAP: usize = 1000;

/// How the MPC solves its QP each step (both solve the same problem).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MpcSolver {
    /// [`MpcSolver::Dense`] for horizons shorter than [`BANDED_FROM`]
    /// steps, [`MpcSolver::Banded`] from there: whichever is faster (the
    /// crossover measured on the Panda, docs/control.md). The default.
    #[default]
    Auto,
    /// The predicted configurations as variables and the band interior-point
    /// solver: a step costs `O(N)`. A step it cannot solve falls back to the
    /// dense solver (and its elastic mode).
    Banded,
    /// The condensed problem (rates as variables) on the dense active-set
    /// solver: linearised along the shifted plan but solved from a cold
    /// start (no warm start of the active set), exact active sets, a step
    /// costs `O(N^3)`.
    Dense,
}

/// The horizon from which [`MpcSolver::Auto`] takes the band solver.
pub const BANDED_FROM: usize = 8;

/// Everything an [`MpcController`] is built with.
#[derive(Debug, Clone)]
pub struct MpcOptions {
    /// Steps `N` of the horizon (>= 1).
    pub horizon: usize,
    /// Step of the horizon (s); the controller should be stepped at this period.
    pub dt: f64,
    /// Soft tasks, one level (at least one [`QpTask::Frame`]; the first one
    /// follows the target). Their gains and feedforward are not used: the
    /// horizon does the error correction.
    pub tasks: Vec<QpTask>,
    /// Hard limits: [`QpLimit::Position`] (its gain unused: the predicted
    /// positions themselves are bounded), velocity and acceleration.
    pub limits: Vec<QpLimit>,
    /// Weight of `|u_k|^2` ((rad/s)^-2 relative to m^2 of tip error); > 0.
    pub input_cost: f64,
    /// Weight of `|u_k - u_{k-1}|^2`; >= 0.
    pub rate_cost: f64,
    /// Weight of the tasks at the last step, relative to the others; > 0.
    pub terminal_weight: f64,
    /// Weight of `(influence - d)^2` (m^-2, relative to m^2 of tip error)
    /// for each pair of the collision limit within its influence distance,
    /// at every predicted configuration; >= 0, 0 (the default) for none.
    /// It makes the plan move away from an obstacle as soon as the horizon
    /// sees it coming, not only when a hard row binds at the safety distance.
    pub clearance_cost: f64,
    /// QPs per control step: 1 is real-time iteration, more re-linearise (SQP).
    pub iterations: usize,
    /// Most interior-point iterations of the band solver a control step
    /// may take over all its QPs (1 to [`MAX_ITERATIONS_CAP`]; `None`, the
    /// default: each QP up to the solver's own limit, then the dense
    /// fallback): the bound on a step's time. A step that reaches it applies
    /// the solver's last iterate (the first step of a plan that moves
    /// toward the solution, and the next step's start) clamped into the
    /// first step's box — position limits with the braking bound, speed
    /// and acceleration limits — and reports
    /// [`ControlStatus::IterationLimit`](super::super::ControlStatus); no
    /// dense fallback is tried after it. The dense solver (horizons below
    /// [`BANDED_FROM`], or [`MpcSolver::Dense`]) is not counted.
    /// [`REAL_TIME_MAX_ITERATIONS`] is the real-time setting.
    pub max_iterations: Option<usize>,
    /// Collision avoidance (hard rows at every predicted configuration).
    pub collision: Option<CollisionLimit>,
    /// The QP formulation and solver.
    pub solver: MpcSolver,
}

impl MpcOptions {
    /// The tip follows the target (cost 1 on every component), a light
    /// posture cost toward the neutral pose (1e-6: the costs are on
    /// positions here, so a posture cost competes with the tip's), input
    /// cost 1e-5 (an error decay of about `1/sqrt(1e-5) = 300/s` without
    /// limits), rate cost 1e-6, terminal weight 10, the
    /// model's position and velocity limits, horizon 20 steps of 10 ms.
    pub fn defaults(model: &Model) -> Result<Self> {
        let neutral = model.neutral();
        let target = model.fk(&mut model.data(), &neutral)?;
        Ok(Self {
            horizon: DEFAULT_HORIZON,
            dt: DEFAULT_MPC_DT,
            tasks: vec![
                QpTask::Frame { task: FrameTask::new(model.tip(), target, 1.0), cost: [1.0; 6] },
                QpTask::Posture { q_ref: neutral, cost: 1e-6, gain: 1.0 },
            ],
            limits: QpLimit::defaults(model),
            input_cost: 1e-5,
            rate_cost: 1e-6,
            terminal_weight: 10.0,
            clearance_cost: 0.0,
            iterations: 1,
            max_iterations: None,
            collision: None,
            solver: MpcSolver::Auto,
        })
    }
}

/// The plan of the last step: `q_0 .. q_N`, `u_0 .. u_{N-1}` and the
/// controlled frame's predicted positions (forward kinematics at each `q_k`).
#[derive(Debug, Clone, PartialEq)]
pub struct MpcPlan {
    /// Step of the horizon (s).
    pub dt: f64,
    /// Joints.
    pub nv: usize,
    /// `(N + 1) x n`, row-major; `q_0` is the measured configuration.
    pub q: Vec<f64>,
    /// `N x n`, row-major.
    pub u: Vec<f64>,
    /// `N + 1` positions of the first frame task's frame (m, base frame).
    pub tip: Vec<Vector3<f64>>,
}

/// The last step's QP in the band formulation, as dense matrices, for
/// checking it with another solver: the variables are the predicted
/// configurations `z = (q_1, .., q_N)` (`N n`, row-major by step), and the
/// problem is `minimise 1/2 z^T h z + g^T z` subject to `lower <= a z <=
/// upper` (entries may be infinite); `solution` is the band solver's `z`.
#[derive(Debug, Clone)]
pub struct MpcQp {
    pub h: DMatrix<f64>,
    pub g: DVector<f64>,
    pub a: DMatrix<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub solution: Vec<f64>,
}
