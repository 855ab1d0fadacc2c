//! The sim's judge, free of LCM and of the clock: steps taken from the joint trajectories
//! the planner sends (the swing leg read from the trajectory itself), the measured legs
//! from each joint status by FK with the support foot fixed on its heel, judged by the
//! walk's [`Referee`], each step landed by the one rule of [`gait::landing`], and the
//! walk's outcome. [`super::run`] feeds it from the bus; a test feeds it what an
//! in-process walk showed its observer, and both must agree.

use gait::landing::{Landing, Progress, end_utime};
use gait::legs::{angles_by_name, measured_poses, poses_at_hip};
use gait::{GaitConfig, StepStatus};
use lcm_types::exo::JointTrajectoryT;
use planner_api::PlanError;
use planner_api::kinematics::{LegGeometry, LegPose, Side};
use robot::config::Config;

use crate::Scenario;
use crate::referee::Referee;
use crate::walk::{Outcome, StepRecord, TracePoint};

/// The longest step trajectory the sim takes (s); a longer one is malformed.
pub const MAX_STEP_S: f64 = 60.0;

/// A step under way or done, from its joint trajectory.
#[derive(Debug)]
pub struct Active {
    /// When its trajectory starts (µs).
    pub start_utime: i64,
    /// The swing leg.
    pub swing: Side,
    /// Its record, filled as it goes.
    pub record: StepRecord,
    landing: Landing,
    /// The landed heel has been read.
    pub landed: bool,
}

impl Active {
    /// When its trajectory ends (µs).
    pub fn end_utime(&self) -> i64 {
        self.landing.end_utime()
    }
}

/// A step whose trajectory has arrived and has not started yet.
#[derive(Debug, Clone)]
struct Pending {
    swing: Side,
    start_utime: i64,
    landing: Landing,
}

/// Why a trajectory is no step of this walk.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Malformed(pub String);

/// The judge of a closed-loop walk.
#[derive(Debug)]
pub struct Judge {
    geom: LegGeometry,
    gait: GaitConfig,
    referee: Referee,
    /// The support foot and the heels (world y).
    support: Side,
    heels: [f64; 2],
    /// The heels relative to each other and the hip's height the course starts from.
    start_stance: ([f64; 2], f64),
    steps: Vec<Active>,
    pending: Option<Pending>,
    /// The measured legs from the newest joint status (world frame).
    poses: Option<[LegPose; 2]>,
    /// The legs as they first stood disagree with the course's walker: why.
    mismatch: Option<String>,
    start_utime: i64,
    finish_y_m: f64,
    max_steps: usize,
}

impl Judge {
    /// The judge of `scenario` as a course; times are µs of the clock whose start is
    /// `start_utime`.
    pub fn new(scenario: &Scenario, config: &Config, start_utime: i64) -> Result<Self, PlanError> {
        let heels = scenario.walker.start_heels();
        Ok(Self {
            geom: LegGeometry::from(&config.exo),
            gait: (*config.gait).clone(),
            referee: Referee::new(scenario, &config.exo)?,
            support: scenario.walker.swing.other(),
            heels,
            start_stance: (heels, config.exo.hip_height_m),
            steps: Vec::new(),
            pending: None,
            poses: None,
            mismatch: None,
            start_utime,
            finish_y_m: scenario.finish_y_m(),
            max_steps: scenario.walk.max_steps,
        })
    }

