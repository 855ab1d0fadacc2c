//! `exoplan walk`: a whole course, step after step, in simulated time. At each double
//! support the synthetic camera renders the course from the pelvis, perception and the
//! footstep policy choose the foothold ([`gait::choose_step`], as the node does), the
//! pipeline plans and gates the swing, and the joint trajectory is executed by the same
//! PID [`controller::Controller`] and [`controller::SimulatedLegs`] as `exoplan pid`, at its
//! rate (`walk::step`). Odometry is FK of the measured angles with the support foot fixed on
//! the floor: the landed heel includes the tracking error. Every tick the ground-truth
//! [`Referee`] judges both measured legs against the course's true boxes and the floor —
//! the same referee as `exoplan sim`'s.
//!
//! With the terrain memory (`[memory] enabled`) the camera also renders at its `rate_hz`
//! through every step, from the measured pelvis, and every frame is fused into the
//! walker's [`View`] placed by that odometry (plus the course's `odometry_sigma_m` of
//! drift per step); the step is planned from the map.

mod camera;
pub mod map_svg;
pub mod output;
mod report;
mod step;

use std::time::Instant;

use controller::{Controller, SimulatedLegs};
use gait::view::View;
use gait::{FootstepOptions, Stance, StepStatus, choose_step};
use lcm_types::exo::JointTrajectoryT;
use planner_api::SwingPlanner;
use planner_api::kinematics::{JOINT_NAMES, LegGeometry, LegPose, Side};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use robot::config::Config;

use crate::Scenario;
use crate::referee::Referee;
pub use crate::referee::TracePoint;
use camera::Pose;
pub use report::{MapSnapshot, Outcome, StepRecord, WalkError, WalkReport};

/// The walk's options besides the config: the footstep policy and its depth.
pub type WalkOptions = FootstepOptions;

/// What a walk shows an observer as it goes, as the LCM processes would see it.
#[derive(Debug, Clone, Copy)]
pub enum WalkEvent<'a> {
    /// A step's joint trajectory, as the node sends it (its `utime` is its start, on the
    /// walk's clock: µs since the start).
    Trajectory(&'a JointTrajectoryT),
    /// The measured joints at `utime` (µs since the start), in [`JOINT_NAMES`] order, at
    /// the joint status's rate (`[pid] status_rate_hz`).
    Joints {
        /// When.
        utime: i64,
        /// The angles (rad).
        q: [f64; 6],
    },
}

/// Where the walk is.
struct State {
    heels: [f64; 2],
    swing: Side,
    legs: Option<SimulatedLegs>,
    controller: Controller,
    now_s: f64,
    /// Controller ticks so far.
    tick: usize,
    /// The measured hip's height above its double-support height (m).
    hip_rise_m: f64,
    /// What the walker sees, with its terrain memory when on.
    view: View,
    /// When the camera renders its next frame during a step (s).
    next_frame_s: f64,
    /// The terrain memory's odometry error (m, along y): its pelvis minus the true one.
    drift_m: f64,
    /// The terrain memory's heading error (rad).
    drift_yaw_rad: f64,
    /// The drift `(y, heading)` at each double support so far.
    drifts: Vec<(f64, f64)>,
    /// Draws the drift's steps: along y (m) and in heading (rad).
    drift: Option<(ChaCha8Rng, Normal<f64>, Normal<f64>)>,
    /// The measured legs when the last step ended (world frame), as judged.
    last_poses: Option<[LegPose; 2]>,
}

impl State {
    /// The walk before its first step: the heels where they stand, `swing` about to swing.
    fn new(config: &Config, swing: Side, heels: [f64; 2]) -> Result<Self, WalkError> {
        Ok(Self {
            heels,
            swing,
            legs: None,
            controller: Controller::new(&config.pid, &config.joints, &JOINT_NAMES)?,
            now_s: 0.0,
            tick: 0,
            hip_rise_m: 0.0,
            view: View::new(&config.memory),
            next_frame_s: 0.0,
            drift_m: 0.0,
            drift_yaw_rad: 0.0,
            drifts: vec![(0.0, 0.0)],
            drift: None,
            last_poses: None,
        })
    }
}

/// Walks `scenario` as a course with `planner`.
pub fn run(
    scenario: &Scenario,
    config: &Config,
    planner: &dyn SwingPlanner,
    options: WalkOptions,
) -> Result<WalkReport, WalkError> {
    run_observed(scenario, config, planner, options, &mut |_| {})
}

