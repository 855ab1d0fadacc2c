//! The metrics of one planned step, measured the same way for every backend.

use planner_api::kinematics::JointTrajectory;
pub use planner_api::metrics::curve_integrals;

/// Largest joint rate (rad/s).
pub fn max_joint_speed(joints: &JointTrajectory) -> f64 {
    joints.max_rate_rad_s()
}
