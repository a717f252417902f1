//! Jacobian-transpose iteration: gradient descent on `E = e^T e / 2`.
//!
//! `dq = alpha J^T e` with `alpha = <e, J J^T e> / |J J^T e|^2`, the step
//! that minimises the linearised error along the gradient (Buss & Kim).
//! No matrix is inverted, so it is cheap per step but converges linearly.

use nalgebra::{DVector, Matrix6xX, Vector6};

/// The transpose step; zero when the gradient vanishes (a stationary point).
#[inline]
pub(crate) fn transpose_step(j: &Matrix6xX<f64>, e: &Vector6<f64>, dq: &mut DVector<f64>) {
    dq.gemv_tr(1.0, j, e, 0.0);
    let mut jg = Vector6::zeros();
    jg.gemv(1.0, j, dq, 0.0);
    let den = jg.norm_squared();
    let alpha = if den > 0.0 { e.dot(&jg) / den } else { 0.0 };
    *dq *= alpha;
}
