//! Both legs over one swing: poses and the joint trajectory.

use nalgebra::Vector2;
use serde::Serialize;

use super::{
    AnkleModel, HipTrajectory, JOINTS, LegGeometry, LegPose, Side, ik_support, ik_swing, ik_swing_level,
    joint_angles,
};
use crate::{Checked, ExoParams, PlanError, Result, SwingCurve};

/// Joint angles and rates over a step; the joints are a prefix of
/// [`super::JOINT_NAMES`] (four with the `fixed` ankle, six with `level`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointTrajectory {
    /// Joint names.
    pub names: &'static [&'static str],
    /// Sample times from lift-off (s).
    pub t_s: Vec<f64>,
    /// Joint angles (rad) per sample, one per name.
    pub q_rad: Vec<Vec<f64>>,
    /// Joint rates (rad/s) per sample, one per name.
    pub qd_rad_s: Vec<Vec<f64>>,
}

impl JointTrajectory {
    /// Largest absolute joint rate (rad/s).
    pub fn max_rate_rad_s(&self) -> f64 {
        self.qd_rad_s.iter().flatten().fold(0.0, |m, v| m.max(v.abs()))
    }
}

/// Both legs at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepPose {
    /// Time from lift-off (s).
    pub t_s: f64,
    /// The swing leg.
    pub swing: LegPose,
    /// The support leg.
    pub support: LegPose,
}

/// The kinematics of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepKinematics {
    /// Which leg swings.
    pub swing_side: Side,
    /// How the swing foot was held.
    pub ankle: AnkleModel,
    /// The hip's path.
    pub hip: HipTrajectory,
    /// Both legs at each sample.
    pub poses: Vec<StepPose>,
    /// Joint angles and rates at each sample.
    pub joints: JointTrajectory,
}

struct Solver<'a> {
    geom: LegGeometry,
    hip: HipTrajectory,
    support_heel: Vector2<f64>,
    curve: &'a dyn SwingCurve,
    swing_side: Side,
    ankle: AnkleModel,
}

impl Solver<'_> {
    fn pose(&self, t_s: f64) -> Result<StepPose> {
        let (y, z) = self.hip.eval(t_s);
        let hip = Vector2::new(y.pos, z.pos);
        let s = self.curve.state(t_s);
        let centroid = Vector2::new(s.y_m, s.z_m);
        let swing = match self.ankle {
            AnkleModel::Level => ik_swing_level(&self.geom, hip, centroid, t_s)?,
            AnkleModel::Fixed => ik_swing(&self.geom, hip, centroid, t_s)?,
        };
        let support = ik_support(&self.geom, hip, self.support_heel, t_s)?;
        Ok(StepPose { t_s, swing, support })
    }

    fn angles(&self, t_s: f64) -> Result<Vec<f64>> {
        let p = self.pose(t_s)?;
        Ok(self.order(joint_angles(&p.swing), joint_angles(&p.support)))
    }

    /// Joint rates `[hip, knee, ankle]` of both legs at `pose` from the chain's Jacobian:
    /// the hip and the swing centroid move at their trajectories' velocities, the support
    /// heel stands still. `None` near a straight knee, where the Jacobian is singular.
    fn rates(&self, pose: &StepPose) -> Option<([f64; 3], [f64; 3])> {
        let t = pose.t_s;
        let (hy, hz) = self.hip.eval(t);
        let hip_v = Vector2::new(hy.vel, hz.vel);
        let s = self.curve.state(t);
        let centroid_v = Vector2::new(s.vy_mps, s.vz_mps);
        let g = &self.geom;
        // The swing chain ends at the heel (level) or, on the virtual shank, the centroid.
        let (swing_end, swing_l2) = match self.ankle {
            AnkleModel::Level => (pose.swing.heel, g.shank_m),
            AnkleModel::Fixed => (pose.swing.centroid(), g.virtual_shank_m()),
        };
        let swing = chain_rates(&pose.swing, swing_end, g.thigh_m, swing_l2, centroid_v - hip_v)?;
        let support = chain_rates(&pose.support, pose.support.heel, g.thigh_m, g.shank_m, -hip_v)?;
        let ankle_rate = |shank_rate: f64| match self.ankle {
            // The sole keeps its pitch (0): the ankle turns against the shank.
            AnkleModel::Level => -shank_rate,
            AnkleModel::Fixed => 0.0,
        };
        Some((
            [swing.0, swing.0 - swing.1, ankle_rate(swing.1)],
            // The support foot lies flat whatever the ankle model.
            [support.0, support.0 - support.1, -support.1],
        ))
    }
}

