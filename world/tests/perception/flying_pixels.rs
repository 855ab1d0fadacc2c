//! Flying pixels seen at grazing angles: a low, nearly level camera (and the usual mounts)
//! looking at low boxes 0.8–2.5 m ahead, flying pixels at half the edge pixels (the D455
//! preset). Behind such a box the trail between its top edge and the floor is up to 70 cm
//! long; the density test removes it without losing the box, whose top the camera also
//! sees at a grazing angle. Each scene holds one box and must give one obstacle, holding
//! at least half the box's length and height.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use crate::common::{Errors, Sensor, Truth};
use perception::{PerceptionSettings, analyze};
use planner_api::ExoParams;
use world::synth::{CameraSpec, SceneBox, render};

#[test]
fn trails_behind_low_boxes_at_grazing_angles_are_removed_and_the_boxes_kept() {
    let params = planner_api::Checked::<ExoParams>::default();
    let settings = planner_api::Checked::<PerceptionSettings>::default();
    let mut errors = Errors::default();
    let mut flying = 0;
    for (height_m, pitch_deg) in [(0.5, 10.0), (0.5, 20.0), (1.0, 30.0), (1.0, 45.0)] {
        for (box_height_m, near_y_m) in [(0.03, 0.8), (0.03, 1.5), (0.05, 2.0), (0.10, 2.5)] {
            let camera = CameraSpec {
                height_m,
                pitch_deg,
                ..CameraSpec::default()
            };
            let b = SceneBox {
                center_x_m: 0.15,
                near_y_m,
                length_m: 0.05,
                width_m: 0.3,
                height_m: box_height_m,
                yaw_deg: 0.0,
            };
            let r = render(&camera, &[b]);
            flying += r.flying_points;
            let a = analyze(&r.cloud, &params, &settings).unwrap();
            let t = r.boxes[0];
            let what = format!("camera {height_m} m at {pitch_deg}°, box {box_height_m} m at {near_y_m} m");
            // One box in the scene, one obstacle: no piece of a trail anywhere becomes one.
            let near: Vec<_> = a.obstacles.iter().collect();
            assert_eq!(near.len(), 1, "{what}: {:?}", a.obstacles);
            // The box itself, not a sliver of it: where the sensor's bound exceeds the box
            // at a grazing view, a detection must still hold most of its length and height.
            assert!(
                near[0].length_m >= t.length_m / 2.0 && near[0].height_m >= t.height_m / 2.0,
                "{what}: the box is {:.3} m long and {:.3} m high, the obstacle {:.3} m and {:.3} m",
                t.length_m,
                t.height_m,
                near[0].length_m,
                near[0].height_m
            );
            let k = camera.preset.intrinsics();
            let sensor = Sensor {
                height_m,
                focal_px: k.fx.min(k.fy),
                noise_k_per_m: 1e-3,
                quantum_m: 1e-3,
                flying_trail_m: settings.leaf_m,
            };
            let truth = Truth {
                distance_m: t.distance_m,
                length_m: t.length_m,
                width_m: t.width_m,
                height_m: t.height_m,
                x_range_m: t.x_range_m,
            };
            errors.check(&what, &truth, near[0], sensor.bound(&truth, r.box_points[0]));
        }
    }
    // The model made flying pixels for the test to remove.
    assert!(flying > 16 * 300, "{flying} flying pixels");
    errors.report("16 grazing views");
}
