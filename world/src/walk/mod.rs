//! `exoplan walk`: a whole course, step after step, in simulated time. At each double
//! support the synthetic camera renders the course from the pelvis, perception and the
//! footstep policy choose the foothold, the pipeline plans and gates the swing, and the
//! joint trajectory is executed by the same PID [`controller::Controller`] and
//! [`controller::SimulatedLegs`] as `exoplan pid`, at its rate. Odometry is FK of the
//! measured angles with the support foot fixed on the floor: the landed heel includes the
//! tracking error. Every tick the ground-truth referee ([`world`]) judges both measured
//! legs against the course's true boxes and the floor.
//!
//! With the terrain memory (`[memory] enabled`) the camera also renders at its
//! `rate_hz` through every step, from the measured pelvis, and every frame is fused into a
//! [`perception::memory::TerrainMap`] placed by that odometry (plus the course's
//! `odometry_sigma_m` of drift per step); the step is planned from the map.

pub mod map_svg;
pub mod output;

use std::time::Instant;

use controller::{Controller, Plant, SimulatedLegs};
use gait::footsteps::Stance;
use gait::legs::{leg_solids, measured_poses};
use gait::{FootstepOptions, Policy, StepStatus, choose_step};
use nalgebra::Vector2;
use perception::FrameStream;
use perception::memory::{Odometry, TerrainMap};
use planner_api::SwingPlanner;
use planner_api::kinematics::{JOINT_NAMES, LegGeometry, LegPose, Side, joint_index_of};
use planner_api::referee::leg_clearance;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use robot::config::Config;
use robot::messages::trajectory_to_msg;

use crate::Scenario;
use crate::referee::{self, Penetration, World};

/// A step's trajectory starts this long after it is planned (s), as the node's lead.
const LEAD_S: f64 = 0.05;
/// The legs settle this long after a trajectory ends before the landed heel is read (s).
const SETTLE_S: f64 = 0.3;
/// The trajectory is offered to the controller again at this rate (Hz), as the node does.
const REPEAT_HZ: f64 = 20.0;
/// The trace keeps a pose this often (s).
const TRACE_PERIOD_S: f64 = 0.01;

/// How the walk ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Both heels at or beyond the finish.
    Finished,
    /// No admissible step (blocked, no window, infeasible), or the step limit.
    Stopped,
    /// A measured leg went into a box or the floor.
    Collided,
}

impl Outcome {
    /// Its name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Finished => "finished",
            Outcome::Stopped => "stopped",
            Outcome::Collided => "collided",
        }
    }
}

/// One step of the walk.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    /// The swing leg.
    pub side: Side,
    /// The plan's status, or why there was none.
    pub status: StepStatus,
    /// The support heel, world y (m).
    pub support_heel_y_m: f64,
    /// The landed swing heel from the measured angles, world y (m); `None` without a step.
    pub heel_y_m: Option<f64>,
    /// The swing's peak centroid height (m).
    pub peak_height_m: Option<f64>,
    /// The measured legs' least distance from the true boxes during the step (m); `None`
    /// without a box on either track.
    pub leg_clearance_m: Option<f64>,
    /// Perception, footstep choice, planning and gates (s, wall time; the synthetic
    /// camera's rendering is not counted).
    pub plan_s: f64,
    /// Of which the footstep choice (s, wall time).
    pub footstep_s: f64,
}

impl StepRecord {
    /// A step of `side` from the support heel at `support_heel_y_m`, nothing measured yet.
    pub fn new(side: Side, support_heel_y_m: f64) -> Self {
        Self {
            side,
            status: StepStatus::Planned,
            support_heel_y_m,
            heel_y_m: None,
            peak_height_m: None,
            leg_clearance_m: None,
            plan_s: 0.0,
            footstep_s: 0.0,
        }
    }
}

/// A measured instant, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracePoint {
    /// Simulated time since the start (s).
    pub t_s: f64,
    /// The left leg.
    pub left: LegPose,
    /// The right leg.
    pub right: LegPose,
}

