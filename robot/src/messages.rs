//! Between the pipeline's types and the LCM messages of `lcm-types`: clouds and depth
//! images in, gait state in, foothold analysis, swing plan and joint trajectory out.
//! Every incoming message is checked here; a bad one is an error naming the field.

use anyhow::{bail, ensure};
use lcm_types::exo::{
    DepthImageT, FootholdAnalysisT, GaitStateT, JointTrajectoryT, ObstacleT, PointCloudT, SwingPlanT,
};
use perception::io::DepthIntrinsics;
use perception::{FootholdAnalysis, PointCloud, Verdict};
use planner_api::kinematics::{JointTrajectory, MAX_SUPPORT_HEEL_Y_M, Side};

use gait::{GaitState, Step};

/// The cloud of a `point_cloud_t` (points in the frame the configuration's
/// `[perception] frame` names; non-finite and zero points dropped as for files). Takes
/// the message so that its points become the cloud without a copy.
pub fn cloud_from_msg(mut m: PointCloudT) -> anyhow::Result<PointCloud> {
    let mut cloud = PointCloud::default();
    cloud_from_msg_into(&mut m, &mut cloud)?;
    Ok(cloud)
}

/// [`cloud_from_msg`] into `cloud`, without a copy or an allocation: the message's points
/// become the cloud's and the cloud's old buffer goes to the message, for its next decode.
pub fn cloud_from_msg_into(m: &mut PointCloudT, cloud: &mut PointCloud) -> anyhow::Result<()> {
    ensure!(
        m.n >= 0 && m.points.len() == m.n as usize,
        "point_cloud_t: n = {} but {} points",
        m.n,
        m.points.len()
    );
    std::mem::swap(&mut cloud.points, &mut m.points);
    // The message keeps only the buffer, for its next decode: no stale points.
    m.points.clear();
    m.n = 0;
    cloud.invalid = 0;
    cloud.pixel_pitch_rad = None;
    cloud.drop_invalid();
    ensure!(!cloud.is_empty(), "point_cloud_t: no finite points among {}", m.n);
    Ok(())
}

/// A `point_cloud_t` of `cloud`.
pub fn cloud_to_msg(cloud: &PointCloud, utime: i64, frame_id: &str) -> PointCloudT {
    PointCloudT {
        utime,
        frame_id: frame_id.to_owned(),
        n: i32::try_from(cloud.len()).unwrap_or(i32::MAX),
        points: cloud.points[..cloud.len().min(i32::MAX as usize)].to_vec(),
    }
}

/// The cloud of a `depth_image_t`, deprojected with its intrinsics.
pub fn cloud_from_depth(m: &DepthImageT) -> anyhow::Result<PointCloud> {
    let mut cloud = PointCloud::default();
    cloud_from_depth_into(m, &mut Vec::new(), &mut cloud)?;
    Ok(cloud)
}

/// [`cloud_from_depth`] into `cloud`, `raw` holding the unsigned depths: their buffers
/// kept.
pub fn cloud_from_depth_into(
    m: &DepthImageT,
    raw: &mut Vec<u16>,
    cloud: &mut PointCloud,
) -> anyhow::Result<()> {
    ensure!(
        m.width > 0 && m.height > 0,
        "depth_image_t: size {}x{} is empty",
        m.width,
        m.height
    );
    let (w, h) = (m.width as usize, m.height as usize);
    ensure!(
        w.checked_mul(h) == Some(m.depth.len()),
        "depth_image_t: {}x{} pixels but {} depth values",
        m.width,
        m.height,
        m.depth.len()
    );
    for (name, v) in [
        ("fx", m.fx),
        ("fy", m.fy),
        ("cx", m.cx),
        ("cy", m.cy),
        ("depth_scale_m", m.depth_scale_m),
    ] {
        ensure!(v.is_finite(), "depth_image_t: {name} = {v} is not finite");
    }
    ensure!(
        m.fx > 0.0 && m.fy > 0.0 && m.depth_scale_m > 0.0,
        "depth_image_t: fx, fy and depth_scale_m must be positive (got {}, {}, {})",
        m.fx,
        m.fy,
        m.depth_scale_m
    );
    let intrinsics = DepthIntrinsics {
        width: w,
        height: h,
        fx: m.fx,
        fy: m.fy,
        cx: m.cx,
        cy: m.cy,
        depth_scale_m: m.depth_scale_m,
    };
    // The schema carries the unsigned depth bit for bit in int16.
    raw.clear();
    raw.extend(m.depth.iter().map(|&d| d as u16));
    intrinsics
        .deproject_into(raw, cloud)
        .map_err(|e| anyhow::anyhow!("depth_image_t: {e}"))
}