/// Rates `(thigh, lower link)` of the angles from the downward vertical of a two-link
/// chain hip–knee–`end` (links `l1`, `l2`) whose end moves at `relative_v` with respect to
/// the hip: `l1·(cos θ, sin θ)·θ' + l2·(cos β, sin β)·β' = v`. `None` when singular.
fn chain_rates(
    pose: &LegPose,
    end: Vector2<f64>,
    l1: f64,
    l2: f64,
    relative_v: Vector2<f64>,
) -> Option<(f64, f64)> {
    let thigh = (pose.knee - pose.hip) / l1;
    let lower = (end - pose.knee) / l2;
    // (cos θ, sin θ) = (−thigh.z, thigh.y) for a link (sin θ, −cos θ).
    let a = Vector2::new(-thigh.y, thigh.x) * l1;
    let b = Vector2::new(-lower.y, lower.x) * l2;
    let det = a.x * b.y - a.y * b.x;
    if det.abs() < 1e-6 * l1 * l2 {
        return None;
    }
    let v = relative_v;
    Some(((v.x * b.y - v.y * b.x) / det, (a.x * v.y - a.y * v.x) / det))
}

impl Solver<'_> {
    /// Rates by central differences of the exact IK (step `h_s`, one-sided at the ends):
    /// the fallback where the Jacobian is singular.
    fn rates_by_difference(&self, t: f64, duration: f64, h_s: f64) -> Result<Vec<f64>> {
        let (ta, tb) = ((t - h_s).max(0.0), (t + h_s).min(duration));
        let (qa, qb) = (self.angles(ta)?, self.angles(tb)?);
        Ok(qa.iter().zip(&qb).map(|(a, b)| (b - a) / (tb - ta)).collect())
    }

    /// The joint vector in [`JOINTS`] order, as many joints as the ankle model publishes.
    fn order(&self, swing: [f64; 3], support: [f64; 3]) -> Vec<f64> {
        let n = self.ankle.joint_names().len();
        JOINTS[..n]
            .iter()
            .map(|&(side, kind)| {
                let leg = if side == self.swing_side { swing } else { support };
                leg[kind.index()]
            })
            .collect()
    }
}

