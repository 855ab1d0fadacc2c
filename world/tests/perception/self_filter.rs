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

/// The points a test of every point against every solid removes: within the margin of a
/// solid, or behind one along the ray from the camera.
fn removed_by_every_test(
    cloud: &perception::PointCloud,
    mount: &Mount,
    solids: &[Capsule],
    margin_m: f64,
) -> Vec<bool> {
    let origin = Vector3::new(0.0, 0.0, mount.height_m);
    cloud
        .points
        .iter()
        .map(|p| {
            let ray =
                mount.robot_from_optical * Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            solids.iter().any(|c| {
                let c = Capsule {
                    radius_m: c.radius_m + margin_m,
                    ..*c
                };
                c.distance(&(ray + origin)) <= 0.0 || c.hit(&origin, &ray).is_some_and(|s| s <= 1.0)
            })
        })
        .collect()
}

/// The filter's culling (the bins of the image plane, spanning the previous frame's
/// points, and the solids' cones) removes exactly what testing every point against every
/// solid removes — also when a frame reaches beyond the one before, whose points spanned
/// only a narrow strip of the view.
#[test]
fn the_culling_removes_what_testing_every_point_removes() {
    let camera = CameraSpec::default();
    let mount = Mount {
        robot_from_optical: camera.robot_from_optical(),
        height_m: camera.height_m,
    };
    let boxes = [SceneBox {
        center_x_m: 0.3,
        near_y_m: 0.5,
        width_m: 0.2,
        length_m: 0.2,
        height_m: 0.1,
        yaw_deg: 0.0,
    }];
    let full = render_with(&camera, &boxes, &[], &legs()).cloud;
    // A strip around the optical axis first: the next frame's bins span only it.
    let strip = perception::PointCloud::new(
        full.points
            .iter()
            .copied()
            .filter(|p| (p[0] / p[2]).abs() < 0.05 && (p[1] / p[2]).abs() < 0.05)
            .collect(),
    );
    let (mut kept, mut removed, mut scratch) = (
        perception::PointCloud::default(),
        Removed::default(),
        SelfFilterScratch::default(),
    );
    for cloud in [&strip, &full, &full] {
        remove_solids_into(
            cloud,
            (&mount, &legs(), 0.03),
            &mut scratch,
            &mut kept,
            &mut removed,
        );
        let every = removed_by_every_test(cloud, &mount, &legs(), 0.03);
        let expected: Vec<[f32; 3]> = cloud
            .points
            .iter()
            .zip(&every)
            .filter(|(_, r)| !**r)
            .map(|(p, _)| *p)
            .collect();
        assert_eq!(removed.points, every.iter().filter(|r| **r).count());
        assert!(
            kept.points == expected,
            "{} kept, {} expected",
            kept.len(),
            expected.len()
        );
    }
    // The legs are in view and removed; most of the frame is kept.
    assert!(
        removed.points > full.len() / 20 && kept.len() > full.len() / 2,
        "{} of {}",
        removed.points,
        full.len()
    );
}
