//! The thesis as a test (§3.2, tables 3.1–3.6): on each experiment's scene, rendered
//! with the table's real measures, the perceived obstacles are within the thesis's own
//! error bound of those measures, and the footholds lie where the thesis's geometry
//! (eq. 2.10, the window of alg. 9) puts them.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::PathBuf;

use perception::{PerceptionSettings, Verdict, analyze};
use planner_api::ExoParams;
use world::Scenario;

/// One table: real (distance, length, height) per obstacle on the swing track (m), the
/// thesis's estimates of them, whether the foot lands beyond each (or before it), and the
/// thesis's swing foot centroid (m).
struct Table {
    name: &'static str,
    real: &'static [(f64, f64, f64)],
    beyond: &'static [bool],
    estimated: &'static [(f64, f64, f64)],
    thesis_centroid_m: f64,
}

const TABLES: [Table; 6] = [
    Table {
        name: "a",
        real: &[(0.15, 0.17, 0.17)],
        beyond: &[true],
        estimated: &[(0.1557, 0.1732, 0.1723)],
        thesis_centroid_m: 0.625,
    },
    Table {
        name: "b",
        real: &[(0.15, 0.17, 0.17)],
        beyond: &[true],
        estimated: &[(0.153, 0.1744, 0.1716)],
        thesis_centroid_m: 0.635,
    },
    Table {
        name: "c",
        real: &[(0.55, 0.17, 0.17)],
        beyond: &[false],
        estimated: &[(0.552, 0.1713, 0.1748)],
        thesis_centroid_m: 0.275,
    },
    Table {
        name: "d",
        real: &[(0.075, 0.17, 0.05)],
        beyond: &[true],
        estimated: &[(0.0766, 0.1709, 0.0388)],
        thesis_centroid_m: 0.515,
    },
    Table {
        name: "e",
        real: &[(0.12, 0.10, 0.10), (0.79, 0.17, 0.17)],
        beyond: &[true, false],
        estimated: &[(0.1216, 0.1033, 0.0987), (0.796, 0.172, 0.1772)],
        thesis_centroid_m: 0.515,
    },
    Table {
        name: "f",
        real: &[(0.325, 0.10, 0.10)],
        beyond: &[true],
        estimated: &[(0.3271, 0.1062, 0.1022)],
        thesis_centroid_m: 0.625,
    },
];

/// The thesis's accuracy claims (§3.3): a mean absolute error of 0.43 cm over the
/// tables, the worst single error 1.12 cm (the height in (d)).
const THESIS_MEAN_ERROR_M: f64 = 0.0043;
const THESIS_WORST_ERROR_M: f64 = 0.0112;

fn analysed(name: &str) -> (Scenario, perception::FootholdAnalysis) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/thesis-{name}.toml"));
    let mut s = Scenario::load(&path).unwrap();
    // The thesis's error bound is its camera's: the scenes are rendered without the
    // preset's flying pixels, which may add up to a voxel leaf to a length
    // (`synthetic_accuracy` checks both).
    s.camera.flying_pixel_share = Some(0.0);
    let a = analyze(
        &s.render().cloud,
        &planner_api::Checked::<ExoParams>::default(),
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap();
    (s, a)
}