/// The gait state of a `gait_state_t`.
pub fn gait_from_msg(m: &GaitStateT) -> anyhow::Result<GaitState> {
    let swing = match m.swing_side {
        GaitStateT::LEFT => Side::Left,
        GaitStateT::RIGHT => Side::Right,
        other => bail!("gait_state_t: swing_side = {other} is neither LEFT (0) nor RIGHT (1)"),
    };
    ensure!(
        m.support_heel_y_m.is_finite() && m.support_heel_y_m.abs() <= MAX_SUPPORT_HEEL_Y_M,
        "gait_state_t: support_heel_y_m = {} is outside [-{MAX_SUPPORT_HEEL_Y_M}, {MAX_SUPPORT_HEEL_Y_M}] m",
        m.support_heel_y_m
    );
    ensure!(
        m.goal_y_m.is_nan() || (m.goal_y_m.is_finite() && m.goal_y_m.abs() <= 2.0),
        "gait_state_t: goal_y_m = {} is neither NaN nor within [-2, 2] m",
        m.goal_y_m
    );
    Ok(GaitState {
        swing,
        support_heel_y_m: m.support_heel_y_m,
        goal_y_m: (!m.goal_y_m.is_nan()).then_some(m.goal_y_m),
    })
}

/// A `gait_state_t` of `gait` (in double support: ready for the next step).
pub fn gait_to_msg(gait: &GaitState, utime: i64) -> GaitStateT {
    GaitStateT {
        utime,
        swing_side: match gait.swing {
            Side::Left => GaitStateT::LEFT,
            Side::Right => GaitStateT::RIGHT,
        },
        support_heel_y_m: gait.support_heel_y_m,
        double_support: true,
        imu_pitch_rad: 0.0,
        imu_roll_rad: 0.0,
        goal_y_m: gait.goal_y_m.unwrap_or(f64::NAN),
    }
}

fn verdict_code(v: Verdict) -> i8 {
    match v {
        Verdict::Free => FootholdAnalysisT::FREE,
        Verdict::Obstacle => FootholdAnalysisT::OBSTACLE,
        Verdict::Blocked => FootholdAnalysisT::BLOCKED,
        Verdict::NoValidWindow => FootholdAnalysisT::NO_VALID_WINDOW,
        Verdict::Drop => FootholdAnalysisT::DROP,
    }
}

/// The `foothold_analysis_t` of an analysis.
pub fn analysis_to_msg(a: &FootholdAnalysis, utime: i64) -> FootholdAnalysisT {
    let mut m = FootholdAnalysisT::default();
    analysis_to_msg_into(a, utime, &mut m);
    m
}

/// [`analysis_to_msg`] into `m`, its obstacles' buffer kept.
pub fn analysis_to_msg_into(a: &FootholdAnalysis, utime: i64, m: &mut FootholdAnalysisT) {
    let n = a.ground.normal;
    let per_track = |f: &dyn Fn(usize) -> Option<f64>| [f(0).unwrap_or(f64::NAN), f(1).unwrap_or(f64::NAN)];
    let mut obstacles = std::mem::take(&mut m.obstacles);
    obstacles.clear();
    obstacles.extend(a.obstacles.iter().map(|o| ObstacleT {
        distance_m: o.distance_m,
        length_m: o.length_m,
        width_m: o.width_m,
        height_m: o.height_m,
        on_left: o.tracks.contains(&Side::Left),
        on_right: o.tracks.contains(&Side::Right),
    }));
    let t = &a.timings;
    *m = FootholdAnalysisT {
        utime,
        plane: [n.x, n.y, n.z, a.ground.offset_m],
        tilt_rad: a.frame.tilt_rad,
        camera_height_m: a.frame.camera_height_m,
        max_height_m: per_track(&|i| a.tracks[i].max_height_m),
        min_dist_m: per_track(&|i| a.tracks[i].min_dist_m),
        foothold_y_m: per_track(&|i| a.tracks[i].foothold_y_m),
        score: [a.tracks[0].score, a.tracks[1].score],
        verdict: [
            verdict_code(a.tracks[0].verdict),
            verdict_code(a.tracks[1].verdict),
        ],
        num_obstacles: obstacles.len() as i32,
        obstacles,
        stage_time_s: [
            t.voxel_s,
            t.ground_s,
            t.frame_s,
            t.obstacles_s,
            t.tracks_s,
            t.total_s,
        ],
    };
}

