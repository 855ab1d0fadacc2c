//! Drops: holes and steps down of 5–30 cm cut into the floor of the swing track are never
//! stepped into or past; a 2 cm dip is not a drop; a hole beside the track is no track's.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use perception::{FootholdAnalysis, PerceptionSettings, Verdict, analyze};
use planner_api::ExoParams;
use world::synth::{CameraSpec, SceneHole, render_scene};

fn analyse(holes: &[SceneHole], seed: u64) -> FootholdAnalysis {
    let camera = CameraSpec {
        seed,
        ..CameraSpec::default()
    };
    let r = render_scene(&camera, &[], holes);
    analyze(
        &r.cloud,
        &planner_api::Checked::<ExoParams>::default(),
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap()
}

fn hole(near_y_m: f64, length_m: f64, depth_m: f64) -> SceneHole {
    // Across the right track (x 0.05–0.15 m at the default feet).
    SceneHole {
        center_x_m: 0.1,
        near_y_m,
        length_m,
        width_m: 0.24,
        depth_m,
    }
}

#[test]
fn holes_and_steps_down_are_never_stepped_into() {
    let params = planner_api::Checked::<ExoParams>::default();
    let mut drops = 0;
    let mut stepped_short = 0;
    let mut seed = 0;
    for depth in [0.05, 0.1, 0.2, 0.3] {
        for near in [0.2, 0.35, 0.5, 0.65] {
            // A hole 20 cm long, and a step down (the floor lower from there on).
            for length in [0.2, 3.0] {
                seed += 1;
                let a = analyse(&[hole(near, length, depth)], seed);
                let right = &a.tracks[1];
                let edge = right
                    .drop_y_m
                    .unwrap_or_else(|| panic!("{depth} m deep at {near} m: no drop seen"));
                assert!(
                    edge <= near + 0.03,
                    "{depth} m at {near} m: the drop found at {edge:.3} m"
                );
                match right.foothold_y_m {
                    Some(y) => {
                        let toe = y + params.foot_length_m / 2.0;
                        assert!(toe <= near, "{depth} m at {near} m: the foot reaches {toe:.3} m");
                        stepped_short += 1;
                    }
                    None => {
                        assert_eq!(right.verdict, Verdict::Drop, "{depth} m at {near} m");
                        drops += 1;
                    }
                }
                // The other track is untouched.
                assert_eq!(a.tracks[0].verdict, Verdict::Free);
                assert_eq!(a.tracks[0].drop_y_m, None);
            }
        }
    }
    // Both outcomes occur: near drops leave no foothold, far ones a shorter step.
    assert!(
        drops > 0 && stepped_short > 0,
        "{drops} drops, {stepped_short} short steps"
    );
}

#[test]
fn a_drop_edge_is_not_found_past_the_true_one() {
    // Past a drop's edge the camera's pixels mix both levels: they lie below the floor and
    // farther out, and those within the floor's band are floor voxels. Taken back along
    // their rays they lie at the edge, up to the pixels that graze it (about a centimetre
    // at 1 m here). Without that, the edge was found up to 2.4 cm past the true one, 1.3
    // cm on the median (now 1.1 and 0.5 cm).
    let mut errors = Vec::new();
    let mut seed = 100;
    for depth in [0.05, 0.2] {
        for near in [0.35, 0.5, 0.65, 0.8, 1.0] {
            for length in [0.2, 3.0] {
                seed += 1;
                let a = analyse(&[hole(near, length, depth)], seed);
                let edge = a.tracks[1].drop_y_m.unwrap();
                errors.push((
                    edge - near,
                    format!("{depth} m deep at {near} m, {length} m long"),
                ));
            }
        }
    }
    errors.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (least, most) = (&errors[0], &errors[errors.len() - 1]);
    let median = errors[errors.len() / 2].0;
    assert!(
        most.0 <= 0.015,
        "{}: the edge found {:.4} m past it",
        most.1,
        most.0
    );
    assert!(
        median <= 0.008,
        "the edge found {median:.4} m past it on the median"
    );
    // And not far short of it either: the floor before the edge is kept.
    assert!(
        least.0 >= -0.01,
        "{}: the edge found {:.4} m short of it",
        least.1,
        -least.0
    );
}

#[test]
fn a_narrow_hole_inside_the_track_is_not_stepped_into() {
    // 6 cm wide in the middle of the right track, 20 cm deep: the floor beside it, as far
    // as its bottom's first visible point, does not move its edge.
    let params = planner_api::Checked::<ExoParams>::default();
    for near in [0.4, 0.55] {
        let a = analyse(
            &[SceneHole {
                width_m: 0.06,
                ..hole(near, 0.25, 0.2)
            }],
            3,
        );
        let right = &a.tracks[1];
        let edge = right.drop_y_m.unwrap();
        assert!(edge <= near + 0.03, "at {near} m: the drop found at {edge:.3} m");
        if let Some(y) = right.foothold_y_m {
            assert!(
                y + params.foot_length_m / 2.0 <= near,
                "at {near} m: foothold {y:.3}"
            );
        }
    }
}

#[test]
fn a_two_centimetre_dip_and_a_hole_beside_the_track_are_no_drop() {
    let flat = analyse(&[], 1);
    let dip = analyse(&[hole(0.35, 0.3, 0.02)], 1);
    let beside = analyse(
        &[SceneHole {
            center_x_m: 0.45,
            ..hole(0.3, 0.4, 0.3)
        }],
        1,
    );
    for a in [&flat, &dip, &beside] {
        let right = &a.tracks[1];
        assert_eq!((right.verdict, right.drop_y_m), (Verdict::Free, None));
        assert!(right.foothold_y_m.is_some());
    }
    // The hole beside the track is seen, as a drop of no track.
    assert!(!beside.drops_robot.is_empty());
    assert_eq!(beside.tracks[0].drop_y_m, None);
}

#[test]
fn floor_missing_where_it_should_be_seen_is_a_drop() {
    // A hole that returns no depth (too deep, too dark): the floor points of a 20 cm
    // stretch of the right track, 0.5 m ahead, removed from the frame.
    use perception::RobotFrame;
    let params = planner_api::Checked::<ExoParams>::default();
    let camera = CameraSpec::default();
    let mut cloud = render_scene(&camera, &[], &[]).cloud;
    let flat = analyze(
        &cloud,
        &params,
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap();
    let frame: &RobotFrame = &flat.frame;
    cloud.points.retain(|p| {
        let r = frame.to_robot(&p.map(f64::from));
        !(r.x > 0.0 && r.x < 0.2 && r.y > 0.5 && r.y < 0.7)
    });
    let a = analyze(
        &cloud,
        &params,
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap();
    let right = &a.tracks[1];
    let edge = right.drop_y_m.expect("the missing floor is a drop");
    assert!((0.45..=0.5).contains(&edge), "its edge at {edge:.3} m");
    if let Some(y) = right.foothold_y_m {
        assert!(y + params.foot_length_m / 2.0 <= 0.5, "foothold {y:.3}");
    }
    assert_eq!(a.tracks[0].drop_y_m, None);
    assert_eq!(flat.tracks[1].drop_y_m, None);
}

/// A 15 cm step down 2 m wide across the view, 0.62 m ahead.
fn wide_step_down() -> SceneHole {
    SceneHole {
        center_x_m: 0.0,
        near_y_m: 0.62,
        length_m: 3.0,
        width_m: 2.0,
        depth_m: 0.15,
    }
}

#[test]
fn the_floor_stood_on_is_found_when_a_step_down_fills_more_of_the_view() {
    // A 15 cm step down 2 m wide, 0.62 m ahead: the lower floor holds more voxels than the
    // floor under the feet, and RANSAC's largest plane is the lower one.
    let step = wide_step_down();
    let camera = CameraSpec::default();
    let r = render_scene(&camera, &[], &[step]);
    let points: Vec<[f64; 3]> = perception::VoxelGrid::new(&r.cloud, 0.025).centroids().to_vec();
    let largest = perception::fit_ground(&points, &Default::default()).unwrap();
    assert!(
        (largest.offset_m - 1.15).abs() < 0.01,
        "the largest plane at {:.3} m",
        largest.offset_m
    );
    let a = analyse(&[step], 1);
    assert!(
        (a.frame.camera_height_m - 1.0).abs() < 0.01,
        "{:.3} m",
        a.frame.camera_height_m
    );
    for t in &a.tracks {
        let edge = t.drop_y_m.unwrap();
        assert!(
            (edge - 0.62).abs() < 0.03,
            "{}: the step down at {edge:.3} m",
            t.side
        );
    }
}

#[test]
fn the_floor_stood_on_is_held_while_a_step_down_fills_the_view() {
    // The 15 cm step down 0.62 m ahead, then the same view with the floor before its edge
    // hidden but for its last 4 cm (the walker's legs, the view's lower edge): a frame
    // alone takes the lower level for the floor it stands on; a stream keeps the floor of
    // its last frame, and the lower level is a drop.
    let params = planner_api::Checked::<ExoParams>::default();
    let settings = planner_api::Checked::<PerceptionSettings>::default();
    let step = wide_step_down();
    let camera = CameraSpec::default();
    let mut cloud = render_scene(&camera, &[], &[step]).cloud;
    let mut stream = perception::FrameStream::new();
    let seen = stream.analyze(&cloud, &params, &settings).unwrap();
    assert!((seen.frame.camera_height_m - 1.0).abs() < 0.01);
    let frame = seen.frame.clone();
    cloud.points.retain(|p| {
        let r = frame.to_robot(&p.map(f64::from));
        !(r.y < 0.58 && r.z > -0.05)
    });
    let alone = analyze(&cloud, &params, &settings).unwrap();
    assert!(
        (alone.frame.camera_height_m - 1.15).abs() < 0.01,
        "alone: {:.3} m",
        alone.frame.camera_height_m
    );
    let held = stream.analyze(&cloud, &params, &settings).unwrap();
    assert!(
        (held.frame.camera_height_m - 1.0).abs() < 0.01,
        "held: {:.3} m",
        held.frame.camera_height_m
    );
    let truth = camera.floor_optical();
    let angle = held
        .ground
        .normal
        .dot(&nalgebra::Vector3::from(truth.0))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    assert!(angle < 0.5, "the held floor {angle:.2}° off");
    for t in &held.tracks {
        let edge = t.drop_y_m.unwrap_or_else(|| panic!("{}: no drop", t.side));
        assert!(edge <= 0.62 + 0.015, "{}: the drop at {edge:.3} m", t.side);
        if let Some(y) = t.foothold_y_m {
            assert!(
                y + params.foot_length_m / 2.0 <= 0.62,
                "{}: foothold {y:.3}",
                t.side
            );
        }
    }
    // Once the floor before the edge shows again, it is the floor as before.
    let back = stream
        .analyze(&render_scene(&camera, &[], &[step]).cloud, &params, &settings)
        .unwrap();
    assert!((back.frame.camera_height_m - 1.0).abs() < 0.01);
}
