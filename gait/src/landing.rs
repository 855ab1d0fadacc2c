//! When a step has landed — the one rule of the walk, the simulated world and the node:
//! once its trajectory has ended and every joint it drives is within `[gait]
//! arrival_tolerance_deg` of its last sample. A step whose legs have not arrived
//! [`ARRIVAL_TIMEOUT_S`] after its end is given up (a fault, a torque limit, a controller
//! holding after its planner died): its foot is not taken for landed.

use planner_api::kinematics::{JOINT_NAMES, joint_index_of};

use crate::settings::GaitConfig;

/// A step whose legs are not at its last sample this long after its end is given up (s).
pub const ARRIVAL_TIMEOUT_S: f64 = 3.0;

/// When a trajectory starting at `start_utime` (µs) and lasting `duration_s` ends (µs),
/// as every process reckons it; `None` beyond the end of time.
pub fn end_utime(start_utime: i64, duration_s: f64) -> Option<i64> {
    start_utime.checked_add((duration_s * 1e6) as i64)
}

/// How far a step has come.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    /// Its trajectory has not ended.
    Swinging,
    /// It has ended; `joint` (an index in [`JOINT_NAMES`] order) is still `off_rad` from
    /// its last sample.
    Arriving {
        /// The first joint not yet arrived.
        joint: usize,
        /// How far it is from its last sample (rad).
        off_rad: f64,
    },
    /// Every joint it drives is at its last sample: the step has landed.
    Landed,
    /// The legs have not arrived within [`ARRIVAL_TIMEOUT_S`] of its end.
    GivenUp {
        /// The first joint not arrived.
        joint: usize,
        /// How far it is from its last sample (rad).
        off_rad: f64,
    },
}

/// A step's landing, judged from the measured joint angles.
#[derive(Debug, Clone, PartialEq)]
pub struct Landing {
    end_utime: i64,
    /// The last sample of each joint the trajectory drives: (index in [`JOINT_NAMES`]
    /// order, angle in rad).
    last: Vec<(usize, f64)>,
    tolerance_rad: f64,
}

impl Landing {
    /// The landing of a trajectory of the joints `names` whose last sample is `last_q`
    /// (rad, one per name) and which ends at `end_utime` (µs). Names exoplan does not
    /// drive are ignored.
    pub fn new<S: AsRef<str>>(names: &[S], last_q: &[f64], end_utime: i64, settings: &GaitConfig) -> Self {
        let last = names
            .iter()
            .zip(last_q)
            .filter_map(|(name, &q)| Some((joint_index_of(name.as_ref())?, q)))
            .collect();
        Self {
            end_utime,
            last,
            tolerance_rad: settings.arrival_tolerance_deg.to_radians(),
        }
    }

    /// When the trajectory ends (µs).
    pub fn end_utime(&self) -> i64 {
        self.end_utime
    }

    /// The step's progress with the joints at `q` ([`JOINT_NAMES`] order) at `utime` (µs).
    pub fn observe(&self, q: &[f64; 6], utime: i64) -> Progress {
        if utime < self.end_utime {
            return Progress::Swinging;
        }
        let away = self
            .last
            .iter()
            .map(|&(k, want)| (k, (q[k] - want).abs()))
            .find(|&(_, off)| off.is_nan() || off > self.tolerance_rad);
        match away {
            None => Progress::Landed,
            Some((joint, off_rad)) => {
                if utime.saturating_sub(self.end_utime) as f64 * 1e-6 > ARRIVAL_TIMEOUT_S {
                    Progress::GivenUp { joint, off_rad }
                } else {
                    Progress::Arriving { joint, off_rad }
                }
            }
        }
    }
}

impl Progress {
    /// The name of the joint not arrived, when there is one.
    pub fn joint_name(&self) -> Option<&'static str> {
        match self {
            Progress::Arriving { joint, .. } | Progress::GivenUp { joint, .. } => {
                JOINT_NAMES.get(*joint).copied()
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn landing() -> Landing {
        let names = ["right_knee", "left_hip", "left_elbow"];
        Landing::new(&names, &[0.5, -0.2, 9.0], 1_000_000, &GaitConfig::default())
    }

    /// Not before the end; then only once every driven joint is within the tolerance of
    /// its last sample; given up after the timeout; joints it does not drive are ignored.
    #[test]
    fn a_step_lands_when_its_joints_arrive_after_its_end() {
        let l = landing();
        let mut q = [0.0; 6];
        q[3] = 0.5;
        q[0] = -0.2;
        assert_eq!(l.observe(&q, 999_999), Progress::Swinging);
        assert_eq!(l.observe(&q, 1_000_000), Progress::Landed);
        let tol = GaitConfig::default().arrival_tolerance_deg.to_radians();
        q[3] = 0.5 + 1.5 * tol;
        let p = l.observe(&q, 1_500_000);
        assert!(matches!(p, Progress::Arriving { joint: 3, .. }), "{p:?}");
        assert_eq!(p.joint_name(), Some("right_knee"));
        let late = 1_000_000 + (ARRIVAL_TIMEOUT_S * 1e6) as i64 + 1;
        assert!(matches!(l.observe(&q, late), Progress::GivenUp { joint: 3, .. }));
        q[3] = 0.5 + 0.5 * tol;
        assert_eq!(l.observe(&q, late), Progress::Landed);
        // A NaN angle has not arrived.
        q[0] = f64::NAN;
        assert!(matches!(
            l.observe(&q, 1_500_000),
            Progress::Arriving { joint: 0, .. }
        ));
    }
}
