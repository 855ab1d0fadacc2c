//! Inverse and forward kinematics of one leg (thesis eq. 2.31–2.42).

use nalgebra::Vector2;

use super::LegPose;
use crate::{ExoParams, PlanError, Result};

/// Segment lengths of a leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegGeometry {
    /// Thigh L1, hip to knee (m).
    pub thigh_m: f64,
    /// Shank L2, knee to heel (m).
    pub shank_m: f64,
    /// Foot, heel to toe (m).
    pub foot_m: f64,
}

impl From<&ExoParams> for LegGeometry {
    fn from(p: &ExoParams) -> Self {
        Self {
            thigh_m: p.thigh_length_m,
            shank_m: p.shank_length_m,
            foot_m: p.foot_length_m,
        }
    }
}

impl From<&crate::Checked<ExoParams>> for LegGeometry {
    fn from(p: &crate::Checked<ExoParams>) -> Self {
        Self::from(&**p)
    }
}

impl LegGeometry {
    /// `L2'`: knee to foot centroid with the foot at 90° to the shank (eq. 2.33).
    pub fn virtual_shank_m(&self) -> f64 {
        self.shank_m.hypot(self.foot_m / 2.0)
    }
}

/// Knee of a two-link chain from `hip` to `target` (links `l1`, `l2`), knee ahead of the
/// hip–target line (eq. 2.34–2.38 with atan2).
fn knee(
    hip: Vector2<f64>,
    target: Vector2<f64>,
    l1: f64,
    l2: f64,
    leg: &'static str,
    t_s: f64,
) -> Result<Vector2<f64>> {
    let d = target - hip;
    let m = d.norm();
    let (reach_min_m, reach_max_m) = ((l1 - l2).abs(), l1 + l2);
    let slack = 1e-12 * reach_max_m;
    if !m.is_finite() || m > reach_max_m + slack || m < reach_min_m - slack || m == 0.0 {
        return Err(PlanError::Unreachable {
            leg,
            t_s,
            distance_m: m,
            reach_min_m,
            reach_max_m,
        });
    }
    let cos_lambda = ((m * m + l1 * l1 - l2 * l2) / (2.0 * m * l1)).clamp(-1.0, 1.0);
    let angle = cos_lambda.acos() + d.x.atan2(-d.y);
    Ok(hip + Vector2::new(angle.sin(), -angle.cos()) * l1)
}

/// Angle of `to − from` from the downward vertical, positive forward.
fn from_down(from: Vector2<f64>, to: Vector2<f64>) -> f64 {
    (to.x - from.x).atan2(from.y - to.y)
}

/// IK of the swing leg: hip and foot centroid given; knee, heel and toe found with the
/// foot at 90° to the shank (eq. 2.33–2.42). `t_s` only labels an error.
///
/// The thesis's branch puts the knee ahead of the hip–centroid line, so the swing knee
/// is always bent by at least `ρ = atan(foot/2 / L2)` (15.5° for the default leg); the
/// two branches meet at full reach, so the solution is continuous over a swing.
pub fn ik_swing(geom: &LegGeometry, hip: Vector2<f64>, centroid: Vector2<f64>, t_s: f64) -> Result<LegPose> {
    let knee = knee(hip, centroid, geom.thigh_m, geom.virtual_shank_m(), "swing", t_s)?;
    // ω: knee→centroid from the vertical; ρ: the heel's offset from that line (eq. 2.39–2.40).
    let omega = from_down(knee, centroid);
    let rho = (geom.foot_m / 2.0).atan2(geom.shank_m);
    let shank = omega - rho;
    let heel = knee + Vector2::new(shank.sin(), -shank.cos()) * geom.shank_m;
    let toe = heel + Vector2::new(shank.cos(), shank.sin()) * geom.foot_m;
    Ok(LegPose { hip, knee, heel, toe })
}

/// IK of the swing leg with the `level` ankle: hip and foot centroid given; the sole is
/// parallel to the floor, so the heel is the centroid less half the foot and the two-link
/// chain hip–knee–heel is solved for the heel. `t_s` only labels an error.
pub fn ik_swing_level(
    geom: &LegGeometry,
    hip: Vector2<f64>,
    centroid: Vector2<f64>,
    t_s: f64,
) -> Result<LegPose> {
    let half = Vector2::new(geom.foot_m / 2.0, 0.0);
    let heel = centroid - half;
    let knee = knee(hip, heel, geom.thigh_m, geom.shank_m, "swing", t_s)?;
    Ok(LegPose {
        hip,
        knee,
        heel,
        toe: centroid + half,
    })
}