/// Everything a walk produced.
#[derive(Debug, Clone, Serialize)]
pub struct WalkReport {
    /// How it ended.
    pub outcome: Outcome,
    /// Why it stopped or collided; `None` when finished.
    pub reason: Option<String>,
    /// The steps, the last one unmade when the walk stopped.
    pub steps: Vec<StepRecord>,
    /// Controller ticks with a penetrating leg.
    pub collisions: usize,
    /// The least distance of the measured legs from the true boxes over the walk (m).
    pub min_leg_clearance_m: Option<f64>,
    /// How far the pelvis moved (m).
    pub distance_m: f64,
    /// The finish (m).
    pub finish_y_m: f64,
    /// The footstep policy.
    pub footsteps: Policy,
    /// The backend.
    pub backend: String,
    /// Whether the terrain memory planned the steps.
    pub memory: bool,
    /// How far a remembered obstacle stood from the true one when it was used, at most
    /// (m, along y; 0 without memory): the largest odometry drift over two consecutive
    /// steps — an obstacle leaves the view at most about two steps before it is passed.
    pub max_odometry_error_m: f64,
    /// The same for the heading (deg): a remembered obstacle d metres away stands
    /// d·sin(error) aside.
    pub max_heading_error_deg: f64,
    /// The measured legs over the walk.
    #[serde(skip)]
    pub trace: Vec<TracePoint>,
    /// The terrain memory at each double support (empty without memory).
    #[serde(skip)]
    pub map_snapshots: Vec<MapSnapshot>,
}

/// The terrain memory as it was when a step was planned.
#[derive(Debug, Clone)]
pub struct MapSnapshot {
    /// The step about to be planned (0-based).
    pub step: usize,
    /// The true pelvis's world y (m).
    pub pelvis_y_m: f64,
    /// Where the frame's view began (the nearest floor it saw), world y (m).
    pub view_starts_y_m: Option<f64>,
    /// The map's cell (m).
    pub cell_m: f64,
    /// Every cell held: world x, world y (true frame), terrain, age (s; 0: the frame's).
    pub cells: Vec<(f64, f64, perception::memory::Terrain, f64)>,
}

