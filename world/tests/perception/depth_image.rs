//! The depth-image path against the cloud shipped beside it (the same back-projection).

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use perception::io::{DepthIntrinsics, load_depth_png, load_pcd};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/real/polylidar_d435_basement")
}

#[test]
fn png_deprojection_matches_the_shipped_cloud() {
    let k = DepthIntrinsics::load(&dir().join("camera_intrinsic_rgb_424.json")).unwrap();
    assert_eq!((k.width, k.height), (424, 240));
    let ours = load_depth_png(&dir().join("depth_00000003_1580908154939.png"), &k).unwrap();
    let theirs = load_pcd(&dir().join("depth_00000003_1580908154939.pcd")).unwrap();
    assert_eq!(ours.len(), theirs.len());
    let worst = ours
        .points
        .iter()
        .zip(&theirs.points)
        .flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "worst difference {worst} m");
}

#[test]
fn mismatched_intrinsics_and_bad_files_are_errors() {
    let mut k = DepthIntrinsics::load(&dir().join("camera_intrinsic_rgb_424.json")).unwrap();
    k.width = 640;
    let e = load_depth_png(&dir().join("depth_00000003_1580908154939.png"), &k)
        .unwrap_err()
        .to_string();
    assert!(e.contains("424") && e.contains("640"), "{e}");
    let e = load_depth_png(&dir().join("color_00000003_1580908154938.jpg"), &k)
        .unwrap_err()
        .to_string();
    assert!(e.contains("PNG"), "{e}");
    assert!(k.deproject(&[0u16; 10]).is_err());
}

#[test]
fn zero_and_saturated_depths_are_counted_not_deprojected() {
    let k = DepthIntrinsics::from_fov(8, 4, 87.0, 58.0);
    let mut depth = vec![1000u16; 32];
    depth[3] = 0;
    depth[7] = u16::MAX;
    depth[8] = u16::MAX;
    let cloud = k.deproject(&depth).unwrap();
    assert_eq!((cloud.len(), cloud.invalid), (29, 3));
    assert!(cloud.points.iter().all(|p| (p[2] - 1.0).abs() < 1e-6));
    // Into a cloud holding another frame: exactly the same cloud.
    let mut kept = perception::PointCloud::new(vec![[5.0; 3]; 40]);
    kept.invalid = 11;
    k.deproject_into(&depth, &mut kept).unwrap();
    assert_eq!(kept, cloud);
}

#[test]
fn points_beyond_the_valid_range_are_dropped_and_counted() {
    use perception::{PerceptionSettings, analyze};
    use world::synth::{CameraSpec, render};
    // A D455 frame of bare floor, and 12 % as many pixels at 65.535 m (a driver that passed
    // 65535 through): a perfect plane facing the camera, with more voxels than the floor.
    let camera = CameraSpec::default();
    let mut cloud = render(&camera, &[]).cloud;
    let k = camera.preset.intrinsics();
    let far = cloud.len() * 12 / 100;
    for i in 0..far {
        let (u, v) = ((i * 7) % k.width, (i * 13) % k.height);
        let z = 65.535;
        cloud.points.push([
            ((u as f64 - k.cx) * z / k.fx) as f32,
            ((v as f64 - k.cy) * z / k.fy) as f32,
            z as f32,
        ]);
    }
    let params = planner_api::Checked::<planner_api::ExoParams>::default();
    let a = analyze(
        &cloud,
        &params,
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap();
    assert_eq!(a.out_of_range_points, far);
    assert_eq!(a.input_points, cloud.len());
    assert!(
        (a.frame.camera_height_m - camera.height_m).abs() < 0.01,
        "{}",
        a.frame.camera_height_m
    );
    // Without the range (and without the mount's height range, which alone would also
    // refuse a plane 65 m away) the garbage is the largest plane.
    let open = planner_api::Checked::new(PerceptionSettings {
        max_range_m: 100.0,
        ground: perception::GroundSettings {
            camera_height_range_m: [0.2, 100.0],
            ..Default::default()
        },
        ..PerceptionSettings::default()
    })
    .unwrap();
    match analyze(&cloud, &params, &open) {
        Ok(a) => assert!(
            (a.frame.camera_height_m - camera.height_m).abs() > 0.01,
            "the floor found through the garbage: {}",
            a.frame.camera_height_m
        ),
        Err(e) => assert!(e.to_string().contains("plane"), "{e}"),
    }
    let bad = PerceptionSettings {
        max_range_m: 0.05,
        ..PerceptionSettings::default()
    };
    assert!(
        planner_api::Checked::new(bad)
            .unwrap_err()
            .to_string()
            .contains("max_range_m")
    );
}
