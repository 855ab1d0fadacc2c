//! The crop around the region ([`perception::PerceptionSettings::crop_margin_m`]): once a
//! stream knows its floor, only the cells around the region are voxelised. The floor is
//! then fitted to the floor around the tracks, and the analysis matches the whole frame's:
//! the same obstacles (measured within 2 mm), verdicts and footholds. A floor that moved
//! more than the margin allows is analysed whole, exactly as without the crop.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use crate::common::{corridor, floors_apart, low_camera, mounted, next_frame, wall, whole};

use perception::io::load_cloud;
use perception::{FootholdAnalysis, FrameStream, PerceptionSettings, PointCloud};
use planner_api::ExoParams;
use world::synth::{CameraSpec, SceneBox, SceneHole, render, render_scene};

/// Two frames of one camera: the thesis's view over boxes, a view in a room, a low
/// camera in a corridor.
fn scenes() -> Vec<(&'static str, CameraSpec, Vec<SceneBox>)> {
    vec![
        (
            "60° over two boxes",
            CameraSpec::default(),
            vec![
                wall(0.1, 0.45, 0.17, 0.17, 0.17),
                wall(-0.12, 1.0, 0.1, 0.2, 0.08),
            ],
        ),
        (
            "15° in a room",
            CameraSpec {
                pitch_deg: 15.0,
                max_range_m: 10.0,
                ..CameraSpec::default()
            },
            vec![
                wall(0.0, 4.0, 0.2, 8.0, 3.0),
                wall(-1.6, -0.5, 4.5, 0.1, 3.0),
                wall(1.6, -0.5, 4.5, 0.1, 3.0),
                wall(0.1, 0.95, 0.15, 0.17, 0.12),
            ],
        ),
        (
            "0.5 m, 6° in a corridor",
            low_camera(),
            [corridor(0.9, 7.0), vec![wall(0.05, 1.2, 0.2, 0.2, 0.1)]].concat(),
        ),
    ]
}

/// The second frame streamed after the first, cropped and whole.
fn streamed(
    first: &PointCloud,
    next: &PointCloud,
    settings: &planner_api::Checked<PerceptionSettings>,
) -> [FootholdAnalysis; 2] {
    let exo = planner_api::Checked::<ExoParams>::default();
    [settings.clone(), whole(settings)].map(|s| {
        let mut stream = FrameStream::new();
        let a = stream.analyze(first, &exo, &s).unwrap();
        assert!(!a.cropped, "a first frame has no floor to crop around");
        stream.analyze(next, &exo, &s).unwrap()
    })
}

fn matches_whole(what: &str, cropped: &FootholdAnalysis, whole: &FootholdAnalysis) {
    assert!(cropped.cropped && !whole.cropped, "{what}: not cropped");
    assert!(
        cropped.cropped_points > 0 && whole.cropped_points == 0,
        "{what}: cropped points"
    );
    // The whole first frame's floor share, taken inside the crop, is the cropped frame's:
    // the prior is taken without a search.
    assert_eq!(
        cropped.ground.iterations, 0,
        "{what}: the cropped frame searched again"
    );
    let (angle, offset) = floors_apart(&cropped.ground, &whole.ground);
    println!(
        "FIGURE {what}: {} of {} voxels kept; floor {angle:.4}° and {:.3} mm from the whole frame's",
        cropped.voxels,
        whole.voxels,
        offset * 1e3
    );
    assert!(cropped.voxels < whole.voxels, "{what}: nothing cropped");
    assert!(
        angle < 0.05 && offset < 1e-3,
        "{what}: {angle}°, {offset} m apart"
    );
    assert_eq!(
        cropped.obstacles.len(),
        whole.obstacles.len(),
        "{what}: obstacles"
    );
    for (a, b) in cropped.obstacles.iter().zip(&whole.obstacles) {
        for (m, x, y) in [
            ("distance", a.distance_m, b.distance_m),
            ("length", a.length_m, b.length_m),
            ("width", a.width_m, b.width_m),
            ("height", a.height_m, b.height_m),
        ] {
            assert!((x - y).abs() < 2e-3, "{what}: {m} {x} against {y}");
        }
        // The same raw points, in the same order: they differ only by the two floors.
        assert_eq!(
            a.points_robot.len(),
            b.points_robot.len(),
            "{what}: obstacle points"
        );
        let apart = a
            .points_robot
            .iter()
            .zip(&b.points_robot)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
        assert!(apart < 2e-3, "{what}: obstacle points {apart} m apart");
        assert_eq!(a.tracks, b.tracks, "{what}: tracks touched");
    }
    for (s, t) in cropped.tracks.iter().zip(&whole.tracks) {
        assert_eq!(s.verdict, t.verdict, "{what}: verdicts");
        match (s.foothold_y_m, t.foothold_y_m) {
            (Some(a), Some(b)) => assert!((a - b).abs() <= 0.0101, "{what}: footholds {a} and {b}"),
            (a, b) => assert_eq!(a, b, "{what}: footholds"),
        }
    }
}

