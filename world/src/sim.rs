//! `exoplan sim --scenario COURSE`: the world of a closed-loop walk over LCM. It takes the
//! measured joints from the joint status, keeps the pelvis and the feet by FK with the
//! support foot fixed on the floor (as `walk` does), renders the course's synthetic camera
//! from the moving pelvis at its `rate_hz` (depth images by default; the walker's legs in
//! view with `--legs`), judges the measured legs against the true boxes and the
//! floor with the walk's referee ([`crate::walk::world`]), publishes `exo.sim_status_t`,
//! and ends when the course is finished, a leg collided, or no step came (`stall_s`).
//!
//! The swing leg of a step is read from its joint trajectory — the leg whose heel rises
//! above the other's — so any planner that sends `exo.joint_trajectory_t` can be judged.
//! As in `walk`, a landed leg is judged in its touch-down pose (the simulated joints have
//! no ground contact).

use std::time::{Duration, Instant};

use anyhow::Context;
use gait::StepStatus;
use gait::legs::{angles_by_name, leg_solids, measured_poses};
use lcm_transport::{Lcm, SubscribeOptions, escape, now_utime};
use lcm_types::exo::{DepthImageT, JointStatusT, JointTrajectoryT, SimStatusT, SwingPlanT};
use nalgebra::Vector2;
use perception::io::DepthImage;
use planner_api::kinematics::{JOINT_NAMES, LegGeometry, LegPose, Side, fk};
use planner_api::referee::leg_clearance;
use robot::config::Config;
use robot::messages;

use crate::Scenario;
use crate::referee::{self, Penetration, World};
use crate::walk::{Outcome, StepRecord, TracePoint, WalkReport};

/// The sim's channels besides the config's.
pub const SIM_STATUS_CHANNEL: &str = "EXO_SIM_STATUS";

/// A landed heel is read this long after its trajectory ends (s), as `walk` does.
const SETTLE_S: f64 = 0.3;
/// A swing heel higher than this above the floor has not landed (m).
const LANDED_M: f64 = 0.02;
/// The status goes out at this rate (Hz).
const STATUS_HZ: f64 = 10.0;

/// The sim's options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Publish point clouds instead of depth images.
    pub clouds: bool,
    /// The walk is stopped when no step starts for this long while standing (s).
    pub stall_s: f64,
    /// Render the walker's legs in view (thigh, shank, foot as `[memory]`'s capsules).
    pub legs: bool,
}

impl SimOptions {
    /// Checks the options before anything is opened.
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.stall_s.is_finite() && self.stall_s > 0.0,
            "--stall-s {} must be a positive number of seconds",
            self.stall_s
        );
        Ok(())
    }
}

/// A step under way or done, from its joint trajectory.
struct Active {
    start_utime: i64,
    end_utime: i64,
    swing: Side,
    /// Its record, filled as it goes.
    record: StepRecord,
    /// The swing leg's pose at touch-down, once the trajectory has ended.
    touchdown: Option<LegPose>,
    /// The landed heel has been read.
    landed: bool,
    /// Poses for the clearance: per leg, (s, pose).
    poses: [Vec<(f64, LegPose)>; 2],
}

/// The longest step trajectory the sim takes (s); a longer one is malformed.
const MAX_STEP_S: f64 = 60.0;

/// The leg whose heel rises highest above the other's over `t`, and the trajectory's
/// start and end; `None` when the trajectory is not a step of both legs (a hip or knee
/// missing, a row shorter than the names, a value not finite, no or too long a duration).
fn swing_of(t: &JointTrajectoryT, geom: &LegGeometry) -> Option<(Side, i64, i64)> {
    let col = |name: &str| t.joint_names.iter().position(|n| n == name);
    let cols: Vec<Option<usize>> = JOINT_NAMES.iter().map(|n| col(n)).collect();
    let whole = |row: &Vec<f64>| row.len() >= t.joint_names.len() && row.iter().all(|v| v.is_finite());
    if cols[..4].iter().any(Option::is_none) || t.q.is_empty() || !t.q.iter().all(whole) {
        return None;
    }
    let at = |row: &[f64], k: usize| cols[k].and_then(|c| row.get(c).copied()).unwrap_or(0.0);
    let mut rise = [0.0_f64; 2];
    for row in &t.q {
        let l = fk(geom, Vector2::zeros(), [at(row, 0), at(row, 1), at(row, 4)]);
        let r = fk(geom, Vector2::zeros(), [at(row, 2), at(row, 3), at(row, 5)]);
        rise[0] = rise[0].max(l.heel.y - r.heel.y);
        rise[1] = rise[1].max(r.heel.y - l.heel.y);
    }
    let swing = if rise[0] > rise[1] {
        Side::Left
    } else {
        Side::Right
    };
    let duration = t.t_s.last().copied().filter(|d| (0.0..=MAX_STEP_S).contains(d))?;
    Some((swing, t.utime, t.utime.checked_add((duration * 1e6) as i64)?))
}

