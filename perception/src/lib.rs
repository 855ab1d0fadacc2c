//! Perception for exoplan: from a depth cloud in the camera frame to the ground plane,
//! the robot frame, the obstacles and the best foothold per track (thesis §2.3), plus a
//! synthetic depth camera with ground truth.
//!
//! It depends only on `planner-api` (for height profiles and parameters); it knows
//! nothing of planners, LCM or the CLI.
