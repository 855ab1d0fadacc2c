//! The referees: the one judgement of a swing that every backend, test and study uses.
//!
//! [`judge`] checks the foot centroid path against the enlarged profile f2 (thesis eq.
//! 2.14–2.15): the minimum signed vertical clearance `z(t) − f2(y(t))` over f2's support,
//! the lowest and highest z. It evaluates the curve on its own dense time grid (1001
//! instants: 1 ms over a 1 s swing), and also at the instants the path enters and leaves
//! each run of constant f2 (found by bisection, since y(t) is monotone), so a backend
//! cannot hide a violation between its own samples, nor at an obstacle's edge.
//!
//! [`leg_clearance`] is the stricter check after IK: a leg's thigh (hip to knee), shank
//! (knee to heel) and foot sole (heel to toe) as segments, against the raw profile's bins
//! as solid columns standing on the floor. Its distance is Euclidean, negative when
//! penetrating. [`floor_clearance`] is the lowest point of a sole above the floor.

use nalgebra::Vector2;
use serde::Serialize;

use crate::kinematics::LegPose;
use crate::{HeightProfile, SwingCurve, SwingProblem};

/// Uniform samples of the dense grid of [`judge`].
pub const DENSE_SAMPLES: usize = 1001;

/// Tolerance of the referee's verdict (m): rounding, not a margin.
pub const TOLERANCE_M: f64 = 1e-9;

/// What the referee found on a swing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Clearance {
    /// Minimum of `z − f2(y)` over f2's support, `None` when the path never passes over it.
    pub min_clearance_m: Option<f64>,
    /// When that minimum occurs.
    pub worst_t_s: Option<f64>,
    /// Where that minimum occurs.
    pub worst_y_m: Option<f64>,
    /// Lowest centroid height over the swing.
    pub min_z_m: f64,
    /// Highest centroid height over the swing.
    pub peak_z_m: f64,
    /// Number of instants evaluated.
    pub instants: usize,
}

impl Clearance {
    /// Why the referee rejects the swing for `problem`, `None` when it accepts it.
    pub fn rejection(&self, problem: &SwingProblem) -> Option<String> {
        if let Some(c) = self.min_clearance_m
            && c < -TOLERANCE_M
        {
            return Some(format!(
                "the centroid passes {:.4} m below the enlarged obstacle at t = {:.4} s, y = {:.4} m",
                -c,
                self.worst_t_s.unwrap_or(f64::NAN),
                self.worst_y_m.unwrap_or(f64::NAN)
            ));
        }
        if self.peak_z_m > problem.max_step_height_m() + TOLERANCE_M {
            return Some(format!(
                "peak height {:.4} m exceeds the max step height {:.4} m",
                self.peak_z_m,
                problem.max_step_height_m()
            ));
        }
        if self.min_z_m < -TOLERANCE_M {
            return Some(format!(
                "the centroid goes {:.4} m below the floor",
                -self.min_z_m
            ));
        }
        None
    }
}

