//! `exoplan sim --scenario COURSE`: the world of a closed-loop walk over LCM. It takes the
//! measured joints from the joint status, keeps the pelvis and the feet by FK with the
//! support foot fixed on the floor (as `walk` does), renders the course's synthetic camera
//! from the moving pelvis at its `rate_hz` (depth images by default; the walker's legs in
//! view with `--legs`), judges the measured legs against the true boxes and the
//! floor with the walk's referee ([`crate::referee::Referee`]), publishes `exo.sim_status_t`,
//! and ends when the course is finished, a leg collided, or no step came (`stall_s`).
//!
//! The swing leg of a step is read from its joint trajectory — the leg whose heel rises
//! above the other's — so any planner that sends `exo.joint_trajectory_t` can be judged.
//! As in `walk`, a landed leg is judged in its touch-down pose (the simulated joints have
//! no ground contact).

use std::time::{Duration, Instant};

use anyhow::Context;
use gait::StepStatus;
use gait::legs::{angles_by_name, leg_solids};
use lcm_transport::{Lcm, SubscribeOptions, escape, now_utime};
use lcm_types::exo::{DepthImageT, JointStatusT, JointTrajectoryT, SimStatusT, SwingPlanT};
use nalgebra::Vector2;
use perception::io::DepthImage;
use planner_api::kinematics::{LegPose, Side};
use robot::config::Config;
use robot::messages;

use crate::Scenario;
use crate::walk::{Outcome, WalkReport};

pub mod judge;

use judge::Judge;

/// The sim's channels besides the config's.
pub const SIM_STATUS_CHANNEL: &str = "EXO_SIM_STATUS";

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