/// The `swing_plan_t` of a step: the sampled curve when planned, the reason otherwise.
pub fn step_to_plan_msg(step: &Step, backend: &str, utime: i64) -> SwingPlanT {
    let mut m = SwingPlanT {
        utime,
        backend: backend.to_owned(),
        clearance_m: f64::NAN,
        ..SwingPlanT::default()
    };
    match step {
        Step::Blocked { verdict } => {
            m.status = SwingPlanT::BLOCKED;
            m.reason = format!("swing track verdict: {verdict}");
        }
        Step::Infeasible { error, .. } => {
            m.status = SwingPlanT::INFEASIBLE;
            m.reason = error.to_string();
        }
        Step::Planned(step) => {
            let plan = step.plan();
            m.status = match plan.status() {
                planner_api::PlanStatus::Optimal => SwingPlanT::OPTIMAL,
                planner_api::PlanStatus::Feasible => SwingPlanT::FEASIBLE,
                // `Approximate`, and any status a later planner-api adds: the weakest claim.
                _ => SwingPlanT::APPROXIMATE,
            };
            m.param_names = plan.params().keys().cloned().collect();
            m.param_values = plan.params().values().copied().collect();
            m.num_params = m.param_names.len() as i32;
            m.clearance_m = plan.clearance().min_clearance_m.unwrap_or(f64::NAN);
            m.iterations = i32::try_from(plan.stats().iterations).unwrap_or(i32::MAX);
            m.solve_time_s = plan.stats().solve_time_s;
            // The plan's own samples (planner_api::DEFAULT_SAMPLES over the swing).
            for s in plan.trajectory().samples() {
                m.t_s.push(s.t_s);
                m.y_m.push(s.y_m);
                m.z_m.push(s.z_m);
                m.vy_mps.push(s.vy_mps);
                m.vz_mps.push(s.vz_mps);
            }
            m.n = m.t_s.len() as i32;
        }
    }
    m
}

