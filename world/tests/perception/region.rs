//! The region obstacles are clustered in (the tracks plus a margin, out to a horizon):
//! on every scene the tracks come out as with obstacles clustered everywhere (a cluster
//! reaching beyond the region measured on its part inside: heights within 1 mm), while
//! obstacles beside it cost nothing and are not reported.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use perception::io::load_cloud;
use perception::{FootholdAnalysis, PerceptionSettings, PointCloud, analyze};
use planner_api::ExoParams;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use world::Scenario;
use world::synth::{CameraSpec, SceneBox, render};

fn everywhere() -> planner_api::Checked<PerceptionSettings> {
    planner_api::Checked::new(PerceptionSettings {
        region_margin_m: f64::INFINITY,
        region_horizon_m: f64::INFINITY,
        ..PerceptionSettings::default()
    })
    .unwrap()
}

/// A cluster that reaches beyond the region is measured on its part inside it: its
/// robust height (which bounds its height in a track) may move by a little.
const HEIGHT_TOLERANCE_M: f64 = 0.001;

/// The same verdicts, footholds, drops and profiles; heights and minimum distances within
/// the tolerance.
fn same_tracks(what: &str, region: &FootholdAnalysis, all: &FootholdAnalysis) {
    let close = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() <= HEIGHT_TOLERANCE_M,
        (a, b) => a == b,
    };
    for (a, b) in region.tracks.iter().zip(&all.tracks) {
        let side = a.side;
        assert_eq!(a.verdict, b.verdict, "{what}: {side} verdict");
        assert_eq!(a.foothold_y_m, b.foothold_y_m, "{what}: {side} foothold");
        assert!(
            close(a.max_height_m, b.max_height_m),
            "{what}: {side} height {:?} vs {:?}",
            a.max_height_m,
            b.max_height_m
        );
        assert!(
            close(a.min_dist_m, b.min_dist_m),
            "{what}: {side} minimum distance {:?} vs {:?}",
            a.min_dist_m,
            b.min_dist_m
        );
        assert_eq!(a.drop_y_m, b.drop_y_m, "{what}: {side} drop");
        assert_eq!(a.profile, b.profile, "{what}: {side} profile");
    }
}

fn compare(what: &str, cloud: &PointCloud) -> (FootholdAnalysis, FootholdAnalysis) {
    let params = planner_api::Checked::<ExoParams>::default();
    let region = analyze(
        cloud,
        &params,
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap();
    let all = analyze(cloud, &params, &everywhere()).unwrap();
    same_tracks(what, &region, &all);
    (region, all)
}

#[test]
fn the_region_changes_no_track_on_rendered_scenes() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut outside = 0;
    for name in ["a", "b", "c", "d", "e", "f"] {
        let s = Scenario::load(&dir.join(format!("thesis-{name}.toml"))).unwrap();
        let (region, all) = compare(&format!("thesis-{name}"), &s.render().cloud);
        outside += all.obstacles.len() - region.obstacles.len();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for scene in 0..40 {
        let camera = CameraSpec {
            height_m: rng.random_range(0.8..1.1),
            pitch_deg: rng.random_range(35.0..65.0),
            seed: scene,
            ..CameraSpec::default()
        };
        // Boxes anywhere in view: in the tracks, beside them, across the region's edge,
        // beyond its horizon.
        let boxes: Vec<SceneBox> = (0..rng.random_range(1..=5))
            .map(|_| SceneBox {
                center_x_m: rng.random_range(-1.2..1.2),
                near_y_m: rng.random_range(0.2..4.0),
                length_m: rng.random_range(0.05..0.6),
                width_m: rng.random_range(0.05..0.8),
                height_m: rng.random_range(0.03..0.6),
                yaw_deg: rng.random_range(-30.0..30.0),
            })
            .collect();
        let (region, all) = compare(&format!("scene {scene}"), &render(&camera, &boxes).cloud);
        outside += all.obstacles.len() - region.obstacles.len();
    }
    for seed in 0..10 {
        let room = world::synth::rooms::room(seed);
        compare(&format!("room {seed}"), &render(&room.camera, &room.boxes).cloud);
    }
    // The scenes had obstacles outside the region for it to leave out.
    assert!(outside >= 20, "{outside} obstacles outside the region");
}

#[test]
fn the_region_changes_no_track_on_the_shared_real_clouds() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    for path in [
        "real/polylidar_d435_basement/depth_00000003_1580908154939.pcd",
        "real/pcl_office_floor_chair/region_growing_rgb_tutorial.pcd",
        "real/pcl_carpet_floor_bottles/milk_cartoon_all_small_clorox.pcd",
        "real/mosd_kinect_tabletop/test0.pcd",
        "synthetic/scene_r848x480_binary.pcd",
    ] {
        let cloud = load_cloud(&data.join(path)).unwrap();
        compare(path, &cloud);
    }
}
