//! Accuracy of obstacle measurement on rendered scenes against their ground truth:
//! the six thesis scenarios and seeded random scenes.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use perception::{Obstacle, PerceptionSettings, analyze};
use planner_api::ExoParams;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use world::Scenario;
use world::synth::{BoxTruth, CameraSpec, Preset, Render, SceneBox, render};

fn scenarios_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

use crate::common::{Errors, Sensor, Truth};

fn truth(b: &BoxTruth) -> Truth {
    Truth {
        distance_m: b.distance_m,
        length_m: b.length_m,
        width_m: b.width_m,
        height_m: b.height_m,
        x_range_m: b.x_range_m,
    }
}

/// The D455 model `synth` renders with: σ = 1e-3·z², 1 mm quantum; with flying pixels,
/// a voxel leaf more on the sizes.
fn sensor(camera: &CameraSpec) -> Sensor {
    let k = camera.preset.intrinsics();
    Sensor {
        height_m: camera.height_m,
        focal_px: k.fx.min(k.fy),
        noise_k_per_m: 1e-3,
        quantum_m: 1e-3,
        flying_trail_m: if camera.flying_pixels() > 0.0 {
            planner_api::Checked::<PerceptionSettings>::default().leaf_m
        } else {
            0.0
        },
    }
}

/// Obstacles clustered in the whole view: some boxes stand beside the tracks, beyond the
/// default region (`tests/region.rs` checks the region).
fn everywhere() -> planner_api::Checked<PerceptionSettings> {
    planner_api::Checked::new(PerceptionSettings {
        region_margin_m: f64::INFINITY,
        region_horizon_m: f64::INFINITY,
        ..PerceptionSettings::default()
    })
    .unwrap()
}

/// Each test runs without flying pixels (the noise model's bound alone) and with the
/// preset's (the density test keeps at most a leaf of trail on a size).
const FLYING_PIXEL_SHARES: [Option<f64>; 2] = [Some(0.0), None];

/// Matches one to one, checks every measure within the sensor's bound.
fn grade(what: &str, camera: &CameraSpec, render: &Render, found: &[Obstacle], errors: &mut Errors) {
    let truths: Vec<Truth> = render.boxes.iter().map(truth).collect();
    let pairs = crate::common::assign(&truths, found, what);
    for ((t, &j), &n) in truths.iter().zip(&pairs).zip(&render.box_points) {
        errors.check(what, t, &found[j], sensor(camera).bound(t, n));
    }
}

#[test]
fn thesis_scenarios_are_measured_accurately() {
    let params = planner_api::Checked::<ExoParams>::default();
    let mut errors = Errors::default();
    for (name, flying) in ["a", "b", "c", "d", "e", "f"]
        .into_iter()
        .flat_map(|n| FLYING_PIXEL_SHARES.map(|f| (n, f)))
    {
        let mut s = Scenario::load(&scenarios_dir().join(format!("thesis-{name}.toml"))).unwrap();
        s.camera.flying_pixel_share = flying;
        let r = s.render();
        let a = analyze(&r.cloud, &params, &everywhere()).unwrap();
        grade(
            &format!("thesis-{name}, flying pixels {flying:?}"),
            &s.camera,
            &r,
            &a.obstacles,
            &mut errors,
        );
    }
    errors.report("thesis scenarios");
}

