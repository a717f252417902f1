//! What a solve returns: the configuration, whether it reaches the target,
//! why the search stopped, and what it cost.

use std::time::Duration;

/// Why a solve stopped. Only [`IkStatus::Converged`] is a success; the
/// others say why the last attempt ended once no restart was left.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IkStatus {
    /// The errors are within the tolerances.
    Converged,
    /// The last attempt used up `max_iterations`.
    MaxIterations,
    /// The last attempt's step became shorter than `step_tolerance` away from
    /// the target: a local minimum, a joint limit, or an unreachable target.
    Stalled,
    /// `max_time` ran out.
    Timeout,
    /// Collision-free IK: no attempt succeeded, and the configuration nearest
    /// the target found (the result's `q`) has a pair closer than
    /// `min_distance` plus [`BLOCKED_BAND`](super::BLOCKED_BAND): in
    /// collision, or held against it by a collision constraint.
    Collision,
}

impl IkStatus {
    /// Every status, in declaration order.
    pub const ALL: [IkStatus; 5] =
        [Self::Converged, Self::MaxIterations, Self::Stalled, Self::Timeout, Self::Collision];

    /// Snake-case name, as in Python: "converged", "max_iterations", "stalled", "timeout", "collision".
    pub fn name(&self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::MaxIterations => "max_iterations",
            Self::Stalled => "stalled",
            Self::Timeout => "timeout",
            Self::Collision => "collision",
        }
    }

    /// True for [`IkStatus::Converged`].
    pub fn is_success(&self) -> bool {
        matches!(self, Self::Converged)
    }
}

impl std::fmt::Display for IkStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The outcome of one IK solve.
#[derive(Debug, Clone, PartialEq)]
pub struct IkResult {
    /// The solution, or when not converged the configuration with the
    /// smallest weighted error found; always within the joint limits, with
    /// continuous joints wrapped to `[-pi, pi]`. `nq` values, rad or m.
    pub q: Vec<f64>,
    /// `status == Converged`.
    pub success: bool,
    /// Why the solve stopped.
    pub status: IkStatus,
    /// Norm of the selected position error components at `q` (m).
    pub position_error: f64,
    /// Norm of the selected rotation error components at `q` (rad); the
    /// rotation angle to the target when all three are selected.
    pub rotation_error: f64,
    /// Iterations over all attempts.
    pub iterations: usize,
    /// Attempts after the first.
    pub restarts: usize,
    /// Wall time of the solve.
    pub elapsed: Duration,
    /// With an [`IkObjective`](super::IkObjective) other than the first: the
    /// other distinct solutions found, best first by the objective
    /// (`nq` values each). Empty otherwise.
    pub alternatives: Vec<Vec<f64>>,
}
