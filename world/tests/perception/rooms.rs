//! Rooms with walls and flying pixels (`world::synth::rooms`, 20 seeded scenes): the
//! boxes in the tracks are measured within 0.5 cm on average (distance, height; the length
//! within 1.5 cm: no trail of flying pixels behind them) and each within 1 cm (distance,
//! height) and a voxel (length), every point of an obstacle inside a track
//! lies on a box (within a voxel), and no wall beside the tracks blocks them.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use perception::{PerceptionSettings, Verdict, analyze};
use planner_api::ExoParams;
use world::synth::render;
use world::synth::rooms::room;

#[test]
fn walls_and_flying_pixels_make_no_obstacle_and_block_no_track() {
    let params = planner_api::Checked::<ExoParams>::default();
    let settings = planner_api::Checked::<PerceptionSettings>::default();
    let (mut distance_err, mut height_err, mut length_err, mut measured) = (0.0, 0.0, 0.0, 0usize);
    let mut flying = 0usize;
    // The worst box's distance, height and length errors (m).
    let mut worst = [0.0f64; 3];
    for seed in 0..20 {
        let scene = room(seed);
        let r = render(&scene.camera, &scene.boxes);
        flying += r.flying_points;
        let a = analyze(&r.cloud, &params, &settings).unwrap();
        for t in &a.tracks {
            assert_ne!(
                t.verdict,
                Verdict::Blocked,
                "room {seed}: the {} track is blocked",
                t.side
            );
        }
        let truths: Vec<_> = scene.boxes.iter().map(|b| b.truth()).collect();
        for (i, t) in truths
            .iter()
            .enumerate()
            .filter(|(i, _)| !scene.walls.contains(i))
        {
            let o = a
                .obstacles
                .iter()
                .find(|o| {
                    o.x_range_m.0 < t.x_range_m.1
                        && o.x_range_m.1 > t.x_range_m.0
                        && (o.distance_m - t.distance_m).abs() < 0.1
                })
                .unwrap_or_else(|| panic!("room {seed}: box {i} not found"));
            let errors = [
                (o.distance_m - t.distance_m).abs(),
                (o.height_m - t.height_m).abs(),
                (o.length_m - t.length_m).abs(),
            ];
            distance_err += errors[0];
            height_err += errors[1];
            length_err += errors[2];
            for (w, e) in worst.iter_mut().zip(errors) {
                *w = w.max(e);
            }
            measured += 1;
        }
        // Every point of an obstacle inside a track lies on a box's footprint, within a
        // voxel: no phantom obstacle, and none hiding behind one true point.
        let geometry = perception::tracks::TrackGeometry::new(&params);
        let voxel = settings.leaf_m;
        for o in &a.obstacles {
            for p in o
                .points_robot
                .iter()
                .filter(|p| geometry.side_of(p.x).is_some() && p.y < 1.5)
            {
                let on_a_box = truths.iter().any(|t| {
                    p.x > t.x_range_m.0 - voxel
                        && p.x < t.x_range_m.1 + voxel
                        && p.y > t.distance_m - voxel
                        && p.y < t.distance_m + t.length_m + voxel
                });
                assert!(
                    on_a_box,
                    "room {seed}: obstacle at y {:.3}, x {:?} has a point at ({:.3}, {:.3}) on no box",
                    o.distance_m, o.x_range_m, p.x, p.y
                );
            }
        }
    }
    let n = measured as f64;
    assert!(measured >= 25, "{measured} boxes");
    assert!(
        distance_err / n < 0.005,
        "mean distance error {:.4} m",
        distance_err / n
    );
    assert!(
        height_err / n < 0.005,
        "mean height error {:.4} m",
        height_err / n
    );
    // The trails behind the boxes' top edges are gone (7.7 cm without the density test).
    assert!(
        length_err / n < 0.015,
        "mean length error {:.4} m",
        length_err / n
    );
    let [distance, height, length] = worst;
    assert!(
        distance < 0.01 && height < 0.01 && length < settings.leaf_m,
        "worst box: distance {distance:.4} m, height {height:.4} m, length {length:.4} m off"
    );
    // The model made flying pixels: the test has something to ignore.
    assert!(flying > 20 * 500, "{flying} flying pixels in 20 rooms");
}