    /// A joint trajectory received at `now_utime`: the next step from its start on, unless
    /// it is the current step again. Not a step of both legs (a hip or knee missing, a row
    /// shorter than the names, a value not finite, no or too long a duration, a start far
    /// in the future) is malformed.
    pub fn trajectory(&mut self, t: &JointTrajectoryT, now_utime: i64) -> Result<(), Malformed> {
        let bad = |why: &str| Err(Malformed(format!("joint trajectory: {why}")));
        if t.q.is_empty() {
            return bad("no samples");
        }
        let mut rise = [0.0_f64; 2];
        for row in &t.q {
            if row.len() < t.joint_names.len() || !row.iter().all(|v| v.is_finite()) {
                return bad("a row shorter than its names or not finite");
            }
            let q = angles_by_name(&t.joint_names, row).map_err(|e| Malformed(e.to_string()))?;
            let [l, r] = poses_at_hip(&self.geom, &q);
            rise[0] = rise[0].max(l.heel.y - r.heel.y);
            rise[1] = rise[1].max(r.heel.y - l.heel.y);
        }
        // The leg whose heel rises highest above the other's swings.
        let swing = if rise[0] > rise[1] {
            Side::Left
        } else {
            Side::Right
        };
        let Some(duration) = t.t_s.last().copied().filter(|d| (0.0..=MAX_STEP_S).contains(d)) else {
            return bad("no duration, or one above MAX_STEP_S");
        };
        let Some(end_utime) = end_utime(t.utime, duration) else {
            return bad("its end is beyond the end of time");
        };
        if t.utime.saturating_sub(now_utime) > (MAX_STEP_S * 1e6) as i64 {
            return bad("it starts too far in the future");
        }
        let repeat = self.steps.last().is_some_and(|a| a.start_utime == t.utime)
            || self.pending.as_ref().is_some_and(|p| p.start_utime == t.utime);
        if !repeat {
            let last = t.q.last().map_or(&[][..], Vec::as_slice);
            self.pending = Some(Pending {
                swing,
                start_utime: t.utime,
                landing: Landing::new(&t.joint_names, last, end_utime, &self.gait),
            });
        }
        Ok(())
    }

    /// Starts the pending step once `now_utime` has reached its start; `status` is how it
    /// was planned (the newest swing plan's). A step cut short by it lands where its leg
    /// is now.
    pub fn start_due(&mut self, now_utime: i64, status: StepStatus) {
        let Some(p) = self.pending.take_if(|p| now_utime >= p.start_utime) else {
            return;
        };
        if let Some(poses) = self.poses {
            self.land(&poses);
        }
        self.support = p.swing.other();
        let mut record = StepRecord::new(p.swing, self.heels[self.support.index()]);
        record.status = status;
        self.referee.begin_step(self.steps.len(), p.swing);
        self.steps.push(Active {
            start_utime: p.start_utime,
            swing: p.swing,
            record,
            landing: p.landing,
            landed: false,
        });
    }

    /// The measured joints `q` at `utime`: the legs judged, the current step landed when
    /// they have arrived.
    pub fn joints(&mut self, q: &[f64; 6], utime: i64) -> [LegPose; 2] {
        if self.poses.is_none() && self.steps.is_empty() {
            self.check_stance(q);
        }
        let swing = self.support.other();
        let poses = measured_poses(&self.geom, q, swing, self.heels[self.support.index()]);
        let t_s = utime.saturating_sub(self.start_utime) as f64 * 1e-6;
        let airborne = self
            .steps
            .last()
            .is_some_and(|a| !a.landed && utime >= a.start_utime && utime <= a.end_utime());
        let judged = self.referee.judge(t_s, &poses, airborne, true);
        self.poses = Some(judged);
        if let Some(a) = self.steps.last()
            && !a.landed
            && a.landing.observe(q, utime) == Progress::Landed
        {
            self.land(&poses);
        }
        judged
    }

    /// The legs as they first stood against the course's walker: the heels apart by as
    /// much and the hip as high, within `[gait] standing_tolerance_m`.
    fn check_stance(&mut self, q: &[f64; 6]) {
        let [l, r] = poses_at_hip(&self.geom, q);
        let (heels, hip_m) = self.start_stance;
        let (apart, want_apart) = (l.heel.x - r.heel.x, heels[0] - heels[1]);
        let (up, want_up) = (-(l.heel.y + r.heel.y) / 2.0, hip_m);
        let tolerance = self.gait.standing_tolerance_m;
        if (apart - want_apart).abs() > tolerance || (up - want_up).abs() > tolerance {
            self.mismatch = Some(format!(
                "the legs stand with the left heel {apart:.3} m ahead of the right and the hip \
                 {up:.3} m up, the course's walker with {want_apart:.3} m and {want_up:.3} m \
                 (more than [gait] standing_tolerance_m = {tolerance} m apart): start the joint \
                 controller standing as the course's walker (`exoplan pid --scenario COURSE`)"
            ));
        }
    }

