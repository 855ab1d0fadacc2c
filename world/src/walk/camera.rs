//! The walk's camera: the course rendered from the true pelvis (its legs in view with
//! `[memory] legs`), seen through the walker's [`View`] as the node sees its frames, fused
//! into the terrain memory where the walk's odometry (the true pose plus its drift) puts
//! the pelvis.

use gait::legs::leg_solids;
use gait::view::{Legs, View};
use perception::FootholdAnalysis;
use perception::memory::Odometry;
use planner_api::kinematics::LegPose;
use robot::config::Config;

use crate::Scenario;

/// Where the camera is: the true pelvis, and where the walk's odometry believes it is.
#[derive(Debug, Clone, Copy)]
pub(super) struct Pose {
    /// The true pelvis's world y (m).
    pub pelvis_y_m: f64,
    /// The hip's height above its double-support height (m).
    pub rise_m: f64,
    /// The walk's time (s).
    pub now_s: f64,
    /// The odometry's error along y (m) and in heading (rad).
    pub drift: (f64, f64),
}

/// The camera's frame at `pose`, seen by `view`: with `[memory] legs` and the legs'
/// `poses` known, the legs are rendered in view and the self-filter removes them first.
pub(super) fn see(
    view: &mut View,
    config: &Config,
    scenario: &Scenario,
    pose: Pose,
    poses: Option<&[LegPose; 2]>,
) -> Result<FootholdAnalysis, perception::PerceptionError> {
    let legs_in_view = poses.filter(|_| config.memory.enabled && config.memory.legs);
    let solids = legs_in_view.map_or_else(Vec::new, |p| leg_solids(&config.exo, &config.memory, p).to_vec());
    let render = scenario.render_from_with(pose.pelvis_y_m, pose.rise_m, pose.now_s, &solids);
    view.see(
        &render.cloud,
        legs_in_view.map(|poses| Legs {
            poses,
            pelvis_y_m: pose.pelvis_y_m,
        }),
        Some(Odometry {
            pelvis_y_m: pose.pelvis_y_m + pose.drift.0,
            yaw_rad: pose.drift.1,
            t_s: pose.now_s,
        }),
        config.pipeline(),
        &config.memory,
    )
}
