//! The previous frame's floor tried first ([`perception::FrameStream`]): where the floor has
//! not moved it replaces RANSAC's random search (no iteration) and perception's result is
//! the one without it; where the floor changed, the prior is refused and the floor is
//! found from scratch.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use crate::common::{corridor, floors_apart, low_camera, mounted, next_frame, wall, whole};

use perception::{FootholdAnalysis, FrameStream, PerceptionSettings, PlanePrior, analyze, analyze_from};
use planner_api::ExoParams;
use world::synth::{CameraSpec, SceneBox, render};

/// The scenes: the thesis's camera over a box, and forward views with walls where 9–20 %
/// of the voxels are floor (RANSAC's adaptive stop then runs all its iterations).
fn scenes() -> Vec<(String, CameraSpec, Vec<SceneBox>)> {
    let mut out = vec![(
        "60° over a box".to_owned(),
        CameraSpec::default(),
        vec![wall(0.1, 0.45, 0.17, 0.17, 0.17)],
    )];
    for (pitch_deg, ahead) in [(10.0, 1.6), (15.0, 1.3), (20.0, 1.15)] {
        out.push((
            format!("{pitch_deg}° toward a wall"),
            CameraSpec {
                pitch_deg,
                max_range_m: 10.0,
                ..CameraSpec::default()
            },
            vec![
                wall(0.0, ahead, 0.2, 8.0, 3.0),
                wall(-0.95, -0.5, ahead + 0.5, 0.1, 3.0),
                wall(0.95, -0.5, ahead + 0.5, 0.1, 3.0),
                wall(0.1, ahead - 0.35, 0.15, 0.17, 0.12),
            ],
        ));
    }
    out.push((
        "0.5 m, 6° in a corridor".to_owned(),
        low_camera(),
        corridor(0.65, 1.2),
    ));
    out
}

/// The camera's settings with every frame analysed whole: these tests are about the
/// prior alone (the crop around the region has its own, `tests/crop.rs`).
fn uncropped(camera: &CameraSpec) -> planner_api::Checked<PerceptionSettings> {
    whole(&mounted(camera))
}

fn same_result(what: &str, a: &FootholdAnalysis, b: &FootholdAnalysis) {
    let (angle, offset) = floors_apart(&a.ground, &b.ground);
    assert!(
        angle < 0.01 && offset < 1e-4,
        "{what}: {angle}°, {offset} m apart"
    );
    assert_eq!(a.ground.inliers, b.ground.inliers, "{what}: inliers");
    assert_eq!(a.obstacles.len(), b.obstacles.len(), "{what}: obstacles");
    for (s, t) in a.tracks.iter().zip(&b.tracks) {
        assert_eq!(s.verdict, t.verdict, "{what}: verdicts");
        assert_eq!(s.foothold_y_m, t.foothold_y_m, "{what}: footholds");
    }
}

#[test]
fn an_unmoved_floor_skips_the_search_and_changes_nothing() {
    let exo = planner_api::Checked::<ExoParams>::default();
    for (what, camera, boxes) in scenes() {
        let settings = uncropped(&camera);
        let cloud = render(&camera, &boxes).cloud;
        let alone = analyze(&cloud, &exo, &settings).unwrap();
        let prior = PlanePrior::of(&alone.ground, alone.voxels);
        let tracked = analyze_from(&cloud, &exo, &settings, Some(&prior)).unwrap();
        println!(
            "FIGURE {what}: floor share {:.3}; RANSAC {} iterations, {:.2} ms; with the prior {} iterations, {:.2} ms",
            prior.inlier_fraction,
            alone.ground.iterations,
            alone.timings.ground_s * 1e3,
            tracked.ground.iterations,
            tracked.timings.ground_s * 1e3
        );
        assert!(alone.ground.iterations > 0);
        assert_eq!(tracked.ground.iterations, 0, "{what}: the prior was not taken");
        same_result(&what, &alone, &tracked);
        // The next frame of the same camera, new noise: the stream takes the prior and
        // finds what a fresh search finds.
        let next = next_frame(&camera, &boxes);
        let mut stream = FrameStream::new();
        stream.analyze(&cloud, &exo, &settings).unwrap();
        let streamed = stream.analyze(&next, &exo, &settings).unwrap();
        let fresh = analyze(&next, &exo, &settings).unwrap();
        assert_eq!(streamed.ground.iterations, 0, "{what}: the stream searched again");
        let (angle, offset) = floors_apart(&streamed.ground, &fresh.ground);
        assert!(
            angle < 0.05 && offset < 1e-3,
            "{what}: next frame {angle}°, {offset} m from a fresh search"
        );
    }
    // Toward the wall at 10° the search is long: all of it.
    let (_, camera, boxes) = scenes().swap_remove(1);
    let a = analyze(&render(&camera, &boxes).cloud, &exo, &mounted(&camera)).unwrap();
    assert_eq!(
        a.ground.iterations,
        perception::GroundSettings::default().max_iterations
    );
}

#[test]
fn a_changed_floor_is_found_again() {
    let exo = planner_api::Checked::<ExoParams>::default();
    let camera = CameraSpec::default();
    let settings = uncropped(&camera);
    let boxes = [wall(0.1, 0.45, 0.17, 0.17, 0.17)];
    let first = analyze(&render(&camera, &boxes).cloud, &exo, &settings).unwrap();
    // The camera 15 cm lower (a step down, a squat), then tilted 6° more.
    for (what, moved) in [
        (
            "15 cm lower",
            CameraSpec {
                height_m: camera.height_m - 0.15,
                ..camera
            },
        ),
        (
            "6° steeper",
            CameraSpec {
                pitch_deg: camera.pitch_deg + 6.0,
                ..camera
            },
        ),
    ] {
        let cloud = render(&moved, &boxes).cloud;
        let mut stream = FrameStream::new();
        let mut prior_frame = stream
            .analyze(&render(&camera, &boxes).cloud, &exo, &settings)
            .unwrap();
        assert_eq!(prior_frame.ground.offset_m, first.ground.offset_m);
        prior_frame = stream.analyze(&cloud, &exo, &settings).unwrap();
        let fresh = analyze(&cloud, &exo, &settings).unwrap();
        assert!(
            prior_frame.ground.iterations > 0,
            "{what}: the old floor was kept"
        );
        same_result(what, &fresh, &prior_frame);
        let truth = moved.floor_optical();
        assert!(
            (prior_frame.ground.offset_m - truth.1).abs() < 0.01,
            "{what}: {} m, truth {} m",
            prior_frame.ground.offset_m,
            truth.1
        );
    }
}
