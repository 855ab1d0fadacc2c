//! The joint limits (`[joints]`): the one set the pipeline's gates and the joint
//! controller both enforce, so a step the planner publishes is one the controller accepts.

use serde::{Deserialize, Serialize};

use crate::SettingError;
use crate::kinematics::{JointKind, JointTrajectory, joint_by_name};
use crate::settings::Validate;

/// Position limits of each joint kind (both legs alike) and the joint rate limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointLimits {
    /// Hip flexion, lowest (deg; negative = thigh behind the hip).
    pub hip_min_deg: f64,
    /// Hip flexion, highest (deg).
    pub hip_max_deg: f64,
    /// Knee flexion, lowest (deg; 0 = straight).
    pub knee_min_deg: f64,
    /// Knee flexion, highest (deg).
    pub knee_max_deg: f64,
    /// Ankle dorsiflexion, lowest (deg; negative = toes down from perpendicular).
    pub ankle_min_deg: f64,
    /// Ankle dorsiflexion, highest (deg). The `level` sole needs much of it: ≥ 45° at
    /// lift-off with the default crouched hip height, up to ~95° over a 35 cm step.
    pub ankle_max_deg: f64,
    /// Largest joint rate, every joint (rad/s).
    pub max_rate_rad_s: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self {
            hip_min_deg: -30.0,
            hip_max_deg: 110.0,
            knee_min_deg: 0.0,
            knee_max_deg: 150.0,
            ankle_min_deg: -30.0,
            ankle_max_deg: 100.0,
            max_rate_rad_s: 6.0,
        }
    }
}

/// A joint trajectory that breaks a limit: which joint, where, and by how much.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitViolation {
    /// An angle outside its joint's range.
    #[error("{joint} = {value_deg:.1}° at t = {t_s:.3} s is outside [{min_deg:.1}°, {max_deg:.1}°]")]
    Position {
        /// The joint's name.
        joint: String,
        /// When.
        t_s: f64,
        /// The angle (deg).
        value_deg: f64,
        /// The range (deg).
        min_deg: f64,
        /// The range (deg).
        max_deg: f64,
    },
    /// A rate above the limit.
    #[error("{joint} rate {rate_rad_s:.2} rad/s at t = {t_s:.3} s is above the limit {limit_rad_s} rad/s")]
    Rate {
        /// The joint's name.
        joint: String,
        /// When.
        t_s: f64,
        /// The rate (rad/s, signed).
        rate_rad_s: f64,
        /// The limit (rad/s).
        limit_rad_s: f64,
    },
    /// A joint the limits do not know.
    #[error("unknown joint `{joint}`")]
    UnknownJoint {
        /// The name.
        joint: String,
    },
}

/// How far the mean rate between two samples may exceed the rate limit: a smooth motion
/// whose sampled rates are within the limit can peak slightly above it between samples,
/// and its chord with it; at the 100 Hz of the published trajectories the excess is far
/// below this.
pub const CHORD_RATE_TOLERANCE: f64 = 1.05;

impl Validate for JointLimits {
    const SECTION: &'static str = "joints";

    /// Every key finite, each minimum below its maximum, the rate positive.
    fn validate(&self) -> Result<(), SettingError> {
        let bad = |key, value, reason: &str| Self::invalid(key, value, reason);
        for (key, value) in [
            ("hip_min_deg", self.hip_min_deg),
            ("hip_max_deg", self.hip_max_deg),
            ("knee_min_deg", self.knee_min_deg),
            ("knee_max_deg", self.knee_max_deg),
            ("ankle_min_deg", self.ankle_min_deg),
            ("ankle_max_deg", self.ankle_max_deg),
        ] {
            if !(value.is_finite() && value.abs() <= 180.0) {
                return Err(bad(key, value, "finite, within ±180°"));
            }
        }
        for (min_key, min, max_key, max) in [
            ("hip_min_deg", self.hip_min_deg, "hip_max_deg", self.hip_max_deg),
            (
                "knee_min_deg",
                self.knee_min_deg,
                "knee_max_deg",
                self.knee_max_deg,
            ),
            (
                "ankle_min_deg",
                self.ankle_min_deg,
                "ankle_max_deg",
                self.ankle_max_deg,
            ),
        ] {
            if min >= max {
                return Err(bad(min_key, min, &format!("below {max_key} = {max}")));
            }
        }
        if !(self.max_rate_rad_s.is_finite() && self.max_rate_rad_s > 0.0) {
            return Err(bad("max_rate_rad_s", self.max_rate_rad_s, "finite and > 0"));
        }
        Ok(())
    }
}

