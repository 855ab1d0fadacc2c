//! The real D415 frame of `gmrpd_d415_pavement`: a low (~0.5 m), nearly level (~6°) camera
//! outdoors, 8.3 % of the pixels 65535 and 19.8 % zero. The floor found must be the
//! labelled pavement's: within 1 cm and 0.5° of the least-squares plane of its labelled
//! floor pixels' voxels (the pavement is not one plane: fitted to the pixels, which weigh
//! the near floor most, the plane is 1.3° from PCL's method's and ours), and the camera
//! height and tilt the folder's README gives.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use crate::common::fit_plane;
use nalgebra::Vector3;
use perception::io::{DepthIntrinsics, read_depth_png};
use perception::{PerceptionSettings, analyze};
use planner_api::ExoParams;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/real/gmrpd_d415_pavement")
}

fn labels() -> Vec<u8> {
    let file = std::fs::File::open(dir().join("sample2_label.png")).unwrap();
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0u8; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let channels = info.color_type.samples();
    buf[..info.buffer_size()].chunks(channels).map(|c| c[0]).collect()
}

#[test]
fn the_pavement_is_the_floor_and_the_invalid_depths_are_counted() {
    let k = DepthIntrinsics::load(&dir().join("intrinsics_nominal.json")).unwrap();
    let image = read_depth_png(&dir().join("sample2_depth_u16.png")).unwrap();
    let saturated = image.depth.iter().filter(|&&d| d == u16::MAX).count();
    let zero = image.depth.iter().filter(|&&d| d == 0).count();
    let cloud = k.deproject(&image.depth).unwrap();
    assert_eq!(cloud.invalid, saturated + zero);
    assert!(
        saturated as f64 > 0.05 * image.depth.len() as f64,
        "{saturated} saturated pixels"
    );
    // The labelled floor's plane, after one pass dropping residuals beyond 3 cm.
    let label = labels();
    assert_eq!(label.len(), image.depth.len());
    let floor: Vec<Vector3<f64>> = image
        .depth
        .iter()
        .enumerate()
        .filter(|&(i, &d)| label[i] == 1 && d != 0 && d != u16::MAX)
        .map(|(i, &d)| {
            let (u, v, z) = (
                (i % k.width) as f64,
                (i / k.width) as f64,
                f64::from(d) * k.depth_scale_m,
            );
            Vector3::new((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z)
        })
        .collect();
    let (n0, d0) = lsq_plane(&floor);
    let kept: Vec<Vector3<f64>> = floor
        .iter()
        .copied()
        .filter(|p| (n0.dot(p) + d0).abs() < 0.03)
        .collect();
    let (_, pixel_d) = lsq_plane(&kept);
    assert!(
        (0.45..0.6).contains(&pixel_d),
        "the labelled floor {pixel_d:.3} m below the camera"
    );
    let a = analyze(
        &cloud,
        &planner_api::Checked::<ExoParams>::default(),
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap();
    // Like for like: the labelled floor's 2.5 cm voxels, each one point, as RANSAC sees
    // it (the pixels alone weigh the near floor 50 times the far).
    let labelled = perception::PointCloud::new(
        kept.iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect(),
    );
    let voxels: Vec<Vector3<f64>> = perception::VoxelGrid::new(&labelled, 0.025)
        .centroids()
        .iter()
        .map(|&c| Vector3::from(c))
        .collect();
    let (n, d) = lsq_plane(&voxels);
    let angle = a.ground.normal.dot(&n).clamp(-1.0, 1.0).acos().to_degrees();
    let offset = (a.ground.offset_m - d).abs();
    let share = a.ground.inliers.len() as f64 / a.voxels as f64;
    println!(
        "D415 pavement: {angle:.3}° and {:.2} mm from the labelled floor ({d:.4} m), floor {:.1} % of {} voxels",
        offset * 1e3,
        100.0 * share,
        a.voxels
    );
    assert!(angle < 0.5 && offset < 0.01, "{angle:.3}°, {offset:.4} m");
    // The folder's README: the camera ~0.52 m above the floor, ~6° down.
    let (height, tilt) = (a.frame.camera_height_m, a.frame.tilt_rad.to_degrees());
    assert!((height - 0.52).abs() < 0.01, "{height:.4} m");
    assert!((tilt - 6.0).abs() < 2.0, "{tilt:.2}°");
    assert!(
        share < 0.3,
        "the frame's floor share, {share:.3}: below the former 30 % bar"
    );
}

/// [`fit_plane`] over `Vector3` points.
fn lsq_plane(points: &[Vector3<f64>]) -> (Vector3<f64>, f64) {
    let raw: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
    fit_plane(&raw)
}
