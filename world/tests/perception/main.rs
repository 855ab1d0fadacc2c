//! Perception judged against the truth: the synthetic camera's scenes (closed-form boxes,
//! floors, rooms, flying pixels, the legs in view) and the shared real frames with their
//! stated floors and PCL's output. One test binary, one module per subject.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

mod common;
mod crop;
mod d415_pavement;
mod depth_image;
mod drops;
mod floor_acceptance;
mod flying_pixels;
mod independent_truth;
mod pcd_formats;
mod plane_prior;
mod recycle;
mod region;
mod rooms;
mod self_filter;
mod synth_truth;
mod synthetic_accuracy;
mod thesis_tables;