/// The `joint_trajectory_t` of a joint trajectory starting at `utime`.
pub fn trajectory_to_msg(j: &JointTrajectory, utime: i64) -> JointTrajectoryT {
    JointTrajectoryT {
        utime,
        num_joints: j.names.len() as i32,
        joint_names: j.names.iter().map(|s| (*s).to_owned()).collect(),
        n: j.t_s.len() as i32,
        t_s: j.t_s.clone(),
        q: j.q_rad.clone(),
        qd: j.qd_rad_s.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lcm_types::Message;
    use planner_api::PlanError;

    fn err(r: anyhow::Result<impl std::fmt::Debug>) -> String {
        format!("{:#}", r.unwrap_err())
    }

    /// Clouds and depth images in turn into one kept cloud: each is what the allocating
    /// conversion gives, nothing of the frame before left in it or in the message.
    #[test]
    fn frames_into_a_kept_cloud_are_as_fresh_ones() {
        let depth = DepthImageT {
            width: 3,
            height: 2,
            fx: 100.0,
            fy: 90.0,
            cx: 1.0,
            cy: 0.5,
            depth_scale_m: 0.001,
            n: 6,
            depth: vec![1000, 0, 1500, 2000, -1, 900],
            ..DepthImageT::default()
        };
        let clouds = [
            cloud_to_msg(&PointCloud::new(vec![[0.1, 0.2, 1.0]; 9]), 1, "c"),
            cloud_to_msg(
                &PointCloud::new(vec![[0.0, 0.0, 0.0], [f32::NAN, 0.0, 1.0], [0.5, 0.5, 2.0]]),
                2,
                "c",
            ),
        ];
        let (mut kept, mut raw) = (PointCloud::new(vec![[7.0; 3]; 20]), Vec::new());
        for round in 0..2 {
            for m in &clouds {
                let mut msg = m.clone();
                cloud_from_msg_into(&mut msg, &mut kept).unwrap();
                assert_eq!(kept, cloud_from_msg(m.clone()).unwrap(), "round {round}");
                assert!(
                    (msg.n, msg.points.len()) == (0, 0),
                    "the message keeps no stale points"
                );
                cloud_from_depth_into(&depth, &mut raw, &mut kept).unwrap();
                assert_eq!(kept, cloud_from_depth(&depth).unwrap(), "round {round}");
            }
        }
    }

    #[test]
    fn bad_clouds_and_depth_images_are_named() {
        let mut m = cloud_to_msg(&PointCloud::from_raw([[0.0, 0.0, 1.0]]), 1, "c");
        assert_eq!(cloud_from_msg(m.clone()).unwrap().len(), 1);
        m.n = 2;
        assert!(err(cloud_from_msg(m.clone())).contains("n = 2 but 1 points"));
        m.n = 1;
        m.points[0] = [f32::NAN, 0.0, 1.0];
        assert!(err(cloud_from_msg(m.clone())).contains("no finite points"));
        let d = DepthImageT {
            width: 2,
            height: 2,
            fx: 100.0,
            fy: 100.0,
            cx: 1.0,
            cy: 1.0,
            depth_scale_m: 0.001,
            n: 4,
            depth: vec![1000, 0, 1000, 65_000_u16 as i16],
            ..DepthImageT::default()
        };
        let cloud = cloud_from_depth(&d).unwrap();
        assert_eq!(cloud.len(), 3, "the zero pixel is dropped, 65 m is kept as u16");
        assert!(cloud.points.iter().any(|p| (p[2] - 65.0).abs() < 1e-3));
        for (bad, says) in [
            (
                DepthImageT {
                    depth: vec![1; 3],
                    ..d.clone()
                },
                "2x2 pixels but 3",
            ),
            (
                DepthImageT {
                    fx: f64::NAN,
                    ..d.clone()
                },
                "fx = NaN",
            ),
            (
                DepthImageT {
                    depth_scale_m: 0.0,
                    ..d.clone()
                },
                "must be positive",
            ),
            (
                DepthImageT {
                    width: 0,
                    ..d.clone()
                },
                "is empty",
            ),
        ] {
            assert!(err(cloud_from_depth(&bad)).contains(says), "{says}");
        }
    }

    #[test]
    fn gait_states_are_checked_and_round_trip() {
        let g = GaitState {
            swing: Side::Left,
            support_heel_y_m: 0.3,
            goal_y_m: Some(0.6),
        };
        let m = gait_to_msg(&g, 5);
        assert_eq!(
            gait_from_msg(&GaitStateT::decode(&m.encode().unwrap()).unwrap()).unwrap(),
            g
        );
        let none = GaitStateT {
            goal_y_m: f64::NAN,
            ..m.clone()
        };
        assert_eq!(gait_from_msg(&none).unwrap().goal_y_m, None);
        for (bad, says) in [
            (
                GaitStateT {
                    swing_side: 7,
                    ..m.clone()
                },
                "swing_side = 7",
            ),
            (
                GaitStateT {
                    support_heel_y_m: f64::INFINITY,
                    ..m.clone()
                },
                "support_heel_y_m = inf",
            ),
            (
                GaitStateT {
                    goal_y_m: 9.0,
                    ..m.clone()
                },
                "goal_y_m = 9",
            ),
        ] {
            assert!(err(gait_from_msg(&bad)).contains(says), "{says}");
        }
    }

    #[test]
    fn steps_without_a_trajectory_say_why_and_carry_no_samples() {
        let blocked = step_to_plan_msg(
            &Step::Blocked {
                verdict: Verdict::Blocked,
            },
            "qp",
            3,
        );
        assert_eq!(
            (blocked.status, blocked.n, blocked.t_s.len()),
            (SwingPlanT::BLOCKED, 0, 0)
        );
        assert!(blocked.reason.contains("blocked"));
        let infeasible = step_to_plan_msg(
            &Step::Infeasible {
                problem: None,
                error: PlanError::Infeasible {
                    reason: "the goal is inside the obstacle".into(),
                },
            },
            "random",
            4,
        );
        assert_eq!((infeasible.status, infeasible.n), (SwingPlanT::INFEASIBLE, 0));
        assert!(infeasible.reason.contains("inside the obstacle"));
        assert!(infeasible.clearance_m.is_nan());
        // Both encode (no length mismatch in the empty arrays).
        assert!(blocked.encode().is_ok() && infeasible.encode().is_ok());
    }

    #[test]
    fn an_analysis_becomes_its_message() {
        // The shared synthetic frame: a floor with three boxes, at least one in a track.
        let cloud = perception::io::load_pcd(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../shared/data/synthetic/scene_r424x240_binary.pcd"
        )))
        .unwrap();
        let config = crate::config::Config::default();
        let a = perception::analyze(&cloud, &config.exo, &config.perception).unwrap();
        let m = FootholdAnalysisT::decode(&analysis_to_msg(&a, 9).encode().unwrap()).unwrap();
        assert_eq!(m.num_obstacles as usize, a.obstacles.len());
        assert!(!m.obstacles.is_empty(), "the frame's boxes are obstacles");
        for (o, mo) in a.obstacles.iter().zip(&m.obstacles) {
            assert_eq!((mo.distance_m, mo.height_m), (o.distance_m, o.height_m));
            assert_eq!(mo.on_right, o.tracks.contains(&Side::Right));
        }
        for i in 0..2 {
            assert_eq!(m.verdict[i], verdict_code(a.tracks[i].verdict));
            assert_eq!(
                m.foothold_y_m[i].to_bits(),
                a.tracks[i].foothold_y_m.unwrap_or(f64::NAN).to_bits()
            );
        }
        assert_eq!(m.camera_height_m, a.frame.camera_height_m);
        assert!(m.stage_time_s.iter().all(|t| t.is_finite() && *t >= 0.0));
        // Into a kept message that held more obstacles: the same bytes.
        let mut kept = analysis_to_msg(&a, 3);
        kept.obstacles.extend(m.obstacles.iter().cloned());
        kept.num_obstacles = 4;
        analysis_to_msg_into(&a, 9, &mut kept);
        assert_eq!(kept.encode().unwrap(), analysis_to_msg(&a, 9).encode().unwrap());
    }
}
