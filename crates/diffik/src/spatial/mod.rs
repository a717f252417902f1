//! Rigid-body maths: SE(3), SO(3), quaternions, Euler sets, twists,
//! wrenches, the adjoint and exp/log maps.
//!
//! Conventions: twists and wrenches are linear first, `[v; w]` and `[f; m]`.

mod euler;
mod se3;

pub use euler::{
    euler_rate_matrix, euler_rate_matrix_inverse, euler_to_matrix, matrix_to_euler, rot_x, rot_y, rot_z,
    EulerConvention, GIMBAL_LOCK_TOLERANCE,
};
pub use se3::{rpy_matrix, SE3};