/// The status of a swing plan message.
fn plan_status(s: i8) -> StepStatus {
    match s {
        SwingPlanT::OPTIMAL => StepStatus::Optimal,
        SwingPlanT::FEASIBLE => StepStatus::Feasible,
        SwingPlanT::APPROXIMATE => StepStatus::Approximate,
        SwingPlanT::BLOCKED => StepStatus::Blocked,
        _ => StepStatus::Infeasible,
    }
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
    let start_utime = now_utime();
    let mut judge = Judge::new(scenario, config, start_utime)?;
    let finish = judge.finish_y_m();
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
    let frame_period = Duration::from_secs_f64(1.0 / scenario.camera.rate_hz);
    let status_period = Duration::from_secs_f64(1.0 / STATUS_HZ);
    let (mut next_frame, mut next_status) = (start, start);
    let mut frames: i64 = 0;
    let mut malformed: i64 = 0;
    let mut backend = String::new();
    let mut last_plan: Option<SwingPlanT> = None;
    let mut idle_since = start;
    let outcome: (Outcome, Option<String>) = loop {
        if duration.is_some_and(|d| start.elapsed() >= d) {
            break (Outcome::Stopped, Some("the sim's --duration-s ran out".into()));
        }
        // Plans: the backend's name and why a step was not planned.
        while let Some(m) = plans.try_recv() {
            match m.decode::<SwingPlanT>() {
                Ok(p) if (SwingPlanT::OPTIMAL..=SwingPlanT::INFEASIBLE).contains(&p.status) => {
                    backend.clone_from(&p.backend);
                    last_plan = Some(p);
                }
                _ => malformed += 1,
            }
        }
        // A trajectory arrives before it starts (the node's lead); it is the next step
        // from its start on.
        while let Some(m) = trajectories.try_recv() {
            let ok = m
                .decode::<JointTrajectoryT>()
                .map_err(|e| judge::Malformed(e.to_string()))
                .and_then(|t| judge.trajectory(&t, now_utime()));
            malformed += i64::from(ok.is_err());
        }
        let planned = last_plan
            .as_ref()
            .map_or(StepStatus::Planned, |p| plan_status(p.status));
        judge.start_due(now_utime(), planned);
        // Every joint status: the measured legs, judged, at the time it arrived (the
        // controller's own stamps are another clock, or garbage).
        while let Some(m) = statuses.try_recv() {
            match m.decode::<JointStatusT>() {
                Ok(s) => match angles_by_name(&s.joint_names, &s.q) {
                    Ok(q) => {
                        judge.start_due(m.recv_utime, planned);
                        judge.joints(&q, m.recv_utime);
                    }
                    Err(_) => malformed += 1,
                },
                Err(_) => malformed += 1,
            }
        }
        if judge.busy(now_utime()) {
            idle_since = Instant::now();
        }
        if let Some(end) = judge.outcome() {
            break end;
        }
        if idle_since.elapsed().as_secs_f64() > options.stall_s {
            let steps = judge.steps().len();
            let why = match (judge.poses(), &last_plan, judge.up_in_the_air()) {
                (None, _, _) => "no joint status arrived".to_owned(),
                (_, _, Some((a, heel_z))) => format!(
                    "step {steps}: the {} foot did not come down (its heel {:.1} cm above the floor)",
                    a.swing,
                    heel_z * 100.0
                ),
                (_, Some(p), None) if matches!(p.status, SwingPlanT::BLOCKED | SwingPlanT::INFEASIBLE) => {
                    format!("step {}: {}", steps + 1, p.reason)
                }
                _ => format!("step {}: no step came", steps + 1),
            };
            break (
                Outcome::Stopped,
                Some(format!("{why} (nothing for {} s)", options.stall_s)),
            );
        }
        // The camera, from the measured pelvis.
        if Instant::now() >= next_frame {
            next_frame = Instant::now().max(next_frame + frame_period);
            let heels = judge.heels();
            let hip = judge
                .poses()
                .map_or(Vector2::new((heels[0] + heels[1]) / 2.0, exo.hip_height_m), |p| {
                    p[judge.support().index()].hip
                });
            let solids = match judge.poses() {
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
                match robot::camera::Frame::depth(&image, &k, "camera_optical")? {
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
            let s = status(&judge, SimStatusT::WALKING, frames, malformed, "");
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
    if let (Outcome::Stopped, Some(why)) = &outcome {
        eprintln!("exoplan sim: {why}");
    }
    let code = match outcome.0 {
        Outcome::Finished => SimStatusT::FINISHED,
        Outcome::Stopped => SimStatusT::STOPPED,
        Outcome::Collided => SimStatusT::COLLIDED,
    };
    let last = status(
        &judge,
        code,
        frames,
        malformed,
        outcome.1.as_deref().unwrap_or(""),
    );
    // The end is said a few times: a listener must not miss it for one lost datagram.
    for _ in 0..3 {
        lcm.publish_message(SIM_STATUS_CHANNEL, &last)?;
        std::thread::sleep(Duration::from_millis(20));
    }
    let heels = judge.heels();
    let (collisions, min_leg_clearance_m) = (judge.referee().collisions(), judge.referee().min_clearance_m());
    let (steps, trace) = judge.finish();
    Ok(WalkReport {
        outcome: outcome.0,
        reason: outcome.1,
        steps,
        collisions,
        min_leg_clearance_m,
        distance_m: (heels[0] + heels[1]) / 2.0,
        finish_y_m: finish,
        footsteps: config.gait.footsteps,
        backend,
        memory: config.memory.enabled,
        max_odometry_error_m: 0.0,
        max_heading_error_deg: 0.0,
        trace,
        map_snapshots: Vec::new(),
    })
}

fn status(judge: &Judge, outcome: i8, frames: i64, malformed: i64, reason: &str) -> SimStatusT {
    let poses: Option<&[LegPose; 2]> = judge.poses();
    let hip = poses.map(|p| p[judge.support().index()].hip);
    let heels = judge.heels();
    let heel = |side: Side| poses.map_or(Vector2::new(heels[side.index()], 0.0), |p| p[side.index()].heel);
    SimStatusT {
        utime: now_utime(),
        outcome,
        steps: judge.steps().iter().filter(|a| a.landed).count() as i32,
        pelvis_y_m: hip.map_or((heels[0] + heels[1]) / 2.0, |h| h.x),
        pelvis_z_m: hip.map_or(f64::NAN, |h| h.y),
        heel_y_m: [heel(Side::Left).x, heel(Side::Right).x],
        heel_z_m: [heel(Side::Left).y, heel(Side::Right).y],
        support_side: match judge.support() {
            Side::Left => lcm_types::exo::GaitStateT::LEFT,
            Side::Right => lcm_types::exo::GaitStateT::RIGHT,
        },
        collision_ticks: judge.referee().collisions() as i64,
        min_leg_clearance_m: judge.referee().min_clearance_m().unwrap_or(f64::NAN),
        frames_published: frames,
        messages_malformed: malformed,
        reason: reason.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report
    use super::*;

    /// The swing leg is the one whose heel rises above the other's, whichever the
    /// trajectory's column order; a trajectory that is no step is malformed, naming why.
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
        // The step read from its trajectory: its swing leg, its start and its end.
        let swing_of = |t: &JointTrajectoryT| -> Result<(Side, i64, i64), judge::Malformed> {
            let mut j = Judge::new(&scenario, &config, 0).unwrap();
            j.trajectory(t, 0)?;
            j.start_due(t.utime, StepStatus::Planned);
            let a = &j.steps()[0];
            Ok((a.swing, a.start_utime, a.end_utime()))
        };
        let mut t = messages::trajectory_to_msg(&step.kinematics().joints, 5);
        let (side, s, e) = swing_of(&t).unwrap();
        assert_eq!(side, scenario.walker.swing);
        assert_eq!(s, 5);
        assert!(e > s);
        // The columns reversed: the same leg.
        t.joint_names.reverse();
        for row in &mut t.q {
            row.reverse();
        }
        assert_eq!(swing_of(&t).unwrap().0, scenario.walker.swing);
        // Too long, ending beyond the end of time or starting far ahead: no step.
        let mut long = messages::trajectory_to_msg(&step.kinematics().joints, 5);
        *long.t_s.last_mut().unwrap() = 1e6;
        assert!(swing_of(&long).unwrap_err().0.contains("duration"));
        let late = messages::trajectory_to_msg(&step.kinematics().joints, i64::MAX - 10);
        assert!(swing_of(&late).is_err());
        let ahead = messages::trajectory_to_msg(&step.kinematics().joints, 100_000_000);
        assert!(swing_of(&ahead).unwrap_err().0.contains("future"));
        let mut nan = messages::trajectory_to_msg(&step.kinematics().joints, 5);
        nan.q[3][1] = f64::NAN;
        assert!(swing_of(&nan).is_err());
        // Without the knees it is no step.
        t.joint_names.retain(|n| !n.ends_with("knee"));
        assert!(swing_of(&t).unwrap_err().0.contains("knee"));
    }
}
