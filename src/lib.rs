//! exoplan, the composition root: the configuration file, and (as the other crates grow)
//! the backend registry, the pipeline from a depth cloud to joint trajectories, the LCM
//! processes and the study harness. It is the only crate that knows every backend.

pub mod config;
pub mod pipeline;
pub mod plots;
pub mod registry;
pub mod report;
pub mod study;
