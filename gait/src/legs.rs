//! The walker's legs: the measured poses from the joint angles (the support foot fixed on
//! its heel), the heels a course starts from, the standing pose, the joint angles read by
//! name from a joint status, and the legs as solids for the self-filter and the camera.

use nalgebra::{Vector2, Vector3};
use perception::Capsule;
use perception::memory::MemorySettings;
use planner_api::kinematics::{
    JOINT_NAMES, LegGeometry, LegPose, Side, fk, ik_support, joint_angles, joint_index_of, joint_vector,
    leg_angles,
};
use planner_api::{ExoParams, PlanError};

/// The measured legs, world frame: the support foot's heel fixed at `support_heel_y_m` on
/// the floor, the hip where the support leg's measured angles put it; `q` in
/// [`planner_api::kinematics::JOINTS`] order.
pub fn measured_poses(geom: &LegGeometry, q: &[f64; 6], swing: Side, support_heel_y_m: f64) -> [LegPose; 2] {
    let support = swing.other();
    let at_origin = fk(geom, Vector2::zeros(), leg_angles(q, support));
    let hip = Vector2::new(support_heel_y_m, 0.0) - at_origin.heel;
    let mut poses = [at_origin; 2];
    poses[support.index()] = fk(geom, hip, leg_angles(q, support));
    poses[swing.index()] = fk(geom, hip, leg_angles(q, swing));
    poses
}

/// Each leg's pose with its hip at the origin, `[left, right]`: where the heels stand
/// relative to each other, whichever foot supports.
pub fn poses_at_hip(geom: &LegGeometry, q: &[f64; 6]) -> [LegPose; 2] {
    Side::BOTH.map(|side| fk(geom, Vector2::zeros(), leg_angles(q, side)))
}

/// The heels' y at the start of a walk, `[left, right]`: the support heel
/// `support_heel_y_m` ahead of the pelvis (at 0), the swing heel as far behind.
pub fn start_heels(swing: Side, support_heel_y_m: f64) -> [f64; 2] {
    let mut heels = [0.0; 2];
    heels[swing.other().index()] = support_heel_y_m;
    heels[swing.index()] = -support_heel_y_m;
    heels
}

/// The joint angles (in [`planner_api::kinematics::JOINTS`] order) of the walker standing
/// with its heels at `heels` (`[left, right]`, relative to the hip), both feet flat, the
/// hip at `[exo] hip_height_m`.
pub fn standing_angles(exo: &ExoParams, heels: [f64; 2]) -> Result<[f64; 6], PlanError> {
    let geom = LegGeometry::from(exo);
    let hip = Vector2::new(0.0, exo.hip_height_m);
    let leg = |side: Side| -> Result<[f64; 3], PlanError> {
        let heel = Vector2::new(heels[side.index()], 0.0);
        Ok(joint_angles(&ik_support(&geom, hip, heel, 0.0)?))
    };
    Ok(joint_vector(leg(Side::Left)?, leg(Side::Right)?))
}