/// The world's state.
struct World2 {
    /// The support foot and its heel (world y).
    support: Side,
    heels: [f64; 2],
    steps: Vec<Active>,
    collisions: usize,
    first_penetration: Option<(usize, Penetration)>,
    min_clearance: Option<f64>,
    trace: Vec<TracePoint>,
    backend: String,
    last_plan: Option<SwingPlanT>,
    malformed: i64,
    /// When the newest judged joint status arrived (the sim's clock).
    last_status_utime: i64,
}

/// Runs the world until the walk ends (or `duration`); returns the walk's report.
pub fn run(
    scenario: &Scenario,
    config: &Config,
    lcm: &Lcm,
    options: SimOptions,
    duration: Option<Duration>,
) -> anyhow::Result<WalkReport> {
    options.validate()?;
    let exo = &config.exo;
    let geom = LegGeometry::from(exo);
    let truth = World::new(scenario, exo);
    let profiles = [truth.profile(Side::Left)?, truth.profile(Side::Right)?];
    let finish = scenario.finish_y_m();
    let ch = &config.lcm;
    let statuses = lcm.subscribe(
        &escape(&ch.joint_status_channel),
        SubscribeOptions {
            capacity: 1000,
            ..SubscribeOptions::default()
        },
    )?;
    // Queues, read to the end each round: garbage after a trajectory or a plan never hides
    // it (a step missed would be judged as the previous one).
    let trajectories = lcm.subscribe(&escape(&ch.joint_trajectory_channel), SubscribeOptions::default())?;
    let plans = lcm.subscribe(&escape(&ch.swing_plan_channel), SubscribeOptions::default())?;
    lcm.start()?;
    let k = scenario.camera.preset.intrinsics();
    let mut w = World2 {
        support: scenario.walker.swing.other(),
        heels: scenario.walker.start_heels(),
        steps: Vec::new(),
        collisions: 0,
        first_penetration: None,
        min_clearance: None,
        trace: Vec::new(),
        backend: String::new(),
        last_plan: None,
        malformed: 0,
        last_status_utime: i64::MIN,
    };
    eprintln!(
        "exoplan sim: {} on {} (finish at y = {finish:.2} m), joints from {}, status on {SIM_STATUS_CHANNEL}",
        if options.clouds { "clouds" } else { "depth images" },
        if options.clouds {
            &ch.point_cloud_channel
        } else {
            &ch.depth_image_channel
        },
        ch.joint_status_channel
    );
    let start = Instant::now();
    let start_utime = now_utime();
    let frame_period = Duration::from_secs_f64(1.0 / scenario.camera.rate_hz);
    let status_period = Duration::from_secs_f64(1.0 / STATUS_HZ);
    let (mut next_frame, mut next_status) = (start, start);
    let mut frames: i64 = 0;
    let mut poses: Option<[LegPose; 2]> = None;
    let mut idle_since = start;
    let mut pending: Option<(Side, i64, i64)> = None;
    let outcome: (Outcome, Option<String>) = loop {
        if duration.is_some_and(|d| start.elapsed() >= d) {
            break (Outcome::Stopped, Some("the sim's --duration-s ran out".into()));
        }
        // Plans: the backend's name and why a step was not planned.
        while let Some(m) = plans.try_recv() {
            match m.decode::<SwingPlanT>() {
                Ok(p) if (SwingPlanT::OPTIMAL..=SwingPlanT::INFEASIBLE).contains(&p.status) => {
                    w.backend.clone_from(&p.backend);
                    w.last_plan = Some(p);
                }
                _ => w.malformed += 1,
            }
        }
        // A trajectory arrives before it starts (the node's lead); it is the next step
        // from its start on.
        while let Some(m) = trajectories.try_recv() {
            match m.decode::<JointTrajectoryT>() {
                Ok(t) => match swing_of(&t, &geom) {
                    // A step starting far in the future is no step of this walk.
                    Some(next) if next.1.saturating_sub(now_utime()) > (MAX_STEP_S * 1e6) as i64 => {
                        w.malformed += 1;
                    }
                    Some(next) if w.steps.last().is_none_or(|a| a.start_utime != next.1) => {
                        pending = Some(next);
                    }
                    Some(_) => {}
                    None => w.malformed += 1,
                },
                Err(_) => w.malformed += 1,
            }
        }
        if let Some((swing, s, e)) = pending
            && now_utime() >= s
        {
            // A step cut short by the next lands where its leg is now.
            if let Some(p) = &poses {
                land(&mut w, p, i64::MAX, &profiles, true);
            }
            new_step(&mut w, swing, s, e);
            pending = None;
        }
        // Every joint status: the measured legs, judged, at the time it arrived (the
        // controller's own stamps are another clock, or garbage).
        while let Some(m) = statuses.try_recv() {
            let q = match m
                .decode::<JointStatusT>()
                .map_err(|e| e.to_string())
                .and_then(|s| {
                    angles_by_name(&s.joint_names, &s.q)
                        .map(|q| (q, m.recv_utime))
                        .map_err(|e| e.to_string())
                }) {
                Ok(q) => q,
                Err(_) => {
                    w.malformed += 1;
                    continue;
                }
            };
            poses = Some(judge(&mut w, &truth, &geom, q.0, q.1, start_utime));
            w.last_status_utime = q.1;
        }
        let now = now_utime();
        // A step lands once a status from after its settling time has been judged.
        if let Some(p) = &poses {
            let at = w.last_status_utime;
            land(&mut w, p, at, &profiles, false);
        }
        if pending.is_some() || w.steps.last().is_some_and(|a| now < a.end_utime) {
            idle_since = Instant::now();
        }
        // The outcome.
        if let Some((step, p)) = w.first_penetration {
            break (Outcome::Collided, Some(p.reason(step)));
        }
        let all_landed = w.steps.last().is_none_or(|a| a.landed);
        if all_landed && w.heels.iter().all(|&h| h >= finish) {
            break (Outcome::Finished, None);
        }
        if all_landed && w.steps.len() >= scenario.walk.max_steps {
            break (
                Outcome::Stopped,
                Some(format!(
                    "max_steps = {} reached before the finish",
                    scenario.walk.max_steps
                )),
            );
        }
        if idle_since.elapsed().as_secs_f64() > options.stall_s {
            let up = w.steps.last().filter(|a| !a.landed).zip(poses.as_ref());
            let why = match (&poses, &w.last_plan, up) {
                (None, _, _) => "no joint status arrived".to_owned(),
                (_, _, Some((a, p))) => format!(
                    "step {}: the {} foot did not come down (its heel {:.1} cm above the floor)",
                    w.steps.len(),
                    a.swing,
                    p[a.swing.index()].heel.y * 100.0
                ),
                (_, Some(p), None) if matches!(p.status, SwingPlanT::BLOCKED | SwingPlanT::INFEASIBLE) => {
                    format!("step {}: {}", w.steps.len() + 1, p.reason)
                }
                _ => format!("step {}: no step came", w.steps.len() + 1),
            };
            break (
                Outcome::Stopped,
                Some(format!("{why} (nothing for {} s)", options.stall_s)),
            );
        }
        // The camera, from the measured pelvis.
        if Instant::now() >= next_frame {
            next_frame = Instant::now().max(next_frame + frame_period);
            let hip = poses.map_or(
                Vector2::new((w.heels[0] + w.heels[1]) / 2.0, exo.hip_height_m),
                |p| p[w.support.index()].hip,
            );
            let solids = match &poses {
                Some(p) if options.legs => leg_solids(&config.exo, &config.memory, p).to_vec(),
                _ => Vec::new(),
            };
            let t_s = start.elapsed().as_secs_f64();
            let render = scenario.render_from_with(hip.x, hip.y - exo.hip_height_m, t_s, &solids);
            let utime = now_utime();
            let sent = if options.clouds {
                lcm.publish_message(
                    &ch.point_cloud_channel,
                    &messages::cloud_to_msg(&render.cloud, utime, "camera_optical"),
                )
            } else {
                let image = DepthImage::from_cloud(&render.cloud, &k);
                let frame = robot::camera::Frame::depth(&image, &k, "camera_optical")?;
                match frame {
                    robot::camera::Frame::Depth(mut d) => {
                        d.utime = utime;
                        lcm.publish_message::<DepthImageT>(&ch.depth_image_channel, &d)
                    }
                    robot::camera::Frame::Cloud(_) => Ok(()),
                }
            };
            sent.context("publishing a camera frame")?;
            frames += 1;
        }
        if Instant::now() >= next_status {
            next_status += status_period;
            let s = status(&w, poses.as_ref(), SimStatusT::WALKING, frames, "");
            lcm.publish_message(SIM_STATUS_CHANNEL, &s)?;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let wall_s = start.elapsed().as_secs_f64();
    eprintln!(
        "exoplan sim: {}: {frames} frames in {wall_s:.1} s ({:.1} Hz of {} asked)",
        outcome.0.as_str(),
        frames as f64 / wall_s.max(1e-9),
        scenario.camera.rate_hz
    );
    let code = match outcome.0 {
        Outcome::Finished => SimStatusT::FINISHED,
        Outcome::Stopped => SimStatusT::STOPPED,
        Outcome::Collided => SimStatusT::COLLIDED,
    };
    let last = status(
        &w,
        poses.as_ref(),
        code,
        frames,
        outcome.1.as_deref().unwrap_or(""),
    );
    // The end is said a few times: a listener must not miss it for one lost datagram.
    for _ in 0..3 {
        lcm.publish_message(SIM_STATUS_CHANNEL, &last)?;
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(WalkReport {
        outcome: outcome.0,
        reason: outcome.1,
        steps: w.steps.into_iter().map(|a| a.record).collect(),
        collisions: w.collisions,
        min_leg_clearance_m: w.min_clearance,
        distance_m: (w.heels[0] + w.heels[1]) / 2.0,
        finish_y_m: finish,
        footsteps: config.gait.footsteps,
        backend: w.backend,
        memory: config.memory.enabled,
        max_odometry_error_m: 0.0,
        max_heading_error_deg: 0.0,
        trace: w.trace,
        map_snapshots: Vec::new(),
    })
}

/// A new step: its swing leg lifts, the other becomes the support where it stands. Its
/// status is the newest swing plan's (sent just before its trajectory).
fn new_step(w: &mut World2, swing: Side, start_utime: i64, end_utime: i64) {
    w.support = swing.other();
    let support_heel = w.heels[w.support.index()];
    let mut record = StepRecord::new(swing, support_heel);
    record.status = w
        .last_plan
        .as_ref()
        .map_or(StepStatus::Planned, |p| plan_status(p.status));
    w.steps.push(Active {
        start_utime,
        end_utime,
        swing,
        record,
        touchdown: None,
        landed: false,
        poses: [Vec::new(), Vec::new()],
    });
}

/// The measured legs at `utime` (support foot at its heel), judged by the referee.
fn judge(
    w: &mut World2,
    truth: &World,
    geom: &LegGeometry,
    q: [f64; 6],
    utime: i64,
    start_utime: i64,
) -> [LegPose; 2] {
    let poses = measured_poses(geom, &q, w.support.other(), w.heels[w.support.index()]);
    let t_s = utime.saturating_sub(start_utime) as f64 * 1e-6;
    let index = w.steps.len().saturating_sub(1);
    let (swing, support) = (w.support.other(), w.support);
    let active = w.steps.last_mut();
    // The swing leg flies from lift-off to touch-down; after it, it stands where it
    // touched down.
    let (judged, airborne) = match active {
        Some(a) if utime >= a.start_utime && utime <= a.end_utime => (poses[swing.index()], true),
        Some(a) if utime > a.end_utime => (*a.touchdown.get_or_insert(poses[swing.index()]), false),
        _ => (poses[swing.index()], false),
    };
    let mut hit = false;
    for (side, pose, floor) in [
        (swing, &judged, airborne),
        (support, &poses[support.index()], false),
    ] {
        if let Some(p) = referee::penetration(truth, side, pose, floor, t_s) {
            hit = true;
            if w.first_penetration
                .is_none_or(|(i, f)| i == index && p.depth_m > f.depth_m)
            {
                w.first_penetration = Some((index, p));
            }
        }
    }
    w.collisions += usize::from(hit);
    if let Some(a) = w.steps.last_mut() {
        if let Some(h) = a.record.peak_height_m.as_mut() {
            *h = h.max(judged.centroid().y);
        } else if airborne {
            a.record.peak_height_m = Some(judged.centroid().y);
        }
        a.poses[swing.index()].push((t_s, judged));
        a.poses[support.index()].push((t_s, poses[support.index()]));
    }
    let (mut left, mut right) = (poses[0], poses[1]);
    if swing == Side::Left {
        left = judged;
    } else {
        right = judged;
    }
    w.trace.push(TracePoint { t_s, left, right });
    poses
}

/// Reads the landed heel of the current step once it has settled (`now` past its end and
/// the settling time).
fn land(
    w: &mut World2,
    poses: &[LegPose; 2],
    now: i64,
    profiles: &[Option<planner_api::HeightProfile>; 2],
    cut_short: bool,
) {
    let Some(a) = w.steps.last_mut() else { return };
    if a.landed || now < a.end_utime.saturating_add((SETTLE_S * 1e6) as i64) {
        return;
    }
    // A foot held in the air (the controller holding after its planner died) has not
    // landed, unless the next step starts from it.
    if !cut_short && poses[a.swing.index()].heel.y > LANDED_M {
        return;
    }
    a.landed = true;
    let heel = poses[a.swing.index()].heel.x;
    w.heels[a.swing.index()] = heel;
    a.record.heel_y_m = Some(heel);
    let clearance = Side::BOTH
        .into_iter()
        .filter_map(|side| {
            let profile = profiles[side.index()].as_ref()?;
            leg_clearance(a.poses[side.index()].iter().map(|(t, p)| (*t, p)), profile).min_distance_m
        })
        .reduce(f64::min);
    a.record.leg_clearance_m = clearance;
    if let Some(c) = clearance {
        w.min_clearance = Some(w.min_clearance.map_or(c, |m: f64| m.min(c)));
    }
    a.poses = [Vec::new(), Vec::new()];
}

fn plan_status(s: i8) -> StepStatus {
    match s {
        SwingPlanT::OPTIMAL => StepStatus::Optimal,
        SwingPlanT::FEASIBLE => StepStatus::Feasible,
        SwingPlanT::APPROXIMATE => StepStatus::Approximate,
        SwingPlanT::BLOCKED => StepStatus::Blocked,
        _ => StepStatus::Infeasible,
    }
}

fn status(w: &World2, poses: Option<&[LegPose; 2]>, outcome: i8, frames: i64, reason: &str) -> SimStatusT {
    let hip = poses.map(|p| p[w.support.index()].hip);
    let heel = |side: Side| poses.map_or(Vector2::new(w.heels[side.index()], 0.0), |p| p[side.index()].heel);
    SimStatusT {
        utime: now_utime(),
        outcome,
        steps: w.steps.iter().filter(|a| a.landed).count() as i32,
        pelvis_y_m: hip.map_or((w.heels[0] + w.heels[1]) / 2.0, |h| h.x),
        pelvis_z_m: hip.map_or(f64::NAN, |h| h.y),
        heel_y_m: [heel(Side::Left).x, heel(Side::Right).x],
        heel_z_m: [heel(Side::Left).y, heel(Side::Right).y],
        support_side: match w.support {
            Side::Left => lcm_types::exo::GaitStateT::LEFT,
            Side::Right => lcm_types::exo::GaitStateT::RIGHT,
        },
        collision_ticks: w.collisions as i64,
        min_leg_clearance_m: w.min_clearance.unwrap_or(f64::NAN),
        frames_published: frames,
        messages_malformed: w.malformed,
        reason: reason.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report
    use super::*;

    /// The swing leg is the one whose heel rises above the other's, whichever the
    /// trajectory's column order.
    #[test]
    fn the_swing_leg_is_read_from_the_trajectory() {
        let config = Config::default();
        let scenario = Scenario::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/thesis-a.toml"
        )))
        .unwrap();
        let planner = backend_qp::QpPlanner::new(backend_qp::Config::default()).unwrap();
        let out = gait::pipeline::run(
            &scenario.render().cloud,
            &gait::GaitState::from(&scenario.walker),
            config.pipeline(),
            &planner,
        )
        .unwrap();
        let gait::Step::Planned(step) = out.step else {
            panic!("thesis (a) plans")
        };
        let geom = LegGeometry::from(&config.exo);
        let mut t = messages::trajectory_to_msg(&step.kinematics().joints, 5);
        let (side, s, e) = swing_of(&t, &geom).unwrap();
        assert_eq!(side, scenario.walker.swing);
        assert_eq!(s, 5);
        assert!(e > s);
        // The columns reversed: the same leg.
        t.joint_names.reverse();
        for row in &mut t.q {
            row.reverse();
        }
        assert_eq!(swing_of(&t, &geom).unwrap().0, scenario.walker.swing);
        // Too long, or ending beyond the end of time: no step.
        let mut long = messages::trajectory_to_msg(&step.kinematics().joints, 5);
        *long.t_s.last_mut().unwrap() = 1e6;
        assert!(swing_of(&long, &geom).is_none());
        let late = messages::trajectory_to_msg(&step.kinematics().joints, i64::MAX - 10);
        assert!(swing_of(&late, &geom).is_none());
        let mut nan = messages::trajectory_to_msg(&step.kinematics().joints, 5);
        nan.q[3][1] = f64::NAN;
        assert!(swing_of(&nan, &geom).is_none());
        // Without the knees it is no step.
        t.joint_names.retain(|n| !n.ends_with("knee"));
        assert!(swing_of(&t, &geom).is_none());
    }
}
