//! The floor without a fixed share: forward-looking and low cameras that see at most 15 %
//! floor voxels, walls larger than the floor, and clouds with no floor at all. A forward
//! view needs the mount's normal (`[perception.ground] expected_normal`): a wall in front
//! is then a larger plane, and as near as a floor.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use crate::common::{corridor, low_camera, mounted, wall};

use nalgebra::Vector3;
use perception::{PerceptionError, PerceptionSettings, analyze};
use planner_api::ExoParams;
use world::synth::{CameraSpec, SceneBox, render};

/// The found plane against the camera's true floor: (angle in degrees, offset error in m,
/// the plane's share of the voxels).
fn plane_error(
    camera: &CameraSpec,
    settings: &planner_api::Checked<PerceptionSettings>,
    boxes: &[SceneBox],
) -> (f64, f64, f64) {
    let r = render(camera, boxes);
    let a = analyze(&r.cloud, &planner_api::Checked::<ExoParams>::default(), settings).unwrap();
    let (n, d) = r.floor_optical;
    let truth = Vector3::from(n);
    let angle = a.ground.normal.dot(&truth).clamp(-1.0, 1.0).acos().to_degrees();
    let share = a.ground.inliers.len() as f64 / a.voxels as f64;
    (angle, (a.ground.offset_m - d).abs(), share)
}

#[test]
fn a_forward_view_with_little_floor_finds_the_floor() {
    // Pitched 10–20° down, 1 m high: a 3 m wall 1.15–1.6 m ahead, walls 0.9 m either side
    // and a low box before the wall; 9–15 % of the voxels are floor. Without the second,
    // tighter refit the plane tilts towards the walls' feet: 0.8–1.4° and 1.3–2.7 cm off.
    for (pitch_deg, ahead) in [(10.0, 1.6), (15.0, 1.3), (20.0, 1.15)] {
        let camera = CameraSpec {
            pitch_deg,
            max_range_m: 10.0,
            ..CameraSpec::default()
        };
        let boxes = [
            wall(0.0, ahead, 0.2, 8.0, 3.0),
            wall(-0.95, -0.5, ahead + 0.5, 0.1, 3.0),
            wall(0.95, -0.5, ahead + 0.5, 0.1, 3.0),
            wall(0.1, ahead - 0.35, 0.15, 0.17, 0.12),
        ];
        let (angle, offset, share) = plane_error(&camera, &mounted(&camera), &boxes);
        assert!(
            share <= 0.15,
            "pitch {pitch_deg}: the scene must show little floor, {share:.3}"
        );
        assert!(
            angle < 0.5 && offset < 0.01,
            "pitch {pitch_deg}: {angle:.3}°, {offset:.4} m"
        );
        // Without the mount's normal the wall, as near the camera as the floor, is the
        // larger plane.
        let (angle, _, _) = plane_error(
            &camera,
            &planner_api::Checked::<PerceptionSettings>::default(),
            &boxes,
        );
        assert!(angle > 45.0, "pitch {pitch_deg}: {angle:.1}°");
    }
}

#[test]
fn a_low_level_camera_finds_the_floor() {
    // A wheelchair or child-size mount: 0.5 m high, 6° down, a wall 1.2 m ahead and walls 0.6 m either side.
    let camera = low_camera();
    let boxes = corridor(0.65, 1.2);
    let (angle, offset, share) = plane_error(&camera, &mounted(&camera), &boxes);
    assert!(share <= 0.2, "{share:.3}");
    assert!(angle < 0.5 && offset < 0.01, "{angle:.3}°, {offset:.4} m");
}

#[test]
fn walls_larger_than_the_floor_need_the_expected_normal() {
    // A corridor: walls 0.45 m either side, pitched 15°; each wall shows more voxels than
    // the floor and its plane passes 0.45 m from the camera, within the height range.
    let camera = CameraSpec {
        pitch_deg: 15.0,
        max_range_m: 10.0,
        ..CameraSpec::default()
    };
    let boxes = [
        wall(-0.5, -0.5, 8.0, 0.1, 3.0),
        wall(0.5, -0.5, 8.0, 0.1, 3.0),
        wall(0.0, 4.0, 0.2, 2.0, 3.0),
    ];
    let (angle, offset, share) = plane_error(&camera, &mounted(&camera), &boxes);
    assert!(share <= 0.3, "{share:.3}");
    assert!(angle < 0.5 && offset < 0.01, "{angle:.3}°, {offset:.4} m");
    // Without it the largest plane consistent with the height range is a wall.
    let (angle, _, _) = plane_error(
        &camera,
        &planner_api::Checked::<PerceptionSettings>::default(),
        &boxes,
    );
    assert!(angle > 45.0, "{angle:.1}°");
}

#[test]
fn no_plane_consistent_with_the_mount_is_refused_by_name() {
    // Only a wall 4 m in front of the camera: a perfect plane, too far to be the floor.
    let points: Vec<[f32; 3]> = (0..2000)
        .map(|i| [(i % 50) as f32 * 0.04 - 1.0, (i / 50) as f32 * 0.04 - 0.8, 4.0])
        .collect();
    let cloud = perception::PointCloud::new(points);
    let Err(e) = analyze(
        &cloud,
        &planner_api::Checked::<ExoParams>::default(),
        &planner_api::Checked::<PerceptionSettings>::default(),
    ) else {
        panic!("a wall 4 m away accepted as the floor");
    };
    assert!(matches!(e, PerceptionError::NoPlane { .. }), "{e}");
    assert!(e.to_string().contains("0.2–3 m"), "{e}");
    // Within the range it is a plane like any other.
    let near = planner_api::Checked::new(PerceptionSettings {
        ground: perception::GroundSettings {
            camera_height_range_m: [0.2, 5.0],
            ..Default::default()
        },
        ..PerceptionSettings::default()
    })
    .unwrap();
    let points: Vec<[f64; 3]> = cloud.points.iter().map(|p| p.map(f64::from)).collect();
    let plane = perception::fit_ground(&points, &near.ground).unwrap();
    assert!((plane.offset_m - 4.0).abs() < 1e-3);
}
