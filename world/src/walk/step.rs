//! One step of the walk on the simulated legs: the joint trajectory is offered to the PID
//! controller `[node] trajectory_lead_s` after it was planned and again at `[node]
//! trajectory_repeat_hz`, as the node sends it; the controller runs at `[pid] rate_hz`;
//! the referee judges every tick; the step has landed by the one rule of
//! [`gait::landing`], judged on the joints at the joint status's rate as the node and the
//! sim see them, and the legs then stand for `[gait] double_support_s` before the next
//! step is planned. With the terrain memory the camera renders at its `rate_hz`
//! throughout, from the measured pelvis.

use controller::{Plant, SimulatedLegs};
use gait::landing::{ARRIVAL_TIMEOUT_S, Landing, Progress, end_utime};
use gait::legs::measured_poses;
use planner_api::kinematics::{JointTrajectory, LegGeometry, LegPose, joint_index_of};
use robot::config::Config;
use robot::messages::trajectory_to_msg;

use super::camera::{self, Pose};
use super::{State, WalkEvent};
use crate::Scenario;
use crate::referee::{Referee, StepVerdict};

/// The trace and the clearance keep a pose this often (s).
const TRACE_PERIOD_S: f64 = 0.01;

/// What executing a step measured.
pub(super) struct Executed {
    /// The landed swing heel (world y, m); `None` when the legs never arrived.
    pub landed_heel_y_m: Option<f64>,
    /// The referee's verdict on the step.
    pub verdict: StepVerdict,
    /// Why the step did not land or the controller refused it.
    pub failure: Option<String>,
}

/// The time `s` as the controller's µs.
fn utime(s: f64) -> i64 {
    (s * 1e6).round() as i64
}

/// Ticks of `dt_s` in `period_s`, at least one.
fn ticks(period_s: f64, dt_s: f64) -> usize {
    (period_s / dt_s).round().max(1.0) as usize
}

/// Runs step `index`'s joint trajectory on the legs until it has landed and the legs have
/// stood for the double support.
#[allow(clippy::too_many_arguments)] // one step's whole context, called once
pub(super) fn execute(
    st: &mut State,
    config: &Config,
    scenario: &Scenario,
    geom: &LegGeometry,
    referee: &mut Referee,
    index: usize,
    joints: &JointTrajectory,
    observer: &mut dyn FnMut(WalkEvent<'_>),
) -> Executed {
    let (swing, support) = (st.swing, st.swing.other());
    let support_heel = st.heels[support.index()];
    let mut legs = st.legs.take().unwrap_or_else(|| {
        let mut q0 = [0.0; 6];
        for (k, name) in joints.names.iter().enumerate() {
            if let (Some(i), Some(q)) = (joint_index_of(name), joints.q_rad.first()) {
                q0[i] = q[k];
            }
        }
        SimulatedLegs::new(q0, config.pid.max_torque_nm)
    });
    let dt = 1.0 / config.pid.rate_hz;
    // Reckoned in µs, as the node sends it and the sim judges it.
    let start_utime = utime(st.now_s + config.node.trajectory_lead_s);
    let end = end_utime(start_utime, joints.t_s.last().copied().unwrap_or(0.0)).unwrap_or(i64::MAX);
    let message = trajectory_to_msg(joints, start_utime);
    observer(WalkEvent::Trajectory(&message));
    let last = joints.q_rad.last().map_or(&[][..], Vec::as_slice);
    let landing = Landing::new(joints.names, last, end, &config.gait);
    let repeat_every = ticks(1.0 / config.node.trajectory_repeat_hz, dt);
    let status_every = ticks(1.0 / config.pid.status_rate_hz, dt);
    let trace_every = ticks(TRACE_PERIOD_S, dt);
    let mut begun = false;
    let mut refused = None;
    let mut landed: Option<(f64, f64)> = None;
    let mut verdict = None;
    // Assigned each tick before the loop can end.
    let mut last_poses: [LegPose; 2];
    let mut k = 0usize;
    let failure = loop {
        if k.is_multiple_of(repeat_every)
            && let Err(why) = st.controller.offer(&message, utime(st.now_s))
        {
            refused.get_or_insert(why);
        }
        let tau = st.controller.tick(utime(st.now_s), legs.state(), dt).to_vec();
        legs.apply(&tau, dt);
        st.now_s += dt;
        st.tick += 1;
        k += 1;
        let q: [f64; 6] = std::array::from_fn(|i| legs.state()[i].q_rad);
        let poses = measured_poses(geom, &q, swing, support_heel);
        let now = utime(st.now_s);
        // The step is judged from its start, as the sim takes it from its trajectory.
        if !begun && now >= start_utime {
            referee.begin_step(index, swing);
            begun = true;
        }
        let airborne = now >= start_utime && now <= end;
        let judged = referee.judge(st.now_s, &poses, airborne, st.tick.is_multiple_of(trace_every));
        // The joints are read as the node reads them: at the joint status's rate.
        let status = st.tick.is_multiple_of(status_every);
        if status {
            observer(WalkEvent::Joints { utime: now, q });
        }
        if st.view.map().is_some() && st.now_s >= st.next_frame_s {
            st.next_frame_s = st.now_s + 1.0 / scenario.camera.rate_hz;
            // The camera on the measured pelvis: the support leg's hip.
            let hip = poses[support.index()].hip;
            let pose = Pose {
                pelvis_y_m: hip.x,
                rise_m: hip.y - config.exo.hip_height_m,
                now_s: st.now_s,
                drift: (st.drift_m, st.drift_yaw_rad),
            };
            // A frame perception refuses (no floor in view) is not fused.
            if let Ok(frame) = camera::see(&mut st.view, config, scenario, pose, Some(&judged)) {
                st.view.recycle(frame);
            }
        }
        last_poses = judged;
        if let Some(why) = refused.take() {
            break Some(format!("the joint controller refused the trajectory: {why}"));
        }
        match landed {
            None if !status => {}
            None => match landing.observe(&q, now) {
                Progress::Landed => {
                    landed = Some((st.now_s, poses[swing.index()].heel.x));
                    verdict = referee.end_step();
                }
                p @ Progress::GivenUp { off_rad, .. } => {
                    break Some(format!(
                        "the legs did not arrive at the step's last sample: {} is {:.1}° from it {ARRIVAL_TIMEOUT_S} s after the trajectory ended",
                        p.joint_name().unwrap_or("a joint"),
                        off_rad.to_degrees()
                    ));
                }
                Progress::Swinging | Progress::Arriving { .. } => {}
            },
            Some((at_s, _)) if st.now_s - at_s >= config.gait.double_support_s => break None,
            Some(_) => {}
        }
    };
    st.legs = Some(legs);
    st.hip_rise_m = last_poses[support.index()].hip.y - config.exo.hip_height_m;
    st.last_poses = Some(last_poses);
    Executed {
        landed_heel_y_m: landed.map(|l| l.1),
        verdict: verdict.or_else(|| referee.end_step()).unwrap_or(StepVerdict {
            leg_clearance_m: None,
            peak_m: None,
        }),
        failure,
    }
}
