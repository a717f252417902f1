//! Newton-Raphson, the loop of the lecture notes: `dq = J^+ dx`.

use nalgebra::{DVector, Matrix6xX, Vector6};

use super::error::Task;
use super::normal::{column_space_step, row_space_step};

/// The undamped step `J^+ e` of the scaled Jacobian `j`: through `J J^T`
/// when there are at least as many joints as selected task rows, else
/// through `J^T J` (least squares).
#[inline]
pub(crate) fn newton_step(
    task: &Task,
    j: &Matrix6xX<f64>,
    e: &Vector6<f64>,
    secondary: Option<&DVector<f64>>,
    dq: &mut DVector<f64>,
) {
    if j.ncols() >= task.active {
        row_space_step(j, e, 0.0, &task.selected, secondary, dq);
    } else {
        column_space_step(j, e, dq);
    }
}
