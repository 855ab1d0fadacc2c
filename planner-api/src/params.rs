//! User parameters (thesis §2.3.2, §2.4, §2.5), in SI units.

use serde::{Deserialize, Serialize};

use crate::SettingError;
use crate::kinematics::AnkleModel;
use crate::settings::Validate;

/// The exoskeleton's and the user's parameters.
///
/// Defaults are the thesis's values where it gives them (foot length, max step length,
/// safe distance, max step height, low-obstacle limit, knee bend, the 1 cm enlargement
/// margin and the 45° foot tilt of algorithm 10). Where it is silent (segment lengths,
/// hip height, foot width, gap between the feet, step duration) the defaults are those of
/// an adult of about 1.75 m, chosen so that every thesis experiment is reachable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExoParams {
    /// Foot length, heel to toe (m).
    pub foot_length_m: f64,
    /// Foot width (m): the width of a track.
    pub foot_width_m: f64,
    /// Inner gap between the two feet in the frontal plane (the thesis's `distBtFeet`, m).
    pub feet_gap_m: f64,
    /// Longest step: farthest foothold ahead of the camera origin (m).
    pub max_step_length_m: f64,
    /// Duration of the swing (s).
    pub step_duration_s: f64,
    /// Longest swing the gates may stretch a step to when its joint rates are too fast
    /// (s); equal to `step_duration_s` disables time scaling.
    pub max_step_duration_s: f64,
    /// Fraction of the swing during which the foot lifts without moving forward.
    pub lift_off_delay: f64,
    /// Minimum distance between a foothold and an obstacle (the thesis's `safeDist`, m).
    pub safe_dist_m: f64,
    /// Highest the foot centroid may be lifted (m).
    pub max_step_height_m: f64,
    /// Obstacles this tall or taller block a track (m).
    pub max_obstacle_height_m: f64,
    /// Margin added to half the foot length when enlarging obstacles (m).
    pub enlarge_margin_m: f64,
    /// Largest foot pitch assumed during the swing, for the vertical enlargement (deg).
    pub foot_tilt_deg: f64,
    /// Thigh length L1, hip to knee (m).
    pub thigh_length_m: f64,
    /// Shank length L2, knee to heel (m).
    pub shank_length_m: f64,
    /// Hip height H in double support (m); 10 % (L1 + L2) <= H <= L1 + L2.
    pub hip_height_m: f64,
    /// Knee bend δ of the support leg at mid-stance (deg).
    pub knee_bend_deg: f64,
    /// How the swing foot is held: `"level"` (sole parallel to the floor, driven ankle) or
    /// `"fixed"` (the thesis's foot at 90° to the shank; its toe dips below the floor).
    pub ankle: AnkleModel,
    /// Smallest distance the legs (thigh, shank, sole of both) must keep from the raw
    /// obstacle profile (m); 0 forbids only contact.
    pub leg_margin_m: f64,
    /// When the legs come closer than `leg_margin_m`, the step is re-planned with the
    /// enlargement margin raised in 1 cm steps up to this much more (m); 0 disables it.
    pub max_replan_margin_m: f64,
}

impl Default for ExoParams {
    fn default() -> Self {
        Self {
            foot_length_m: 0.25,
            foot_width_m: 0.10,
            feet_gap_m: 0.10,
            max_step_length_m: 0.75,
            step_duration_s: 1.0,
            max_step_duration_s: 2.0,
            lift_off_delay: 0.3,
            safe_dist_m: 0.10,
            max_step_height_m: 0.40,
            max_obstacle_height_m: 0.20,
            enlarge_margin_m: 0.01,
            foot_tilt_deg: 45.0,
            thigh_length_m: 0.45,
            shank_length_m: 0.45,
            hip_height_m: 0.75,
            knee_bend_deg: 20.0,
            ankle: AnkleModel::Level,
            leg_margin_m: 0.0,
            max_replan_margin_m: 0.05,
        }
    }
}