/// Judges a swing centroid path against the problem's enlarged profile.
pub fn judge(curve: &dyn SwingCurve, problem: &SwingProblem) -> Clearance {
    let f2 = problem.enlarged();
    let duration = curve.duration_s();
    let mut times: Vec<f64> = (0..DENSE_SAMPLES)
        .map(|i| duration * i as f64 / (DENSE_SAMPLES - 1) as f64)
        .collect();
    let (y0, y1) = (curve.state(0.0).y_m, curve.state(duration).y_m);
    let (lo, hi) = if y0 <= y1 { (y0, y1) } else { (y1, y0) };
    let runs = f2.runs();
    let mut edges: Vec<f64> = runs.iter().flat_map(|&(a, b, _)| [a, b]).collect();
    edges.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    for edge in edges.into_iter().filter(|e| (lo..=hi).contains(e)) {
        times.push(crossing_time(curve, edge, y0 <= y1));
    }
    let mut out = Clearance {
        min_clearance_m: None,
        worst_t_s: None,
        worst_y_m: None,
        min_z_m: f64::INFINITY,
        peak_z_m: f64::NEG_INFINITY,
        instants: times.len(),
    };
    let eps = 1e-9 * f2.bin_m();
    for t in times {
        let s = curve.state(t);
        out.min_z_m = out.min_z_m.min(s.z_m);
        out.peak_z_m = out.peak_z_m.max(s.z_m);
        // Runs as closed intervals: on an edge both neighbours apply.
        let f = runs
            .iter()
            .filter(|&&(lo, hi, _)| s.y_m >= lo - eps && s.y_m <= hi + eps)
            .map(|r| r.2)
            .reduce(f64::max);
        if let Some(f) = f {
            let c = s.z_m - f;
            if out.min_clearance_m.is_none_or(|m| c < m) {
                out.min_clearance_m = Some(c);
                out.worst_t_s = Some(t);
                out.worst_y_m = Some(s.y_m);
            }
        }
    }
    out
}

/// The instant at which a monotone y(t) reaches `y_m`, by bisection.
fn crossing_time(curve: &dyn SwingCurve, y_m: f64, increasing: bool) -> f64 {
    let (mut a, mut b) = (0.0, curve.duration_s());
    for _ in 0..60 {
        let mid = 0.5 * (a + b);
        let below = curve.state(mid).y_m < y_m;
        if below == increasing {
            a = mid;
        } else {
            b = mid;
        }
    }
    0.5 * (a + b)
}

/// Which part of a leg came closest to the obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LegPart {
    /// The foot sole, heel to toe.
    Sole,
    /// The shank, knee to heel.
    Shank,
    /// The thigh, hip to knee.
    Thigh,
}

impl LegPart {
    /// The part's name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            LegPart::Sole => "sole",
            LegPart::Shank => "shank",
            LegPart::Thigh => "thigh",
        }
    }
}

/// What the leg referee found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LegClearance {
    /// Smallest signed distance of sole and shank to the raw obstacle (m), negative when
    /// penetrating; `None` without obstacles.
    pub min_distance_m: Option<f64>,
    /// When it occurs.
    pub worst_t_s: Option<f64>,
    /// Which part.
    pub worst_part: Option<LegPart>,
}

/// Judges a leg's poses `(t_s, pose)` — thigh, shank and sole — against the raw obstacle
/// profile.
pub fn leg_clearance<'a>(
    poses: impl IntoIterator<Item = (f64, &'a LegPose)>,
    profile: &HeightProfile,
) -> LegClearance {
    let columns = profile.runs();
    let mut out = LegClearance {
        min_distance_m: None,
        worst_t_s: None,
        worst_part: None,
    };
    if columns.is_empty() {
        return out;
    }
    for (t, pose) in poses {
        for (part, a, b) in [
            (LegPart::Sole, pose.heel, pose.toe),
            (LegPart::Shank, pose.knee, pose.heel),
            (LegPart::Thigh, pose.hip, pose.knee),
        ] {
            let d = segment_distance(a, b, &columns, out.min_distance_m.unwrap_or(f64::INFINITY));
            if out.min_distance_m.is_none_or(|m| d < m) {
                out = LegClearance {
                    min_distance_m: Some(d),
                    worst_t_s: Some(t),
                    worst_part: Some(part),
                };
            }
        }
    }
    out
}

/// The lowest point of the sole (heel to toe) over the poses `(t_s, pose)`: its height
/// above the floor (m, negative below it) and when; `None` without poses.
pub fn floor_clearance<'a>(poses: impl IntoIterator<Item = (f64, &'a LegPose)>) -> Option<(f64, f64)> {
    poses
        .into_iter()
        .map(|(t, p)| (p.heel.y.min(p.toe.y), t))
        .reduce(|a, b| if b.0 < a.0 { b } else { a })
}