#[test]
fn random_scenes_are_measured_accurately() {
    let params = planner_api::Checked::<ExoParams>::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let mut errors = Errors::default();
    for scene in 0..50 {
        let camera = CameraSpec {
            preset: Preset::D455,
            height_m: rng.random_range(0.9..1.1),
            pitch_deg: rng.random_range(45.0..65.0),
            seed: scene,
            // Every other scene with flying pixels.
            flying_pixel_share: FLYING_PIXEL_SHARES[scene as usize % 2],
            ..CameraSpec::default()
        };
        // Boxes fully in view: ahead of the nearest visible floor, apart from each other.
        let near_view = camera.height_m / (camera.pitch_deg + 29.0).to_radians().tan();
        let mut boxes: Vec<SceneBox> = Vec::new();
        for _ in 0..rng.random_range(1..=3) {
            let b = SceneBox {
                center_x_m: rng.random_range(-0.35..0.35),
                near_y_m: rng.random_range((0.1f64).max(near_view + 0.05)..1.2),
                length_m: rng.random_range(0.06..0.25),
                width_m: rng.random_range(0.06..0.25),
                height_m: rng.random_range(0.03..0.20),
                yaw_deg: 0.0,
            };
            let clear = boxes.iter().all(|o| {
                (o.center_x_m - b.center_x_m).abs() > (o.width_m + b.width_m) / 2.0 + 0.08
                    || (o.near_y_m - b.near_y_m).abs() > o.length_m.max(b.length_m) + 0.08
            });
            if clear {
                boxes.push(b);
            }
        }
        let r = render(&camera, &boxes);
        let a = analyze(&r.cloud, &params, &everywhere()).unwrap();
        grade(&format!("scene {scene}"), &camera, &r, &a.obstacles, &mut errors);
    }
    errors.report("50 random scenes");
}

/// Two boxes side by side on the right track, `gap_m` apart along y.
fn pair(gap_m: f64) -> [SceneBox; 2] {
    let first = SceneBox {
        center_x_m: 0.15,
        near_y_m: 0.45,
        length_m: 0.12,
        width_m: 0.15,
        height_m: 0.10,
        yaw_deg: 0.0,
    };
    let second = SceneBox {
        near_y_m: first.near_y_m + first.length_m + gap_m,
        height_m: 0.16,
        ..first
    };
    [first, second]
}

#[test]
fn boxes_farther_apart_than_the_reach_are_two_obstacles() {
    // The clustering joins voxels within 2 cells (5 cm) per axis; 9 cm leaves a voxel
    // column of floor between them wherever the voxel boundaries fall.
    for flying_pixel_share in FLYING_PIXEL_SHARES {
        let camera = CameraSpec {
            flying_pixel_share,
            ..CameraSpec::default()
        };
        let r = render(&camera, &pair(0.09));
        let a = analyze(
            &r.cloud,
            &planner_api::Checked::<ExoParams>::default(),
            &everywhere(),
        )
        .unwrap();
        let mut errors = Errors::default();
        grade("9 cm apart", &camera, &r, &a.obstacles, &mut errors);
        errors.report(&format!(
            "two boxes 9 cm apart, flying pixels {flying_pixel_share:?}"
        ));
    }
}

#[test]
fn boxes_closer_than_the_reach_are_one_obstacle_covering_both() {
    // 2 cm apart: one cluster, spanning both footprints, as tall as the taller box (the
    // step must clear both; a foot does not fit in the gap).
    for flying_pixel_share in FLYING_PIXEL_SHARES {
        let camera = CameraSpec {
            flying_pixel_share,
            ..CameraSpec::default()
        };
        let r = render(&camera, &pair(0.02));
        let a = analyze(
            &r.cloud,
            &planner_api::Checked::<ExoParams>::default(),
            &everywhere(),
        )
        .unwrap();
        assert_eq!(a.obstacles.len(), 1, "{:?}", a.obstacles);
        let o = &a.obstacles[0];
        let (near, far) = (&r.boxes[0], &r.boxes[1]);
        let merged = Truth {
            distance_m: near.distance_m,
            length_m: far.distance_m + far.length_m - near.distance_m,
            width_m: near.width_m,
            height_m: far.height_m,
            x_range_m: near.x_range_m,
        };
        let points = r.box_points.iter().sum();
        let what = format!("2 cm apart, flying pixels {flying_pixel_share:?}");
        Errors::default().check(&what, &merged, o, sensor(&camera).bound(&merged, points));
    }
}
