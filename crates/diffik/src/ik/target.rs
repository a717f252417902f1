//! IK targets are poses checked like every other pose a user gives.

pub use crate::spatial::{
    check_pose as check_target, pose_from_row_major as target_from_row_major,
    POSE_ROTATION_TOLERANCE as TARGET_ROTATION_TOLERANCE,
};
