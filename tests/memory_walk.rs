//! The terrain memory on the courses with a pelvis camera pitched 40° at 0.95 m, which
//! never sees the first ~0.37 m ahead of the pelvis: the obstacle being stepped over is
//! out of view at take-off. With memory every course ends as with the thesis's 60° mount
//! (finished where that finishes, stopped where it stops), with no collision; without
//! memory the same walks collide or stop, and the referee says so.
//!
//! Each course gets a 0.6 m run-up of free floor (its boxes, holes and finish moved
//! ahead): at 40° the first frame cannot see the near field, and nothing has been seen
//! before it.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::Path;

use exoplan::config::Config;
use planner_api::kinematics::Side;
use world::Scenario;
use world::walk::{Outcome, WalkReport, run};

const RUN_UP_M: f64 = 0.6;

/// The courses where the near field decides (and two where it does not).
const COURSES: [&str; 8] = [
    "alternating-tracks",
    "staggered-low",
    "two-boxes-one-track",
    "thesis-d-walk",
    "thesis-c-walk",
    "cable-across",
    "one-box-right",
    "step-down",
];

fn course(name: &str, pitch_deg: f64, height_m: f64) -> Scenario {
    let mut s = Scenario::load(Path::new(&format!("scenarios/courses/{name}.toml"))).unwrap();
    s.camera.pitch_deg = pitch_deg;
    s.camera.height_m = height_m;
    s.walk.finish_y_m = Some(s.finish_y_m() + RUN_UP_M);
    for b in &mut s.boxes {
        b.near_y_m += RUN_UP_M;
    }
    for h in &mut s.holes {
        h.near_y_m += RUN_UP_M;
    }
    s
}

fn walk(s: &Scenario, memory: bool) -> WalkReport {
    walk_with(s, |m| m.enabled = memory)
}

/// Walks `s` with the default configuration, its `[memory]` changed by `memory`, and the
/// footstep options that configuration gives.
fn walk_with(s: &Scenario, memory: impl FnOnce(&mut perception::memory::MemorySettings)) -> WalkReport {
    let mut config = Config::default();
    config.memory = config.memory.with(memory).unwrap();
    let planner = exoplan::Registry::with_builtins().build(&config.planner).unwrap();
    let options = config.gait.footstep_options(&config.memory);
    run(s, &config, planner.as_ref(), options).unwrap()
}

#[test]
fn at_40_degrees_memory_walks_as_the_60_degree_mount_and_without_it_the_walks_fail() {
    // Two courses at a time: the machine's two cores.
    let results: Vec<(&str, [WalkReport; 3])> = std::thread::scope(|scope| {
        let workers: Vec<_> = COURSES
            .chunks(COURSES.len() / 2)
            .map(|chunk| {
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|&name| {
                            let steep = course(name, 60.0, 1.0);
                            let low = course(name, 40.0, 0.95);
                            (name, [walk(&steep, true), walk(&low, true), walk(&low, false)])
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().unwrap()).collect()
    });
    let mut failed_without = 0;
    for (name, [steep, low, blind]) in &results {
        assert_eq!(
            low.outcome, steep.outcome,
            "{name}: 40° with memory {:?} ({:?}), 60° {:?}",
            low.outcome, low.reason, steep.outcome
        );
        assert_eq!(
            low.collisions, 0,
            "{name}: 40° with memory collided: {:?}",
            low.reason
        );
        assert_eq!(steep.collisions, 0, "{name}: 60°: {:?}", steep.reason);
        // Without memory: a collision is reported as one, never as a finished walk.
        assert_eq!(
            blind.collisions > 0,
            blind.outcome == Outcome::Collided,
            "{name}: {} penetrating ticks, outcome {:?}",
            blind.collisions,
            blind.outcome
        );
        failed_without += usize::from(blind.outcome != low.outcome);
    }
    // The near field matters on these courses: without memory at least half fail.
    assert!(
        failed_without >= COURSES.len() / 2,
        "only {failed_without} of {} walks fail without memory",
        COURSES.len()
    );
}

/// A moving object (`scenarios/memory/moving-box.toml`): a 30 cm box on the right track,
/// taken away one second into the walk while the camera still sees where it stood. Once
/// the floor is seen there the memory clears it, and the walk passes where it stood; the
/// same course with the box staying is blocked.
#[test]
fn a_box_taken_away_is_cleared_and_the_walk_passes_where_it_stood() {
    let moving = Scenario::load(Path::new("scenarios/memory/moving-box.toml")).unwrap();
    let r = walk(&moving, true);
    assert_eq!(r.outcome, Outcome::Finished, "{:?}", r.reason);
    assert_eq!(r.collisions, 0);
    // A right heel landed where the box stood: the box is on the right track only, so a
    // left foot beside it is no proof that the track was cleared.
    let config = Config::default();
    let truth = world::referee::World::new(&moving, &config.exo);
    assert!(truth.boxes(Side::Left).is_empty() && truth.boxes(Side::Right).len() == 1);
    let foot = config.exo.foot_length_m;
    let landed: Vec<(Side, f64)> = r
        .steps
        .iter()
        .filter_map(|s| Some((s.side, s.heel_y_m?)))
        .collect();
    assert!(
        landed
            .iter()
            .any(|&(side, heel)| truth.box_under_foot(side, heel, foot).is_some()),
        "no right foot where the box stood: {landed:?}"
    );
    let mut staying = moving.clone();
    staying.removals.clear();
    let r = walk(&staying, true);
    assert_eq!(r.outcome, Outcome::Stopped, "{:?}", r.reason);
    assert!(
        r.reason.as_deref().is_some_and(|w| w.contains("blocked")),
        "{:?}",
        r.reason
    );
}

/// Odometry drift moves a remembered box against the feet: planned to the swing's
/// enlargement alone, the left foot lands 2.5 cm before a 3 cm box that the drifted map
/// then puts 1.8 cm nearer, and no swing can start from there. With `[memory]
/// drift_margin_m` (the default) the footholds keep the margin and the course finishes,
/// with no collision.
#[test]
fn footholds_keep_the_drift_margin_and_the_next_swing_starts_from_them() {
    let course = Scenario::load(Path::new("scenarios/memory/drift-near-box.toml")).unwrap();
    let r = walk(&course, true);
    assert_eq!(r.outcome, Outcome::Finished, "{:?}", r.reason);
    assert_eq!(r.collisions, 0);
    let r = walk_with(&course, |m| m.drift_margin_m = 0.0);
    assert_eq!(r.outcome, Outcome::Stopped, "{:?}", r.reason);
    assert!(
        r.reason
            .as_deref()
            .is_some_and(|w| w.contains("no admissible step")),
        "{:?}",
        r.reason
    );
}
