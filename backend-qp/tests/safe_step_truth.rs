//! The gated steps judged against the truth, not against the checkers the gates used: on
//! each of the thesis's experiments, the step `plan_safe_step` returns with the `qp`
//! backend is recomputed here from its published samples — every joint's rate by finite
//! differences between consecutive samples, every angle against the shared joint ranges,
//! and the swing leg's segments (thigh, shank, sole) against the true boxes as rectangles
//! in the sagittal plane — with geometry of its own, not the referee's.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use backend_qp::{Config, QpPlanner};
use nalgebra::Vector2;
use planner_api::kinematics::Side;
use planner_api::safe_step::{StepRequest, plan_safe_step};
use planner_api::testing::thesis_experiments;
use planner_api::{Checked, DEFAULT_BIN_M, ExoParams, HeightProfile, JointLimits};

/// Distance from `p` to the segment `a`–`b`.
fn point_segment(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared().max(1e-18)).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// Whether the segments `a`–`b` and `c`–`d` cross.
fn segments_cross(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>, d: Vector2<f64>) -> bool {
    let cross = |o: Vector2<f64>, p: Vector2<f64>, q: Vector2<f64>| (p - o).perp(&(q - o));
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// Distance from the segment `a`–`b` to the box `[y0, y1] × [0, h]` (y forward, z up);
/// zero when it touches or enters it.
fn segment_box(a: Vector2<f64>, b: Vector2<f64>, (y0, y1, h): (f64, f64, f64)) -> f64 {
    let inside = |p: Vector2<f64>| p.x >= y0 && p.x <= y1 && p.y >= 0.0 && p.y <= h;
    if inside(a) || inside(b) {
        return 0.0;
    }
    let corners = [
        Vector2::new(y0, 0.0),
        Vector2::new(y1, 0.0),
        Vector2::new(y1, h),
        Vector2::new(y0, h),
    ];
    let edges = [(0, 1), (1, 2), (2, 3), (3, 0)];
    if edges
        .iter()
        .any(|&(i, j)| segments_cross(a, b, corners[i], corners[j]))
    {
        return 0.0;
    }
    let to_edges = edges.iter().flat_map(|&(i, j)| {
        [
            point_segment(a, corners[i], corners[j]),
            point_segment(b, corners[i], corners[j]),
        ]
    });
    let to_corners = corners.iter().map(|&c| point_segment(c, a, b));
    to_edges.chain(to_corners).fold(f64::INFINITY, f64::min)
}

#[test]
fn the_gated_steps_keep_their_rates_ranges_and_clearance_by_independent_measure() {
    let params = Checked::<ExoParams>::default();
    let limits = Checked::<JointLimits>::default();
    let planner = QpPlanner::new(Config::default()).unwrap();
    let none = HeightProfile::empty(DEFAULT_BIN_M).unwrap();
    for e in thesis_experiments() {
        let swing = HeightProfile::from_boxes(&e.boxes, DEFAULT_BIN_M).unwrap();
        let request = StepRequest {
            swing: Side::Right,
            support_heel_y_m: e.support_heel_y_m,
            goal_y_m: e.goal_y_m,
            swing_profile: &swing,
            support_profile: &none,
        };
        let step = plan_safe_step(&params, &limits, &planner, &request).unwrap();
        let joints = &step.kinematics().joints;
        assert!(joints.t_s.len() > 50, "({}) {} samples", e.name, joints.t_s.len());
        // Rates by finite differences: by the mean value theorem none exceeds the fastest
        // rate in between, which the limit bounds.
        let mut fastest: f64 = 0.0;
        for k in 1..joints.t_s.len() {
            let dt = joints.t_s[k] - joints.t_s[k - 1];
            assert!(dt > 0.0, "({}) samples {} and {k} at one time", e.name, k - 1);
            for (j, name) in joints.names.iter().enumerate() {
                let rate = (joints.q_rad[k][j] - joints.q_rad[k - 1][j]) / dt;
                fastest = fastest.max(rate.abs());
                assert!(
                    rate.abs() <= limits.max_rate_rad_s,
                    "({}) {name} moves at {rate:.3} rad/s between {:.3} and {:.3} s, the limit {}",
                    e.name,
                    joints.t_s[k - 1],
                    joints.t_s[k],
                    limits.max_rate_rad_s
                );
            }
        }
        assert!(
            fastest > 0.5,
            "({}) the joints hardly move: {fastest} rad/s",
            e.name
        );
        // Every angle within its joint's range.
        for (k, q) in joints.q_rad.iter().enumerate() {
            for (j, name) in joints.names.iter().enumerate() {
                let (lo, hi) = limits.range_of(name).unwrap();
                assert!(
                    (lo..=hi).contains(&q[j]),
                    "({}) {name} at {:.1}° at sample {k}, its range {:.1}°..{:.1}°",
                    e.name,
                    q[j].to_degrees(),
                    lo.to_degrees(),
                    hi.to_degrees()
                );
            }
        }
        // The swing leg's segments never touch a true box; the least distance is what the
        // gate reported, within the sampling.
        let mut least = f64::INFINITY;
        for pose in &step.kinematics().poses {
            let leg = pose.swing;
            for (a, b) in [(leg.hip, leg.knee), (leg.knee, leg.heel), (leg.heel, leg.toe)] {
                for &b3 in &e.boxes {
                    least = least.min(segment_box(a, b, b3));
                }
            }
        }
        assert!(least > 0.0, "({}) the swing leg touches a box", e.name);
        let reported = step.report().swing_leg.min_distance_m.unwrap();
        assert!(
            (least - reported).abs() < 0.01,
            "({}) the swing leg's least distance {least:.4} m, the gate's {reported:.4} m",
            e.name
        );
    }
}

/// The geometry above is right: a segment through, beside and above a box.
#[test]
fn the_distance_of_a_segment_to_a_box_is_closed_form() {
    let b = (0.0, 1.0, 0.5);
    let v = Vector2::new;
    assert_eq!(segment_box(v(-1.0, 0.25), v(2.0, 0.25), b), 0.0);
    assert_eq!(segment_box(v(0.5, 0.1), v(0.5, 0.2), b), 0.0);
    assert!((segment_box(v(-1.0, 0.8), v(2.0, 0.8), b) - 0.3).abs() < 1e-12);
    assert!((segment_box(v(1.5, 0.0), v(1.5, 2.0), b) - 0.5).abs() < 1e-12);
    assert!((segment_box(v(1.3, 0.9), v(1.3, 0.9), b) - 0.5).abs() < 1e-12);
}