#[test]
fn a_cropped_frame_matches_the_whole_frame() {
    for (what, camera, boxes) in scenes() {
        let settings = mounted(&camera);
        let first = render(&camera, &boxes).cloud;
        let next = next_frame(&camera, &boxes);
        let [cropped, whole] = streamed(&first, &next, &settings);
        matches_whole(what, &cropped, &whole);
        // Against the true floor: the floor around the tracks fits within 0.02° and 1 mm
        // (the whole frame's has more points, and is sometimes the closer).
        let (normal, height_m) = camera.floor_optical();
        let truth = nalgebra::Vector3::from(normal);
        let [e_cropped, e_whole] = [&cropped, &whole].map(|a| {
            let angle = a.ground.normal.dot(&truth).clamp(-1.0, 1.0).acos().to_degrees();
            (angle, (a.ground.offset_m - height_m).abs())
        });
        println!(
            "FIGURE {what}: floor error cropped {:.4}° {:.3} mm, whole {:.4}° {:.3} mm",
            e_cropped.0,
            e_cropped.1 * 1e3,
            e_whole.0,
            e_whole.1 * 1e3
        );
        assert!(
            e_cropped.0 < 0.02 && e_cropped.1 < 1e-3,
            "{what}: the cropped floor is off"
        );
    }
}

/// A step down across both tracks, walked towards: the floor around the tracks ends at
/// its edge, where the voxels across the edge (part floor, part flying pixels, 1–2 cm
/// low) would tilt a floor fitted on so little floor beyond them. The largest plane in
/// the crop is the lower floor, so the floor stood on is found as the nearer level, and
/// refit as the floor is: within 0.1° and 1 mm of the whole frame's and of the true
/// floor, the drop's edge within 5 mm of where the whole frame puts it. (Refit on the
/// threshold alone, it tilted by 0.14–0.3° and put the edge up to 16 mm farther.)
#[test]
fn a_step_down_ahead_crops_alike() {
    let camera = CameraSpec::default();
    let settings = mounted(&camera);
    let exo = planner_api::Checked::<ExoParams>::default();
    let step_down = |near_y_m: f64| SceneHole {
        center_x_m: 0.0,
        near_y_m,
        length_m: 3.0,
        width_m: 2.0,
        depth_m: 0.15,
    };
    let mut frames = [0.9, 0.8, 0.7, 0.6].into_iter().enumerate().map(|(k, near_y_m)| {
        let camera = CameraSpec {
            seed: camera.seed + k as u64,
            ..camera
        };
        render_scene(&camera, &[], &[step_down(near_y_m)]).cloud
    });
    let first = frames.next().unwrap();
    let mut stream = FrameStream::new();
    stream.analyze(&first, &exo, &settings).unwrap();
    let mut searched = 0;
    for (k, next) in frames.enumerate() {
        let what = format!("step down, frame {}", k + 1);
        let cropped = stream.analyze(&next, &exo, &settings).unwrap();
        let whole = perception::analyze(&next, &exo, &whole(&settings)).unwrap();
        assert!(cropped.cropped, "{what}: not cropped");
        // The lower floor is the crop's largest plane: the floor stood on is the nearer
        // level (on a frame whose prior no longer holds, searched).
        assert!(
            cropped.drops_robot.len() > cropped.floor_robot.len(),
            "{what}: the lower floor is not the larger"
        );
        searched += usize::from(cropped.ground.iterations > 0);
        let (angle, offset) = floors_apart(&cropped.ground, &whole.ground);
        let edges = |a: &FootholdAnalysis| a.tracks.each_ref().map(|t| t.drop_y_m.unwrap());
        let (e_cropped, e_whole) = (edges(&cropped), edges(&whole));
        println!(
            "FIGURE {what}: floor {angle:.4}° and {:.3} mm from the whole frame's; edges {e_cropped:.3?} and {e_whole:.3?} m",
            offset * 1e3
        );
        let (normal, height_m) = camera.floor_optical();
        let truth = nalgebra::Vector3::from(normal);
        let off_truth = cropped
            .ground
            .normal
            .dot(&truth)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        println!(
            "FIGURE {what}: cropped floor {off_truth:.4}° and {:.3} mm from the true floor",
            (cropped.ground.offset_m - height_m).abs() * 1e3
        );
        assert!(angle < 0.1 && offset < 1e-3, "{what}: {angle}°, {offset} m apart");
        assert!(
            off_truth < 0.1 && (cropped.ground.offset_m - height_m).abs() < 1e-3,
            "{what}: the cropped floor is off"
        );
        for (c, w) in e_cropped.iter().zip(&e_whole) {
            assert!(
                (c - w).abs() < 5e-3,
                "{what}: the edge at {c} m cropped, {w} m whole"
            );
        }
    }
    assert!(
        searched > 0,
        "every frame took its prior: the level refit is not tested"
    );
}