/// [`run`], showing `observer` every trajectory sent and the measured joints as it goes.
pub fn run_observed(
    scenario: &Scenario,
    config: &Config,
    planner: &dyn SwingPlanner,
    options: WalkOptions,
    observer: &mut dyn FnMut(WalkEvent<'_>),
) -> Result<WalkReport, WalkError> {
    let exo = &config.exo;
    let geom = LegGeometry::from(exo);
    let mut referee = Referee::new(scenario, exo)?;
    let finish = scenario.finish_y_m();
    let first = scenario.walker.swing;
    let heels = scenario.walker.start_heels();
    for side in Side::BOTH {
        if let Some(b) = referee
            .world()
            .box_under_foot(side, heels[side.index()], exo.foot_length_m)
        {
            return Err(WalkError::StartInBox {
                side,
                heel_y_m: heels[side.index()],
                box_y0_m: b.y0_m,
            });
        }
    }
    let mut st = State::new(config, first, heels)?;
    let (sigma, yaw_sigma) = (
        scenario.walk.odometry_sigma_m,
        scenario.walk.odometry_yaw_sigma_deg.to_radians(),
    );
    if st.view.map().is_some() && (sigma > 0.0 || yaw_sigma > 0.0) {
        st.drift = match (Normal::new(0.0, sigma), Normal::new(0.0, yaw_sigma)) {
            (Ok(a), Ok(t)) => Some((ChaCha8Rng::seed_from_u64(scenario.walk.odometry_seed), a, t)),
            _ => None,
        };
    }
    let mut steps = Vec::new();
    let mut snapshots = Vec::new();
    let mut end: Option<(Outcome, Option<String>)> = None;
    for index in 0..scenario.walk.max_steps {
        if st.heels.iter().all(|&h| h >= finish) {
            end = Some((Outcome::Finished, None));
            break;
        }
        let (swing, support) = (st.swing, st.swing.other());
        let pelvis = (st.heels[0] + st.heels[1]) / 2.0;
        let support_heel = st.heels[support.index()];
        let mut record = StepRecord::new(swing, support_heel);
        // The camera rides on the pelvis: its height follows the measured hip.
        let started = Instant::now();
        let pose = Pose {
            pelvis_y_m: pelvis,
            rise_m: st.hip_rise_m,
            now_s: st.now_s,
            drift: (st.drift_m, st.drift_yaw_rad),
        };
        let last_poses = st.last_poses;
        let seen = camera::see(&mut st.view, config, scenario, pose, last_poses.as_ref()).and_then(|frame| {
            if let Some(map) = st.view.map() {
                snapshots.push(MapSnapshot::of(
                    map,
                    index,
                    &frame,
                    pelvis,
                    (st.drift_m, st.drift_yaw_rad),
                ));
            }
            let planned_from = st.view.plan_view(&frame, config.pipeline());
            st.view.recycle(frame);
            planned_from
        });
        let analysis = match seen {
            Ok(a) => a,
            Err(e) => {
                record.status = StepStatus::PerceptionFailed;
                record.plan_s = started.elapsed().as_secs_f64();
                steps.push(record);
                end = Some((
                    Outcome::Stopped,
                    Some(format!("step {}: perception: {e}", index + 1)),
                ));
                break;
            }
        };
        let stance = Stance {
            swing,
            swing_heel_y_m: st.heels[swing.index()],
            support_heel_y_m: support_heel,
        };
        let chosen = choose_step(&analysis, &stance, config.pipeline(), planner, options);
        record.footstep_s = chosen.footstep_s;
        record.plan_s = started.elapsed().as_secs_f64();
        let safe = match chosen.step {
            Ok(safe) => safe,
            Err(no) => {
                record.status = no.status();
                steps.push(record);
                end = Some((Outcome::Stopped, Some(format!("step {}: {no}", index + 1))));
                break;
            }
        };
        record.status = safe.plan().status().into();
        let done = step::execute(
            &mut st,
            config,
            scenario,
            &geom,
            &mut referee,
            index,
            &safe.kinematics().joints,
            observer,
        );
        record.heel_y_m = done.landed_heel_y_m;
        record.leg_clearance_m = done.verdict.leg_clearance_m;
        record.peak_height_m = done.verdict.peak_m;
        if let Some(heel) = done.landed_heel_y_m {
            st.heels[swing.index()] = heel;
            st.swing = support;
        }
        if let Some((rng, along, turn)) = &mut st.drift {
            st.drift_m += along.sample(rng);
            st.drift_yaw_rad += turn.sample(rng);
            st.drifts.push((st.drift_m, st.drift_yaw_rad));
        }
        steps.push(record);
        if let Some((step, p)) = referee.first_penetration() {
            end = Some((Outcome::Collided, Some(p.reason(step))));
            break;
        }
        if let Some(why) = done.failure {
            end = Some((Outcome::Stopped, Some(format!("step {}: {why}", index + 1))));
            break;
        }
    }
    let (outcome, reason) = end.unwrap_or_else(|| {
        if st.heels.iter().all(|&h| h >= finish) {
            (Outcome::Finished, None)
        } else {
            (
                Outcome::Stopped,
                Some(format!(
                    "max_steps = {} reached before the finish",
                    scenario.walk.max_steps
                )),
            )
        }
    });
    Ok(WalkReport {
        outcome,
        reason,
        steps,
        collisions: referee.collisions(),
        min_leg_clearance_m: referee.min_clearance_m(),
        distance_m: (st.heels[0] + st.heels[1]) / 2.0,
        finish_y_m: finish,
        footsteps: options.policy,
        backend: planner.name().to_owned(),
        memory: st.view.map().is_some(),
        max_odometry_error_m: two_step_drift(&st.drifts, |d| d.0),
        max_heading_error_deg: two_step_drift(&st.drifts, |d| d.1).to_degrees(),
        trace: referee.take_trace(),
        map_snapshots: snapshots,
    })
}

/// The largest change of `which` part of the drift over two consecutive steps.
fn two_step_drift(drifts: &[(f64, f64)], which: fn(&(f64, f64)) -> f64) -> f64 {
    drifts
        .iter()
        .enumerate()
        .flat_map(|(k, d)| {
            drifts[k.saturating_sub(2)..k]
                .iter()
                .map(move |e| (which(d) - which(e)).abs())
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests;
