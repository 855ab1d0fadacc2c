//! Accuracy of obstacle measurement on rendered scenes against their ground truth:
//! the six thesis scenarios and seeded random scenes.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use perception::synth::{BoxTruth, CameraSpec, Preset, SceneBox, render};
use perception::{Obstacle, PerceptionSettings, Scenario, analyze};
use planner_api::ExoParams;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn scenarios_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

/// The detected obstacle that best matches a true box (overlap in x and y).
fn matching<'a>(truth: &BoxTruth, found: &'a [Obstacle]) -> Option<&'a Obstacle> {
    found.iter().min_by(|a, b| {
        let score = |o: &Obstacle| {
            (o.distance_m - truth.distance_m).abs()
                + ((o.x_range_m.0 + o.x_range_m.1) - (truth.x_range_m.0 + truth.x_range_m.1)).abs()
        };
        score(a).total_cmp(&score(b))
    })
}

#[derive(Default)]
struct Errors {
    distance: Vec<f64>,
    length: Vec<f64>,
    height: Vec<f64>,
    width: Vec<f64>,
}

impl Errors {
    fn add(&mut self, t: &BoxTruth, o: &Obstacle) {
        self.distance.push((o.distance_m - t.distance_m).abs());
        self.length.push((o.length_m - t.length_m).abs());
        self.height.push((o.height_m - t.height_m).abs());
        self.width.push((o.width_m - t.width_m).abs());
    }

    fn report(&self, what: &str) {
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64 * 100.0;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max) * 100.0;
        println!(
            "{what}: {} boxes; mean/max abs error (cm): distance {:.2}/{:.2}, length {:.2}/{:.2}, height {:.2}/{:.2}, width {:.2}/{:.2}",
            self.distance.len(),
            mean(&self.distance),
            max(&self.distance),
            mean(&self.length),
            max(&self.length),
            mean(&self.height),
            max(&self.height),
            mean(&self.width),
            max(&self.width)
        );
        assert!(mean(&self.distance) <= 0.5, "{what}: distance MAE");
        assert!(mean(&self.height) <= 0.5, "{what}: height MAE");
        assert!(mean(&self.length) <= 1.0, "{what}: length MAE");
        for v in [&self.distance, &self.length, &self.height] {
            assert!(max(v) <= 2.0, "{what}: an error above 2 cm");
        }
    }
}

#[test]
fn thesis_scenarios_are_measured_accurately() {
    let params = ExoParams::default();
    let mut errors = Errors::default();
    for name in ["a", "b", "c", "d", "e", "f"] {
        let s = Scenario::load(&scenarios_dir().join(format!("thesis-{name}.toml"))).unwrap();
        let r = s.render();
        let a = analyze(&r.cloud, &params, &PerceptionSettings::default()).unwrap();
        let found: Vec<(f64, f64, f64)> = a
            .obstacles
            .iter()
            .map(|o| (o.distance_m, o.length_m, o.height_m))
            .collect();
        assert_eq!(
            a.obstacles.len(),
            s.boxes.len(),
            "thesis-{name}: found (distance, length, height) {found:.3?}"
        );
        for t in &r.boxes {
            let o = matching(t, &a.obstacles).unwrap();
            println!(
                "thesis-{name}: truth d {:.3} l {:.3} h {:.3} | found d {:.3} l {:.3} h {:.3}",
                t.distance_m, t.length_m, t.height_m, o.distance_m, o.length_m, o.height_m
            );
            errors.add(t, o);
        }
    }
    errors.report("thesis scenarios");
}

#[test]
fn random_scenes_are_measured_accurately() {
    let params = ExoParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let mut errors = Errors::default();
    for scene in 0..50 {
        let camera = CameraSpec {
            preset: Preset::D455,
            height_m: rng.random_range(0.9..1.1),
            pitch_deg: rng.random_range(45.0..65.0),
            seed: scene,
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
        let a = analyze(&r.cloud, &params, &PerceptionSettings::default()).unwrap();
        for t in &r.boxes {
            let o = matching(t, &a.obstacles).unwrap_or_else(|| panic!("scene {scene}: box {t:?} not found"));
            errors.add(t, o);
        }
    }
    errors.report("50 random scenes");
}
