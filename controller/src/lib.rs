//! The joint controller of exoplan's legs, on its own for a motor-driver author: the
//! [`Plant`] trait a drive implements, [`SimulatedLegs`] (the default plant), the PID
//! [`Controller`] that follows an `exo.joint_trajectory_t` under the shared joint limits,
//! the `[pid]` settings and the checks a received trajectory must pass. It depends on the
//! message types and the planner's shared vocabulary only; the `exoplan pid` process that
//! runs it over LCM is in the CLI.

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

pub mod pid;
pub mod plant;
pub mod settings;
pub mod trajectory;

pub use pid::{Controller, Offer};
pub use plant::{JointState, Plant, SimulatedLegs};
pub use settings::PidConfig;
pub use trajectory::{admissible, check_trajectory};

/// Why a controller cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A setting out of its range, named.
    #[error(transparent)]
    Setting(#[from] planner_api::SettingError),
    /// The plant's joints are not joints the controller knows.
    #[error("{0}")]
    Plant(String),
}