#[test]
fn the_shared_synthetic_frames_crop_alike() {
    for name in ["scene_r848x480_binary.pcd", "scene_r424x240_binary.pcd"] {
        let path = format!(
            "{}/../../shared/data/synthetic/{name}",
            env!("CARGO_MANIFEST_DIR")
        );
        let cloud = load_cloud(path.as_ref()).unwrap();
        let [cropped, whole] = streamed(
            &cloud,
            &cloud,
            &planner_api::Checked::<PerceptionSettings>::default(),
        );
        matches_whole(name, &cropped, &whole);
    }
}

#[test]
fn a_floor_moved_beyond_the_margin_is_analysed_whole() {
    let exo = planner_api::Checked::<ExoParams>::default();
    let boxes = vec![wall(0.1, 0.45, 0.17, 0.17, 0.17)];
    let camera = CameraSpec::default();
    let settings = mounted(&camera);
    // 3° more pitch: every point within 20 m may move by up to 1.1 m, beyond the 0.25 m
    // margin.
    let tilted = CameraSpec {
        pitch_deg: camera.pitch_deg + 3.0,
        ..camera
    };
    let [first, next] = [camera, tilted].map(|c| render(&c, &boxes).cloud);
    let mut stream = FrameStream::new();
    stream.analyze(&first, &exo, &settings).unwrap();
    let prior = *stream.prior().unwrap();
    let a = stream.analyze(&next, &exo, &settings).unwrap();
    assert!(!a.cropped, "a floor 3° away was cropped around");
    let b = perception::analyze_from(&next, &exo, &whole(&settings), Some(&prior)).unwrap();
    assert_eq!(a.ground, b.ground);
    assert_eq!(a.obstacles, b.obstacles);
    assert_eq!(a.floor_robot, b.floor_robot);
    // With a margin of 2 m the same frame is cropped.
    let wide = settings.with(|s| s.crop_margin_m = 2.0).unwrap();
    let mut stream = FrameStream::new();
    stream.analyze(&first, &exo, &wide).unwrap();
    assert!(stream.analyze(&next, &exo, &wide).unwrap().cropped);
}

#[test]
fn a_lower_camera_finds_its_new_floor_in_the_crop() {
    // 15 cm lower: along the floor the view barely moves, so the frame is cropped; the old
    // floor holds no share there, and RANSAC finds the new one among the crop's voxels.
    let exo = planner_api::Checked::<ExoParams>::default();
    let boxes = vec![wall(0.1, 0.45, 0.17, 0.17, 0.17)];
    let camera = CameraSpec::default();
    let lower = CameraSpec {
        height_m: camera.height_m - 0.15,
        ..camera
    };
    let settings = mounted(&camera);
    let [first, next] = [camera, lower].map(|c| render(&c, &boxes).cloud);
    let mut stream = FrameStream::new();
    stream.analyze(&first, &exo, &settings).unwrap();
    let a = stream.analyze(&next, &exo, &settings).unwrap();
    assert!(a.cropped, "the lower camera's frame was not cropped");
    assert!(a.ground.iterations > 0, "the old floor was taken");
    let fresh = perception::analyze(&next, &exo, &whole(&settings)).unwrap();
    let (angle, offset) = floors_apart(&a.ground, &fresh.ground);
    assert!(
        angle < 0.05 && offset < 1e-3,
        "{angle}°, {offset} m from the whole frame's floor"
    );
    assert!((a.ground.offset_m - lower.height_m).abs() < 2e-3);
    assert_eq!(a.obstacles.len(), fresh.obstacles.len());
}