#[test]
fn perceived_obstacles_are_within_the_thesis_error_bound_of_the_tables() {
    let mut errors = Vec::new();
    for t in &TABLES {
        let (_, a) = analysed(t.name);
        let on_track: Vec<_> = a
            .obstacles
            .iter()
            .filter(|o| o.tracks.contains(&planner_api::kinematics::Side::Right))
            .collect();
        assert_eq!(
            on_track.len(),
            t.real.len(),
            "({}): obstacles on the swing track",
            t.name
        );
        for ((real, est), o) in t.real.iter().zip(t.estimated).zip(&on_track) {
            let ours = (o.distance_m, o.length_m, o.height_m);
            println!(
                "({}): real {real:?}, thesis {est:?}, ours ({:.4}, {:.4}, {:.4})",
                t.name, ours.0, ours.1, ours.2
            );
            for (what, r, e) in [
                ("distance", real.0, ours.0),
                ("length", real.1, ours.1),
                ("height", real.2, ours.2),
            ] {
                let err = (e - r).abs();
                assert!(
                    err <= THESIS_WORST_ERROR_M,
                    "({}): {what} {e:.4} m is {:.2} cm from the table's {r}, beyond the thesis's worst 1.12 cm",
                    t.name,
                    err * 100.0
                );
                errors.push(err);
            }
        }
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    println!(
        "mean abs error {:.3} cm over {} measures (thesis: 0.43 cm)",
        mean * 100.0,
        errors.len()
    );
    assert!(
        mean <= THESIS_MEAN_ERROR_M,
        "mean error {mean} m above the thesis's 0.43 cm"
    );
}

/// The foot centroids eq. 2.10 admits on the swing track for the table's real measures:
/// each obstacle keeps `h + safeDist − foot/2` from the foot's nearer edge (per obstacle,
/// the thesis's own proposed fix, DESIGN.md), and the window of alg. 9 keeps the centroid
/// in `[foot/2, maxStep − foot/2]`.
fn admissible(t: &Table, p: &planner_api::Checked<ExoParams>) -> Option<(f64, f64)> {
    let half = p.foot_length_m / 2.0;
    let (mut lo, mut hi) = (half, p.max_step_length_m - half);
    for (&(d, l, h), &beyond) in t.real.iter().zip(t.beyond) {
        let keep = (h + p.safe_dist_m - half).max(0.0);
        if beyond {
            lo = lo.max(d + l + keep + half);
        } else {
            hi = hi.min(d - keep - half);
        }
    }
    (lo <= hi + 1e-9).then_some((lo, hi))
}

/// Where ours and the thesis's footholds differ, and why:
/// - (a), (b), (d), (e): the score (alg. 7) weighs a Gaussian centred at maxStep/2, and
///   the thesis gives no maxStep (DESIGN.md: 0.75 m), so inside the admissible band the
///   chosen centroid is not the thesis's; the band itself is eq. 2.10's.
/// - (b): the thesis's 63.5 cm lies beyond the window's end at 62.5 cm; it needs a
///   maxStep of at least 0.76 m.
/// - (f): the band is the single centroid 62.5 cm for the real measures; any
///   overestimate closes it. Ours measures the box 1.8 mm taller and finds no window; the
///   thesis, with its 10.22 cm, placed the foot at 62.5 cm all the same, 1 cm inside its
///   own eq. 2.10.
#[test]
fn footholds_lie_where_the_thesis_geometry_puts_them() {
    let p = planner_api::Checked::<ExoParams>::default();
    for t in &TABLES {
        let (_, a) = analysed(t.name);
        let track = &a.tracks[1];
        let band = admissible(t, &p);
        println!(
            "({}): admissible centroids {band:?}, ours {:?} ({:?}), the thesis's {}",
            t.name, track.foothold_y_m, track.verdict, t.thesis_centroid_m
        );
        match (band, track.foothold_y_m) {
            // Inside the band of the real measures, with no allowance: outside it the foot
            // would be nearer an obstacle than eq. 2.10 allows.
            (Some((lo, hi)), Some(y)) => assert!(
                y >= lo - 1e-9 && y <= hi + 1e-9,
                "({}): foothold {y} outside [{lo}, {hi}]",
                t.name
            ),
            // A band narrower than the measurement bound may close once the measures
            // carry their (conservative) error: then no window is the safe answer.
            (Some((lo, hi)), None) => assert!(
                hi - lo < THESIS_WORST_ERROR_M && track.verdict == Verdict::NoValidWindow,
                "({}): no foothold although [{lo}, {hi}] admits one ({:?})",
                t.name,
                track.verdict
            ),
            (None, y) => assert!(
                y.is_none(),
                "({}): a foothold {y:?} where none is admissible",
                t.name
            ),
        }
    }
}
