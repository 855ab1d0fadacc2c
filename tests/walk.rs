//! `exoplan walk` on the shipped courses: outcomes, footholds, safety, determinism, bad
//! courses.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::Path;

use exoplan::config::Config;
use gait::Policy;
use planner_api::kinematics::Side;
use world::Scenario;
use world::referee::World;
use world::walk::{Outcome, WalkError, WalkOptions, WalkReport, run};

mod common;

use common::{PERCEPTION_ALLOWANCE_M, thesis_gaps};

/// The single-frame walk: the terrain memory is tested where it matters, with the camera
/// pitched 40° (`tests/memory_walk.rs`); at these courses' 60° every course ends the same
/// with it.
fn walk(course: &str, policy: Policy) -> (Scenario, WalkReport) {
    let s = Scenario::load(Path::new(&format!("scenarios/courses/{course}.toml"))).unwrap();
    let mut config = Config::default();
    config.memory = config.memory.with(|s| s.enabled = false).unwrap();
    let planner = exoplan::Registry::with_builtins().build(&config.planner).unwrap();
    let options = WalkOptions {
        policy,
        ..WalkOptions::default()
    };
    let r = run(&s, &config, planner.as_ref(), options).unwrap();
    (s, r)
}

/// Every course, both policies: the expected outcome, no collision, and where the walk
/// stopped, both feet short of the box that stopped it.
#[test]
fn courses_end_as_expected() {
    use Outcome::{Finished, Stopped};
    for (course, lookahead, greedy) in [
        ("free-floor", Finished, Stopped),
        ("one-box-right", Finished, Stopped),
        ("two-boxes-one-track", Finished, Finished),
        ("alternating-tracks", Finished, Finished),
        ("cable-across", Finished, Finished),
        // The first-ranked foothold's swing is refused; the walk plans the next.
        ("low-cable-near", Finished, Finished),
        ("beam-across", Finished, Stopped),
        ("long-box-right", Finished, Stopped),
        ("staggered-low", Finished, Finished),
        ("thesis-c-walk", Finished, Stopped),
        ("thesis-d-walk", Finished, Finished),
        ("blocked-track", Stopped, Stopped),
        ("tall-wall", Stopped, Stopped),
        ("long-low-box", Stopped, Stopped),
        ("step-down", Stopped, Stopped),
    ] {
        for (policy, expected) in [(Policy::Lookahead, lookahead), (Policy::Greedy, greedy)] {
            let (s, r) = walk(course, policy);
            assert_eq!(r.outcome, expected, "{course} {policy:?}: {:?}", r.reason);
            assert_eq!(r.collisions, 0, "{course} {policy:?}");
            assert_eq!(r.reason.is_none(), expected == Finished, "{course}");
            // The finish crossed by both feet, or not by both, from the landed heels; the
            // distance walked is the pelvis's, midway between them.
            let heels = last_heels(&s, &r);
            let finish = s.finish_y_m();
            assert_eq!(r.finish_y_m, finish, "{course}");
            assert_eq!(
                heels.iter().all(|&h| h >= finish),
                expected == Finished,
                "{course} {policy:?}: heels {heels:?}, finish {finish:.3} m"
            );
            assert!(
                (r.distance_m - (heels[0] + heels[1]) / 2.0).abs() < 1e-9,
                "{course} {policy:?}: {} m walked, heels {heels:?}",
                r.distance_m
            );
            if expected == Stopped {
                let world = World::new(&s, &Config::default().exo);
                let foot = Config::default().exo.foot_length_m;
                // Where no sequence passes (look-ahead stops), both feet end short of every
                // box on their tracks; where greedy stops, no foot stands on a box.
                let short_of_all = lookahead == Stopped;
                for side in Side::BOTH {
                    let heel = heels[side.index()];
                    for b in world.boxes(side) {
                        assert!(
                            heel + foot <= b.y0_m || (!short_of_all && heel >= b.y1_m),
                            "{course} {policy:?}: the {side} foot ends at {heel:.3} m, the box is at {:.3}–{:.3} m",
                            b.y0_m,
                            b.y1_m
                        );
                    }
                }
            }
        }
    }
}

