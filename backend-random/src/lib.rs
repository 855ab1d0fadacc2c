//! The thesis's collision-free foot trajectory generator (algorithm 10): a randomized
//! search over the peak time and height of a cubic swing, as a `planner_api::SwingPlanner`.
//!
//! It depends only on `planner-api`; it knows nothing of perception, other backends or
//! LCM.
