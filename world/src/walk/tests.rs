use super::*;
use crate::referee::{Part, TrackBox};
use gait::legs::leg_solids;
use planner_api::kinematics::solve_step;
use planner_api::traj::{PolySwing, swing_y};

/// A state with the legs about to take `kinematics`'s step, the support heel at 0.235 m.
fn state(config: &Config, swing: Side) -> State {
    let mut heels = [0.0; 2];
    heels[swing.other().index()] = 0.235;
    heels[swing.index()] = -0.235;
    State::new(config, swing, heels).unwrap()
}

/// The thesis's curve at `height_m` from the swing's start to `goal_y_m`, solved to joints.
fn joints(config: &Config, height_m: f64) -> planner_api::kinematics::JointTrajectory {
    let exo = &config.exo;
    let start = -0.235 + exo.foot_length_m / 2.0;
    let y = swing_y(start, 0.625, exo.step_duration_s, exo.lift_off_delay).unwrap();
    let curve = PolySwing::thesis(y, 2.0, height_m).unwrap();
    solve_step(exo, Side::Right, 0.235, &curve, 101).unwrap().joints
}

/// A trajectory forced through a box — a 2 cm swing over a 10 cm box, which no gate
/// would let through — is caught by the referee, naming the leg, the part and the depth;
/// the same box under a 35 cm swing is not.
#[test]
fn the_referee_catches_a_trajectory_forced_through_a_box() {
    // The referee alone: no camera frames during the step.
    let mut config = Config::default();
    config.memory.enabled = false;
    let scenario = Scenario::from_toml("", "an empty floor").unwrap();
    let geom = LegGeometry::from(&config.exo);
    let world = World {
        tracks: [
            Vec::new(),
            vec![TrackBox {
                until_s: f64::INFINITY,
                y0_m: 0.15,
                y1_m: 0.32,
                height_m: 0.10,
            }],
        ],
    };
    let profiles = Side::BOTH.map(|s| world.profile(s).unwrap());
    let mut low = state(&config, Side::Right);
    let done = execute(
        &mut low,
        &config,
        &scenario,
        &geom,
        &world,
        &profiles,
        0,
        &joints(&config, 0.02),
    );
    assert!(done.refused.is_none(), "{:?}", done.refused);
    let (step, p) = low.first_penetration.expect("no penetration found");
    assert_eq!((step, p.side, p.box_y0_m), (0, Side::Right, Some(0.15)));
    assert!(matches!(p.part, Part::Sole | Part::Shank), "{p:?}");
    assert!(p.depth_m > 0.05, "{p:?}");
    assert!(low.collisions > 10);
    // The clearance the walk reports is the same referee's, negative inside the box.
    assert!(done.clearance_m.unwrap() < -0.05, "{:?}", done.clearance_m);
    let mut high = state(&config, Side::Right);
    let done = execute(
        &mut high,
        &config,
        &scenario,
        &geom,
        &world,
        &profiles,
        0,
        &joints(&config, 0.35),
    );
    assert!(high.first_penetration.is_none(), "{:?}", high.first_penetration);
    assert_eq!(high.collisions, 0);
    assert!(done.clearance_m.unwrap() > 0.02, "{:?}", done.clearance_m);
    // The landed heel is measured: within the controller's tracking error of the goal's heel.
    let goal_heel = 0.625 - config.exo.foot_length_m / 2.0;
    assert!(
        (done.landed_heel_y_m - goal_heel).abs() < 0.02,
        "{}",
        done.landed_heel_y_m
    );
}

/// Only the foot is lifted onto its sole, whatever the radii: a shank as thick as the foot
/// stays on the knee–heel line.
#[test]
fn only_the_foot_stands_on_its_sole() {
    let mut config = Config::default();
    config.memory.shank_radius_m = config.memory.foot_radius_m;
    let v = |x: f64, y: f64| nalgebra::Vector2::new(x, y);
    let pose = LegPose {
        hip: v(0.0, 0.9),
        knee: v(0.05, 0.5),
        heel: v(0.0, 0.1),
        toe: v(0.2, 0.1),
    };
    let solids = leg_solids(&config.exo, &config.memory, &[pose; 2]);
    for leg in solids.chunks(3) {
        let (thigh, shank, foot) = (&leg[0], &leg[1], &leg[2]);
        assert_eq!((thigh.a.z, thigh.b.z), (0.9, 0.5));
        assert_eq!((shank.a.z, shank.b.z), (0.5, 0.1), "the shank was lifted");
        let r = config.memory.foot_radius_m;
        assert_eq!((foot.a.z, foot.b.z), (0.1 + r, 0.1 + r));
        assert_eq!((foot.a.y, foot.b.y), (0.0, 0.2));
    }
    assert!(
        solids[0].a.x < 0.0 && solids[3].a.x > 0.0,
        "left leg first, at negative x"
    );
}