/// The texts of an SVG document, in order.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..t.find("</text>")?];
            Some(body.trim().replace("&apos;", "'"))
        })
        .collect()
}

/// The heels after the walk: the last landed heel of each side, or where it started.
fn last_heels(s: &Scenario, r: &WalkReport) -> [f64; 2] {
    let mut heels = s.walker.start_heels();
    for s in &r.steps {
        if let Some(h) = s.heel_y_m {
            heels[s.side.index()] = h;
        }
    }
    heels
}

#[test]
fn a_step_down_stops_the_walk_at_its_edge() {
    let foot = Config::default().exo.foot_length_m;
    for policy in [Policy::Lookahead, Policy::Greedy] {
        let (s, r) = walk("step-down", policy);
        assert_eq!(r.outcome, Outcome::Stopped, "{policy:?}");
        let edge = s.holes[0].near_y_m;
        // The safe distance short of the edge, up to the 1.5 cm the pixels grazing a drop's
        // edge may leave in perception (`perception --test drops`: 1.1 cm at most).
        let limit = edge - Config::default().exo.safe_dist_m + 0.015;
        for heel in last_heels(&s, &r) {
            assert!(
                heel + foot <= limit,
                "{policy:?}: a toe ends at {:.3} m, the edge is at {edge} m",
                heel + foot
            );
        }
        if policy == Policy::Lookahead {
            let reason = r.reason.unwrap_or_default();
            assert!(reason.contains("drop"), "{reason}");
        }
    }
}

/// Every landed foot keeps the thesis's height-dependent minimum distance (eq. 2.10) from
/// every true box on its track, up to perception's error.
#[test]
fn landed_feet_keep_the_thesis_distance() {
    let exo = Config::default().exo;
    let mut closest = f64::INFINITY;
    for course in [
        "one-box-right",
        "two-boxes-one-track",
        "alternating-tracks",
        "long-box-right",
        "beam-across",
        "staggered-low",
        "thesis-c-walk",
        "long-low-box",
    ] {
        let (s, r) = walk(course, Policy::Lookahead);
        let world = World::new(&s, &exo);
        for step in &r.steps {
            let Some(heel) = step.heel_y_m else { continue };
            for (gap, min, near_y_m) in thesis_gaps(&world, &exo, step.side, heel) {
                closest = closest.min(gap - min);
                assert!(
                    gap >= min - PERCEPTION_ALLOWANCE_M,
                    "{course}: the {} foot lands {gap:.3} m from the box at {near_y_m:.3} m, eq. 2.10 asks {min:.3} m",
                    step.side,
                );
            }
        }
    }
    assert!(closest.is_finite());
}

/// Look-ahead takes the short step greedy cannot see the point of: on the long box it
/// finishes where greedy stops in front of it, and its first right step stays short of the
/// box.
#[test]
fn lookahead_passes_the_long_box_that_stops_greedy() {
    let (_, look) = walk("long-box-right", Policy::Lookahead);
    let (_, greedy) = walk("long-box-right", Policy::Greedy);
    assert_eq!(
        (look.outcome, greedy.outcome),
        (Outcome::Finished, Outcome::Stopped)
    );
    assert!(
        greedy.reason.as_ref().unwrap().contains("no-valid-window"),
        "{:?}",
        greedy.reason
    );
    // The box is at 0.40–0.65 m on the right track; the right foot crosses it once.
    let right: Vec<f64> = look
        .steps
        .iter()
        .filter(|s| s.side == Side::Right)
        .filter_map(|s| s.heel_y_m)
        .collect();
    assert!(right[0] + 0.25 <= 0.40 && right[1] >= 0.65, "{right:?}");
}