/// Why joint angles cannot be read from a list of names and values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AnglesError {
    /// More names than values.
    #[error("joint status names {names} joints but carries {angles} angles")]
    Short {
        /// Names given.
        names: usize,
        /// Values given.
        angles: usize,
    },
    /// A hip or knee is not named.
    #[error("joint status names no {0}")]
    Missing(&'static str),
    /// A value is not finite.
    #[error("joint status: {name} = {value} is not a finite angle")]
    NotFinite {
        /// The joint.
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

/// The angles of `names` (values `q`) in [`JOINT_NAMES`] order; an ankle not named is 0
/// (the fixed ankle), names exoplan does not drive are ignored.
pub fn angles_by_name(names: &[String], q: &[f64]) -> Result<[f64; 6], AnglesError> {
    let mut out = [0.0; 6];
    let mut seen = [false; 6];
    for (i, name) in names.iter().enumerate() {
        let Some(k) = joint_index_of(name) else { continue };
        let Some(&v) = q.get(i) else {
            return Err(AnglesError::Short {
                names: names.len(),
                angles: q.len(),
            });
        };
        if !seen[k] {
            if !v.is_finite() {
                return Err(AnglesError::NotFinite {
                    name: JOINT_NAMES[k],
                    value: v,
                });
            }
            out[k] = v;
            seen[k] = true;
        }
    }
    for (k, name) in JOINT_NAMES.iter().enumerate() {
        if !seen[k] && !name.ends_with("ankle") {
            return Err(AnglesError::Missing(name));
        }
    }
    Ok(out)
}

/// The walker's legs as solids, world frame: thigh, shank and foot of each leg on its
/// track's centre line, `[left thigh, shank, foot, right thigh, shank, foot]`, with the
/// radii of `[memory]`.
pub fn leg_solids(exo: &ExoParams, memory: &MemorySettings, poses: &[LegPose; 2]) -> [Capsule; 6] {
    let lateral = exo.feet_gap_m / 2.0 + exo.foot_width_m / 2.0;
    let [left, right] = Side::BOTH.map(|side| {
        let x = match side {
            Side::Left => -lateral,
            Side::Right => lateral,
        };
        let p = poses[side.index()];
        let at = |v: Vector2<f64>| Vector3::new(x, v.x, v.y);
        // The foot stands on its sole: its axis a radius above it (`true`).
        [
            (p.hip, p.knee, memory.thigh_radius_m, false),
            (p.knee, p.heel, memory.shank_radius_m, false),
            (p.heel, p.toe, memory.foot_radius_m, true),
        ]
        .map(|(a, b, radius_m, on_sole)| {
            let up = Vector3::new(0.0, 0.0, if on_sole { radius_m } else { 0.0 });
            Capsule {
                a: at(a) + up,
                b: at(b) + up,
                radius_m,
            }
        })
    });
    [left[0], left[1], left[2], right[0], right[1], right[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The angles come by name, whatever the order; a missing ankle is the fixed ankle's
    /// 0; a missing hip or knee, a NaN, or a list shorter than its names is refused.
    #[test]
    fn angles_are_read_by_name() {
        let names: Vec<String> = [
            "right_knee",
            "left_hip",
            "right_hip",
            "left_knee",
            "right_ankle",
            "left_ankle",
        ]
        .map(String::from)
        .to_vec();
        let q = angles_by_name(&names, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        // JOINT_NAMES order: left_hip, left_knee, right_hip, right_knee, left_ankle, right_ankle.
        assert_eq!(q, [2.0, 4.0, 3.0, 1.0, 6.0, 5.0]);
        let q = angles_by_name(&names[..4], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(q, [2.0, 4.0, 3.0, 1.0, 0.0, 0.0]);
        let e = angles_by_name(&names[1..], &[2.0, 3.0, 4.0, 5.0, 6.0]).unwrap_err();
        assert_eq!(e, AnglesError::Missing("right_knee"));
        let e = angles_by_name(&names, &[1.0, f64::NAN, 3.0, 4.0, 5.0, 6.0]).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("left_hip") && text.contains("NaN"), "{text}");
        let e = angles_by_name(&names, &[1.0, 2.0]).unwrap_err();
        assert!(e.to_string().contains("6 joints but carries 2 angles"), "{e}");
    }

    /// The measured poses keep the support heel where it is said to stand and put the
    /// swing leg on the same hip; standing angles put both heels where they were asked.
    #[test]
    fn measured_poses_stand_on_the_support_heel() {
        let exo = ExoParams::default();
        let geom = LegGeometry::from(&exo);
        let q = standing_angles(&exo, start_heels(Side::Right, 0.2)).unwrap();
        let poses = measured_poses(&geom, &q, Side::Right, 1.0);
        assert!((poses[Side::Left.index()].heel - Vector2::new(1.0, 0.0)).norm() < 1e-9);
        assert!((poses[Side::Right.index()].heel - Vector2::new(0.6, 0.0)).norm() < 1e-9);
        assert!((poses[0].hip - poses[1].hip).norm() < 1e-12);
        assert!((poses[0].hip.y - exo.hip_height_m).abs() < 1e-9);
        assert_eq!(start_heels(Side::Left, 0.3), [-0.3, 0.3]);
    }

    /// Only the foot is lifted onto its sole, whatever the radii: a shank as thick as the foot
    /// stays on the knee–heel line.
    #[test]
    fn only_the_foot_stands_on_its_sole() {
        let exo = ExoParams::default();
        let mut memory = MemorySettings::default();
        memory.shank_radius_m = memory.foot_radius_m;
        let v = |x: f64, y: f64| nalgebra::Vector2::new(x, y);
        let pose = LegPose {
            hip: v(0.0, 0.9),
            knee: v(0.05, 0.5),
            heel: v(0.0, 0.1),
            toe: v(0.2, 0.1),
        };
        let solids = leg_solids(&exo, &memory, &[pose; 2]);
        for leg in solids.chunks(3) {
            let (thigh, shank, foot) = (&leg[0], &leg[1], &leg[2]);
            assert_eq!((thigh.a.z, thigh.b.z), (0.9, 0.5));
            assert_eq!((shank.a.z, shank.b.z), (0.5, 0.1), "the shank was lifted");
            let r = memory.foot_radius_m;
            assert_eq!((foot.a.z, foot.b.z), (0.1 + r, 0.1 + r));
            assert_eq!((foot.a.y, foot.b.y), (0.0, 0.2));
        }
        assert!(
            solids[0].a.x < 0.0 && solids[3].a.x > 0.0,
            "left leg first, at negative x"
        );
    }
}
