//! Leg kinematics of thesis §2.5, with DESIGN.md's corrections.
//!
//! Sagittal plane of the robot frame, points as `Vector2(y, z)`. The hip trajectory
//! ([`hip`]) runs from midway between the heels at lift-off to midway at touch-down and
//! dips by the piston-motion drop `s` (eq. 2.22–2.30) as it passes over the support heel.
//! IK ([`leg`]) places the knee ahead of the hip–foot line; the swing foot is held at 90°
//! to the shank (passive ankle), so the shank's virtual length to the centroid is
//! `L2' = √(L2² + (foot/2)²)`, which DESIGN.md says eq. 2.34 must use for the swing leg.
//!
//! Joint angles leave in the convention of exoskeleton controllers (torso upright):
//! hip flexion = thigh angle from the downward vertical, positive with the knee ahead of
//! the hip; knee flexion = 0 straight, positive bent. The thesis's θH, θK (eq. 2.31–2.32,
//! from the horizontal) convert as `hip = 90° − θH`, `knee = −θK`.

pub mod hip;
pub mod leg;
mod step;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

pub use hip::{HipTrajectory, piston_drop_m};
pub use leg::{LegGeometry, fk, ik_support, ik_swing, joint_angles};
pub use step::{JOINT_NAMES, JointTrajectory, StepKinematics, StepPose, solve_step};

/// Which leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The left leg (track at x < 0).
    Left,
    /// The right leg (track at x > 0).
    Right,
}

impl Side {
    /// The other leg.
    pub fn other(self) -> Self {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// Hip, knee, heel and toe of one leg at one instant, `(y, z)` in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPose {
    /// Hip joint.
    pub hip: Vector2<f64>,
    /// Knee joint.
    pub knee: Vector2<f64>,
    /// Heel (ankle) — the end of the shank.
    pub heel: Vector2<f64>,
    /// Toe — the front of the sole.
    pub toe: Vector2<f64>,
}

impl LegPose {
    /// The foot centroid: midway between heel and toe.
    pub fn centroid(&self) -> Vector2<f64> {
        (self.heel + self.toe) * 0.5
    }
}
