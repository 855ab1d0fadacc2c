//! exoplan, the composition root: the configuration file, the backend registry, the
//! pipeline from a depth cloud to joint trajectories, the LCM processes (planner node,
//! joint PID controller, camera, simulated world) and the study harness. It is the only crate that knows
//! every backend.

pub mod camera;
pub mod cli;
pub mod config;
pub mod messages;
pub mod node;
pub mod pid;
pub mod pipeline;
pub mod plots;
pub mod profile;
pub mod registry;
pub mod report;
pub mod sim;
pub mod study;
pub mod walk;

pub use registry::{Backend, Registry};
