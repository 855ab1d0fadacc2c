//! The real clouds of `../shared/data/real`: the fitted floor agrees with the plane each
//! folder's README gives (within 0.5° and 1 cm), and the module runs to a verdict.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use perception::io::load_pcd;
use perception::{FrameConvention, PerceptionSettings, analyze};
use planner_api::ExoParams;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/real")
        .join(rel)
}

#[test]
fn real_floors_match_their_readmes() {
    // (file, normal and offset from the folder's README, input frame)
    let flip_yz = FrameConvention::Explicit([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]);
    let cases = [
        (
            "mosd_kinect_tabletop/test0.pcd",
            [-0.05, -0.73, -0.69],
            0.587,
            FrameConvention::Optical,
        ),
        (
            "pcl_carpet_floor_bottles/milk_cartoon_all_small_clorox.pcd",
            [0.003, 0.819, 0.574],
            0.468,
            flip_yz,
        ),
        (
            "pcl_office_floor_chair/region_growing_rgb_tutorial.pcd",
            [0.065, -0.844, -0.533],
            0.801,
            FrameConvention::Optical,
        ),
        (
            "polylidar_d435_basement/depth_00000003_1580908154939.pcd",
            [-0.013, -0.863, -0.505],
            0.783,
            FrameConvention::Optical,
        ),
    ];
    let params = planner_api::Checked::<ExoParams>::default();
    for (file, normal, offset, frame) in cases {
        let cloud = load_pcd(&data(file)).unwrap();
        let settings = planner_api::Checked::new(PerceptionSettings {
            frame,
            ..PerceptionSettings::default()
        })
        .unwrap();
        let a = analyze(&cloud, &params, &settings).unwrap_or_else(|e| panic!("{file}: {e}"));
        let n = nalgebra::Vector3::from(normal).normalize();
        let angle = a.ground.normal.dot(&n).abs().min(1.0).acos().to_degrees();
        let doff = (a.ground.offset_m - offset).abs();
        println!(
            "{file}: angle {angle:.3}°, offset {:.4} m (README {offset}), {} obstacles, verdicts {:?} / {:?}, total {:.1} ms",
            a.ground.offset_m,
            a.obstacles.len(),
            a.tracks[0].verdict,
            a.tracks[1].verdict,
            a.timings.total_s * 1e3
        );
        // The bound, 0.5° and 1 cm (measured: 0.03–0.17°, 0–3.6 mm); the README's
        // normals carry three decimals, a rounding of at most ~0.05°.
        assert!(angle < 0.5, "{file}: normal off by {angle}°");
        assert!(doff < 0.01, "{file}: offset off by {doff} m");
    }
}