#[test]
fn walks_are_deterministic() {
    let (_, a) = walk("two-boxes-one-track", Policy::Lookahead);
    let (_, b) = walk("two-boxes-one-track", Policy::Lookahead);
    let strip = |r: &WalkReport| -> Vec<(Side, gait::StepStatus, Option<f64>, Option<f64>)> {
        r.steps
            .iter()
            .map(|s| (s.side, s.status, s.heel_y_m, s.peak_height_m))
            .collect()
    };
    assert_eq!(strip(&a), strip(&b));
    assert_eq!(a.min_leg_clearance_m, b.min_leg_clearance_m);
}

#[test]
fn bad_courses_are_refused_naming_the_problem() {
    let base = std::fs::read_to_string("scenarios/courses/one-box-right.toml").unwrap();
    // A foot that starts in a box.
    let inside = base.replace("near_y_m = 0.45", "near_y_m = 0.0");
    let s = Scenario::from_toml(&inside, "inside.toml").unwrap();
    let config = Config::default();
    let planner = exoplan::Registry::with_builtins().build(&config.planner).unwrap();
    let Err(err) = run(&s, &config, planner.as_ref(), WalkOptions::default()) else {
        panic!("a course with the right foot in a box was walked")
    };
    assert!(
        matches!(
            err,
            WalkError::StartInBox {
                side: Side::Right,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("right foot"), "{err}");
    // A finish behind the start, and a key typo in [walk].
    for (text, says) in [
        (
            base.replace("max_steps = 20", "finish_y_m = 0.1"),
            "walk.finish_y_m",
        ),
        (base.replace("max_steps = 20", "max_step = 20"), "max_step"),
        (base.replace("max_steps = 20", "max_steps = 0"), "walk.max_steps"),
        // A camera's flying-pixel share above 1, a hole without depth.
        (
            base.replace("seed = 1", "seed = 1\nflying_pixel_share = 1.5"),
            "flying_pixel_share",
        ),
        (
            format!(
                "{base}\n[[hole]]\ncenter_x_m = 0.1\nnear_y_m = 0.5\nlength_m = 0.3\nwidth_m = 0.3\ndepth_m = 0.0\n"
            ),
            "depth_m",
        ),
        // A removal naming no box, a camera rate of zero, a negative odometry error.
        (
            format!("{base}\n[[removal]]\nbox = 7\nafter_s = 1.0\n"),
            "names no box",
        ),
        (base.replace("seed = 1", "seed = 1\nrate_hz = 0.0"), "rate_hz"),
        (
            base.replace("max_steps = 20", "max_steps = 20\nodometry_sigma_m = -0.01"),
            "odometry_sigma_m",
        ),
    ] {
        let err = Scenario::from_toml(&text, "course.toml").unwrap_err().to_string();
        assert!(err.contains(says) && err.contains("course.toml"), "{says}: {err}");
    }
}

fn exoplan(args: &[&str]) -> std::process::Output {
    lcm_transport::official::output_within(
        std::process::Command::new(env!("CARGO_BIN_EXE_exoplan"))
            .args(args)
            .stdin(std::process::Stdio::null()),
        std::time::Duration::from_secs(300),
    )
    .unwrap()
}

/// The command: its JSON document, its exit status, its pictures and table; `bench` on a
/// folder of courses walks them.
#[test]
fn the_walk_command_reports_and_draws() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = exoplan(&[
        "walk",
        "--scenario",
        "scenarios/courses/one-box-right.toml",
        "--json",
        "--out",
        out,
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(json["outcome"], "finished");
    assert!(json["reason"].is_null());
    let step = &json["steps"][0];
    for key in [
        "side",
        "status",
        "support_heel_y_m",
        "heel_y_m",
        "peak_height_m",
        "leg_clearance_m",
        "plan_s",
    ] {
        assert!(step.get(key).is_some(), "no {key} in {step}");
    }
    for key in [
        "collisions",
        "min_leg_clearance_m",
        "distance_m",
        "max_odometry_error_m",
    ] {
        assert!(json.get(key).is_some(), "no {key}");
    }
    // The default walk remembers terrain, and draws the map at each double support.
    assert_eq!(json["memory"], true);
    // The pictures hold what a lab reads them for: the walk's outcome, the true box (one,
    // on the right track), both feet, the pelvis and the finish in the legend; every step
    // numbered on the footprints.
    let steps = json["steps"].as_array().unwrap().len();
    let walk_svg = std::fs::read_to_string(dir.path().join("walk.svg")).unwrap();
    let labels = svg_texts(&walk_svg);
    assert!(labels[0].starts_with("Walk: finished"), "{labels:?}");
    for legend in [
        "true box on the right track",
        "left heel, measured",
        "right heel, measured",
        "pelvis",
        "finish",
    ] {
        assert!(
            labels.iter().any(|l| l == legend),
            "no `{legend}` in walk.svg: {labels:?}"
        );
    }
    // Each track's legend swatch, and the box on the right track.
    let shaded = |colour: &str| {
        walk_svg
            .matches(&format!(r#"opacity="0.25" fill="{colour}""#))
            .count()
    };
    assert_eq!(
        (shaded("#1E64C8"), shaded("#C83228")),
        (1, 2),
        "walk.svg: the left and right tracks' shaded boxes (a swatch each, and the one box on the right)"
    );
    let footsteps = svg_texts(&std::fs::read_to_string(dir.path().join("footsteps.svg")).unwrap());
    for k in 1..=steps {
        assert!(
            footsteps.iter().any(|l| *l == k.to_string()),
            "step {k} is not numbered in footsteps.svg: {footsteps:?}"
        );
    }
    let panels = std::fs::read_to_string(dir.path().join("memory.svg")).unwrap();
    assert_eq!(
        panels.matches("before step").count(),
        json["steps"].as_array().unwrap().len(),
        "one panel per planned step"
    );
    let csv = std::fs::read_to_string(dir.path().join("steps.csv")).unwrap();
    assert_eq!(csv.lines().count(), json["steps"].as_array().unwrap().len() + 1);
    // A course that cannot be finished exits non-zero, with its table and reason.
    let run = exoplan(&["walk", "--scenario", "scenarios/courses/tall-wall.toml"]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stdout).contains("stopped (step 1: the right track is blocked)"));
    // A bad policy name, and a bench over a folder of two courses.
    let run = exoplan(&[
        "walk",
        "--scenario",
        "scenarios/courses/tall-wall.toml",
        "--footsteps",
        "random",
    ]);
    assert!(!run.status.success() && String::from_utf8_lossy(&run.stderr).contains("random"));
    let courses = dir.path().join("courses");
    std::fs::create_dir_all(&courses).unwrap();
    for c in ["free-floor", "blocked-track"] {
        std::fs::copy(
            format!("scenarios/courses/{c}.toml"),
            courses.join(format!("{c}.toml")),
        )
        .unwrap();
    }
    let bench_out = dir.path().join("bench");
    let bench = |last: [&str; 2]| {
        let suite = courses.to_str().unwrap();
        let out = bench_out.to_str().unwrap();
        exoplan(&[
            "bench",
            "--suite",
            suite,
            "--backends",
            "qp",
            "--out",
            out,
            last[0],
            last[1],
        ])
    };
    let run = bench(["--jobs", "1"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let csv = std::fs::read_to_string(bench_out.join("walks.csv")).unwrap();
    assert!(csv.contains("free-floor,qp,lookahead,finished"), "{csv}");
    assert!(csv.contains("blocked-track,qp,lookahead,stopped"), "{csv}");
    assert!(String::from_utf8_lossy(&run.stdout).contains("| qp | lookahead | 1 / 2: 50 % ("));
    // Courses are walked once: repeats are refused, not ignored.
    let repeated = bench(["--repeats", "3"]);
    assert!(!repeated.status.success());
    let err = String::from_utf8_lossy(&repeated.stderr);
    assert!(
        err.contains("--repeats 3") && err.contains("folder of courses"),
        "{err}"
    );
}
