//! Perception graded against truth it did not make: the shared synthetic frames (another
//! renderer: its meta gives the boxes and the floor) and the mOSD Kinect cloud, whose
//! points carry hand labels (table, first object, second object).

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common::{Errors, Sensor, Truth, fit_plane};
use nalgebra::Vector3;
use pcd_rs::{DynReader, Field};
use perception::io::load_pcd;
use perception::{FootholdAnalysis, FrameConvention, GroundPlane, PerceptionSettings, RobotFrame, analyze};
use planner_api::ExoParams;
use serde::Deserialize;

fn shared(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data")
        .join(rel)
}

/// The fields of `scene_*_meta.json` this test reads.
#[derive(Deserialize)]
struct Meta {
    fy: f64,
    fx: f64,
    cam_height_m: f64,
    depth_unit: f64,
    noise: String,
    /// World frame: x forward, y left, z up, origin on the floor under the camera;
    /// centre x, centre y, size x, size y, size z (m).
    boxes_world_cx_cy_sx_sy_sz: Vec<[f64; 5]>,
    gt_floor_plane_optical_abcd: [f64; 4],
    points_valid: usize,
    points_per_box: Vec<usize>,
}

fn analyse(cloud: &perception::PointCloud) -> FootholdAnalysis {
    analyze(
        cloud,
        &planner_api::Checked::<ExoParams>::default(),
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap()
}

/// The plane bound: 3σ of a least-squares plane through `n` points with the noise of
/// the farthest range (`sigma_m`), spread over `spread_m` (the tilt's lever).
fn plane_bound(sigma_m: f64, n: usize, spread_m: f64) -> (f64, f64) {
    let offset_m = 3.0 * sigma_m / (n as f64).sqrt();
    (offset_m, (offset_m / spread_m).atan().to_degrees())
}

#[test]
fn shared_synthetic_frames_match_their_meta() {
    let mut errors = Errors::default();
    for (pcd, meta) in [
        ("scene_r424x240_binary.pcd", "scene_r424x240_meta.json"),
        ("scene_r424x240_organized_nan.pcd", "scene_r424x240_meta.json"),
        ("scene_r848x480_binary.pcd", "scene_r848x480_meta.json"),
    ] {
        let m: Meta =
            serde_json::from_str(&std::fs::read_to_string(shared(&format!("synthetic/{meta}"))).unwrap())
                .unwrap();
        assert_eq!(
            m.noise, "sigma_z = 0.001 * z^2",
            "{meta}: the bound below assumes this model"
        );
        let cloud = load_pcd(&shared(&format!("synthetic/{pcd}"))).unwrap();
        assert_eq!(cloud.len(), m.points_valid, "{pcd}: valid points");
        let a = analyse(&cloud);

        // The floor: the meta's plane, within the noise bound of the inliers' fit.
        let [na, nb, nc, d] = m.gt_floor_plane_optical_abcd;
        let truth_n = Vector3::new(na, nb, nc);
        let angle_deg = a.ground.normal.dot(&truth_n).clamp(-1.0, 1.0).acos().to_degrees();
        let (offset_bound, angle_bound) = plane_bound(1e-3 * 6.0 * 6.0, a.ground.inliers.len(), 1.0);
        println!(
            "{pcd}: floor {angle_deg:.4}° and {:.2} mm from the meta's (bounds {angle_bound:.3}°, {:.2} mm)",
            (a.ground.offset_m - d).abs() * 1e3,
            offset_bound * 1e3
        );
        assert!(angle_deg <= angle_bound, "{pcd}: floor normal {angle_deg}° off");
        assert!(
            (a.ground.offset_m - d).abs() <= offset_bound,
            "{pcd}: floor offset"
        );

        // The boxes: world (x forward, y left) to robot (x right, y forward).
        let truths: Vec<Truth> = m
            .boxes_world_cx_cy_sx_sy_sz
            .iter()
            .map(|&[cx, cy, sx, sy, sz]| Truth {
                distance_m: cx - sx / 2.0,
                length_m: sx,
                width_m: sy,
                height_m: sz,
                x_range_m: (-cy - sy / 2.0, -cy + sy / 2.0),
            })
            .collect();
        let sensor = Sensor {
            height_m: m.cam_height_m,
            focal_px: m.fx.min(m.fy),
            noise_k_per_m: 1e-3,
            quantum_m: m.depth_unit,
            flying_trail_m: 0.0,
        };
        let pairs = crate::common::assign(&truths, &a.obstacles, pcd);
        for ((t, &j), &n) in truths.iter().zip(&pairs).zip(&m.points_per_box) {
            errors.check(pcd, t, &a.obstacles[j], sensor.bound(t, n));
        }
    }
    errors.report("shared synthetic frames");
}

/// Each labelled group of points of an mOSD PCD (label field first, then x, y, z).
fn labelled(path: &Path) -> BTreeMap<u32, Vec<[f64; 3]>> {
    let mut groups: BTreeMap<u32, Vec<[f64; 3]>> = BTreeMap::new();
    for record in DynReader::open(path).unwrap() {
        let fields = record.unwrap().0;
        let Field::U32(label) = &fields[0] else {
            panic!("label field: {:?}", fields[0])
        };
        let coord = |i: usize| match &fields[i] {
            Field::F32(v) => f64::from(v[0]),
            other => panic!("coordinate field: {other:?}"),
        };
        let p = [coord(1), coord(2), coord(3)];
        if p[2].is_finite() {
            groups.entry(label[0]).or_default().push(p);
        }
    }
    groups
}

#[test]
fn mosd_labels_agree_with_the_plane_and_the_obstacles() {
    let path = shared("real/mosd_kinect_tabletop/test0.pcd");
    let groups = labelled(&path);
    let table: Vec<[f64; 3]> = groups.range(1..10).flat_map(|(_, v)| v.iter().copied()).collect();
    let objects: Vec<&Vec<[f64; 3]>> = groups.range(20..).map(|(_, v)| v).collect();
    assert_eq!(objects.len(), 2, "test0 has two labelled objects");
    let a = analyse(&load_pcd(&path).unwrap());

    // The plane against the labelled table's own least-squares plane. Kinect noise
    // σ(z) = 2.85e-3·z² (Khoshelham and Elberink 2012) at the table's far end (1.2 m).
    let (n, offset) = fit_plane(&table);
    let sigma_far = 2.85e-3 * 1.21 * 1.21;
    let (offset_bound, angle_bound) = plane_bound(sigma_far, a.ground.inliers.len(), 0.5);
    let angle_deg = a.ground.normal.dot(&n).clamp(-1.0, 1.0).acos().to_degrees();
    let doff = (a.ground.offset_m - offset).abs();
    println!(
        "test0: plane {angle_deg:.3}°, {:.2} mm from the labelled table's (bounds {angle_bound:.3}°, {:.2} mm); our RANSAC inliers {}",
        doff * 1e3,
        offset_bound * 1e3,
        a.ground.inliers.len()
    );
    // The labelled table is not a perfect plane: its own flatness, the planes of its near
    // and far halves (by depth) apart at its centroid, widens the noise bound.
    let mut by_depth = table.clone();
    by_depth.sort_by(|p, q| p[2].total_cmp(&q[2]));
    let (near, far) = by_depth.split_at(by_depth.len() / 2);
    let ((n1, d1), (n2, d2)) = (fit_plane(near), fit_plane(far));
    let centroid = table.iter().map(|p| Vector3::from(*p)).sum::<Vector3<f64>>() / table.len() as f64;
    let flat_angle_deg = n1.dot(&n2).clamp(-1.0, 1.0).acos().to_degrees();
    let flat_offset_m = ((n1.dot(&centroid) + d1) - (n2.dot(&centroid) + d2)).abs();
    println!(
        "test0: the labelled table's halves differ by {flat_angle_deg:.3}° and {:.2} mm",
        flat_offset_m * 1e3
    );
    assert!(
        angle_deg <= angle_bound + flat_angle_deg,
        "plane normal {angle_deg}° off"
    );
    assert!(doff <= offset_bound + flat_offset_m, "plane offset {doff} m off");

    // Each labelled object is one obstacle, measured from its labelled points in the robot
    // frame of the labelled table's plane, with heights above that plane.
    let labelled_plane = GroundPlane {
        normal: nalgebra::Unit::try_new(n, 1e-9).unwrap(),
        offset_m: offset,
        inliers: Vec::new(),
        inliers_before_refit: 0,
        iterations: 0,
    };
    let frame = RobotFrame::from_plane(&labelled_plane, FrameConvention::Optical).unwrap();
    let truths: Vec<Truth> = objects
        .iter()
        .map(|points| {
            let robot: Vec<Vector3<f64>> = points.iter().map(|p| frame.to_robot(p)).collect();
            let range = |f: fn(&Vector3<f64>) -> f64| {
                robot
                    .iter()
                    .map(f)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        (lo.min(v), hi.max(v))
                    })
            };
            let (y0, y1) = range(|p| p.y);
            let (x0, x1) = range(|p| p.x);
            let mut heights: Vec<f64> = points
                .iter()
                .map(|p| n.dot(&Vector3::from(*p)) + offset)
                .collect();
            heights.sort_by(f64::total_cmp);
            Truth {
                distance_m: y0,
                length_m: y1 - y0,
                width_m: x1 - x0,
                height_m: heights[(heights.len() as f64 * 0.98) as usize],
                x_range_m: (x0, x1),
            }
        })
        .collect();
    // A Kinect at 640×480 (f ≈ 525 px), 0.59 m above the table.
    let sensor = Sensor {
        height_m: a.ground.offset_m,
        focal_px: 525.0,
        noise_k_per_m: 2.85e-3,
        quantum_m: 1e-3,
        flying_trail_m: 0.0,
    };
    let pairs = crate::common::assign(&truths, &a.obstacles, "test0");
    let mut errors = Errors::default();
    for ((t, &j), points) in truths.iter().zip(&pairs).zip(&objects) {
        errors.check("test0", t, &a.obstacles[j], sensor.bound(t, points.len()));
    }
    errors.report("mOSD test0 labelled objects");
}
