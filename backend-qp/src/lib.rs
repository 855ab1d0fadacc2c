//! The swing height as a Bezier curve in time, constrained above the enlarged obstacle
//! and optimised for smoothness as a convex QP solved by Clarabel, as a
//! `planner_api::SwingPlanner`.
//!
//! It depends only on `planner-api`; it knows nothing of perception, other backends or
//! LCM.
