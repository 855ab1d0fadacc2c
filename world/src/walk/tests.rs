use super::*;
use crate::referee::{Part, TrackBox, World};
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
    config.memory = config.memory.with(|s| s.enabled = false).unwrap();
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
    let mut referee = Referee::of(world.clone()).unwrap();
    let mut low = state(&config, Side::Right);
    let done = step::execute(
        &mut low,
        &config,
        &scenario,
        &geom,
        &mut referee,
        0,
        &joints(&config, 0.02),
        &mut |_| {},
    );
    assert!(done.failure.is_none(), "{:?}", done.failure);
    let (step, p) = referee.first_penetration().expect("no penetration found");
    assert_eq!((step, p.side, p.box_y0_m), (0, Side::Right, Some(0.15)));
    assert!(matches!(p.part, Part::Sole | Part::Shank), "{p:?}");
    assert!(p.depth_m > 0.05, "{p:?}");
    assert!(referee.collisions() > 10);
    // The clearance the walk reports is the same referee's, negative inside the box.
    let clearance = done.verdict.leg_clearance_m.unwrap();
    assert!(clearance < -0.05, "{clearance}");
    let mut referee = Referee::of(world).unwrap();
    let mut high = state(&config, Side::Right);
    let done = step::execute(
        &mut high,
        &config,
        &scenario,
        &geom,
        &mut referee,
        0,
        &joints(&config, 0.35),
        &mut |_| {},
    );
    assert!(
        referee.first_penetration().is_none(),
        "{:?}",
        referee.first_penetration()
    );
    assert_eq!(referee.collisions(), 0);
    let clearance = done.verdict.leg_clearance_m.unwrap();
    assert!(clearance > 0.02, "{clearance}");
    // The measured peak is the curve's, within the tracking error.
    let peak = done.verdict.peak_m.unwrap();
    assert!((peak - 0.35).abs() < 0.03, "{peak}");
    // The landed heel is measured: within the controller's tracking error of the goal's heel.
    let goal_heel = 0.625 - config.exo.foot_length_m / 2.0;
    let heel = done.landed_heel_y_m.unwrap();
    assert!((heel - goal_heel).abs() < 0.02, "{heel}");
}
