use super::*;
use proptest::prelude::{ProptestConfig, prop_assert, proptest};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn plane_cloud(normal: Vector3<f64>, d: f64, n: usize, outliers: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let nn = normal.normalize();
    let u = nn
        .cross(&if nn.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let v = nn.cross(&u);
    let mut pts: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let p = u * rng.random_range(-2.0..2.0) + v * rng.random_range(-2.0..2.0) - nn * d
                + nn * rng.random_range(-0.005..0.005);
            [p.x, p.y, p.z]
        })
        .collect();
    pts.extend((0..outliers).map(|_| {
        let p = u * rng.random_range(-1.0..1.0) + nn * (rng.random_range(0.05..0.5) - d);
        [p.x, p.y, p.z]
    }));
    pts
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn recovers_a_known_plane(nx in -0.5f64..0.5, nz in -1.0f64..-0.3, d in 0.5f64..2.0, seed in 0u64..1000) {
        let normal = Vector3::new(nx, -1.0, nz).normalize();
        let pts = plane_cloud(normal, d, 2000, 300, seed);
        let g = fit_ground(&pts, &GroundSettings { seed, ..Default::default() }).unwrap();
        let angle = g.normal.dot(&normal).abs().min(1.0).acos().to_degrees();
        prop_assert!(angle < 0.5, "angle {}", angle);
        prop_assert!((g.offset_m - d).abs() < 0.005);
        prop_assert!(g.inliers.len() >= 1990 && g.inliers.len() <= 2000);
    }
}

#[test]
fn too_few_points_and_no_plane_are_errors() {
    assert!(matches!(
        fit_ground(&[[0.0; 3]; 2], &GroundSettings::default()),
        Err(PerceptionError::TooFewPoints { .. })
    ));
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // Uniform in a 2 m cube: a 4 cm slab holds ~2 % of it, below the 5 % floor share.
    let blob: Vec<[f64; 3]> = (0..2000)
        .map(|_| [0, 1, 2].map(|_| 2.0 * rng.random::<f64>()))
        .collect();
    assert!(matches!(
        fit_ground(&blob, &GroundSettings::default()),
        Err(PerceptionError::NoPlane { .. })
    ));
}

#[test]
fn the_prior_rejects_a_dominant_wall() {
    // A wall (normal x) with more points than the floor (normal y).
    let mut pts = plane_cloud(Vector3::x(), 1.0, 3000, 0, 1);
    pts.extend(plane_cloud(Vector3::y(), 1.0, 2000, 0, 2));
    let s = GroundSettings {
        expected_normal: Some([0.0, 1.0, 0.0]),
        min_inlier_fraction: 0.3,
        ..Default::default()
    };
    let g = fit_ground(&pts, &s).unwrap();
    assert!(g.normal.y.abs() > 0.999, "{:?}", g.normal);
}