impl Validate for ExoParams {
    const SECTION: &'static str = "exo";

    /// Checks every field; the error names the field, its value and the allowed range.
    fn validate(&self) -> Result<(), SettingError> {
        let positive = [
            ("foot_length_m", self.foot_length_m),
            ("foot_width_m", self.foot_width_m),
            ("max_step_length_m", self.max_step_length_m),
            ("step_duration_s", self.step_duration_s),
            ("max_step_height_m", self.max_step_height_m),
            ("max_obstacle_height_m", self.max_obstacle_height_m),
            ("thigh_length_m", self.thigh_length_m),
            ("shank_length_m", self.shank_length_m),
            ("hip_height_m", self.hip_height_m),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(Self::invalid(field, value, "a finite value > 0"));
            }
        }
        let non_negative = [
            ("feet_gap_m", self.feet_gap_m),
            ("safe_dist_m", self.safe_dist_m),
            ("enlarge_margin_m", self.enlarge_margin_m),
            ("leg_margin_m", self.leg_margin_m),
            ("max_replan_margin_m", self.max_replan_margin_m),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Self::invalid(field, value, "a finite value >= 0"));
            }
        }
        check_lift_off_delay(self.lift_off_delay)?;
        if !(self.max_step_duration_s.is_finite() && self.max_step_duration_s >= self.step_duration_s) {
            return Err(Self::invalid(
                "max_step_duration_s",
                self.max_step_duration_s,
                format!("finite and at least step_duration_s = {}", self.step_duration_s),
            ));
        }
        check_range("foot_tilt_deg", self.foot_tilt_deg, 0.0, 90.0)?;
        check_range("knee_bend_deg", self.knee_bend_deg, 0.0, 90.0)?;
        let leg_m = self.thigh_length_m + self.shank_length_m;
        check_range("hip_height_m", self.hip_height_m, 0.1 * leg_m, leg_m)?;
        if self.max_step_length_m <= self.foot_length_m {
            return Err(Self::invalid(
                "max_step_length_m",
                self.max_step_length_m,
                format!("more than foot_length_m = {}", self.foot_length_m),
            ));
        }
        if self.max_obstacle_height_m > self.max_step_height_m {
            return Err(Self::invalid(
                "max_obstacle_height_m",
                self.max_obstacle_height_m,
                format!("at most max_step_height_m = {}", self.max_step_height_m),
            ));
        }
        Ok(())
    }
}

impl ExoParams {
    /// Horizontal obstacle enlargement: half the foot plus the margin (algorithm 10's
    /// `safeDist`, not to be confused with [`Self::safe_dist_m`]).
    pub fn enlarge_dy_m(&self) -> f64 {
        self.foot_length_m / 2.0 + self.enlarge_margin_m
    }

    /// Eq. 2.10: the least distance a foot's edge keeps from an obstacle `height_m` tall,
    /// `height + safe_dist − foot/2`, never below 0 (m).
    pub fn min_obstacle_distance_m(&self, height_m: f64) -> f64 {
        (height_m + self.safe_dist_m - self.foot_length_m / 2.0).max(0.0)
    }

    /// Vertical obstacle enlargement: `enlarge_dy_m · sin(foot_tilt)`.
    pub fn enlarge_dz_m(&self) -> f64 {
        self.enlarge_dy_m() * self.foot_tilt_deg.to_radians().sin()
    }

    /// Knee bend δ in radians.
    pub fn knee_bend_rad(&self) -> f64 {
        self.knee_bend_deg.to_radians()
    }
}

/// Largest lift-off delay (fraction of the swing): the foot must travel in what is left.
pub const MAX_LIFT_OFF_DELAY: f64 = 0.9;

/// Checks a lift-off delay against [0, [`MAX_LIFT_OFF_DELAY`]], the one bound every
/// user of the timing shares.
pub fn check_lift_off_delay(value: f64) -> Result<(), SettingError> {
    check_range("lift_off_delay", value, 0.0, MAX_LIFT_OFF_DELAY)
}

