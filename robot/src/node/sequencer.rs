//! The node's own gait (`[gait] source = "internal"`): the stance read from the joint
//! status, each step followed until the legs have arrived at its last sample, the feet
//! alternated, and the next step allowed after `double_support_s`. Odometry is FK of the
//! measured angles with the support foot fixed on the floor, in the node's own world frame
//! (y forward, 0 at the pelvis where the node started).

use gait::landing::{Landing, Progress, end_utime};
use gait::legs::{measured_poses, poses_at_hip};
use gait::{GaitConfig, Stance};
use planner_api::kinematics::{JointTrajectory, LegGeometry, LegPose, Side};

#[derive(Debug, Clone, PartialEq)]
enum Phase {
    /// No stance known yet.
    Unknown,
    /// Both feet on the floor since this time.
    Standing { since_utime: i64 },
    /// A step under way, landing by the one rule.
    Stepping(Landing),
}

/// The internal gait's state.
#[derive(Debug, Clone)]
pub struct Sequencer {
    geom: LegGeometry,
    settings: GaitConfig,
    swing: Side,
    heels: [f64; 2],
    phase: Phase,
    landed: u64,
    /// Why no step can be planned now, when that is not just waiting.
    pub waiting_for: Option<String>,
}

impl Sequencer {
    /// Before the first joint status; `default_swing` swings first when the heels are level.
    pub fn new(geom: LegGeometry, settings: &GaitConfig, default_swing: Side) -> Self {
        Self {
            geom,
            settings: settings.clone(),
            swing: default_swing,
            heels: [0.0; 2],
            phase: Phase::Unknown,
            landed: 0,
            waiting_for: Some("no joint status yet: the stance is unknown".into()),
        }
    }

    /// Says why no step can be planned, in the kept message's buffer: a state that lasts
    /// (a foot held up) allocates nothing on each joint status.
    fn wait_for(&mut self, why: std::fmt::Arguments<'_>) {
        use std::fmt::Write;
        let w = self.waiting_for.get_or_insert_with(String::new);
        w.clear();
        // Writing into a String cannot fail.
        let _ = w.write_fmt(why);
    }

    /// Steps landed so far.
    pub fn landed(&self) -> u64 {
        self.landed
    }

    /// The leg that swings next (or now).
    pub fn swing(&self) -> Side {
        self.swing
    }

    /// The measured legs in the node's world frame (the support foot at its heel).
    pub fn poses(&self, q: &[f64; 6]) -> Option<[LegPose; 2]> {
        (self.phase != Phase::Unknown)
            .then(|| measured_poses(&self.geom, q, self.swing, self.heels[self.swing.other().index()]))
    }

    /// Takes the measured angles `q` at `utime`: learns the stance, or lands a step.
    pub fn observe(&mut self, q: &[f64; 6], utime: i64) {
        match &self.phase {
            Phase::Unknown => {
                let [l, r] = poses_at_hip(&self.geom, q);
                let rise = (l.heel.y - r.heel.y).abs();
                if rise > self.settings.standing_tolerance_m {
                    let tolerance = self.settings.standing_tolerance_m;
                    self.wait_for(format_args!(
                        "the heels differ by {:.1} cm in height (more than [gait] \
                         standing_tolerance_m = {tolerance} m): not both feet on the floor, no step planned",
                        rise * 100.0,
                    ));
                    return;
                }
                self.heels = [l.heel.x, r.heel.x];
                // The trailing foot swings; level heels keep the default.
                if (l.heel.x - r.heel.x).abs() > 0.01 {
                    self.swing = if l.heel.x < r.heel.x {
                        Side::Left
                    } else {
                        Side::Right
                    };
                }
                self.phase = Phase::Standing { since_utime: utime };
                self.waiting_for = None;
            }
            Phase::Standing { .. } => {}
            Phase::Stepping(landing) => {
                let progress = landing.observe(q, utime);
                match progress {
                    Progress::Swinging => return,
                    Progress::Landed => {}
                    p @ (Progress::Arriving { off_rad, .. } | Progress::GivenUp { off_rad, .. }) => {
                        // Legs that never arrive (a fault, a torque limit): the stance is
                        // read again from the joints, and no step comes from a foot in the air.
                        self.wait_for(format_args!(
                            "the step ended but {} is {:.1}° from its last sample",
                            p.joint_name().unwrap_or("a joint"),
                            off_rad.to_degrees(),
                        ));
                        if matches!(p, Progress::GivenUp { .. }) {
                            self.phase = Phase::Unknown;
                        }
                        return;
                    }
                }
                let support = self.swing.other();
                let poses = measured_poses(&self.geom, q, self.swing, self.heels[support.index()]);
                self.heels[self.swing.index()] = poses[self.swing.index()].heel.x;
                self.swing = support;
                self.landed += 1;
                self.phase = Phase::Standing { since_utime: utime };
                self.waiting_for = None;
            }
        }
    }

