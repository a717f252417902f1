//! Levenberg-Marquardt with error-scaled, adaptive damping.
//!
//! The step solves `(J^T J + lambda I) dq = J^T e` (J and e already scaled
//! by the weights), as `dq = J^T (J J^T + lambda I)^-1 e`, a 6 x 6 system
//! whatever the number of joints. The damping is
//! `lambda = mu * E + bias` with `E = e^T e / 2`: Sugihara's choice
//! `lambda = E + bias` (T. Sugihara, "Solvability-unconcerned inverse
//! kinematics by the Levenberg-Marquardt method", IEEE Transactions on
//! Robotics 27(5):984-991, 2011) makes steps short far from the target and
//! Gauss-Newton-fast near it; the factor `mu` is Marquardt's adaptation
//! (D. W. Marquardt, SIAM J. Appl. Math. 11(2), 1963): a step that lowers
//! `E` is accepted and `mu` shrinks, one that does not is rejected and `mu`
//! grows. The factors below were chosen on the Panda benchmark of
//! `examples/05_ik.rs` (iterations per solve, over a grid of factors).

use nalgebra::{DVector, Matrix6xX, Vector6};

use super::error::Task;
use super::normal::row_space_step;

/// `mu` after an accepted step.
pub(crate) const ACCEPT_FACTOR: f64 = 0.5;
/// `mu` after a rejected step.
pub(crate) const REJECT_FACTOR: f64 = 8.0;
/// Bounds of `mu`, so a long run of accepts or rejects cannot underflow or overflow it.
pub(crate) const MU_MIN: f64 = 1e-6;
pub(crate) const MU_MAX: f64 = 1e12;

/// The damped step for damping `lambda`.
#[inline]
pub(crate) fn lm_step(
    task: &Task,
    j: &Matrix6xX<f64>,
    e: &Vector6<f64>,
    lambda: f64,
    secondary: Option<&DVector<f64>>,
    dq: &mut DVector<f64>,
) {
    row_space_step(j, e, lambda, &task.selected, secondary, dq);
}
