//! The simulated world exoplan is proven in, and what studies it: scenario and course
//! files ([`scenario`]), the synthetic depth camera ([`synth`]), the ground-truth referee
//! ([`referee`]), the walk of a course in simulated time ([`walk`]), the world of a
//! closed-loop walk over LCM ([`sim`]), the comparative study of backends ([`study`]) and
//! the plots of all of them ([`plots`]).
//!
//! It builds on the crates of the robot (`gait`, `robot`, `perception`, `controller`);
//! nothing that runs on the robot depends on it.

pub mod courses;
pub mod plots;
pub mod referee;
pub mod scenario;
pub mod sim;
pub mod study;
pub mod synth;
pub mod walk;

pub use scenario::{Scenario, Walker};
