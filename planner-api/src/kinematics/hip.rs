//! The hip trajectory (thesis §2.5, eq. 2.16–2.30).

use crate::traj::{CubicPolyTraj, Kin1, smoothstep_inverse};
use crate::{ExoParams, Result};

/// The piston-motion drop `s` of the hip at mid-stance for a knee bend `δ` (eq. 2.22,
/// 2.30): `α = atan2(sin δ, cos δ + L2/L1)`, `β = δ − α`, `s = L1 + L2 − L1 cos β − L2 cos α`.
pub fn piston_drop_m(thigh_m: f64, shank_m: f64, knee_bend_rad: f64) -> f64 {
    let alpha = knee_bend_rad.sin().atan2(knee_bend_rad.cos() + shank_m / thigh_m);
    let beta = knee_bend_rad - alpha;
    thigh_m + shank_m - (thigh_m * beta.cos() + shank_m * alpha.cos())
}

/// The hip's path during one swing.
#[derive(Debug, Clone, PartialEq)]
pub struct HipTrajectory {
    /// Forward motion: smoothstep from midway between the heels at lift-off to midway at
    /// touch-down.
    pub y: CubicPolyTraj,
    /// Height: `H`, dipping to `H − s` when the hip passes over the support heel.
    pub z: CubicPolyTraj,
    /// Fraction of the hip's travel at which it passes over the support heel (eq. 2.20),
    /// clamped to [0, 1].
    pub step_fraction: f64,
    /// Instant of the minimum (s).
    pub min_t_s: f64,
    /// Height of the minimum (m).
    pub min_z_m: f64,
}

impl HipTrajectory {
    /// The hip's path for a swing whose centroid goes from `start_centroid_y_m` to
    /// `goal_centroid_y_m` over `duration_s`, with the support heel at `support_heel_y_m`.
    ///
    /// Eq. 2.18–2.19 as DESIGN.md fixes them: the hip is at the midpoint of the heels,
    /// `H1.y = (Fp + Fs1 − foot/2)/2` and `H2.y = (Fs2 − foot/2 + Fp)/2`. The minimum
    /// occurs when the hip is over the support heel; because y(t) is a smoothstep, that
    /// instant is `T·h⁻¹(step%)`, which equals eq. 2.21's corrected `step%·T` for the
    /// uniform motion the thesis assumed.
    pub fn new(
        params: &ExoParams,
        support_heel_y_m: f64,
        start_centroid_y_m: f64,
        goal_centroid_y_m: f64,
        duration_s: f64,
    ) -> Result<Self> {
        let half_foot = params.foot_length_m / 2.0;
        let h1 = (support_heel_y_m + start_centroid_y_m - half_foot) / 2.0;
        let h2 = (goal_centroid_y_m - half_foot + support_heel_y_m) / 2.0;
        let y = CubicPolyTraj::new(&[h1, h2], &[0.0, duration_s])?;
        let step_fraction = if (h2 - h1).abs() < 1e-9 {
            0.5
        } else {
            ((support_heel_y_m - h1) / (h2 - h1)).clamp(0.0, 1.0)
        };
        let min_t_s = duration_s * smoothstep_inverse(step_fraction);
        let h = params.hip_height_m;
        let min_z_m = h - piston_drop_m(
            params.thigh_length_m,
            params.shank_length_m,
            params.knee_bend_rad(),
        );
        let edge = 1e-6 * duration_s;
        let z = if min_t_s <= edge {
            CubicPolyTraj::new(&[min_z_m, h], &[0.0, duration_s])?
        } else if min_t_s >= duration_s - edge {
            CubicPolyTraj::new(&[h, min_z_m], &[0.0, duration_s])?
        } else {
            CubicPolyTraj::new(&[h, min_z_m, h], &[0.0, min_t_s, duration_s])?
        };
        Ok(Self {
            y,
            z,
            step_fraction,
            min_t_s,
            min_z_m,
        })
    }

    /// Hip position and velocity at `t_s`.
    pub fn eval(&self, t_s: f64) -> (Kin1, Kin1) {
        (self.y.eval(t_s), self.z.eval(t_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piston_drop_hand_computed() {
        // Equal segments: α = β = δ/2, s = 2L(1 − cos(δ/2)).
        let s = piston_drop_m(0.45, 0.45, 20f64.to_radians());
        assert!((s - 0.9 * (1.0 - 10f64.to_radians().cos())).abs() < 1e-12);
        assert_eq!(piston_drop_m(0.4, 0.5, 0.0), 0.0);
        // Unequal segments satisfy eq. 2.24: L2 sin α = L1 sin β.
        let (l1, l2, d) = (0.42_f64, 0.48_f64, 0.5_f64);
        let a = d.sin().atan2(d.cos() + l2 / l1);
        assert!((l2 * a.sin() - l1 * (d - a).sin()).abs() < 1e-12);
    }

    #[test]
    fn hip_is_midway_and_dips_over_the_support_heel() {
        let p = ExoParams::default();
        // Experiment (a): support heel 0.235, swing centroid -0.11 -> 0.625.
        let hip = HipTrajectory::new(&p, 0.235, -0.235 + 0.125, 0.625, 1.0).unwrap();
        assert!(hip.eval(0.0).0.pos.abs() < 1e-12);
        assert!((hip.eval(1.0).0.pos - (0.5 + 0.235) / 2.0).abs() < 1e-12);
        let (y, z) = hip.eval(hip.min_t_s);
        assert!(
            (y.pos - 0.235).abs() < 1e-9,
            "hip over the heel at the minimum: {}",
            y.pos
        );
        assert!((z.pos - hip.min_z_m).abs() < 1e-12);
        assert!(hip.min_z_m < p.hip_height_m);
        assert_eq!(hip.eval(0.0).1.pos, p.hip_height_m);
    }

    #[test]
    fn landing_behind_the_support_heel_clamps() {
        let p = ExoParams::default();
        // Support heel far ahead: the hip never reaches it, the minimum is at touch-down.
        let hip = HipTrajectory::new(&p, 0.4, -0.4 + 0.125, 0.3, 1.0).unwrap();
        assert_eq!(hip.step_fraction, 1.0);
        assert_eq!(hip.eval(1.0).1.pos, hip.min_z_m);
    }
}
