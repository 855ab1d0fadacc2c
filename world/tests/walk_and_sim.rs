//! The walk and the sim judge alike: what an in-process walk showed its observer (the
//! joint trajectories as the node sends them, the measured joints at the joint status's
//! rate) is replayed into the sim's judge, and on every shipped course the two agree on
//! the outcome, every landed heel, every step's leg clearance and the walk's least one.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::Path;

use gait::StepStatus;
use lcm_types::exo::JointTrajectoryT;
use robot::config::Config;
use world::Scenario;
use world::sim::judge::Judge;
use world::walk::{Outcome, WalkEvent, run_observed};

/// What the walk showed, owned.
enum Event {
    Trajectory(JointTrajectoryT),
    Joints(i64, [f64; 6]),
}

#[test]
fn the_walk_and_the_sim_agree_on_every_course() {
    let mut config = Config::default();
    // Planned from each frame alone: the sim's judge sees no camera, so the memory only
    // slows the walk down here.
    config.memory = config.memory.with(|s| s.enabled = false).unwrap();
    let planner = backend_qp::QpPlanner::new(backend_qp::Config::default()).unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/courses");
    let mut courses: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    courses.sort();
    assert!(courses.len() >= 10, "{courses:?}");
    let mut finished = 0;
    for path in &courses {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let course = Scenario::load(path).unwrap();
        let mut events = Vec::new();
        let walk = run_observed(
            &course,
            &config,
            &planner,
            config.gait.footstep_options(&config.memory),
            &mut |e| {
                events.push(match e {
                    WalkEvent::Trajectory(t) => Event::Trajectory(t.clone()),
                    WalkEvent::Joints { utime, q } => Event::Joints(utime, q),
                })
            },
        )
        .unwrap();
        let mut judge = Judge::new(&course, &config, 0).unwrap();
        let mut now = 0;
        for e in &events {
            match e {
                Event::Trajectory(t) => judge.trajectory(t, now).unwrap(),
                Event::Joints(utime, q) => {
                    now = *utime;
                    judge.start_due(now, StepStatus::Planned);
                    judge.joints(q, now);
                }
            }
        }
        let ended = judge.outcome();
        match walk.outcome {
            Outcome::Finished => {
                finished += 1;
                assert_eq!(
                    ended.as_ref().map(|e| e.0),
                    Some(Outcome::Finished),
                    "{name}: {ended:?}"
                );
            }
            Outcome::Collided => assert_eq!(ended.as_ref().map(|e| e.0), Some(Outcome::Collided), "{name}"),
            // The walk stopped for want of a step: the sim saw no more come.
            Outcome::Stopped => assert!(
                ended.is_none() || walk.reason.as_deref().is_some_and(|r| r.contains("max_steps")),
                "{name}: {ended:?}"
            ),
        }
        let made: Vec<_> = walk.steps.iter().filter(|s| s.heel_y_m.is_some()).collect();
        let judged: Vec<_> = judge.steps().iter().filter(|a| a.landed).collect();
        assert_eq!(made.len(), judged.len(), "{name}: steps landed");
        for (k, (w, s)) in made.iter().zip(&judged).enumerate() {
            assert_eq!(w.side, s.swing, "{name} step {k}");
            // Both read the joints at the joint status's instants, by the same rules.
            let (hw, hs) = (w.heel_y_m.unwrap(), s.record.heel_y_m.unwrap());
            assert!((hw - hs).abs() < 1e-9, "{name} step {k}: heel {hw:.6} vs {hs:.6}");
            assert_eq!(w.peak_height_m, s.record.peak_height_m, "{name} step {k}");
            match (w.leg_clearance_m, s.record.leg_clearance_m) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{name} step {k}: {a} vs {b}"),
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{name} step {k}"),
            }
        }
        assert_eq!(walk.collisions > 0, judge.referee().collisions() > 0, "{name}");
        match (walk.min_leg_clearance_m, judge.referee().min_clearance_m()) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{name}: {a} vs {b}"),
            (a, b) => assert_eq!(a.is_some(), b.is_some(), "{name}"),
        }
    }
    assert!(finished >= 5, "only {finished} courses finished");
}