/// Bottom of the obstacle columns: they stand on (and below) the floor.
const COLUMN_BOTTOM_M: f64 = -10.0;

/// Signed distance of segment `a`–`b` to a union of columns `(y_lo, y_hi, top)`, exact
/// when it is below `cutoff` (m); otherwise some value at least `cutoff`. Columns farther
/// than the cutoff (by their bounding boxes) are skipped, so a leg far from most of a
/// profile costs a few comparisons per column.
fn segment_distance(a: Vector2<f64>, b: Vector2<f64>, columns: &[(f64, f64, f64)], cutoff: f64) -> f64 {
    let (y0, y1) = (a.x.min(b.x), a.x.max(b.x));
    let z0 = a.y.min(b.y);
    // A lower bound of the distance to a column; 0 where the bounding boxes touch.
    let bound = |&(lo, hi, top): &(f64, f64, f64)| {
        let dy = (lo - y1).max(y0 - hi).max(0.0);
        let dz = (z0 - top).max(0.0);
        dy.hypot(dz)
    };
    // Only a column the segment's box touches can be hit; keep those and the near ones
    // (the bound may round above the distance it bounds: keep a tolerance's worth more).
    let limit = cutoff.max(0.0) + TOLERANCE_M;
    let near = || columns.iter().filter(move |c| bound(c) <= limit);
    if near().any(|c| segment_hits_box(a, b, c)) {
        // Penetration depth: the deepest of points sampled every millimetre.
        let n = ((b - a).norm() / 1e-3).ceil().max(1.0) as usize;
        let depth = (0..=n)
            .map(|i| point_depth(a + (b - a) * (i as f64 / n as f64), columns))
            .fold(0.0, f64::max);
        return -depth.max(TOLERANCE_M);
    }
    near()
        .map(|&(lo, hi, top)| {
            let corners = [Vector2::new(lo, top), Vector2::new(hi, top)];
            let ends = [a, b].map(|p| point_box_distance(p, lo, hi, top));
            let edge = corners.map(|c| point_segment_distance(c, a, b));
            ends.into_iter().chain(edge).fold(f64::INFINITY, f64::min)
        })
        .fold(f64::INFINITY, f64::min)
}

fn point_box_distance(p: Vector2<f64>, lo: f64, hi: f64, top: f64) -> f64 {
    let dy = (lo - p.x).max(0.0).max(p.x - hi);
    let dz = (p.y - top).max(0.0).max(COLUMN_BOTTOM_M - p.y);
    dy.hypot(dz)
}

fn point_segment_distance(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let s = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * s - p).norm()
}

