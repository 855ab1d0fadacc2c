//! The synthetic camera against closed-form ray–plane and ray–box results, worked out by
//! hand for a camera pitched by p at height H (optical ray (a, b, 1) for pixel (u, v),
//! a = (u − cx)/fx, b = (v − cy)/fy):
//!
//! - robot-frame direction: (a, cos p − b·sin p, −sin p − b·cos p);
//! - the floor (z = 0) at optical depth s = H / (sin p + b·cos p), so the point is
//!   (a·s, b·s, s) in the optical frame;
//! - a box top z = h at s = (H − h) / (sin p + b·cos p); a box's near face y = y0 at
//!   s = y0 / (cos p − b·sin p).

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use world::synth::{CameraSpec, Noise, Preset, SceneBox, render};

fn camera() -> CameraSpec {
    CameraSpec {
        preset: Preset::D455Small,
        height_m: 1.0,
        pitch_deg: 60.0,
        noise: Noise::None,
        ..CameraSpec::default()
    }
}

/// Optical depth of pixel (u, v) by the closed forms, for one box (or none).
fn analytic_depth(c: &CameraSpec, b: Option<&SceneBox>, u: usize, v: usize) -> f64 {
    let k = c.preset.intrinsics();
    let (ra, rb) = ((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy);
    let p = c.pitch_deg.to_radians();
    let down = p.sin() + rb * p.cos();
    let forward = p.cos() - rb * p.sin();
    let floor = c.height_m / down;
    let Some(b) = b else { return floor };
    let (x0, x1) = (b.center_x_m - b.width_m / 2.0, b.center_x_m + b.width_m / 2.0);
    let (y0, y1) = (b.near_y_m, b.near_y_m + b.length_m);
    let inside = |s: f64| {
        let (x, y, z) = (ra * s, forward * s, c.height_m - down * s);
        (x0..=x1).contains(&x) && (y0..=y1).contains(&y) && (-1e-9..=b.height_m + 1e-9).contains(&z)
    };
    let top = (c.height_m - b.height_m) / down;
    let front = y0 / forward;
    // Sides x = x0 or x1 at s = x/a.
    let sides = [x0, x1].map(|x| if ra.abs() > 1e-12 { x / ra } else { f64::INFINITY });
    [top, front, sides[0], sides[1]]
        .into_iter()
        .filter(|&s| s > 0.0 && (inside(s + 1e-12) || inside(s - 1e-12)))
        .fold(floor, f64::min)
}

#[test]
fn the_floor_is_where_the_closed_form_puts_it() {
    let c = camera();
    let k = c.preset.intrinsics();
    let r = render(&c, &[]);
    // Every ray of a camera pitched 60° with a 58° vertical field meets the floor within
    // range: the cloud is the full raster, row by row.
    assert_eq!(r.cloud.len(), k.width * k.height);
    let mut worst = 0.0f64;
    for (i, p) in r.cloud.points.iter().enumerate() {
        let (u, v) = (i % k.width, i / k.width);
        let s = analytic_depth(&c, None, u, v);
        let want = [(u as f64 - k.cx) / k.fx * s, (v as f64 - k.cy) / k.fy * s, s];
        for j in 0..3 {
            worst = worst.max((f64::from(p[j]) - want[j]).abs());
        }
    }
    assert!(worst < 1e-5, "worst difference {worst} m (f32 storage: ~1e-7 m)");
    // The plane it reports: the up axis seen from the optical frame, (0, −cos p, −sin p),
    // at the camera height.
    let (n, d) = r.floor_optical;
    let p = c.pitch_deg.to_radians();
    assert!(
        (n[1] + p.cos()).abs() < 1e-12 && (n[2] + p.sin()).abs() < 1e-12 && n[0].abs() < 1e-12,
        "{n:?}"
    );
    assert_eq!(d, c.height_m);
}

#[test]
fn a_box_is_hit_where_the_closed_forms_put_it() {
    let c = camera();
    let k = c.preset.intrinsics();
    let b = SceneBox {
        center_x_m: 0.12,
        near_y_m: 0.70,
        length_m: 0.20,
        width_m: 0.15,
        height_m: 0.17,
        yaw_deg: 0.0,
    };
    let r = render(&c, &[b]);
    assert_eq!(r.cloud.len(), k.width * k.height);
    let mut on_box = 0usize;
    for (i, p) in r.cloud.points.iter().enumerate() {
        let (u, v) = (i % k.width, i / k.width);
        let s = analytic_depth(&c, Some(&b), u, v);
        assert!(
            (f64::from(p[2]) - s).abs() < 1e-5,
            "pixel ({u}, {v}): depth {} against {s}",
            p[2]
        );
        if s < analytic_depth(&c, None, u, v) - 1e-9 {
            on_box += 1;
        }
    }
    assert!(on_box > 500, "the box covers {on_box} pixels");
    assert_eq!(r.box_points, vec![on_box], "the render's count of box points");
    let t = r.boxes[0];
    let measures = [t.distance_m, t.length_m, t.width_m, t.height_m];
    for (got, want) in measures.iter().zip([0.70, 0.20, 0.15, 0.17]) {
        assert!((got - want).abs() < 1e-12, "truth {t:?}");
    }
}

#[test]
fn a_yawed_box_reports_its_rotated_footprint() {
    let b = SceneBox {
        center_x_m: 0.0,
        near_y_m: 0.5,
        length_m: 0.3,
        width_m: 0.1,
        height_m: 0.1,
        yaw_deg: 90.0,
    };
    let t = b.truth();
    // A quarter turn about the box's centre (0, 0.65) swaps length and width.
    assert!(
        (t.length_m - 0.1).abs() < 1e-12 && (t.width_m - 0.3).abs() < 1e-12,
        "{t:?}"
    );
    assert!((t.distance_m - 0.6).abs() < 1e-12, "{t:?}");
    let t45 = SceneBox { yaw_deg: 45.0, ..b }.truth();
    let diag = (0.3 + 0.1) / 2f64.sqrt();
    assert!(
        (t45.length_m - diag).abs() < 1e-12 && (t45.width_m - diag).abs() < 1e-12,
        "{t45:?}"
    );
}

#[test]
fn the_noise_has_the_models_spread() {
    // σ(z) = 1e-3·z² on the floor, measured on the central rows against the closed form.
    let c = CameraSpec {
        noise: Noise::D455,
        seed: 7,
        ..camera()
    };
    let k = c.preset.intrinsics();
    let exact = render(
        &CameraSpec {
            noise: Noise::None,
            ..c
        },
        &[],
    );
    let noisy = render(&c, &[]);
    // 5 % of the pixels are dropped.
    let dropped = 1.0 - noisy.cloud.len() as f64 / exact.cloud.len() as f64;
    assert!((dropped - 0.05).abs() < 0.005, "dropped {dropped}");
    // Normalised residuals (depth − closed form)/σ over all points: unit variance. Points
    // are matched to pixels through their ray (x/z, y/z).
    let mut sum2 = 0.0;
    for p in &noisy.cloud.points {
        let (z, a, b) = (f64::from(p[2]), f64::from(p[0] / p[2]), f64::from(p[1] / p[2]));
        let (u, v) = (
            (a * k.fx + k.cx).round() as usize,
            (b * k.fy + k.cy).round() as usize,
        );
        let s = analytic_depth(&c, None, u, v);
        sum2 += ((z - s) / (1e-3 * s * s)).powi(2);
    }
    let var = sum2 / noisy.cloud.len() as f64;
    // With 1 mm quantisation the variance rises by (1 mm)²/12/σ² ≈ 0.03 at σ ≈ 1.7 mm.
    assert!((0.9..1.15).contains(&var), "normalised variance {var}");
}
