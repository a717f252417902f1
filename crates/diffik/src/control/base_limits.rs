//! Position limits of a floating base, a hard limit of the QP controller
//! with [`super::QpLimit::Position`]: the translations of a free-flyer or
//! planar joint given finite limits ([`crate::Model::with_joint_limits`]) stay
//! within them. Its velocity is a body twist, so the translation rates are
//! `p_dot = R v_lin` (`R` the base's rotation; a planar joint's `R(yaw)` on
//! `(vx, vy)`), and each finite limit is a row on `v`,
//!
//! ```text
//!  R_k . v_lin <= gain (upper_k - p_k) / dt,   -R_k . v_lin <= gain (p_k - lower_k) / dt
//! ```
//!
//! the same fraction `gain` of the distance per step as the one-value
//! joints' bounds (first order in `dt`). A floating base without limits
//! adds no row.

use nalgebra::{DMatrix, Vector3};

use crate::model::JointKind;
use crate::spatial::Quaternion;
use crate::Model;

/// One bounded translation: its entry of `q`, the base joint's entries in
/// `q` and `v`, the axis (0, 1, 2), the limit and its side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BaseBound {
    /// The entry of `q` (reported as the active constraint's index).
    pub q_entry: usize,
    at_q: usize,
    at_v: usize,
    axis: usize,
    limit: f64,
    upper: bool,
    planar: bool,
}

/// Every finite translation limit of the model's free-flyer and planar joints.
pub(crate) fn base_bounds(model: &Model) -> Vec<BaseBound> {
    let (lower, upper) = (model.lower(), model.upper());
    let mut out = Vec::new();
    for (j, joint) in model.joints().iter().enumerate() {
        if joint.mimic.is_some() {
            continue;
        }
        let (Some(a), Some(b)) = (model.idx_q(j), model.idx_v(j)) else { continue };
        let axes = match joint.kind {
            JointKind::FreeFlyer => 3,
            JointKind::Planar => 2,
            _ => continue,
        };
        for axis in 0..axes {
            for (limit, is_upper) in [(upper[a + axis], true), (lower[a + axis], false)] {
                if limit.is_finite() {
                    out.push(BaseBound {
                        q_entry: a + axis,
                        at_q: a,
                        at_v: b,
                        axis,
                        limit,
                        upper: is_upper,
                        planar: joint.kind == JointKind::Planar,
                    });
                }
            }
        }
    }
    out
}

/// Fills row `row` of `c` and `d` for `bound` at `q`.
pub(crate) fn fill_base_row(
    bound: &BaseBound,
    q: &[f64],
    gain: f64,
    dt: f64,
    c: &mut DMatrix<f64>,
    d: &mut [f64],
    row: usize,
) {
    let a = bound.at_q;
    // the row of R mapping the body's linear velocity to the world rate of this translation
    let r: Vector3<f64> = if bound.planar {
        let (s, co) = q[a + 2].sin_cos();
        if bound.axis == 0 {
            Vector3::new(co, -s, 0.0)
        } else {
            Vector3::new(s, co, 0.0)
        }
    } else {
        let quat = Quaternion::from_array([q[a + 3], q[a + 4], q[a + 5], q[a + 6]]);
        let m = quat.to_matrix();
        Vector3::new(m[(bound.axis, 0)], m[(bound.axis, 1)], m[(bound.axis, 2)])
    };
    let p = q[a + bound.axis];
    let sign = if bound.upper { 1.0 } else { -1.0 };
    c.row_mut(row).fill(0.0);
    let columns = if bound.planar { 2 } else { 3 };
    for k in 0..columns {
        c[(row, bound.at_v + k)] = sign * r[k];
    }
    let room = if bound.upper { bound.limit - p } else { p - bound.limit };
    d[row] = gain * room / dt;
}