impl JointLimits {
    /// The range of a joint kind (rad).
    pub fn range_rad(&self, kind: JointKind) -> (f64, f64) {
        let (lo, hi) = match kind {
            JointKind::Hip => (self.hip_min_deg, self.hip_max_deg),
            JointKind::Knee => (self.knee_min_deg, self.knee_max_deg),
            JointKind::Ankle => (self.ankle_min_deg, self.ankle_max_deg),
        };
        (lo.to_radians(), hi.to_radians())
    }

    /// The range of a joint by name (rad), `None` for an unknown name.
    pub fn range_of(&self, joint: &str) -> Option<(f64, f64)> {
        joint_by_name(joint).map(|(_, kind)| self.range_rad(kind))
    }

    /// Checks samples `(t_s, q, qd)` of the joints `names`: every angle in its range, every
    /// rate within the limit — the declared rate of each sample, and the mean rate between
    /// consecutive samples (so a jump declared with a zero rate is caught), the latter within
    /// `CHORD_RATE_TOLERANCE` (1.05); a move between samples without time between them is an
    /// infinite rate. The first violation of position (earliest sample) is reported before
    /// any rate violation, and among rate violations the worst by its ratio to its limit.
    pub fn check<'a, N: AsRef<str>>(
        &self,
        names: &[N],
        samples: impl IntoIterator<Item = (f64, &'a [f64], &'a [f64])>,
    ) -> Result<(), LimitViolation> {
        let ranges: Vec<(f64, f64)> = names
            .iter()
            .map(|n| {
                self.range_of(n.as_ref())
                    .ok_or_else(|| LimitViolation::UnknownJoint {
                        joint: n.as_ref().to_owned(),
                    })
            })
            .collect::<Result<_, _>>()?;
        let mut fastest: Option<LimitViolation> = None;
        let mut fastest_rate = self.max_rate_rad_s;
        let chord_limit = self.max_rate_rad_s * CHORD_RATE_TOLERANCE;
        let mut previous: Option<(f64, &[f64])> = None;
        for (t_s, q, qd) in samples {
            if let Some((t0, q0)) = previous.replace((t_s, q)) {
                for (j, (&a, &b)) in q0.iter().zip(q).enumerate().take(ranges.len()) {
                    // A move with no time for it (a repeated or backward time) is an
                    // infinite rate; standing still then is none.
                    let r = if t_s > t0 {
                        (b - a) / (t_s - t0)
                    } else if b == a {
                        0.0
                    } else {
                        f64::INFINITY.copysign(b - a)
                    };
                    if r.abs() > chord_limit && r.abs() / CHORD_RATE_TOLERANCE > fastest_rate {
                        fastest_rate = r.abs() / CHORD_RATE_TOLERANCE;
                        fastest = Some(LimitViolation::Rate {
                            joint: names[j].as_ref().to_owned(),
                            t_s,
                            rate_rad_s: r,
                            limit_rad_s: self.max_rate_rad_s,
                        });
                    }
                }
            }
            for (j, &(lo, hi)) in ranges.iter().enumerate() {
                let (v, r) = (
                    q.get(j).copied().unwrap_or(f64::NAN),
                    qd.get(j).copied().unwrap_or(f64::NAN),
                );
                if !(v >= lo && v <= hi) {
                    return Err(LimitViolation::Position {
                        joint: names[j].as_ref().to_owned(),
                        t_s,
                        value_deg: v.to_degrees(),
                        min_deg: lo.to_degrees(),
                        max_deg: hi.to_degrees(),
                    });
                }
                if r.is_nan() || r.abs() > fastest_rate {
                    fastest_rate = if r.is_nan() { f64::INFINITY } else { r.abs() };
                    fastest = Some(LimitViolation::Rate {
                        joint: names[j].as_ref().to_owned(),
                        t_s,
                        rate_rad_s: r,
                        limit_rad_s: self.max_rate_rad_s,
                    });
                }
            }
        }
        fastest.map_or(Ok(()), Err)
    }

    /// [`Self::check`] of a planned joint trajectory.
    pub fn check_trajectory(&self, j: &JointTrajectory) -> Result<(), LimitViolation> {
        self.check(
            j.names,
            j.t_s
                .iter()
                .zip(j.q_rad.iter().zip(&j.qd_rad_s))
                .map(|(&t, (q, qd))| (t, q.as_slice(), qd.as_slice())),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(l: &JointLimits, q: [f64; 6], qd: [f64; 6]) -> Result<(), LimitViolation> {
        let names = crate::kinematics::JOINT_NAMES;
        l.check(&names, [(0.5, &q[..], &qd[..])])
    }

    #[test]
    fn the_default_limits_are_valid_and_judge_each_joint() {
        let l = JointLimits::default();
        l.validate().unwrap();
        check(&l, [0.0; 6], [0.0; 6]).unwrap();
        // The right knee (index 3) bent backwards.
        let e = check(&l, [0.0, 0.0, 0.0, -0.1, 0.0, 0.0], [0.0; 6]).unwrap_err();
        assert!(
            e.to_string().contains("right_knee") && e.to_string().contains("outside"),
            "{e}"
        );
        // The left ankle (index 4) past -30°.
        let e = check(&l, [0.0, 0.0, 0.0, 0.0, -0.6, 0.0], [0.0; 6]).unwrap_err();
        assert!(e.to_string().contains("left_ankle"), "{e}");
        // The fastest of two joints over the rate limit is named.
        let e = check(&l, [0.0; 6], [0.0, 6.5, 0.0, 0.0, 0.0, -7.0]).unwrap_err();
        assert!(
            matches!(&e, LimitViolation::Rate { joint, rate_rad_s, .. } if joint == "right_ankle" && *rate_rad_s == -7.0),
            "{e}"
        );
        // Exactly at a limit is allowed; NaN never is.
        check(&l, [110f64.to_radians(), 0.0, 0.0, 0.0, 0.0, 0.0], [6.0; 6]).unwrap();
        assert!(check(&l, [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0; 6]).is_err());
        assert!(check(&l, [0.0; 6], [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]).is_err());
        let e = l
            .check(&["left_elbow"], [(0.0, &[0.0][..], &[0.0][..])])
            .unwrap_err();
        assert!(e.to_string().contains("left_elbow"), "{e}");
    }

    #[test]
    fn a_jump_between_samples_is_a_rate_whatever_rate_is_declared() {
        let l = JointLimits::default();
        let names = ["left_hip", "left_knee"];
        let (a, b, c) = ([0.1, 0.2], [0.1, 0.3], [0.1, 0.3]);
        // 0.1 rad in 10 ms on the knee: 10 rad/s, declared as still.
        let e = l
            .check(
                &names,
                [
                    (0.0, &a[..], &[0.0; 2][..]),
                    (0.01, &b[..], &[0.0; 2][..]),
                    (0.02, &c[..], &[0.0; 2][..]),
                ],
            )
            .unwrap_err();
        assert!(
            matches!(&e, LimitViolation::Rate { joint, t_s, rate_rad_s, .. } if joint == "left_knee" && *t_s == 0.01 && (rate_rad_s - 10.0).abs() < 1e-9),
            "{e}"
        );
        // A jump at a repeated time is an infinite rate; a repeated sample is none.
        let e = l
            .check(
                &names,
                [(0.0, &a[..], &[0.0; 2][..]), (0.0, &b[..], &[0.0; 2][..])],
            )
            .unwrap_err();
        assert!(
            matches!(&e, LimitViolation::Rate { rate_rad_s, .. } if *rate_rad_s == f64::INFINITY),
            "{e}"
        );
        l.check(
            &names,
            [(0.0, &a[..], &[0.0; 2][..]), (0.0, &a[..], &[0.0; 2][..])],
        )
        .unwrap();
        // The same step over 20 ms (5 rad/s) and a chord up to the tolerance pass.
        l.check(
            &names,
            [(0.0, &a[..], &[0.0; 2][..]), (0.02, &b[..], &[0.0; 2][..])],
        )
        .unwrap();
        let edge = [0.1, 0.2 + 0.01 * 6.0 * CHORD_RATE_TOLERANCE * 0.999];
        l.check(
            &names,
            [(0.0, &a[..], &[0.0; 2][..]), (0.01, &edge[..], &[6.0; 2][..])],
        )
        .unwrap();
        let over = [0.1, 0.2 + 0.01 * 6.0 * CHORD_RATE_TOLERANCE * 1.001];
        assert!(
            l.check(
                &names,
                [(0.0, &a[..], &[0.0; 2][..]), (0.01, &over[..], &[6.0; 2][..])]
            )
            .is_err()
        );
    }

    #[test]
    fn an_invalid_limit_set_names_its_key() {
        type Edit = fn(&mut JointLimits);
        let cases: &[(&str, Edit)] = &[
            ("hip_min_deg", |l| l.hip_min_deg = 120.0),
            ("knee_min_deg", |l| l.knee_min_deg = l.knee_max_deg),
            ("ankle_max_deg", |l| l.ankle_max_deg = f64::NAN),
            ("ankle_min_deg", |l| l.ankle_min_deg = 105.0),
            ("max_rate_rad_s", |l| l.max_rate_rad_s = 0.0),
            ("max_rate_rad_s", |l| l.max_rate_rad_s = f64::INFINITY),
            ("hip_max_deg", |l| l.hip_max_deg = 1e9),
        ];
        for (key, edit) in cases {
            let mut l = JointLimits::default();
            edit(&mut l);
            let e = l.validate().unwrap_err();
            assert_eq!(e.key, *key, "{e}");
            assert!(e.to_string().contains(key), "{e}");
        }
    }
}