/// IK of the support leg: hip and heel given, the foot flat on the floor.
pub fn ik_support(geom: &LegGeometry, hip: Vector2<f64>, heel: Vector2<f64>, t_s: f64) -> Result<LegPose> {
    let knee = knee(hip, heel, geom.thigh_m, geom.shank_m, "support", t_s)?;
    Ok(LegPose {
        hip,
        knee,
        heel,
        toe: heel + Vector2::new(geom.foot_m, 0.0),
    })
}

/// Into (−π, π].
fn wrap(a: f64) -> f64 {
    a - std::f64::consts::TAU * ((a + std::f64::consts::PI) / std::f64::consts::TAU).floor()
}

/// Hip, knee and ankle angles of a pose (rad): hip = thigh from the downward vertical,
/// positive with the knee ahead; knee = thigh angle minus shank angle, 0 straight,
/// positive bent; ankle = the sole's pitch (toes up positive) minus the shank's angle, 0
/// with the foot perpendicular to the shank, positive toes up.
pub fn joint_angles(pose: &LegPose) -> [f64; 3] {
    let hip = from_down(pose.hip, pose.knee);
    let shank = from_down(pose.knee, pose.heel);
    // atan2 wraps the shank's angle when the foot points up behind.
    let knee = wrap(hip - shank);
    let sole = pose.toe - pose.heel;
    let ankle = wrap(sole.y.atan2(sole.x) - shank);
    [hip, knee, ankle]
}

