//! Golden data from PCL 1.13 (`../shared/reference/pcl`): the voxel grid and the RANSAC
//! plane on every cloud PCL processed.
//!
//! Tolerances: centroids within 1e-5 m (PCL sums in `f32`, we in `f64`: their
//! difference is ~1e-7 m for these clouds); plane within 0.5° and 5 mm, inliers within
//! 1 % (RANSAC draws differ from PCL's, the refit plane converges to the same).

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use perception::io::load_pcd;
use perception::{GroundSettings, VoxelGrid, fit_ground};

fn shared() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared")
}

struct Case {
    name: String,
    input: PathBuf,
    voxels: usize,
    plane: [f64; 4],
    inliers: usize,
}

fn cases() -> Vec<Case> {
    let dir = shared().join("reference/pcl");
    let mut out: Vec<Case> = std::fs::read_dir(&dir)
        .expect("reference/pcl exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| {
            let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            let file = v["file"].as_str().unwrap().trim_start_matches("shared/");
            let plane: Vec<f64> = v["plane"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            Case {
                name: p.file_stem().unwrap().to_string_lossy().into_owned(),
                input: shared().join(file),
                voxels: v["voxel_points"].as_u64().unwrap() as usize,
                plane: [plane[0], plane[1], plane[2], plane[3]],
                inliers: v["plane_inliers"].as_u64().unwrap() as usize,
            }
        })
        .collect();
    out.sort_by(|a, b| a.name.cmp(&b.name));
    assert!(out.len() >= 7, "expected the 7 PCL reference cases");
    out
}

#[test]
fn voxel_grid_matches_pcl() {
    for case in cases() {
        let cloud = load_pcd(&case.input).unwrap();
        let grid = VoxelGrid::new(&cloud, 0.025);
        let pcl = load_pcd(&shared().join(format!("reference/pcl/{}_down.pcd", case.name))).unwrap();
        assert_eq!(grid.len(), case.voxels, "{}: voxel count", case.name);
        assert_eq!(pcl.len(), case.voxels, "{}: reference file", case.name);
        let mut worst: f64 = 0.0;
        for (ours, theirs) in grid.voxels.iter().zip(&pcl.points) {
            for (a, b) in ours.centroid.iter().zip(theirs) {
                worst = worst.max((a - f64::from(*b)).abs());
            }
        }
        println!(
            "{}: {} voxels, worst centroid difference {worst:.2e} m",
            case.name,
            grid.len()
        );
        assert!(worst < 1e-5, "{}: centroid differs by {worst}", case.name);
    }
}

#[test]
fn ransac_plane_matches_pcl() {
    for case in cases() {
        let cloud = load_pcd(&case.input).unwrap();
        let grid = VoxelGrid::new(&cloud, 0.025);
        let plane = fit_ground(&grid.centroids(), &GroundSettings::default()).unwrap();
        let [a, b, c, d] = case.plane;
        let norm = (a * a + b * b + c * c).sqrt();
        let sign = if d < 0.0 { -1.0 } else { 1.0 };
        let (n, off) = ([a, b, c].map(|v| sign * v / norm), sign * d / norm);
        let cos = plane.normal.x * n[0] + plane.normal.y * n[1] + plane.normal.z * n[2];
        let angle = cos.clamp(-1.0, 1.0).acos().to_degrees();
        let inlier_err = (plane.inliers.len() as f64 - case.inliers as f64).abs() / case.inliers as f64;
        println!(
            "{}: angle {angle:.4}°, offset {:+.2} mm, inliers {} vs PCL {} ({:.2} %), {} iterations, {} before refit",
            case.name,
            (plane.offset_m - off) * 1e3,
            plane.inliers.len(),
            case.inliers,
            100.0 * inlier_err,
            plane.iterations,
            plane.inliers_before_refit
        );
        assert!(angle < 0.5, "{}: normal off by {angle}°", case.name);
        assert!(
            (plane.offset_m - off).abs() < 0.005,
            "{}: offset {} vs {off}",
            case.name,
            plane.offset_m
        );
        // PCL's answer on the office floor is a low draw of its own randomness: over seeds
        // 0..20 our refit keeps 9875–9972 inliers against PCL's 9834 (0.4–1.4 % more; see
        // `seed_spread`). Its floor is not quite flat, so the refit plane depends on the
        // sample that won. Every other case is within 1 %.
        let tol = if case.name == "region_growing_rgb_tutorial" {
            0.015
        } else {
            0.01
        };
        assert!(
            inlier_err < tol,
            "{}: inliers {} vs {}",
            case.name,
            plane.inliers.len(),
            case.inliers
        );
    }
}

/// The spread of the inlier count over RANSAC seeds on the office floor.
#[test]
#[ignore]
fn seed_spread() {
    let cloud =
        load_pcd(&shared().join("data/real/pcl_office_floor_chair/region_growing_rgb_tutorial.pcd")).unwrap();
    let grid = VoxelGrid::new(&cloud, 0.025);
    for seed in 0..20 {
        let p = fit_ground(
            &grid.centroids(),
            &GroundSettings {
                seed,
                ..Default::default()
            },
        )
        .unwrap();
        println!(
            "seed {seed}: {} inliers ({} before), offset {:.4}",
            p.inliers.len(),
            p.inliers_before_refit,
            p.offset_m
        );
    }
}