/// Solves both legs over the swing `curve` at `samples` evenly spaced instants, with the
/// ankle model of `params`.
///
/// The swing starts where `curve` starts and ends where it ends; the support heel stays
/// at `(support_heel_y_m, 0)`, its foot flat. Joint rates are exact: the legs' Jacobians
/// applied to the hip's and the curve's velocities (central differences of the exact IK,
/// step 1 µs·T, only where a knee is straight). An unreachable instant is an error naming it.
pub fn solve_step(
    params: &Checked<ExoParams>,
    swing_side: Side,
    support_heel_y_m: f64,
    curve: &dyn SwingCurve,
    samples: usize,
) -> Result<StepKinematics> {
    if !support_heel_y_m.is_finite() {
        return Err(PlanError::problem(
            "support_heel_y_m",
            support_heel_y_m,
            "not finite",
        ));
    }
    if samples < 2 {
        return Err(PlanError::problem("samples", samples as f64, "need at least 2"));
    }
    let duration = curve.duration_s();
    let (start, goal) = (curve.state(0.0).y_m, curve.state(duration).y_m);
    let hip = HipTrajectory::new(params, support_heel_y_m, start, goal, duration)?;
    let solver = Solver {
        geom: LegGeometry::from(params),
        hip,
        support_heel: Vector2::new(support_heel_y_m, 0.0),
        curve,
        swing_side,
        ankle: params.ankle,
    };
    let h = 1e-6 * duration;
    let mut poses = Vec::with_capacity(samples);
    let mut joints = JointTrajectory {
        names: params.ankle.joint_names(),
        t_s: Vec::with_capacity(samples),
        q_rad: Vec::with_capacity(samples),
        qd_rad_s: Vec::with_capacity(samples),
    };
    for i in 0..samples {
        let t = duration * i as f64 / (samples - 1) as f64;
        let pose = solver.pose(t)?;
        let q = solver.order(joint_angles(&pose.swing), joint_angles(&pose.support));
        let qd = match solver.rates(&pose) {
            Some((swing, support)) => solver.order(swing, support),
            None => solver.rates_by_difference(t, duration, h)?,
        };
        poses.push(pose);
        joints.t_s.push(t);
        joints.q_rad.push(q);
        joints.qd_rad_s.push(qd);
    }
    Ok(StepKinematics {
        swing_side,
        ankle: params.ankle,
        hip: solver.hip,
        poses,
        joints,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::fk;
    use crate::traj::{PolySwing, swing_y};

    fn thesis_a() -> PolySwing {
        let y = swing_y(-0.235 + 0.125, 0.625, 1.0, 0.3).unwrap();
        PolySwing::thesis(y, 2.19, 0.339).unwrap()
    }

    #[test]
    fn thesis_a_step_is_reachable_and_consistent() {
        for ankle in [AnkleModel::Fixed, AnkleModel::Level] {
            let p = Checked::new(ExoParams {
                ankle,
                ..ExoParams::default()
            })
            .unwrap();
            let curve = thesis_a();
            let k = solve_step(&p, Side::Right, 0.235, &curve, 101).unwrap();
            assert_eq!(k.joints.names, ankle.joint_names());
            let geom = LegGeometry::from(&p);
            for (pose, q) in k.poses.iter().zip(&k.joints.q_rad) {
                assert_eq!(q.len(), k.joints.names.len());
                let s = curve.state(pose.t_s);
                assert!((pose.swing.centroid() - Vector2::new(s.y_m, s.z_m)).norm() < 1e-9);
                assert!((pose.support.heel - Vector2::new(0.235, 0.0)).norm() < 1e-12);
                // Right leg swings: hip q[2], knee q[3], ankle q[5] (0 when fixed).
                let ankle_of = |j: usize| q.get(j).copied().unwrap_or(0.0);
                let fwd = fk(&geom, pose.swing.hip, [q[2], q[3], ankle_of(5)]);
                assert!((fwd.centroid() - pose.swing.centroid()).norm() < 1e-9);
                assert!((fwd.toe - pose.swing.toe).norm() < 1e-9);
                let sup = fk(&geom, pose.support.hip, [q[0], q[1], ankle_of(4)]);
                assert!((sup.heel - pose.support.heel).norm() < 1e-9);
                if ankle == AnkleModel::Level {
                    assert!((sup.toe - pose.support.toe).norm() < 1e-9, "support foot flat");
                    assert!(
                        (pose.swing.heel.y - pose.swing.toe.y).abs() < 1e-12,
                        "swing sole level"
                    );
                }
            }
            assert!(k.joints.max_rate_rad_s().is_finite());
            assert!(k.joints.q_rad.iter().flatten().all(|q| q.is_finite()));
        }
    }

    #[test]
    fn the_level_sole_never_goes_below_the_floor_and_the_fixed_toe_does() {
        let lowest = |ankle| {
            let p = Checked::new(ExoParams {
                ankle,
                ..ExoParams::default()
            })
            .unwrap();
            let k = solve_step(&p, Side::Right, 0.235, &thesis_a(), 101).unwrap();
            k.poses
                .iter()
                .map(|s| s.swing.heel.y.min(s.swing.toe.y))
                .fold(f64::INFINITY, f64::min)
        };
        assert!(lowest(AnkleModel::Level) >= -1e-12);
        assert!(lowest(AnkleModel::Fixed) < -0.05, "the thesis's toe dips 5-10 cm");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]

        /// For random reachable footholds and swings, FK of the published angles (looked up
        /// by name, ankles included) reproduces the planned heel, toe and centroid of the
        /// swing leg and the flat support foot.
        #[test]
        fn fk_of_the_published_angles_reproduces_the_feet(
            support in 0.0f64..0.35, goal in 0.15f64..0.7, height in 0.03f64..0.38,
            mult in 1.4f64..3.0, level in proptest::bool::ANY, left in proptest::bool::ANY,
        ) {
            let ankle = if level { AnkleModel::Level } else { AnkleModel::Fixed };
            let side = if left { Side::Left } else { Side::Right };
            let p = Checked::new(ExoParams { ankle, ..ExoParams::default() }).unwrap();
            let y = swing_y(-support + p.foot_length_m / 2.0, goal, 1.0, 0.3).unwrap();
            let curve = PolySwing::thesis(y, mult, height).unwrap();
            let Ok(k) = solve_step(&p, side, support, &curve, 41) else {
                // Out of reach is an error, never NaN angles; nothing more to check.
                return Ok(());
            };
            let geom = LegGeometry::from(&p);
            let index = |leg: Side, joint: &str| {
                k.joints.names.iter().position(|n| *n == format!("{}_{joint}", leg.as_str()))
            };
            for (pose, q) in k.poses.iter().zip(&k.joints.q_rad) {
                for (leg, want) in [(side, &pose.swing), (side.other(), &pose.support)] {
                    let angle = |j: &str| index(leg, j).map_or(0.0, |i| q[i]);
                    let got = fk(&geom, want.hip, [angle("hip"), angle("knee"), angle("ankle")]);
                    proptest::prop_assert!((got.heel - want.heel).norm() < 1e-9, "heel {:?} vs {:?}", got.heel, want.heel);
                    // With the fixed ankle no ankle is published: the support foot lies
                    // flat on its passive ankle, which four angles cannot say.
                    if level || leg == side {
                        proptest::prop_assert!((got.toe - want.toe).norm() < 1e-9, "toe {:?} vs {:?}", got.toe, want.toe);
                        proptest::prop_assert!((got.centroid() - want.centroid()).norm() < 1e-9);
                    }
                }
                let s = curve.state(pose.t_s);
                proptest::prop_assert!((pose.swing.centroid() - Vector2::new(s.y_m, s.z_m)).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn rates_match_the_change_of_angles() {
        let p = Checked::<ExoParams>::default();
        let k = solve_step(&p, Side::Left, 0.235, &thesis_a(), 1001).unwrap();
        let dt = k.joints.t_s[1] - k.joints.t_s[0];
        assert_eq!(k.joints.names.len(), 6);
        for i in 1..1000 {
            for j in 0..6 {
                let fd = (k.joints.q_rad[i + 1][j] - k.joints.q_rad[i - 1][j]) / (2.0 * dt);
                let qd = k.joints.qd_rad_s[i][j];
                assert!(
                    (fd - qd).abs() < 0.05 * qd.abs().max(1.0),
                    "joint {j} at {i}: {fd} vs {qd}"
                );
            }
        }
    }

    /// The Jacobian rates equal central differences of the exact IK (1 µs) at every
    /// sample, for both ankle models and both legs.
    #[test]
    fn jacobian_rates_equal_differences_of_the_exact_ik() {
        for ankle in [AnkleModel::Level, AnkleModel::Fixed] {
            for side in Side::BOTH {
                let p = Checked::new(ExoParams {
                    ankle,
                    ..ExoParams::default()
                })
                .unwrap();
                let curve = thesis_a();
                let k = solve_step(&p, side, 0.235, &curve, 201).unwrap();
                let solver = Solver {
                    geom: LegGeometry::from(&p),
                    hip: k.hip.clone(),
                    support_heel: Vector2::new(0.235, 0.0),
                    curve: &curve,
                    swing_side: side,
                    ankle,
                };
                for ((t, qd), pose) in k.joints.t_s.iter().zip(&k.joints.qd_rad_s).zip(&k.poses) {
                    // The published rates are the Jacobian's: no knee is straight here.
                    let (swing, support) = solver.rates(pose).expect("a bent knee");
                    assert_eq!(*qd, solver.order(swing, support));
                    let fd = solver.rates_by_difference(*t, 1.0, 1e-6).unwrap();
                    assert_eq!(fd.len(), qd.len());
                    for (a, b) in qd.iter().zip(&fd) {
                        // The one-sided differences at lift-off and touch-down are good to
                        // h·|q̈| ≈ 1e-6 s · 50 rad/s²: the bound is theirs, not the Jacobian's.
                        assert!(
                            (a - b).abs() < 1e-4,
                            "{ankle:?} {side:?} at {t} s: {qd:?} vs {fd:?}"
                        );
                    }
                }
            }
        }
    }

    /// With the hip as high as the legs are long, both knees are straight at lift-off:
    /// the Jacobian is singular there and the rates come from differences of the IK.
    #[test]
    fn a_straight_knee_falls_back_to_differences() {
        let p = Checked::new(ExoParams {
            hip_height_m: 0.9,
            ..ExoParams::default()
        })
        .unwrap();
        // A step on the spot: the swing foot lifts and lands beside the support foot, the
        // hip stays over both heels.
        let y = swing_y(p.foot_length_m / 2.0, p.foot_length_m / 2.0, 1.0, 0.3).unwrap();
        let curve = PolySwing::thesis(y, 2.0, 0.1).unwrap();
        let k = solve_step(&p, Side::Right, 0.0, &curve, 101).unwrap();
        let solver = Solver {
            geom: LegGeometry::from(&p),
            hip: k.hip.clone(),
            support_heel: Vector2::new(0.0, 0.0),
            curve: &curve,
            swing_side: Side::Right,
            ankle: p.ankle,
        };
        assert!(solver.rates(&k.poses[0]).is_none(), "straight knees at lift-off");
        let fd = solver.rates_by_difference(0.0, 1.0, 1e-6).unwrap();
        assert_eq!(k.joints.qd_rad_s[0], fd);
        assert!(fd.iter().all(|v| v.is_finite()), "{fd:?}");
        assert!(solver.rates(&k.poses[50]).is_some(), "bent mid-swing");
        assert!(
            solve_step(&p, Side::Right, 0.0, &curve, 1).is_err(),
            "one sample is no trajectory"
        );
    }

    #[test]
    fn an_unreachable_foothold_is_an_error() {
        let p = Checked::<ExoParams>::default();
        let y = swing_y(-0.11, 1.6, 1.0, 0.3).unwrap();
        let curve = PolySwing::thesis(y, 2.0, 0.2).unwrap();
        let err = solve_step(&p, Side::Right, 0.235, &curve, 51).unwrap_err();
        assert!(matches!(err, PlanError::Unreachable { .. }), "{err}");
    }
}
