//! Exponential coordinates of rigid motions: exp and log on SE(3) for
//! twists in `[v; w]` order.
//!
//! `exp_se3(xi)` is the pose reached after one second of the constant body
//! twist `xi` (equivalently, of the constant twist `xi` given in the start
//! frame at its origin): rotation `exp_so3(w)`, translation `V(w) v` with
//! `V = I + (1 - cos t)/t^2 S(w) + (t - sin t)/t^3 S(w)^2`, `t = |w|`.

use nalgebra::{Matrix3, Vector3};

use super::motion::Twist;
use super::se3::SE3;
use super::series::{inverse_jacobian_coefficient, one_minus_cos_over_sq, t_minus_sin_over_cube};
use super::so3::{exp_so3, hat, log_so3};

/// The rigid transform `exp(xi)` of a twist (m, rad). Accurate for every
/// rotation angle, including 0 and pi.
pub fn exp_se3(xi: &Twist) -> SE3 {
    let t = xi.angular.norm();
    let k = hat(&xi.angular);
    let v = Matrix3::identity() + k * one_minus_cos_over_sq(t) + k * k * t_minus_sin_over_cube(t);
    SE3::new(exp_so3(&xi.angular), v * xi.linear)
}

/// The twist `xi` with `exp_se3(xi) = pose`, rotation angle `|w|` in
/// `[0, pi]`. Precondition: `pose.rotation` is a rotation (not checked). At
/// an angle of exactly pi the rotation part may come out as `w` or `-w`.
pub fn log_se3(pose: &SE3) -> Twist {
    let w = log_so3(&pose.rotation);
    Twist::new(inverse_left_jacobian(&w) * pose.translation, w)
}

/// `V(w)^-1 = I - S(w)/2 + (1 - (t/2) cot(t/2))/t^2 S(w)^2`, finite for `t < 2 pi`.
fn inverse_left_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let k = hat(w);
    Matrix3::identity() - k * 0.5 + k * k * inverse_jacobian_coefficient(w.norm())
}