    /// The stance to plan from, once both feet have stood for `double_support_s`.
    pub fn ready(&self, utime: i64) -> Option<Stance> {
        let Phase::Standing { since_utime } = self.phase else {
            return None;
        };
        (utime.saturating_sub(since_utime) as f64 * 1e-6 >= self.settings.double_support_s).then_some(
            Stance {
                swing: self.swing,
                swing_heel_y_m: self.heels[self.swing.index()],
                support_heel_y_m: self.heels[self.swing.other().index()],
            },
        )
    }

    /// A step's trajectory starting at `start_utime` was sent.
    pub fn started(&mut self, joints: &JointTrajectory, start_utime: i64) {
        let duration = joints.t_s.last().copied().unwrap_or(0.0);
        let last = joints.q_rad.last().map_or(&[][..], Vec::as_slice);
        self.phase = Phase::Stepping(Landing::new(
            joints.names,
            last,
            end_utime(start_utime, duration).unwrap_or(i64::MAX),
            &self.settings,
        ));
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report
    use super::*;
    use gait::landing::ARRIVAL_TIMEOUT_S;
    use planner_api::kinematics::{JOINT_NAMES, ik_support, joint_angles};

    fn standing(geom: &LegGeometry, hip_m: f64, left_heel: f64, right_heel: f64) -> [f64; 6] {
        let hip = nalgebra::Vector2::new(0.0, hip_m);
        let l = joint_angles(&ik_support(geom, hip, nalgebra::Vector2::new(left_heel, 0.0), 0.0).unwrap());
        let r = joint_angles(&ik_support(geom, hip, nalgebra::Vector2::new(right_heel, 0.0), 0.0).unwrap());
        [l[0], l[1], r[0], r[1], l[2], r[2]]
    }

    fn config() -> (LegGeometry, GaitConfig) {
        (
            LegGeometry::from(&planner_api::ExoParams::default()),
            GaitConfig::default(),
        )
    }

    /// The stance comes from the measured angles: the trailing foot swings, from where
    /// it stands; a raised foot is no stance.
    #[test]
    fn the_stance_is_read_from_the_joints() {
        let (geom, settings) = config();
        let mut s = Sequencer::new(geom, &settings, Side::Right);
        assert_eq!(s.ready(0), None);
        s.observe(&standing(&geom, 0.75, 0.2, -0.2), 0);
        let st = s.ready(1_000_000).unwrap();
        assert_eq!(st.swing, Side::Right);
        assert!((st.swing_heel_y_m + 0.2).abs() < 1e-6 && (st.support_heel_y_m - 0.2).abs() < 1e-6);
        // Not before double support is over.
        assert_eq!(s.ready((settings.double_support_s * 0.5e6) as i64), None);
        let mut s = Sequencer::new(geom, &settings, Side::Right);
        s.observe(&standing(&geom, 0.75, -0.15, 0.25), 0);
        assert_eq!(s.ready(1_000_000).unwrap().swing, Side::Left);
        // The left foot 5 cm up: its hip flexed, knee bent more.
        let mut q = standing(&geom, 0.75, 0.2, -0.2);
        q[1] += 0.4;
        let mut s = Sequencer::new(geom, &settings, Side::Right);
        s.observe(&q, 0);
        assert_eq!(s.ready(1_000_000), None);
        assert!(
            s.waiting_for.as_deref().unwrap().contains("not both feet"),
            "{:?}",
            s.waiting_for
        );
        // The foot held up: each joint status rewrites the reason in the same buffer.
        let first = s.waiting_for.clone().unwrap();
        let buffer = s.waiting_for.as_ref().unwrap().as_ptr();
        q[1] += 0.05;
        s.observe(&q, 10_000);
        let again = s.waiting_for.as_deref().unwrap();
        assert_ne!(again, first, "the new height is said");
        assert_eq!(again.as_ptr(), buffer, "in the same buffer");
    }

    /// Heels level within a centimetre keep the default swing leg.
    #[test]
    fn level_heels_keep_the_default_swing() {
        let (geom, settings) = config();
        for default in Side::BOTH {
            let mut s = Sequencer::new(geom, &settings, default);
            s.observe(&standing(&geom, 0.75, 0.1, 0.105), 0);
            assert_eq!(s.ready(1_000_000).unwrap().swing, default);
        }
    }

    /// A step lands only after its end and once the legs are at its last sample; then
    /// the feet alternate and the landed heel is where FK puts it.
    #[test]
    fn a_step_lands_when_the_legs_arrive() {
        let (geom, settings) = config();
        let mut s = Sequencer::new(geom, &settings, Side::Right);
        let start = standing(&geom, 0.75, 0.2, -0.2);
        s.observe(&start, 0);
        // The right foot steps to 0.6 (hip midway at 0.4 then).
        let end_q = standing(&geom, 0.75, -0.2, 0.2);
        let joints = JointTrajectory {
            names: &JOINT_NAMES,
            t_s: vec![0.0, 1.0],
            q_rad: vec![start.to_vec(), end_q.to_vec()],
            qd_rad_s: vec![vec![0.0; 6]; 2],
        };
        s.started(&joints, 1_000_000);
        assert_eq!(s.ready(1_500_000), None);
        // Arrived, but the trajectory has not ended.
        s.observe(&end_q, 1_900_000);
        assert_eq!(s.landed(), 0);
        // Ended, but a knee 5° off.
        let mut off = end_q;
        off[3] += 5f64.to_radians();
        s.observe(&off, 2_100_000);
        assert_eq!(s.landed(), 0);
        assert!(s.waiting_for.as_deref().unwrap().contains("right_knee"));
        s.observe(&end_q, 2_200_000);
        assert_eq!(s.landed(), 1);
        // Legs that never arrive: after the timeout the stance is read again.
        let mut stuck = Sequencer::new(geom, &settings, Side::Right);
        stuck.observe(&start, 0);
        stuck.started(&joints, 1_000_000);
        stuck.observe(&off, 2_500_000);
        assert!(stuck.poses(&off).is_some());
        let late = 2_000_000 + (ARRIVAL_TIMEOUT_S * 1e6) as i64 + 1;
        stuck.observe(&off, late);
        assert!(stuck.poses(&off).is_none(), "still stepping after the timeout");
        stuck.observe(&end_q, late + 1);
        assert_eq!(stuck.landed(), 0);
        assert!(
            stuck.ready(late + 1 + 1_000_000).is_some(),
            "the stance was not read again"
        );
        let st = s.ready(2_200_000 + 1_000_000).unwrap();
        assert_eq!(st.swing, Side::Left);
        assert!((st.support_heel_y_m - 0.6).abs() < 1e-6, "{st:?}");
        assert!((st.swing_heel_y_m - 0.2).abs() < 1e-6, "{st:?}");
    }
}
