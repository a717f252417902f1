//! The task of a solve: the pose error the solvers drive to zero (position
//! difference and the SO(3) log of the rotation difference, never a
//! difference of Euler angles), rotated to the task axes, masked and
//! weighted, with its Jacobian and the convergence tests.

use nalgebra::{Matrix3, Matrix6xX, Vector3, Vector6};

use super::options::{IkOptions, TaskAxes};
use crate::spatial::{hat, rotation_error, SE3};

/// The six-vector `dx = x "-" x0` of the notes, in base axes: `[p_d - p;
/// log(R_d R^T)]` (m, rad). The rotation part `w` satisfies
/// `exp(w) R = R_d`, so it pairs with the angular rows of the world Jacobian.
pub fn pose_error(current: &SE3, target: &SE3) -> Vector6<f64> {
    let p = target.translation - current.translation;
    let w = rotation_error(&current.rotation, &target.rotation);
    Vector6::new(p.x, p.y, p.z, w.x, w.y, w.z)
}

/// See [`Task::near`].
const NEAR_FACTOR: f64 = 100.0;

/// The error at one configuration, as the solvers see it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Evaluation {
    /// `sqrt(W) A dx`: rotated to the task axes (`A`), weighted.
    pub e: Vector6<f64>,
    /// `e^T e / 2`, the energy that LM lowers and the best attempt minimises.
    pub energy: f64,
    /// Norm of the selected, unweighted position components (m).
    pub position_error: f64,
    /// Norm of the selected, unweighted rotation components (rad).
    pub rotation_error: f64,
    /// The rotation error `log(R_d R^T)` in base axes (rad).
    pub phi: Vector3<f64>,
    /// Collision-free IK: the smallest pair distance less `min_distance` (m;
    /// negative in collision); infinite without a collision model.
    pub clearance: f64,
}

impl Evaluation {
    /// How far (m) the closest pair is inside `min_distance`; 0 when clear.
    #[inline]
    pub fn violation(&self) -> f64 {
        (-self.clearance).max(0.0)
    }
}

/// Target, axes, weights and tolerances of one solve.
#[derive(Debug, Clone)]
pub(crate) struct Task {
    pub target: SE3,
    /// `R_d^T` when the components are in the target's axes.
    axes: Option<Matrix3<f64>>,
    sqrt_w: [f64; 6],
    /// Components with a weight > 0.
    pub selected: [bool; 6],
    /// Number of selected components.
    pub active: usize,
    position_tolerance: f64,
    rotation_tolerance: f64,
    /// Whether the angular rows use the exact derivative of the log error
    /// (when the rotation components are not all selected with one weight).
    exact_rotation: bool,
}

impl Task {
    /// `target` must already be checked (finite, a rotation).
    pub fn new(target: SE3, options: &IkOptions) -> Self {
        let axes = match options.axes {
            TaskAxes::Base => None,
            TaskAxes::Target => Some(target.rotation.transpose()),
        };
        let sqrt_w = options.weights.map(f64::sqrt);
        let selected = options.weights.map(|w| w > 0.0);
        Self {
            target,
            axes,
            sqrt_w,
            selected,
            active: selected.iter().filter(|s| **s).count(),
            position_tolerance: options.position_tolerance,
            rotation_tolerance: options.rotation_tolerance,
            exact_rotation: {
                let w = &options.weights;
                w[3] != w[4] || w[4] != w[5]
            },
        }
    }

    #[inline]
    pub fn evaluate(&self, pose: &SE3) -> Evaluation {
        let mut p = self.target.translation - pose.translation;
        let phi = rotation_error(&pose.rotation, &self.target.rotation);
        let mut w = phi;
        if let Some(a) = &self.axes {
            p = a * p;
            w = a * w;
        }
        let raw = [p.x, p.y, p.z, w.x, w.y, w.z];
        let mut e = Vector6::zeros();
        let (mut pos2, mut rot2) = (0.0, 0.0);
        for i in 0..6 {
            e[i] = self.sqrt_w[i] * raw[i];
            if self.selected[i] {
                if i < 3 {
                    pos2 += raw[i] * raw[i];
                } else {
                    rot2 += raw[i] * raw[i];
                }
            }
        }
        let position_error = if pos2.is_finite() {
            pos2.sqrt()
        } else {
            // Squares beyond the range of f64: the norm, scaled (targets ~1e200 m away).
            let mask = [self.selected[0], self.selected[1], self.selected[2]];
            scaled_norm(&[p.x, p.y, p.z], &mask)
        };
        Evaluation {
            e,
            energy: 0.5 * e.norm_squared(),
            position_error,
            rotation_error: rot2.sqrt(),
            phi,
            clearance: f64::INFINITY,
        }
    }

    /// Within [`NEAR_FACTOR`] times the tolerances: close enough that a
    /// slow (near-singular) convergence is worth following to the end.
    #[inline]
    pub fn near(&self, ev: &Evaluation) -> bool {
        ev.position_error <= NEAR_FACTOR * self.position_tolerance
            && ev.rotation_error <= NEAR_FACTOR * self.rotation_tolerance
    }