fn check_range(field: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), SettingError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ExoParams::invalid(field, value, format!("in [{lo}, {hi}]")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(err: SettingError) -> &'static str {
        assert_eq!(err.section, "exo");
        err.key
    }

    #[test]
    fn defaults_are_valid_and_the_thesis_values() {
        let p = ExoParams::default();
        p.validate().unwrap();
        assert_eq!(p.foot_length_m, 0.25);
        assert_eq!(p.max_step_length_m, 0.75);
        assert_eq!(p.max_step_height_m, 0.40);
        // Algorithm 10: safe = foot/2 + 1 cm; thesis experiment (c): initial height 9.5 cm.
        assert!((p.enlarge_dy_m() - 0.135).abs() < 1e-12);
        assert!((p.enlarge_dz_m() - 0.135 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
    }

    #[test]
    fn toml_round_trip() {
        let p = ExoParams {
            hip_height_m: 0.8,
            knee_bend_deg: 15.0,
            ..ExoParams::default()
        };
        let text = toml::to_string(&p).unwrap();
        let back: ExoParams = toml::from_str(&text).unwrap();
        assert_eq!(p, back);
    }

    #[test]
    fn unknown_key_is_rejected_by_name() {
        let err = toml::from_str::<ExoParams>("foot_lenght_m = 0.2").unwrap_err();
        assert!(err.to_string().contains("foot_lenght_m"), "{err}");
    }

    #[test]
    fn every_validation_error_names_its_field() {
        type Edit = fn(&mut ExoParams);
        let cases: &[(&str, Edit)] = &[
            ("foot_length_m", |p| p.foot_length_m = 0.0),
            ("foot_width_m", |p| p.foot_width_m = -0.1),
            ("max_step_length_m", |p| p.max_step_length_m = f64::NAN),
            ("step_duration_s", |p| p.step_duration_s = f64::INFINITY),
            ("max_step_height_m", |p| p.max_step_height_m = 0.0),
            ("max_obstacle_height_m", |p| p.max_obstacle_height_m = -1.0),
            ("thigh_length_m", |p| p.thigh_length_m = 0.0),
            ("shank_length_m", |p| p.shank_length_m = -0.4),
            ("feet_gap_m", |p| p.feet_gap_m = -0.01),
            ("safe_dist_m", |p| p.safe_dist_m = f64::NAN),
            ("enlarge_margin_m", |p| p.enlarge_margin_m = -0.01),
            ("lift_off_delay", |p| p.lift_off_delay = 1.0),
            ("foot_tilt_deg", |p| p.foot_tilt_deg = 91.0),
            ("knee_bend_deg", |p| p.knee_bend_deg = -5.0),
            ("hip_height_m", |p| p.hip_height_m = 0.95),
            ("hip_height_m", |p| p.hip_height_m = 0.08),
            ("max_step_length_m", |p| p.max_step_length_m = 0.2),
            ("max_obstacle_height_m", |p| p.max_obstacle_height_m = 0.5),
            ("max_step_duration_s", |p| p.max_step_duration_s = 0.5),
            ("max_step_duration_s", |p| p.max_step_duration_s = f64::NAN),
            ("leg_margin_m", |p| p.leg_margin_m = -0.01),
            ("max_replan_margin_m", |p| p.max_replan_margin_m = f64::INFINITY),
        ];
        for (field, edit) in cases {
            let mut p = ExoParams::default();
            edit(&mut p);
            let err = p.validate().unwrap_err();
            let text = err.to_string();
            assert_eq!(field_of(err), *field, "{text}");
            assert!(text.contains(field), "{text}");
        }
    }

    #[test]
    fn hip_height_bounds_are_inclusive() {
        let mut p = ExoParams {
            hip_height_m: 0.9,
            ..ExoParams::default()
        };
        p.validate().unwrap();
        p.hip_height_m = 0.0901;
        p.validate().unwrap();
    }
}
