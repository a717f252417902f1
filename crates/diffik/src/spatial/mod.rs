//! Rigid-body maths: SE(3), SO(3), quaternions, Euler sets, twists,
//! wrenches, the adjoint and exp/log maps.
//!
//! Conventions: twists and wrenches are linear first, `[v; w]` and `[f; m]`;
//! quaternions are `(x, y, z, w)`; angles are radians.

mod euler;
mod exp_se3;
mod motion;
mod orientation_error;
mod pose_check;
mod quaternion;
mod se3;
mod series;
mod so3;

pub use euler::{
    euler_rate_matrix, euler_rate_matrix_inverse, euler_to_matrix, matrix_to_euler, rot_x, rot_y, rot_z,
    EulerConvention, GIMBAL_LOCK_TOLERANCE,
};
pub use exp_se3::{exp_se3, log_se3};
pub use motion::{Twist, Wrench};
pub use orientation_error::{orientation_error, orientation_error_unchecked, ErrorAxes, OrientationErrorKind};
pub use pose_check::{check_pose, pose_from_row_major, POSE_ROTATION_TOLERANCE};
pub use quaternion::{quaternion_error, Quaternion};
pub use se3::{rpy_matrix, SE3};
pub use so3::{
    angle_between, axis_angle, exp_so3, hat, is_rotation, log_so3, orthonormalize, rodrigues, rotation_error, vee,
    ROTATION_TOLERANCE,
};
