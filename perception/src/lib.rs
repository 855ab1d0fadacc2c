//! Perception for exoplan: from a depth cloud in the camera frame to the ground plane,
//! the robot frame, the obstacles and the best foothold per track (thesis §2.3).
//!
//! Stages: [`io`] (PCD, PLY) → [`VoxelGrid`] (PCL semantics, 2.5 cm) → [`fit_ground`]
//! (RANSAC as PCL, 3000 iterations, 2 cm) → [`RobotFrame`] → [`obstacles`] (clusters) →
//! [`tracks`] (scores, footholds, verdicts), composed by [`analyze`] into a
//! [`FootholdAnalysis`] with stage timings.
//!
//! It depends only on `planner-api` (for height profiles and parameters); it knows
//! nothing of planners, LCM, the CLI or the simulated world (the synthetic camera and the
//! scenarios live in the `world` crate).

mod analysis;
mod capsule;
mod cell_index;
mod cloud;
mod frame;
mod ground;
pub mod io;
pub mod memory;
pub mod obstacles;
pub mod self_filter;
pub mod tracks;
mod voxel;

pub use analysis::{
    DEFAULT_MIN_VOXEL_DENSITY, FootholdAnalysis, FrameStream, PerceptionSettings, StageTimings, analyze,
    analyze_from,
};
pub use capsule::{Capsule, Cone, SeenCapsule};
pub use cloud::{FrameConvention, PointCloud};
pub use frame::{RobotFrame, Split, along_ray_to_floor};
pub use ground::{
    GroundPlane, GroundSettings, PlanePrior, fit_ground, fit_ground_from, fit_standing_floor,
    fit_standing_floor_from,
};
pub use obstacles::Obstacle;
pub use tracks::{MinDistance, Track, Verdict};
pub use voxel::{CellCrop, RangeFilter, Voxel, VoxelGrid};

/// What can go wrong in perception.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PerceptionError {
    /// A stage got too few points.
    #[error("{stage}: {found} points, need at least {needed}")]
    TooFewPoints {
        /// The stage.
        stage: &'static str,
        /// Points it got.
        found: usize,
        /// Points it needs.
        needed: usize,
    },
    /// No ground plane.
    #[error("no ground plane: {reason}")]
    NoPlane {
        /// Why.
        reason: String,
    },
    /// A setting is out of range.
    #[error(transparent)]
    Setting(#[from] planner_api::SettingError),
    /// A file could not be read.
    #[error(transparent)]
    Load(#[from] io::LoadError),
    /// Parameters or profiles.
    #[error(transparent)]
    Plan(#[from] planner_api::PlanError),
}
