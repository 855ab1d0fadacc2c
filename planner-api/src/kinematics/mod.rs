//! Leg kinematics of thesis §2.5, with DESIGN.md's corrections.
//!
//! Sagittal plane of the robot frame, points as `Vector2(y, z)`. The hip trajectory
//! ([`hip`]) runs from midway between the heels at lift-off to midway at touch-down and
//! dips by the piston-motion drop `s` (eq. 2.22–2.30) as it passes over the support heel.
//! IK ([`leg`]) places the knee ahead of the hip–foot line. Two ankle models
//! ([`AnkleModel`]): `level` (the default) keeps the swing sole parallel to the floor, so
//! the heel is the centroid minus half the foot and the ankle is a driven joint; `fixed`
//! is the thesis's, the swing foot held at 90° to the shank (passive ankle), so the
//! shank's virtual length to the centroid is `L2' = √(L2² + (foot/2)²)`, which DESIGN.md
//! says eq. 2.34 must use for the swing leg — its toe dips below the floor at lift-off.
//!
//! Joint angles leave in the convention of exoskeleton controllers (torso upright):
//! hip flexion = thigh angle from the downward vertical, positive with the knee ahead of
//! the hip; knee flexion = 0 straight, positive bent; ankle dorsiflexion = 0 with the foot
//! perpendicular to the shank, positive toes up. The thesis's θH, θK (eq. 2.31–2.32, from
//! the horizontal) convert as `hip = 90° − θH`, `knee = −θK`.

pub mod hip;
pub mod leg;
mod step;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

pub use hip::{HipTrajectory, piston_drop_m};
pub use leg::{LegGeometry, fk, ik_support, ik_swing, ik_swing_level, joint_angles};
pub use step::{JointTrajectory, StepKinematics, StepPose, solve_step};

/// The swing leg of the default gait: the step planned before any gait state says which.
pub const DEFAULT_SWING: Side = Side::Right;

/// The support heel of the default gait (m, robot frame y: ahead of the pelvis).
pub const DEFAULT_SUPPORT_HEEL_Y_M: f64 = 0.2;

/// Farthest a support heel may be from the pelvis, either way (m): a gait state, a
/// scenario's walker or a config's default gait beyond it is refused.
pub const MAX_SUPPORT_HEEL_Y_M: f64 = 1.0;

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
    /// Both legs, left first.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// The config's and the messages' spelling: `"left"` or `"right"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    /// The other leg.
    pub fn other(self) -> Self {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// Its index in per-side arrays (the messages' `[2]` fields, the analysis's tracks):
    /// left 0, right 1.
    pub fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Side {
    type Err = String;

    /// `"left"` or `"right"`, as [`Side::as_str`] spells them.
    fn from_str(s: &str) -> Result<Self, String> {
        Side::BOTH
            .into_iter()
            .find(|side| side.as_str() == s)
            .ok_or_else(|| format!("`{s}` is not a side: left or right"))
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

/// How the swing foot is held (`[exo] ankle`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AnkleModel {
    /// The swing sole stays parallel to the floor; the ankle is a driven, published joint.
    #[default]
    Level,
    /// The thesis's model: the swing foot at 90° to the shank (passive ankle). Its toe
    /// goes below the floor at lift-off and touch-down; kept to reproduce the thesis.
    Fixed,
}

/// A joint of one leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Hip flexion.
    Hip,
    /// Knee flexion.
    Knee,
    /// Ankle dorsiflexion.
    Ankle,
}

impl JointKind {
    /// Index into a leg's `[hip, knee, ankle]`, as [`joint_angles`] returns them.
    pub const fn index(self) -> usize {
        match self {
            JointKind::Hip => 0,
            JointKind::Knee => 1,
            JointKind::Ankle => 2,
        }
    }
}

/// Every joint exoplan can drive, in the order of every joint vector it emits: hips and
/// knees first (the thesis's four), then the ankles. A joint trajectory carries the first
/// four with the `fixed` ankle and all six with `level`.
pub const JOINTS: [(Side, JointKind); 6] = [
    (Side::Left, JointKind::Hip),
    (Side::Left, JointKind::Knee),
    (Side::Right, JointKind::Hip),
    (Side::Right, JointKind::Knee),
    (Side::Left, JointKind::Ankle),
    (Side::Right, JointKind::Ankle),
];

/// The names of [`JOINTS`], as the joint trajectory and status messages spell them.
pub const JOINT_NAMES: [&str; 6] = [
    "left_hip",
    "left_knee",
    "right_hip",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

impl AnkleModel {
    /// The joints this model publishes, a prefix of [`JOINT_NAMES`].
    pub fn joint_names(self) -> &'static [&'static str] {
        match self {
            AnkleModel::Level => &JOINT_NAMES,
            AnkleModel::Fixed => &JOINT_NAMES[..4],
        }
    }
}

/// The joint a name denotes, `None` for a name exoplan does not know.
pub fn joint_by_name(name: &str) -> Option<(Side, JointKind)> {
    joint_index_of(name).map(|i| JOINTS[i])
}

/// The index in [`JOINTS`] (and [`JOINT_NAMES`]) of the joint a name denotes, `None` for a
/// name exoplan does not know.
pub fn joint_index_of(name: &str) -> Option<usize> {
    JOINT_NAMES.iter().position(|n| *n == name)
}

/// The index in [`JOINTS`] of `side`'s `kind`.
pub const fn joint_index(side: Side, kind: JointKind) -> usize {
    match (side, kind) {
        (Side::Left, JointKind::Hip) => 0,
        (Side::Left, JointKind::Knee) => 1,
        (Side::Right, JointKind::Hip) => 2,
        (Side::Right, JointKind::Knee) => 3,
        (Side::Left, JointKind::Ankle) => 4,
        (Side::Right, JointKind::Ankle) => 5,
    }
}

/// One leg's `[hip, knee, ankle]` out of a joint vector in [`JOINTS`] order.
pub fn leg_angles(q: &[f64; 6], side: Side) -> [f64; 3] {
    [JointKind::Hip, JointKind::Knee, JointKind::Ankle].map(|kind| q[joint_index(side, kind)])
}

/// The joint vector in [`JOINTS`] order of each leg's `[hip, knee, ankle]`.
pub fn joint_vector(left: [f64; 3], right: [f64; 3]) -> [f64; 6] {
    let mut q = [0.0; 6];
    for (i, (side, kind)) in JOINTS.iter().enumerate() {
        let leg = match side {
            Side::Left => &left,
            Side::Right => &right,
        };
        q[i] = leg[kind.index()];
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every joint's index is its place in [`JOINTS`] and [`JOINT_NAMES`], and a leg's
    /// angles come back out of the vector they were put in.
    #[test]
    fn joint_indices_agree_with_the_joint_table() {
        for (i, (side, kind)) in JOINTS.iter().enumerate() {
            assert_eq!(joint_index(*side, *kind), i);
            assert_eq!(joint_index_of(JOINT_NAMES[i]), Some(i));
            assert!(JOINT_NAMES[i].starts_with(side.as_str()));
        }
        assert_eq!(joint_index_of("left_elbow"), None);
        let q = joint_vector([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
        assert_eq!(leg_angles(&q, Side::Left), [1.0, 2.0, 3.0]);
        assert_eq!(leg_angles(&q, Side::Right), [4.0, 5.0, 6.0]);
        assert_eq!(q, [1.0, 2.0, 4.0, 5.0, 3.0, 6.0]);
    }
}