/// Why a walk cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WalkError {
    /// A foot starts inside a box.
    #[error(
        "the course starts the {side} foot (heel y = {heel_y_m:.3} m) inside the box at y = {box_y0_m:.3} m"
    )]
    StartInBox {
        /// Which foot.
        side: Side,
        /// Its heel.
        heel_y_m: f64,
        /// The box's near face.
        box_y0_m: f64,
    },
    /// The course's boxes do not make a profile.
    #[error("the course's boxes: {0}")]
    Course(#[from] planner_api::PlanError),
    /// The controller refuses the plant or its settings.
    #[error("joint controller: {0}")]
    Controller(#[from] controller::Error),
    /// The terrain memory's settings.
    #[error("terrain memory: {0}")]
    Memory(#[from] perception::PerceptionError),
}

/// The walk's options besides the config: the footstep policy and its depth.
pub type WalkOptions = FootstepOptions;

/// Where the walk is.
struct State {
    heels: [f64; 2],
    swing: Side,
    legs: Option<SimulatedLegs>,
    controller: Controller,
    now_s: f64,
    collisions: usize,
    min_clearance: Option<f64>,
    first_penetration: Option<(usize, Penetration)>,
    trace: Vec<TracePoint>,
    /// The measured hip's height above its double-support height (m).
    hip_rise_m: f64,
    /// The terrain memory, when on.
    map: Option<TerrainMap>,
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
    /// The measured legs when the last step ended (world frame).
    last_poses: Option<[LegPose; 2]>,
    /// Perception frame after frame, as the node runs it: each frame cropped around the
    /// last one's floor, which is tried first.
    stream: FrameStream,
}

impl WalkReport {
    /// The steps actually made (a stopped walk's last record has no landed heel).
    pub fn steps_made(&self) -> usize {
        self.steps.iter().filter(|s| s.heel_y_m.is_some()).count()
    }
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
            collisions: 0,
            min_clearance: None,
            first_penetration: None,
            trace: Vec::new(),
            hip_rise_m: 0.0,
            map: if config.memory.enabled {
                Some(TerrainMap::new(&config.memory)?)
            } else {
                None
            },
            next_frame_s: 0.0,
            drift_m: 0.0,
            drift_yaw_rad: 0.0,
            drifts: vec![(0.0, 0.0)],
            drift: None,
            last_poses: None,
            stream: FrameStream::new(),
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
    let exo = &config.exo;
    let geom = LegGeometry::from(exo);
    let world = World::new(scenario, exo);
    let finish = scenario.finish_y_m();
    let first = scenario.walker.swing;
    let heels = scenario.walker.start_heels();
    for side in Side::BOTH {
        if let Some(b) = world.box_under_foot(side, heels[side.index()], exo.foot_length_m) {
            return Err(WalkError::StartInBox {
                side,
                heel_y_m: heels[side.index()],
                box_y0_m: b.y0_m,
            });
        }
    }
    let profiles = [world.profile(Side::Left)?, world.profile(Side::Right)?];
    let mut st = State::new(config, first, heels)?;
    let (sigma, yaw_sigma) = (
        scenario.walk.odometry_sigma_m,
        scenario.walk.odometry_yaw_sigma_deg.to_radians(),
    );
    if st.map.is_some() && (sigma > 0.0 || yaw_sigma > 0.0) {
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
        let seen = see(
            config,
            scenario,
            (pelvis, st.hip_rise_m, st.now_s),
            st.last_poses.as_ref(),
            &mut st.stream,
        );
        let analysis = match seen.and_then(|Seen { frame, shadow }| {
            // With memory, the step is planned from the map: this frame plus every
            // remembered cell it does not see.
            match &mut st.map {
                Some(map) => {
                    map.fuse(
                        &frame,
                        Odometry {
                            pelvis_y_m: pelvis + st.drift_m,
                            yaw_rad: st.drift_yaw_rad,
                            t_s: st.now_s,
                        },
                    );
                    // Drawn in the true frame: where the map believes things are, minus
                    // its drift.
                    snapshots.push(MapSnapshot {
                        step: index,
                        pelvis_y_m: pelvis,
                        view_starts_y_m: frame.floor_robot.iter().map(|p| p.y + pelvis).reduce(f64::min),
                        cell_m: map.settings().cell_m,
                        cells: {
                            // From where the map believes the pelvis is to where it is.
                            let (sin, cos) = st.drift_yaw_rad.sin_cos();
                            let believed = pelvis + st.drift_m;
                            map.cells()
                                .into_iter()
                                .map(|(x, y, t, age)| {
                                    let dy = y - believed;
                                    (cos * x + sin * dy, -sin * x + cos * dy + pelvis, t, age)
                                })
                                .collect()
                        },
                    });
                    map.analysis_hidden(&frame, &shadow, exo, &config.perception)
                }
                None => Ok(frame),
            }
        }) {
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
        record.status = safe.plan().status.into();
        record.peak_height_m = Some(safe.plan().peak_height_m());
        let done = execute(
            &mut st,
            config,
            scenario,
            &geom,
            &world,
            &profiles,
            index,
            &safe.kinematics().joints,
        );
        record.heel_y_m = Some(done.landed_heel_y_m);
        record.leg_clearance_m = done.clearance_m;
        st.heels[swing.index()] = done.landed_heel_y_m;
        st.swing = support;
        if let Some((rng, along, turn)) = &mut st.drift {
            st.drift_m += along.sample(rng);
            st.drift_yaw_rad += turn.sample(rng);
            st.drifts.push((st.drift_m, st.drift_yaw_rad));
        }
        steps.push(record);
        if let Some((step, p)) = st.first_penetration {
            end = Some((Outcome::Collided, Some(p.reason(step))));
            break;
        }
        if let Some(why) = done.refused {
            end = Some((
                Outcome::Stopped,
                Some(format!(
                    "step {}: the joint controller refused the trajectory: {why}",
                    index + 1
                )),
            ));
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
        collisions: st.collisions,
        min_leg_clearance_m: st.min_clearance,
        distance_m: (st.heels[0] + st.heels[1]) / 2.0,
        finish_y_m: finish,
        footsteps: options.policy,
        backend: planner.name().to_owned(),
        memory: st.map.is_some(),
        max_odometry_error_m: two_step_drift(&st.drifts, |d| d.0),
        max_heading_error_deg: two_step_drift(&st.drifts, |d| d.1).to_degrees(),
        trace: st.trace,
        map_snapshots: snapshots,
    })
}

/// Runs one step's joint trajectory on the legs; returns the landed swing heel (world y)
/// and the legs' least distance from the true boxes.
#[allow(clippy::too_many_arguments)] // one step's whole context, called once
fn execute(
    st: &mut State,
    config: &Config,
    scenario: &Scenario,
    geom: &LegGeometry,
    world: &World,
    profiles: &[Option<planner_api::HeightProfile>; 2],
    index: usize,
    joints: &planner_api::kinematics::JointTrajectory,
) -> Executed {
    let (swing, support) = (st.swing, st.swing.other());
    let support_heel = st.heels[support.index()];
    let mut legs = st.legs.take().unwrap_or_else(|| {
        let mut q0 = [0.0; 6];
        for (k, name) in joints.names.iter().enumerate() {
            if let Some(i) = joint_index_of(name) {
                q0[i] = joints.q_rad[0][k];
            }
        }
        SimulatedLegs::new(q0, config.pid.max_torque_nm)
    });
    let dt = 1.0 / config.pid.rate_hz;
    let start_s = st.now_s + LEAD_S;
    let message = trajectory_to_msg(joints, (start_s * 1e6).round() as i64);
    let duration = joints.t_s.last().copied().unwrap_or(0.0);
    let ticks = ((LEAD_S + duration + SETTLE_S) / dt).ceil() as usize;
    let repeat_every = ((1.0 / REPEAT_HZ) / dt).round().max(1.0) as usize;
    let trace_every = (TRACE_PERIOD_S / dt).round().max(1.0) as usize;
    let mut refused = None;
    let mut poses_for_clearance: [Vec<(f64, LegPose)>; 2] = [Vec::new(), Vec::new()];
    let mut last = [LegPose {
        hip: Vector2::zeros(),
        knee: Vector2::zeros(),
        heel: Vector2::zeros(),
        toe: Vector2::zeros(),
    }; 2];
    let mut touchdown = last[swing.index()];
    for tick in 0..ticks {
        let now_utime = (st.now_s * 1e6).round() as i64;
        if tick % repeat_every == 0
            && let Err(why) = st.controller.offer(&message, now_utime)
        {
            refused.get_or_insert(why);
        }
        let tau = st.controller.tick(now_utime, legs.state(), dt).to_vec();
        legs.apply(&tau, dt);
        st.now_s += dt;
        let q: [f64; 6] = std::array::from_fn(|i| legs.state()[i].q_rad);
        let poses = measured_poses(geom, &q, swing, support_heel);
        let mut hit = false;
        // The floor judges the swing leg from lift-off to touch-down. After it the foot
        // stands where it touched down: the simulated joints have no ground contact to
        // stop the PID's settling overshoot, which would swing a landed leg centimetres
        // back and below the floor, so the leg is judged in its touch-down pose.
        let airborne = st.now_s <= start_s + duration;
        let judged = if airborne {
            touchdown = poses[swing.index()];
            poses[swing.index()]
        } else {
            touchdown
        };
        for (side, pose, floor) in [
            (swing, &judged, airborne),
            (support, &poses[support.index()], false),
        ] {
            if let Some(p) = referee::penetration(world, side, pose, floor, st.now_s) {
                hit = true;

                if st
                    .first_penetration
                    .is_none_or(|(i, f)| i == index && p.depth_m > f.depth_m)
                {
                    st.first_penetration = Some((index, p));
                }
            }
        }
        st.collisions += usize::from(hit);
        if st.map.is_some() && st.now_s >= st.next_frame_s {
            st.next_frame_s = st.now_s + 1.0 / scenario.camera.rate_hz;
            // The camera on the measured pelvis: the support leg's hip.
            let hip = poses[support.index()].hip;
            fuse_frame(
                st,
                config,
                scenario,
                hip.x,
                hip.y - config.exo.hip_height_m,
                &poses,
            );
        }
        if tick % trace_every == 0 {
            st.trace.push(TracePoint {
                t_s: st.now_s,
                left: poses[0],
                right: poses[1],
            });
            poses_for_clearance[swing.index()].push((st.now_s, judged));
            poses_for_clearance[support.index()].push((st.now_s, poses[support.index()]));
        }
        last = poses;
    }
    st.legs = Some(legs);
    st.last_poses = Some(last);
    st.hip_rise_m = last[swing.index()].hip.y - config.exo.hip_height_m;
    let clearance = Side::BOTH
        .into_iter()
        .filter_map(|side| {
            let profile = profiles[side.index()].as_ref()?;
            leg_clearance(
                poses_for_clearance[side.index()].iter().map(|(t, p)| (*t, p)),
                profile,
            )
            .min_distance_m
        })
        .reduce(f64::min);
    if let Some(c) = clearance {
        st.min_clearance = Some(st.min_clearance.map_or(c, |m: f64| m.min(c)));
    }
    Executed {
        landed_heel_y_m: last[swing.index()].heel.x,
        clearance_m: clearance,
        refused,
    }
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

/// The camera's frame with the pelvis at world `pelvis_y_m`, `rise_m` above its standing
/// height, at the walk's time `now_s`, analysed by `stream` (after the walk's earlier
/// frames, as the node does): with `[memory] legs`, the measured legs (`poses`, when
/// known) are in the view and the self-filter removes them first.
fn see(
    config: &Config,
    scenario: &Scenario,
    (pelvis_y_m, rise_m, now_s): (f64, f64, f64),
    poses: Option<&[LegPose; 2]>,
    stream: &mut FrameStream,
) -> Result<Seen, perception::PerceptionError> {
    let solids = match poses {
        Some(p) if config.memory.enabled && config.memory.legs => {
            leg_solids(&config.exo, &config.memory, p).to_vec()
        }
        _ => Vec::new(),
    };
    let render = scenario.render_from_with(pelvis_y_m, rise_m, now_s, &solids);
    if solids.is_empty() {
        return Ok(Seen {
            frame: stream.analyze(&render.cloud, &config.exo, &config.perception)?,
            shadow: Vec::new(),
        });
    }
    let mount = perception::self_filter::Mount {
        robot_from_optical: scenario.camera.robot_from_optical(),
        height_m: scenario.camera.height_m + rise_m,
    };
    let robot: Vec<_> = solids.iter().map(|c| c.moved_back(pelvis_y_m)).collect();
    let (cloud, removed) = perception::self_filter::remove_solids(
        &render.cloud,
        &mount,
        &robot,
        config.memory.self_filter_margin_m,
    );
    Ok(Seen {
        frame: stream.analyze(&cloud, &config.exo, &config.perception)?,
        shadow: removed.shadow,
    })
}

/// A frame analysed, and the floor the walker's legs hid in it (robot frame).
struct Seen {
    frame: perception::FootholdAnalysis,
    shadow: Vec<[f64; 2]>,
}

/// Sees the camera's frame (as [`see`]) and fuses it into the terrain memory where its
/// odometry (the true pose plus the drift) puts it. A frame perception refuses (no floor
/// in view) is not fused.
fn fuse_frame(
    st: &mut State,
    config: &Config,
    scenario: &Scenario,
    pelvis_y_m: f64,
    rise_m: f64,
    poses: &[LegPose; 2],
) {
    if st.map.is_none() {
        return;
    }
    let seen = see(
        config,
        scenario,
        (pelvis_y_m, rise_m, st.now_s),
        Some(poses),
        &mut st.stream,
    );
    if let (Some(map), Ok(Seen { frame, .. })) = (&mut st.map, seen) {
        map.fuse(
            &frame,
            Odometry {
                pelvis_y_m: pelvis_y_m + st.drift_m,
                yaw_rad: st.drift_yaw_rad,
                t_s: st.now_s,
            },
        );
    }
}

/// What executing a step measured.
struct Executed {
    landed_heel_y_m: f64,
    clearance_m: Option<f64>,
    /// The controller's reason, had it refused the trajectory (the gates make it accept).
    refused: Option<String>,
}

#[cfg(test)]
mod tests;
