//! The self-filter: the walker's legs in view (a swing leg reaching forward, the support
//! leg under the pelvis) become obstacles unless removed; with the filter nothing is
//! reported where only a leg is, and a real box beside the legs is still found.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use nalgebra::Vector3;
use perception::Capsule;
use perception::self_filter::{Mount, Removed, SelfFilterScratch, remove_solids, remove_solids_into};
use perception::{PerceptionSettings, analyze};
use planner_api::ExoParams;
use world::synth::{CameraSpec, SceneBox, render_with};

fn capsule(a: [f64; 3], b: [f64; 3], radius_m: f64) -> Capsule {
    Capsule {
        a: Vector3::from(a),
        b: Vector3::from(b),
        radius_m,
    }
}

/// Both legs, robot frame: the right swinging forward mid-step, its foot 15 cm up; the
/// left standing under the pelvis.
fn legs() -> Vec<Capsule> {
    let (l, r) = (-0.1, 0.1);
    vec![
        capsule([r, 0.0, 0.75], [r, 0.3, 0.42], 0.07),
        capsule([r, 0.3, 0.42], [r, 0.35, 0.19], 0.05),
        capsule([r, 0.35, 0.19], [r, 0.6, 0.19], 0.035),
        capsule([l, 0.0, 0.75], [l, -0.05, 0.38], 0.07),
        capsule([l, -0.05, 0.38], [l, -0.1, 0.035], 0.05),
        capsule([l, -0.1, 0.035], [l, 0.15, 0.035], 0.035),
    ]
}

#[test]
fn legs_are_no_obstacle_once_filtered_and_a_box_beside_them_is_kept() {
    let params = planner_api::Checked::<ExoParams>::default();
    let settings = planner_api::Checked::<PerceptionSettings>::default();
    for pitch_deg in [45.0, 60.0] {
        let camera = CameraSpec {
            pitch_deg,
            ..CameraSpec::default()
        };
        let b = SceneBox {
            center_x_m: -0.1,
            near_y_m: 0.8,
            length_m: 0.15,
            width_m: 0.15,
            height_m: 0.1,
            yaw_deg: 0.0,
        };
        let r = render_with(&camera, &[b], &[], &legs());
        assert!(
            r.solid_points > 1000,
            "{pitch_deg}°: {} leg points in view",
            r.solid_points
        );
        let on_a_leg =
            |a: &perception::FootholdAnalysis| a.obstacles.iter().filter(|o| o.distance_m < 0.75).count();
        // Unfiltered, the legs are obstacles.
        let raw = analyze(&r.cloud, &params, &settings).unwrap();
        assert!(
            on_a_leg(&raw) > 0,
            "{pitch_deg}°: the legs made no obstacle: the test sees nothing"
        );
        let mount = Mount {
            robot_from_optical: camera.robot_from_optical(),
            height_m: camera.height_m,
        };
        let (cloud, removed) = remove_solids(&r.cloud, &mount, &legs(), 0.03);
        assert!(
            removed.points >= r.solid_points,
            "{pitch_deg}°: {} removed",
            removed.points
        );
        assert!(!removed.shadow.is_empty());
        let a = analyze(&cloud, &params, &settings).unwrap();
        assert_eq!(on_a_leg(&a), 0, "{pitch_deg}°: {:?}", a.obstacles);
        let found = a
            .obstacles
            .iter()
            .find(|o| (o.distance_m - 0.8).abs() < 0.03)
            .unwrap_or_else(|| panic!("{pitch_deg}°: the box is lost: {:?}", a.obstacles));
        assert!((found.height_m - 0.1).abs() < 0.01, "{found:?}");
    }
}

/// Filtered into kept buffers, frame after frame (two views, then no legs at all), each
/// frame gives exactly what a fresh filter gives: nothing of the frame before is left.
#[test]
fn kept_buffers_filter_each_frame_as_fresh_ones() {
    let (mut kept, mut removed, mut scratch) = (
        perception::PointCloud::new(vec![[9.0; 3]; 7]),
        Removed {
            points: 5,
            shadow: vec![[1.0, 2.0]; 3],
        },
        SelfFilterScratch::default(),
    );
    let none: Vec<Capsule> = Vec::new();
    for (pitch_deg, solids) in [(45.0, legs()), (60.0, legs()), (60.0, none)] {
        let camera = CameraSpec {
            pitch_deg,
            ..CameraSpec::default()
        };
        let mut cloud = render_with(&camera, &[], &[], &legs()).cloud;
        cloud.invalid = pitch_deg as usize;
        let mount = Mount {
            robot_from_optical: camera.robot_from_optical(),
            height_m: camera.height_m,
        };
        let (fresh, fresh_removed) = remove_solids(&cloud, &mount, &solids, 0.03);
        remove_solids_into(
            &cloud,
            (&mount, &solids, 0.03),
            &mut scratch,
            &mut kept,
            &mut removed,
        );
        assert_eq!(kept, fresh, "{pitch_deg}°, {} solids", solids.len());
        assert_eq!(
            (removed.points, &removed.shadow),
            (fresh_removed.points, &fresh_removed.shadow)
        );
        assert_eq!(kept.len() + removed.points, cloud.len());
    }
}
