//! exoplan, the composition root: the backend registry (the only place that knows every
//! backend), the command line as a library ([`cli::main`]), the thesis-style reports and
//! the profile of the node's work. The rest lives in its own crates, re-exported here for
//! a lab's binary: the pipeline and the gait (`gait`), the processes that run on the robot
//! and the configuration file (`robot`), the simulated world, walks and studies
//! (`world`).

pub mod cli;
pub mod profile;
pub mod registry;
pub mod report;

pub use gait::pipeline;
pub use registry::{Backend, Registry};
pub use robot::{config, messages};
pub use {gait, perception, planner_api, robot, world};