/// FK: knee, heel and toe from the hip and the joint angles `[hip, knee, ankle]` (rad); an
/// ankle of 0 holds the foot at 90° to the shank (the thesis's passive ankle).
pub fn fk(geom: &LegGeometry, hip: Vector2<f64>, [hip_rad, knee_rad, ankle_rad]: [f64; 3]) -> LegPose {
    let knee = hip + Vector2::new(hip_rad.sin(), -hip_rad.cos()) * geom.thigh_m;
    let shank = hip_rad - knee_rad;
    let heel = knee + Vector2::new(shank.sin(), -shank.cos()) * geom.shank_m;
    let pitch = shank + ankle_rad;
    let toe = heel + Vector2::new(pitch.cos(), pitch.sin()) * geom.foot_m;
    LegPose { hip, knee, heel, toe }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const GEOM: LegGeometry = LegGeometry {
        thigh_m: 0.45,
        shank_m: 0.45,
        foot_m: 0.25,
    };

    fn dist(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
        (a - b).norm()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// FK(IK(p)) = p for the swing leg, away from the straight-knee and folded-knee
        /// singularities where acos loses half the digits.
        #[test]
        fn swing_fk_of_ik_reproduces_the_pose(
            hy in -0.4f64..0.6, hz in 0.3f64..1.0,
            qh in -0.9f64..1.3, qk in 0.05f64..2.4,
            l1 in 0.3f64..0.55, l2 in 0.3f64..0.55, foot in 0.15f64..0.3,
        ) {
            let geom = LegGeometry { thigh_m: l1, shank_m: l2, foot_m: foot };
            // The knee-ahead branch bends the swing knee by at least ρ (see `ik_swing`).
            let qk = qk + (foot / 2.0).atan2(l2);
            let hip = Vector2::new(hy, hz);
            let want = fk(&geom, hip, [qh, qk, 0.0]);
            let got = ik_swing(&geom, hip, want.centroid(), 0.0).unwrap();
            prop_assert!(dist(got.knee, want.knee) < 1e-9, "knee {:?} vs {:?}", got.knee, want.knee);
            prop_assert!(dist(got.heel, want.heel) < 1e-9);
            prop_assert!(dist(got.toe, want.toe) < 1e-9);
            let [h, k, a] = joint_angles(&got);
            prop_assert!((h - qh).abs() < 1e-8 && (k - qk).abs() < 1e-8, "{} {} vs {} {}", h, k, qh, qk);
            prop_assert!(a.abs() < 1e-9, "the fixed ankle is at 0: {}", a);
            // And forward again: the angles put through FK land on the centroid.
            let again = fk(&geom, hip, [h, k, a]);
            prop_assert!(dist(again.centroid(), want.centroid()) < 1e-9);
        }

        #[test]
        fn support_fk_of_ik_reproduces_the_pose(
            hy in -0.4f64..0.6, hz in 0.3f64..1.0, qh in -0.9f64..1.3, qk in 0.05f64..2.4,
        ) {
            let hip = Vector2::new(hy, hz);
            let want = fk(&GEOM, hip, [qh, qk, 0.0]);
            let got = ik_support(&GEOM, hip, want.heel, 0.0).unwrap();
            prop_assert!(dist(got.knee, want.knee) < 1e-9);
            let q = joint_angles(&got);
            let again = fk(&GEOM, hip, q);
            prop_assert!(dist(again.heel, want.heel) < 1e-9);
            prop_assert!(dist(again.toe, got.toe) < 1e-9, "the flat foot's toe: {:?} vs {:?}", again.toe, got.toe);
        }

        /// The level ankle: the sole stays parallel to the floor and FK of the three
        /// angles reproduces heel, toe and centroid.
        #[test]
        fn level_swing_fk_of_ik_reproduces_the_sole(
            hy in -0.4f64..0.6, hz in 0.5f64..0.9, cy in -0.4f64..0.8, cz in 0.0f64..0.4,
        ) {
            let hip = Vector2::new(hy, hz);
            let centroid = Vector2::new(cy, cz);
            let Ok(got) = ik_swing_level(&GEOM, hip, centroid, 0.0) else {
                // Out of reach: the heel is beyond the leg.
                let heel = centroid - Vector2::new(GEOM.foot_m / 2.0, 0.0);
                prop_assert!((heel - hip).norm() > GEOM.thigh_m + GEOM.shank_m - 1e-9);
                return Ok(());
            };
            prop_assert!((got.heel.y - got.toe.y).abs() < 1e-12, "level sole");
            let again = fk(&GEOM, hip, joint_angles(&got));
            prop_assert!(dist(again.heel, got.heel) < 1e-9);
            prop_assert!(dist(again.toe, got.toe) < 1e-9);
            prop_assert!(dist(again.centroid(), centroid) < 1e-9);
        }
    }

    #[test]
    fn straight_leg_has_zero_angles() {
        let hip = Vector2::new(0.0, 0.9);
        let pose = ik_support(&GEOM, hip, Vector2::new(0.0, 0.0), 0.0).unwrap();
        let [h, k, a] = joint_angles(&pose);
        assert!(h.abs() < 1e-6 && k.abs() < 1e-6 && a.abs() < 1e-6, "{h} {k} {a}");
    }

    #[test]
    fn thesis_angles_convert() {
        // A bent support leg: hip = 90° − θH and knee = −θK with θ from eq. 2.31–2.32.
        let hip = Vector2::new(0.0, 0.8);
        let p = ik_support(&GEOM, hip, Vector2::new(0.2, 0.0), 0.0).unwrap();
        let theta_h = (p.hip.y - p.knee.y).atan2(p.knee.x - p.hip.x);
        let theta_k = theta_h - (p.knee.y - p.heel.y).atan2(p.heel.x - p.knee.x);
        let [h, k, a] = joint_angles(&p);
        assert!((h - (std::f64::consts::FRAC_PI_2 - theta_h)).abs() < 1e-12);
        assert!((k + theta_k).abs() < 1e-12);
        assert!(k > 0.0, "knee bends forward");
        // The flat support foot: dorsiflexion = −(shank's lean) = knee − hip.
        assert!((a - (k - h)).abs() < 1e-12, "{a} vs {}", k - h);
    }

    #[test]
    fn out_of_reach_is_an_error_not_nan() {
        let hip = Vector2::new(0.0, 0.8);
        let err = ik_swing(&GEOM, hip, Vector2::new(1.2, 0.0), 0.25).unwrap_err();
        match err {
            PlanError::Unreachable {
                leg,
                t_s,
                distance_m,
                reach_max_m,
                ..
            } => {
                assert_eq!(leg, "swing");
                assert_eq!(t_s, 0.25);
                assert!(distance_m > reach_max_m);
            }
            other => panic!("{other:?}"),
        }
        assert!(ik_support(&GEOM, hip, hip, 0.0).is_err());
        assert!(ik_support(&GEOM, hip, Vector2::new(f64::NAN, 0.0), 0.0).is_err());
    }
}

#[cfg(test)]
mod round_trip {
    use super::*;

    /// The worst FK(IK) error over a deterministic sweep of the reachable swing space
    /// (printed with `--nocapture`).
    #[test]
    fn worst_swing_round_trip_error_over_a_sweep() {
        let geom = LegGeometry {
            thigh_m: 0.45,
            shank_m: 0.45,
            foot_m: 0.25,
        };
        let rho = (geom.foot_m / 2.0).atan2(geom.shank_m);
        let hip = Vector2::new(0.1, 0.75);
        let mut worst: f64 = 0.0;
        for i in 0..=200 {
            for j in 0..=200 {
                let qh = -0.9 + 2.2 * i as f64 / 200.0;
                let qk = rho + 0.02 + 2.3 * j as f64 / 200.0;
                let want = fk(&geom, hip, [qh, qk, 0.0]);
                let got = ik_swing(&geom, hip, want.centroid(), 0.0).unwrap();
                worst = worst
                    .max((got.knee - want.knee).norm())
                    .max((got.heel - want.heel).norm());
            }
        }
        println!("worst FK(IK) round-trip error over 40401 swing poses: {worst:.3e} m");
        assert!(worst < 1e-9, "{worst}");
    }
}
