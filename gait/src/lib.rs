//! The gait: from what perception saw and where the feet stand to the next safe step. What
//! the walk, the planner node, the simulated world and the joint controller's process
//! share: the pipeline ([`pipeline`]: a cloud to a gated step), the footstep policies and
//! the stance ([`footsteps`]), the choice of the next step with its typed answer
//! ([`choose`]), the measured legs ([`legs`]), the one rule for a landed step
//! ([`landing`]), what the walker sees frame after frame ([`view`]) and the `[gait]`
//! settings.
//!
//! It depends on `planner-api` and `perception`; it knows nothing of LCM, the simulator
//! or plotting.

pub mod choose;
pub mod footsteps;
pub mod landing;
pub mod legs;
pub mod pipeline;
pub mod settings;
mod status;
pub mod view;

pub use choose::{Chosen, FootstepOptions, NoStep, choose_step};
pub use footsteps::{Lookahead, Stance};
pub use pipeline::{GaitState, Settings, Step};
pub use settings::{DEFAULT_LOOKAHEAD_STEPS, GaitConfig, GaitSource, MAX_LOOKAHEAD_STEPS, Policy};
pub use status::StepStatus;