    /// Lands the current step where its swing heel is in `poses`.
    fn land(&mut self, poses: &[LegPose; 2]) {
        let Some(a) = self.steps.last_mut().filter(|a| !a.landed) else {
            return;
        };
        a.landed = true;
        let heel = poses[a.swing.index()].heel.x;
        self.heels[a.swing.index()] = heel;
        a.record.heel_y_m = Some(heel);
        if let Some(v) = self.referee.end_step() {
            a.record.leg_clearance_m = v.leg_clearance_m;
            a.record.peak_height_m = v.peak_m;
        }
    }

    /// A step has arrived or is under way at `now_utime` (not standing idle).
    pub fn busy(&self, now_utime: i64) -> bool {
        self.pending.is_some() || self.steps.last().is_some_and(|a| now_utime < a.end_utime())
    }

    /// The walk's end, once there is one: a collision, the legs standing unlike the
    /// course's walker, the finish crossed, or the step limit.
    pub fn outcome(&self) -> Option<(Outcome, Option<String>)> {
        if let Some((step, p)) = self.referee.first_penetration() {
            return Some((Outcome::Collided, Some(p.reason(step))));
        }
        if let Some(why) = &self.mismatch {
            return Some((Outcome::Stopped, Some(why.clone())));
        }
        let all_landed = self.steps.last().is_none_or(|a| a.landed);
        if all_landed && self.heels.iter().all(|&h| h >= self.finish_y_m) {
            return Some((Outcome::Finished, None));
        }
        if all_landed && self.steps.len() >= self.max_steps {
            return Some((
                Outcome::Stopped,
                Some(format!(
                    "max_steps = {} reached before the finish",
                    self.max_steps
                )),
            ));
        }
        None
    }

    /// The step not landed and its swing heel's height, when the current step has not
    /// come down.
    pub fn up_in_the_air(&self) -> Option<(&Active, f64)> {
        let a = self.steps.last().filter(|a| !a.landed)?;
        Some((a, self.poses?[a.swing.index()].heel.y))
    }

    /// The steps so far.
    pub fn steps(&self) -> &[Active] {
        &self.steps
    }

    /// The newest measured legs, as judged (world frame).
    pub fn poses(&self) -> Option<&[LegPose; 2]> {
        self.poses.as_ref()
    }

    /// The support foot.
    pub fn support(&self) -> Side {
        self.support
    }

    /// The heels (world y, m).
    pub fn heels(&self) -> [f64; 2] {
        self.heels
    }

    /// The referee.
    pub fn referee(&self) -> &Referee {
        &self.referee
    }

    /// The finish (world y, m).
    pub fn finish_y_m(&self) -> f64 {
        self.finish_y_m
    }

    /// The step records and the judged trace, taken out.
    pub fn finish(&mut self) -> (Vec<StepRecord>, Vec<TracePoint>) {
        (
            self.steps.drain(..).map(|a| a.record).collect(),
            self.referee.take_trace(),
        )
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report
    use super::*;
    use gait::legs::standing_angles;

    fn course() -> Scenario {
        Scenario::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/courses/two-boxes-one-track.toml"
        )))
        .unwrap()
    }

    /// Legs that stand as the course's walker are judged; straight legs (a joint controller
    /// started without the course) stop the walk at once, naming the mismatch and the fix.
    #[test]
    fn legs_that_stand_unlike_the_course_are_named() {
        let (scenario, config) = (course(), Config::default());
        let standing = standing_angles(&config.exo, scenario.walker.start_heels()).unwrap();
        let mut judge = Judge::new(&scenario, &config, 0).unwrap();
        judge.joints(&standing, 10_000);
        assert_eq!(judge.outcome(), None);
        let mut judge = Judge::new(&scenario, &config, 0).unwrap();
        judge.joints(&[0.0; 6], 10_000);
        let (outcome, why) = judge.outcome().unwrap();
        assert_eq!(outcome, Outcome::Stopped);
        let why = why.unwrap();
        assert!(
            why.contains("exoplan pid --scenario") && why.contains("0.900 m up"),
            "{why}"
        );
    }
}