    #[inline]
    pub fn converged(&self, ev: &Evaluation) -> bool {
        ev.position_error <= self.position_tolerance && ev.rotation_error <= self.rotation_tolerance
    }

    /// Whether [`Task::scale_jacobian`] is the identity: base axes, unit
    /// weights (the defaults), so the step's Jacobian is the world one.
    #[inline]
    pub fn unscaled(&self) -> bool {
        self.axes.is_none() && !self.exact_rotation && self.sqrt_w == [1.0; 6]
    }

    /// `out = sqrt(W) A J'`, the Jacobian of `-e` at the evaluation `ev`.
    ///
    /// `J'` is the world Jacobian, with its angular rows multiplied by the
    /// inverse right Jacobian of SO(3) at the error `phi` when the rotation
    /// components are masked or unequally weighted: then the solution can
    /// keep a large rotation error (a free tool roll), where `d phi / dt =
    /// -J_r^-1(phi) omega` differs from `-omega`. With all three selected
    /// alike the solution has `phi = 0`, where the two agree, and the cheaper
    /// `J` is used.
    #[inline]
    pub fn scale_jacobian(&self, j: &Matrix6xX<f64>, ev: &Evaluation, out: &mut Matrix6xX<f64>) {
        if self.axes.is_none() && !self.exact_rotation {
            if self.unscaled() {
                out.copy_from(j);
                return;
            }
            // Base axes and the plain J: only the weights, row by row.
            for (src, dst) in j.as_slice().chunks_exact(6).zip(out.as_mut_slice().chunks_exact_mut(6)) {
                for ((d, s), w) in dst.iter_mut().zip(src).zip(&self.sqrt_w) {
                    *d = w * s;
                }
            }
            return;
        }
        let correction = self.exact_rotation.then(|| right_jacobian_inverse(&ev.phi));
        for (src, mut dst) in j.column_iter().zip(out.column_iter_mut()) {
            let mut v = Vector3::new(src[0], src[1], src[2]);
            let mut w = Vector3::new(src[3], src[4], src[5]);
            if let Some(c) = &correction {
                w = c * w;
            }
            if let Some(a) = &self.axes {
                v = a * v;
                w = a * w;
            }
            let raw = [v.x, v.y, v.z, w.x, w.y, w.z];
            for i in 0..6 {
                dst[i] = self.sqrt_w[i] * raw[i];
            }
        }
    }
}

/// Norm of the selected components without overflow: `m |x / m|`, `m = max |x_i|`.
fn scaled_norm(x: &[f64; 3], selected: &[bool; 3]) -> f64 {
    let m = x.iter().zip(selected).filter(|(_, s)| **s).fold(0.0_f64, |m, (v, _)| m.max(v.abs()));
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * x.iter().zip(selected).filter(|(_, s)| **s).map(|(v, _)| (v / m).powi(2)).sum::<f64>().sqrt()
}

/// The inverse right Jacobian of SO(3), `J_r^-1(phi) = I + [phi]/2 +
/// (1/t^2 - cot(t/2) / (2 t)) [phi]^2` with `t = |phi|` (Sola, Deray &
/// Atchuthan, "A micro Lie theory for state estimation in robotics", 2018,
/// eq. 144; the coefficient written with `cot(t/2) = (1 + cos t) / sin t`,
/// which stays finite up to `t = pi`), with its series `1/12 + t^2/720`
/// near 0.
pub(crate) fn right_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = phi.norm_squared();
    let t = t2.sqrt();
    let c = if t < 1e-4 {
        1.0 / 12.0 + t2 / 720.0
    } else {
        let half = 0.5 * t;
        1.0 / t2 - half.cos() / (2.0 * t * half.sin())
    };
    let k = hat(phi);
    Matrix3::identity() + k * 0.5 + k * k * c
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;
    use crate::spatial::exp_so3;

    #[test]
    fn right_jacobian_inverse_is_the_derivative_of_the_log() {
        // phi(t) = log(E exp(-[w] t)): d phi / dt at 0 = -J_r^-1(phi) w.
        let w = Vector3::new(0.3, -0.7, 0.2);
        for phi in [Vector3::new(1e-6, 2e-6, -1e-6), Vector3::new(0.4, -0.2, 0.9), Vector3::new(2.0, 1.0, -1.5)] {
            let e = exp_so3(&phi);
            let h = 1e-6;
            let plus = crate::spatial::log_so3(&(e * exp_so3(&(-w * h))));
            let minus = crate::spatial::log_so3(&(e * exp_so3(&(w * h))));
            let fd = (plus - minus) / (2.0 * h);
            let analytic = -right_jacobian_inverse(&phi) * w;
            assert!((fd - analytic).amax() < 1e-7, "{phi}: {fd} vs {analytic}");
        }
    }
}
