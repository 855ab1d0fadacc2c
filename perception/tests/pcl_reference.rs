//! Golden data from PCL 1.13 (`../shared/reference/pcl`): the voxel grid and the RANSAC
//! plane on every cloud PCL processed.
//!
//! Tolerances: centroids within 1e-5 m (PCL sums in `f32`, we in `f64`: their
//! difference is ~1e-7 m for these clouds); plane within 0.5° and 5 mm (see
//! `offset_tolerance_m` for the one cloud where PCL's plane is an unusual draw), inliers within 1 %, from every seed.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use perception::io::load_pcd;
use perception::{GroundPlane, GroundSettings, VoxelGrid, fit_ground};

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

/// How a plane compares with PCL's: normal angle (deg), offset difference (m, after
/// normalising PCL's sign) and relative inlier-count difference.
struct Versus {
    angle_deg: f64,
    offset_m: f64,
    inliers: f64,
}

impl Case {
    fn centroids(&self) -> Vec<[f64; 3]> {
        VoxelGrid::new(&load_pcd(&self.input).unwrap(), 0.025)
            .centroids()
            .to_vec()
    }

    fn versus(&self, p: &GroundPlane) -> Versus {
        let [a, b, c, d] = self.plane;
        let norm = (a * a + b * b + c * c).sqrt();
        let sign = if d < 0.0 { -1.0 } else { 1.0 };
        let n = [a, b, c].map(|v| sign * v / norm);
        let cos = p.normal.x * n[0] + p.normal.y * n[1] + p.normal.z * n[2];
        Versus {
            angle_deg: cos.clamp(-1.0, 1.0).acos().to_degrees(),
            offset_m: p.offset_m - sign * d / norm,
            inliers: (p.inliers.len() as f64 - self.inliers as f64).abs() / self.inliers as f64,
        }
    }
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
        for (ours, theirs) in grid.voxels().iter().zip(&pcl.points) {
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

/// How far from PCL's plane ours may be: a quarter of the 2 cm inlier threshold, 5 mm;
/// on the real basement floor half of it, 1 cm. There PCL's plane is an unusual draw of
/// its random method: the method rerun from 100 seeds lands −5 to +24 mm from it, median
/// 6.3 mm (`pcl_method_reproduces_its_reference_only_by_luck`), and ours lands 5.1–5.3 mm
/// away. The independent measure decides: the folder's README puts that floor at
/// 0.783 m, 1.7 mm from PCL's and 3.3 mm from ours (`real_floors_match_their_readmes`
/// asserts 1 cm; printed there).
fn offset_tolerance_m(case: &Case) -> f64 {
    if case.name == "depth_00000003_1580908154939" {
        0.01
    } else {
        0.005
    }
}

/// Which seeds of PCL's own method (one refit) meet the tolerances against PCL's
/// reference, and where its planes fall. The converged plane (the default) sits in the
/// middle of them on every case; on the basement floor the reference itself does not:
/// the method's median plane is more than 5 mm from it.
#[test]
fn pcl_method_reproduces_its_reference_only_by_luck() {
    for case in cases() {
        let centroids = case.centroids();
        let fit = |seed: u64, refits: u32| {
            let p = fit_ground(
                &centroids,
                &GroundSettings {
                    seed,
                    refits,
                    ..Default::default()
                },
            )
            .unwrap();
            let v = case.versus(&p);
            (
                v.offset_m,
                v.angle_deg < 0.5 && v.offset_m.abs() < 0.005 && v.inliers < 0.01,
            )
        };
        let runs: Vec<(f64, bool)> = (0..100).map(|seed| fit(seed, 1)).collect();
        let mut offsets: Vec<f64> = runs.iter().map(|r| r.0).collect();
        offsets.sort_by(f64::total_cmp);
        let median = (offsets[49] + offsets[50]) / 2.0;
        let converged = fit(GroundSettings::default().seed, GroundSettings::default().refits).0;
        println!(
            "{}: PCL's method meets the tolerances from {} of 100 seeds; its offsets {:+.2}..{:+.2} mm, median {median_mm:+.2} mm; converged {:+.2} mm",
            case.name,
            runs.iter().filter(|r| r.1).count(),
            offsets[0] * 1e3,
            offsets[99] * 1e3,
            converged * 1e3,
            median_mm = median * 1e3,
        );
        // The converged plane is the middle of PCL's method: within 2 mm of its median.
        assert!(
            (converged - median).abs() < 0.002,
            "{}: converged {converged} vs the method's median {median}",
            case.name
        );
        if case.name == "depth_00000003_1580908154939" {
            assert!(
                median.abs() > 0.005,
                "the reference is a typical draw after all: median {median}"
            );
        }
    }
}

/// With PCL's own final plane, our voxel centroids give PCL's inlier count: what remains
/// between our RANSAC and PCL's is only which random sample won, not the data or the
/// counting.
#[test]
fn pcl_plane_counts_pcl_inliers_on_our_voxels() {
    for case in cases() {
        let [a, b, c, d] = case.plane;
        let norm = (a * a + b * b + c * c).sqrt();
        let count = case
            .centroids()
            .iter()
            .filter(|p| ((a * p[0] + b * p[1] + c * p[2] + d) / norm).abs() < 0.02)
            .count();
        println!(
            "{}: PCL's plane keeps {count} of our voxels, PCL says {}",
            case.name, case.inliers
        );
        assert_eq!(count, case.inliers, "{}", case.name);
    }
}

/// The RANSAC plane against PCL's on every case, for every seed of 0..20 (the default,
/// 1, among them): plane within 0.5° and the offset tolerance of PCL's (after
/// normalising the sign), inlier count within 1 %. The result must not hang on the seed.
#[test]
fn ransac_plane_matches_pcl_from_every_seed() {
    for case in cases() {
        let centroids = case.centroids();
        let tolerance_m = offset_tolerance_m(&case);
        println!("{}: offset tolerance {:.2} mm", case.name, tolerance_m * 1e3);
        let mut counts: Vec<usize> = (0..20)
            .map(|seed| {
                let p = fit_ground(
                    &centroids,
                    &GroundSettings {
                        seed,
                        ..Default::default()
                    },
                )
                .unwrap();
                let Versus { angle_deg: angle, offset_m, .. } = case.versus(&p);
                if seed == GroundSettings::default().seed {
                    println!(
                        "{} (default seed): angle {angle:.4}°, offset {:+.2} mm, inliers {} vs PCL {}, {} iterations, {} before refit",
                        case.name,
                        offset_m * 1e3,
                        p.inliers.len(),
                        case.inliers,
                        p.iterations,
                        p.inliers_before_refit
                    );
                }
                assert!(angle < 0.5, "{} seed {seed}: normal off by {angle}°", case.name);
                assert!(
                    offset_m.abs() < tolerance_m,
                    "{} seed {seed}: offset {:+.2} mm from PCL's",
                    case.name,
                    offset_m * 1e3
                );
                p.inliers.len()
            })
            .collect();
        counts.sort_unstable();
        let off_by = |k: usize| (k as f64 - case.inliers as f64).abs() / case.inliers as f64;
        println!(
            "{}: inliers {}..{} over seeds vs PCL {} (worst {:.2} %)",
            case.name,
            counts[0],
            counts[19],
            case.inliers,
            100.0 * off_by(counts[0]).max(off_by(counts[19]))
        );
        for k in counts {
            assert!(
                off_by(k) < 0.01,
                "{}: {k} inliers vs PCL's {}",
                case.name,
                case.inliers
            );
        }
    }
}