/// Liang–Barsky clipping of a segment against a column's box.
fn segment_hits_box(a: Vector2<f64>, b: Vector2<f64>, &(lo, hi, top): &(f64, f64, f64)) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-d.x, a.x - lo),
        (d.x, hi - a.x),
        (-d.y, a.y - COLUMN_BOTTOM_M),
        (d.y, top - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Distance from a point inside the columns to the free space above and beside them.
fn point_depth(p: Vector2<f64>, columns: &[(f64, f64, f64)]) -> f64 {
    let inside = columns
        .iter()
        .any(|&(lo, hi, top)| (lo..=hi).contains(&p.x) && p.y <= top);
    if !inside {
        return 0.0;
    }
    // Free space is upward closed: the nearest free point is level with p or above it,
    // either over a column or beside all of them.
    let first = columns[0].0;
    let last = columns[columns.len() - 1].1;
    let mut best = (p.x - first).min(last - p.x);
    let mut prev_hi = first;
    for &(lo, hi, top) in columns {
        if lo > prev_hi {
            // A floor gap between columns.
            let dy = (prev_hi - p.x).max(0.0).max(p.x - lo);
            best = best.min(dy);
        }
        let dy = (lo - p.x).max(0.0).max(p.x - hi);
        best = best.min(dy.hypot((top - p.y).max(0.0)));
        prev_hi = hi;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ExoParams;
    use crate::traj::{CubicPolyTraj, PolySwing};

    fn problem(boxes: &[(f64, f64, f64)], start: f64, goal: f64) -> SwingProblem {
        let profile = HeightProfile::from_boxes(boxes, 0.01).unwrap();
        SwingProblem::new(&crate::Checked::<ExoParams>::default(), start, goal, profile).unwrap()
    }

    /// A curve whose height is constant over the middle: exact known clearance.
    #[derive(Debug)]
    struct Plateau {
        y: CubicPolyTraj,
        z_m: f64,
    }

    impl SwingCurve for Plateau {
        fn duration_s(&self) -> f64 {
            self.y.duration_s()
        }
        fn state(&self, t: f64) -> crate::SwingState {
            crate::SwingState {
                t_s: t,
                y_m: self.y.eval(t).pos,
                z_m: self.z_m,
                ..Default::default()
            }
        }
    }

    fn plateau(start: f64, goal: f64, z_m: f64) -> Plateau {
        Plateau {
            y: CubicPolyTraj::new(&[start, goal], &[0.0, 1.0]).unwrap(),
            z_m,
        }
    }

    /// A foot held still at `(y_m, z_m)` for a second.
    #[derive(Debug)]
    struct Still {
        y_m: f64,
        z_m: f64,
    }

    impl SwingCurve for Still {
        fn duration_s(&self) -> f64 {
            1.0
        }
        fn state(&self, t: f64) -> crate::SwingState {
            crate::SwingState {
                t_s: t.clamp(0.0, 1.0),
                y_m: self.y_m,
                z_m: self.z_m,
                ..Default::default()
            }
        }
    }

    /// Forward at 0.6 m/s, `DIP_ABOVE_M` above the enlarged box, dipping `DIP_DEPTH_M`
    /// for 10 ms around t = 0.3 s (y = 0.18 m, the box's middle, between its edges).
    #[derive(Debug)]
    struct Dip {
        top_m: f64,
    }

    const DIP_ABOVE_M: f64 = 0.05;
    const DIP_DEPTH_M: f64 = 0.1;

    impl SwingCurve for Dip {
        fn duration_s(&self) -> f64 {
            1.0
        }
        fn state(&self, t: f64) -> crate::SwingState {
            let t = t.clamp(0.0, 1.0);
            let dip = (1.0 - (t - 0.3).abs() / 0.005).max(0.0);
            crate::SwingState {
                t_s: t,
                y_m: 0.6 * t,
                z_m: self.top_m + DIP_ABOVE_M - DIP_DEPTH_M * dip,
                ..Default::default()
            }
        }
    }

    #[test]
    fn the_verdict_is_exact_at_its_tolerance() {
        let prob = problem(&[], 0.0, 0.6);
        let max = prob.max_step_height_m();
        let clear = Clearance {
            min_clearance_m: Some(0.01),
            worst_t_s: Some(0.5),
            worst_y_m: Some(0.3),
            min_z_m: 0.0,
            peak_z_m: 0.1,
            instants: 1,
        };
        // On each bound and within its tolerance: accepted; past it: rejected.
        for (c, accepted) in [
            (clear, true),
            (
                Clearance {
                    min_clearance_m: Some(-TOLERANCE_M),
                    ..clear
                },
                true,
            ),
            (
                Clearance {
                    min_clearance_m: Some(-2.0 * TOLERANCE_M),
                    ..clear
                },
                false,
            ),
            (
                Clearance {
                    peak_z_m: max + TOLERANCE_M,
                    ..clear
                },
                true,
            ),
            (
                Clearance {
                    peak_z_m: max + 0.5 * TOLERANCE_M,
                    ..clear
                },
                true,
            ),
            (
                Clearance {
                    peak_z_m: max + 2.0 * TOLERANCE_M,
                    ..clear
                },
                false,
            ),
            (
                Clearance {
                    min_z_m: -TOLERANCE_M,
                    ..clear
                },
                true,
            ),
            (
                Clearance {
                    min_z_m: -2.0 * TOLERANCE_M,
                    ..clear
                },
                false,
            ),
        ] {
            assert_eq!(c.rejection(&prob).is_none(), accepted, "{c:?}");
        }
    }

    #[test]
    fn a_dip_inside_an_obstacle_is_found_at_its_depth_and_instant() {
        let prob = problem(&[(0.1, 0.5, 0.10)], 0.0, 0.6);
        let top = 0.10 + ExoParams::default().enlarge_dz_m();
        let c = judge(&Dip { top_m: top }, &prob);
        // The dip's bottom is an instant of the 1 ms grid: found exactly, when it happens.
        let want = DIP_ABOVE_M - DIP_DEPTH_M;
        assert!((c.min_clearance_m.unwrap() - want).abs() < 1e-12, "{c:?}");
        assert!((c.worst_t_s.unwrap() - 0.3).abs() < 1e-12, "{c:?}");
        assert!((c.worst_y_m.unwrap() - 0.18).abs() < 1e-12, "{c:?}");
        assert!((c.min_z_m - (top + want)).abs() < 1e-12, "{c:?}");
        assert!((c.peak_z_m - (top + DIP_ABOVE_M)).abs() < 1e-12, "{c:?}");
    }

    #[test]
    fn every_run_edge_is_judged_once() {
        // Two touching boxes of different heights: runs that share edges.
        let prob = problem(&[(0.20, 0.30, 0.10), (0.30, 0.40, 0.15)], 0.0, 0.6);
        let runs = prob.enlarged().runs();
        assert!(runs.len() >= 2, "{runs:?}");
        let distinct: std::collections::BTreeSet<u64> = runs
            .iter()
            .flat_map(|&(lo, hi, _)| [lo, hi])
            .map(f64::to_bits)
            .collect();
        assert!(distinct.len() < 2 * runs.len(), "no shared edge: {runs:?}");
        let c = judge(&plateau(0.0, 0.6, 0.5), &prob);
        assert_eq!(c.instants, DENSE_SAMPLES + distinct.len(), "{runs:?}");
    }

    #[test]
    fn an_edge_belongs_to_its_run_and_a_hair_beyond_does_not() {
        let prob = problem(&[(0.25, 0.35, 0.10)], 0.0, 0.6);
        let runs = prob.enlarged().runs();
        let (lo, hi, top) = (runs[0].0, runs[runs.len() - 1].1, runs[0].2);
        for y_m in [lo, hi] {
            let c = judge(&Still { y_m, z_m: 0.0 }, &prob);
            assert!((c.min_clearance_m.unwrap() + top).abs() < 1e-12, "{y_m}: {c:?}");
        }
        // A nanometre is a hundred times the edge's rounding allowance.
        for y_m in [lo - 1e-9, hi + 1e-9] {
            let c = judge(&Still { y_m, z_m: 0.0 }, &prob);
            assert_eq!(c.min_clearance_m, None, "{y_m}: {c:?}");
        }
    }

    #[test]
    fn the_worst_instant_is_the_first_of_equal_clearances() {
        let prob = problem(&[(0.25, 0.35, 0.10)], 0.0, 0.6);
        let curve = plateau(0.0, 0.6, 0.5);
        let c = judge(&curve, &prob);
        let lo = prob.enlarged().runs()[0].0;
        // The first instant of the 1 ms grid over the enlarged box.
        let first = (0..DENSE_SAMPLES)
            .map(|i| i as f64 / (DENSE_SAMPLES - 1) as f64)
            .find(|&t| curve.state(t).y_m >= lo)
            .unwrap();
        assert_eq!(c.worst_t_s, Some(first), "{c:?}");
    }

    #[test]
    fn known_positive_zero_and_negative_clearance() {
        let prob = problem(&[(0.25, 0.35, 0.10)], 0.0, 0.6);
        let top = 0.10 + ExoParams::default().enlarge_dz_m();
        for (z, want) in [(top + 0.05, 0.05), (top, 0.0), (top - 0.02, -0.02)] {
            let c = judge(&plateau(0.0, 0.6, z), &prob);
            assert!((c.min_clearance_m.unwrap() - want).abs() < 1e-12, "{z}: {c:?}");
        }
        assert!(judge(&plateau(0.0, 0.6, top), &prob).rejection(&prob).is_none());
        assert!(
            judge(&plateau(0.0, 0.6, top - 0.02), &prob)
                .rejection(&prob)
                .is_some()
        );
    }

    #[test]
    fn obstacle_beyond_the_step_has_no_clearance_to_judge() {
        let prob = problem(&[(0.9, 1.0, 0.10)], 0.0, 0.5);
        let c = judge(&plateau(0.0, 0.5, 0.0), &prob);
        assert_eq!(c.min_clearance_m, None);
        assert!(c.rejection(&prob).is_none());
    }

    #[test]
    fn a_violation_between_coarse_samples_is_found() {
        // A one-bin spike that a 10-sample check would step over.
        let prob = problem(&[(0.3, 0.31, 0.15)], 0.0, 0.6);
        let y = crate::traj::swing_y(0.0, 0.6, 1.0, 0.0).unwrap();
        let curve = PolySwing::thesis(y, 2.0, 0.2).unwrap();
        let c = judge(&curve, &prob);
        let f2_top = 0.15 + ExoParams::default().enlarge_dz_m();
        // The thesis curve at the f2 support edges is below 0.2; check against brute force.
        let brute = (0..=200_000)
            .map(|i| curve.state(i as f64 / 200_000.0))
            .filter_map(|s| prob.enlarged().height_at(s.y_m).map(|f| s.z_m - f))
            .fold(f64::INFINITY, f64::min);
        assert!(brute < 0.0);
        assert!(c.min_clearance_m.unwrap() <= brute + 1e-6, "{c:?} vs {brute}");
        assert!(c.peak_z_m <= 0.2 + 1e-12 && f2_top > 0.2 - 0.1);
    }

    #[test]
    fn peak_and_floor_are_judged() {
        let prob = problem(&[], 0.0, 0.6);
        assert!(judge(&plateau(0.0, 0.6, 0.41), &prob).rejection(&prob).is_some());
        assert!(judge(&plateau(0.0, 0.6, -0.01), &prob).rejection(&prob).is_some());
        assert!(judge(&plateau(0.0, 0.6, 0.2), &prob).rejection(&prob).is_none());
    }

    fn pose(heel: (f64, f64), toe: (f64, f64), knee: (f64, f64)) -> LegPose {
        LegPose {
            hip: Vector2::new(knee.0, knee.1 + 0.4),
            knee: Vector2::new(knee.0, knee.1),
            heel: Vector2::new(heel.0, heel.1),
            toe: Vector2::new(toe.0, toe.1),
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

        /// The pruned leg referee finds what checking every column of every segment finds.
        #[test]
        fn pruning_columns_changes_no_verdict(
            boxes in proptest::collection::vec((0.0f64..0.8, 0.01f64..0.3, 0.01f64..0.3), 1..4),
            legs in proptest::collection::vec(
                ((-0.3f64..1.0, 0.0f64..0.9), (-0.3f64..1.0, -0.05f64..0.6), (-0.3f64..1.0, -0.05f64..0.5)),
                1..30,
            ),
        ) {
            let boxes: Vec<(f64, f64, f64)> = boxes.iter().map(|&(y, l, h)| (y, y + l, h)).collect();
            let profile = HeightProfile::from_boxes(&boxes, 0.01).unwrap();
            let columns = profile.runs();
            let poses: Vec<LegPose> = legs
                .iter()
                .map(|&(knee, heel, toe)| LegPose {
                    hip: Vector2::new(knee.0, knee.1 + 0.45),
                    knee: Vector2::new(knee.0, knee.1),
                    heel: Vector2::new(heel.0, heel.1),
                    toe: Vector2::new(toe.0, toe.1),
                })
                .collect();
            let got = leg_clearance(poses.iter().map(|p| (0.0, p)), &profile).min_distance_m.unwrap();
            let brute = poses
                .iter()
                .flat_map(|p| [(p.heel, p.toe), (p.knee, p.heel), (p.hip, p.knee)])
                .map(|(a, b)| segment_distance(a, b, &columns, f64::INFINITY))
                .fold(f64::INFINITY, f64::min);
            proptest::prop_assert_eq!(got, brute);
        }
    }

    #[test]
    fn floor_clearance_is_the_lowest_sole_point() {
        let a = pose((0.0, 0.02), (0.25, 0.05), (0.0, 0.45));
        let b = pose((0.1, 0.01), (0.35, -0.03), (0.1, 0.45));
        assert_eq!(floor_clearance([(0.0, &a), (0.5, &b)]), Some((-0.03, 0.5)));
        assert_eq!(floor_clearance([(0.0, &a)]), Some((0.02, 0.0)));
        assert_eq!(floor_clearance(std::iter::empty()), None);
        // Of two equally low instants, the first.
        assert_eq!(floor_clearance([(0.0, &a), (0.5, &a)]), Some((0.02, 0.0)));
    }

    #[test]
    fn the_leg_referee_reports_the_first_of_equal_distances() {
        let profile = HeightProfile::from_boxes(&[(0.30, 0.40, 0.10)], 0.01).unwrap();
        let above = pose((0.25, 0.13), (0.50, 0.13), (0.25, 0.55));
        let c = leg_clearance([(0.0, &above), (1.0, &above)], &profile);
        assert_eq!(c.worst_t_s, Some(0.0), "{c:?}");
    }

    /// The column of [`segment_distance`]'s closed-form cases: 0.30–0.40 m, 10 cm tall.
    const COLUMN: (f64, f64, f64) = (0.30, 0.40, 0.10);

    fn v(y: f64, z: f64) -> Vector2<f64> {
        Vector2::new(y, z)
    }

    #[test]
    fn a_segment_clear_of_a_column_is_as_far_as_its_nearest_end() {
        for (a, b, want) in [
            // Level, ending 5 cm before the near face.
            (v(0.0, 0.05), v(0.25, 0.05), 0.05),
            // Over the top by 5 cm.
            (v(0.32, 0.15), v(0.38, 0.15), 0.05),
            // Below the floor, ending 5 cm before the near face.
            (v(0.0, -0.02), v(0.25, -0.02), 0.05),
        ] {
            let d = segment_distance(a, b, &[COLUMN], f64::INFINITY);
            assert!((d - want).abs() < 1e-12, "{a:?}–{b:?}: {d}");
        }
    }

    #[test]
    fn touching_a_column_is_contact() {
        for (a, b) in [
            // Ending exactly on the near face.
            (v(0.0, 0.05), v(0.30, 0.05)),
            // Lying on the top.
            (v(0.32, 0.10), v(0.38, 0.10)),
        ] {
            let d = segment_distance(a, b, &[COLUMN], f64::INFINITY);
            assert!(d < 0.0, "{a:?}–{b:?}: {d}");
        }
    }

    #[test]
    fn a_segment_into_a_column_is_as_deep_as_it_went() {
        for (a, b, want) in [
            // 2 cm into the near face, 2 cm into the far face, low.
            (v(0.25, 0.02), v(0.32, 0.02), 0.02),
            (v(0.45, 0.02), v(0.38, 0.02), 0.02),
        ] {
            let d = segment_distance(a, b, &[COLUMN], f64::INFINITY);
            assert!((d + want).abs() < 1e-3, "{a:?}–{b:?}: {d}");
        }
        // Across a 1 cm column through its middle, a segment centred on the origin: the
        // middle is 5 mm from either face.
        let thin = [(-0.005, 0.005, 0.10)];
        let d = segment_distance(v(-0.1, -0.05), v(0.1, 0.05), &thin, f64::INFINITY);
        assert!((d + 0.005).abs() < 1e-6, "{d}");
    }

    #[test]
    fn depth_is_to_the_nearest_free_space_beside_above_or_in_a_gap() {
        // A floor gap between two columns (0.32–0.34 m): 1 cm from points on either side.
        let gap = [(0.20, 0.32, 0.20), (0.34, 0.50, 0.20)];
        for p in [v(0.31, 0.05), v(0.35, 0.05)] {
            let d = point_depth(p, &gap);
            assert!((d - 0.01).abs() < 1e-12, "{p:?}: {d}");
        }
        // Touching columns have no gap: out through the far side, 4 cm.
        let touching = [(0.30, 0.35, 0.10), (0.35, 0.40, 0.12)];
        let d = point_depth(v(0.36, 0.02), &touching);
        assert!((d - 0.04).abs() < 1e-12, "{d}");
        assert_eq!(point_depth(v(0.45, 0.02), &touching), 0.0);
    }

    #[test]
    fn leg_referee_distances() {
        let profile = HeightProfile::from_boxes(&[(0.30, 0.40, 0.10)], 0.01).unwrap();
        // Sole 3 cm above the box top.
        let above = pose((0.25, 0.13), (0.50, 0.13), (0.25, 0.55));
        let c = leg_clearance([(0.0, &above)], &profile);
        assert!((c.min_distance_m.unwrap() - 0.03).abs() < 1e-12, "{c:?}");
        assert_eq!(c.worst_part, Some(LegPart::Sole));
        // Sole 2 cm inside the box top: penetrating by 2 cm.
        let inside = pose((0.25, 0.08), (0.50, 0.08), (0.25, 0.50));
        let c = leg_clearance([(0.0, &inside)], &profile);
        assert!((c.min_distance_m.unwrap() + 0.02).abs() < 1e-3, "{c:?}");
        // Heel 5 cm in front of the box's near face, diagonal to its corner.
        let before = pose((0.25, 0.0), (0.25, -0.25), (0.25, 0.45));
        let c = leg_clearance([(0.0, &before)], &profile);
        assert!((c.min_distance_m.unwrap() - 0.05).abs() < 1e-12, "{c:?}");
        // The shank crossing the corner.
        let shank = pose((0.35, 0.15), (0.60, 0.15), (0.25, 0.0));
        let c = leg_clearance([(0.0, &shank)], &profile);
        assert!(c.min_distance_m.unwrap() < 0.0, "{c:?}");
        assert_eq!(c.worst_part, Some(LegPart::Shank));
        // The thigh over a tall column whose top the shank and sole stay clear of.
        let tall = HeightProfile::from_boxes(&[(0.30, 0.40, 0.60)], 0.01).unwrap();
        let thigh = LegPose {
            hip: Vector2::new(0.10, 0.75),
            knee: Vector2::new(0.45, 0.55),
            heel: Vector2::new(0.50, 0.0),
            toe: Vector2::new(0.60, 0.0),
        };
        let c = leg_clearance([(0.0, &thigh)], &tall);
        assert!(c.min_distance_m.unwrap() < 0.0, "{c:?}");
        assert_eq!(c.worst_part, Some(LegPart::Thigh));
        // No obstacle: nothing to judge.
        let none = HeightProfile::empty(0.01).unwrap();
        assert_eq!(leg_clearance([(0.0, &above)], &none).min_distance_m, None);
    }
}
