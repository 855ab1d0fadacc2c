//! The processes that run on the robot, and what they read: the configuration file
//! ([`config`]), the conversions between the pipeline's types and the LCM messages
//! ([`messages`]), the planner node ([`node`]), the joint controller process ([`pid`]) and
//! the camera ([`camera`]).
//!
//! It builds on `gait`, `perception`, `controller` and the LCM crates; it knows no
//! simulator, no study and no plotting, and no backend (a planner comes in as a
//! `dyn SwingPlanner`).

pub mod camera;
pub mod config;
pub mod messages;
pub mod node;
pub mod pid;
