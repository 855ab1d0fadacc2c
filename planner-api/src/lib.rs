//! Shared vocabulary of exoplan: everything a swing planner backend, the perception
//! module and the composition root must agree on.
//!
//! - [`ExoParams`]: the user parameters (thesis §2.3.2, §2.4, §2.5), SI units, validated.
//! - [`HeightProfile`]: an obstacle's sagittal shape z = f(y) on a fixed y grid, and its
//!   enlargement f2 (thesis §2.4).
//! - [`SwingProblem`], [`SwingPlan`], [`PlanStatus`], [`PlanError`] and the
//!   [`SwingPlanner`] trait that every backend implements.
//! - Trajectory primitives ([`traj`]): MATLAB `cubicpolytraj` semantics and the shared
//!   swing timing (smoothstep y(t) with a lift-off delay).
//! - The referees ([`referee`]): the one clearance check every backend, test and study
//!   uses, and the stricter leg check after inverse kinematics.
//! - Leg kinematics ([`kinematics`]): hip trajectory, IK and FK of both legs (with the
//!   `level` or the thesis's `fixed` ankle), joint trajectories.
//! - The joint limits ([`JointLimits`]) shared by the planner's gates and the joint
//!   controller, and the gates themselves ([`safe_step`]): nothing becomes a
//!   [`safe_step::SafeStep`] that a leg, the floor or a joint limit would refuse.
//!
//! Frames: the robot frame of DESIGN.md — origin on the floor under the camera, x right,
//! y forward, z up. This crate only sees the sagittal (y, z) plane. It knows nothing of
//! point clouds, LCM or any particular backend.

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

mod error;
pub mod kinematics;
mod limits;
pub mod metrics;
mod params;
mod plan;
mod problem;
mod profile;
pub mod referee;
pub mod safe_step;
mod settings;
pub mod traj;

#[cfg(feature = "testing")]
pub mod testing;

pub use error::PlanError;
pub use limits::{JointLimits, LimitViolation};
pub use params::{ExoParams, MAX_LIFT_OFF_DELAY, check_lift_off_delay};
pub use plan::{PlanStats, PlanStatus, SwingPlan, SwingPlanner, SwingTrajectory};
pub use problem::{SwingProblem, SwingTiming};
pub use profile::{DEFAULT_BIN_M, HeightProfile, floor_i64};
pub use settings::{Checked, SettingError, Validate};
pub use traj::{SwingCurve, SwingState};

/// Result with this crate's error.
pub type Result<T, E = PlanError> = std::result::Result<T, E>;
