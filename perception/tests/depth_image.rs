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
