//! The look-ahead footstep search on rendered frames: it sees boxes beyond the step range
//! of the frame, refuses a swing over a box at the blocking height, and never puts a foot
//! on a box, too near one or in the floor a box hides; its candidates cover the seen floor,
//! its limits hold to the millimetre, and its choice is the best sequence an exhaustive
//! search finds, equal progress ordered by the thesis's score.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use gait::DEFAULT_LOOKAHEAD_STEPS;
use gait::footsteps::{Lookahead, MAX_FLOOR_GAP_M, Stance};
use perception::FootholdAnalysis;
use planner_api::ExoParams;
use planner_api::kinematics::Side;
use world::Scenario;

fn analysis(box_height_m: f64) -> (FootholdAnalysis, planner_api::Checked<ExoParams>) {
    scene(&right_box(box_height_m), ExoParams::default())
}

/// Beyond the step range of the frame, where perception's tracks see nothing, the
/// search still refuses a swing over a box at the blocking height, and allows it over
/// a lower one; a foothold on the box or too near it is no candidate.
#[test]
fn the_search_sees_boxes_beyond_the_step_range() {
    let stance = Stance {
        swing: Side::Right,
        swing_heel_y_m: 0.55,
        support_heel_y_m: 0.80,
    };
    for (h, over) in [(0.25, false), (0.15, true)] {
        let (a, exo) = analysis(h);
        let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
        // 1.25 m: past the box (0.90–1.00 m) by more than eq. 2.10 asks.
        assert_eq!(search.admissible(&stance, 1.25), over, "{h} m box");
        let near = search.candidates(Side::Right);
        let half = exo.foot_length_m / 2.0;
        let min = h + exo.safe_dist_m - half;
        assert!(!near.is_empty());
        // The camera, 1 m up at y = 0, cannot see the floor behind the box's far top
        // edge until the ray over it lands: no foot goes into that shadow.
        let shadow_end = 1.00 * 1.0 / (1.0 - h);
        for c in near {
            let gap = if c + half <= 0.90 {
                0.90 - (c + half)
            } else {
                (c - half) - 1.00
            };
            assert!(
                gap >= min - 0.02,
                "{h} m box: a foothold at {c:.3} m is {gap:.3} m from it"
            );
            assert!(
                c + half <= 0.90 || c - half >= shadow_end - MAX_FLOOR_GAP_M,
                "{h} m box: a foothold at {c:.3} m stands in the unseen floor up to {shadow_end:.3} m"
            );
        }
    }
}

/// A rendered frame of `extra` (boxes, holes) seen from 1 m up at 45°, with `exo`'s feet.
fn scene(extra: &str, exo: ExoParams) -> (FootholdAnalysis, planner_api::Checked<ExoParams>) {
    let text =
        format!("[camera]\npreset = \"d455\"\nheight_m = 1.0\npitch_deg = 45.0\nnoise = \"none\"\n{extra}");
    let s = Scenario::from_toml(&text, "t.toml").unwrap();
    let exo = planner_api::Checked::new(exo).unwrap();
    let a = perception::analyze(
        &s.render().cloud,
        &exo,
        &planner_api::Checked::<perception::PerceptionSettings>::default(),
    )
    .unwrap();
    (a, exo)
}

/// The seen floor of `side`'s track: its points' y, sorted.
fn floor_of(a: &FootholdAnalysis, exo: &ExoParams, side: Side) -> Vec<f64> {
    let geometry = perception::tracks::TrackGeometry::new(exo);
    let mut ys: Vec<f64> = a
        .floor_robot
        .iter()
        .filter(|p| geometry.side_of(p.x) == Some(side))
        .map(|p| p.y)
        .collect();
    ys.sort_by(f64::total_cmp);
    ys
}

const SPACING_M: f64 = 0.02;

#[test]
fn the_candidates_cover_the_seen_floor_of_a_free_track_every_two_centimetres() {
    let (a, exo) = scene("", ExoParams::default());
    let half = exo.foot_length_m / 2.0;
    let floor = floor_of(&a, &exo, Side::Left);
    let (lo, hi) = (floor[0], floor[floor.len() - 1]);
    let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
    let c = search.candidates(Side::Left);
    assert!(
        (c[0] - (lo + half)).abs() < 1e-9,
        "first {} vs {}",
        c[0],
        lo + half
    );
    let last = c[c.len() - 1];
    assert!(
        last + half <= hi + 1e-9 && last + half > hi - SPACING_M,
        "last {last} vs floor to {hi}"
    );
    for w in c.windows(2) {
        assert!((w[1] - w[0] - SPACING_M).abs() < 1e-9, "{w:?}");
    }
    // In the world frame: shifted by the pelvis's place when the frame was taken.
    let moved = Lookahead::new(&a, &exo, 0.5, DEFAULT_LOOKAHEAD_STEPS).candidates(Side::Left);
    assert_eq!(moved.len(), c.len());
    for (m, c) in moved.iter().zip(&c) {
        assert!((m - c - 0.5).abs() < 1e-12);
    }
}

#[test]
fn a_foot_never_spans_a_hole_in_the_seen_floor_wider_than_the_gap_allowed() {
    let (mut a, exo) = scene("", ExoParams::default());
    let half = exo.foot_length_m / 2.0;
    let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
    let all = search.candidates(Side::Left);
    let geometry = perception::tracks::TrackGeometry::new(&exo);
    let full = a.floor_robot.clone();
    // The floor points' own spacing there: a hole leaves a gap that much wider.
    let floor = floor_of(&a, &exo, Side::Left);
    let spacing = floor
        .windows(2)
        .filter(|w| w[0] > 1.3 && w[1] < 1.8)
        .map(|w| w[1] - w[0])
        .fold(0.0, f64::max);
    assert!(spacing < 0.03, "{spacing}");
    for (width, spanned) in [
        (MAX_FLOOR_GAP_M + 0.02, false),
        (MAX_FLOOR_GAP_M - 2.0 * spacing - 0.005, true),
    ] {
        // The left track's floor unseen over [1.5, 1.5 + width] m.
        a.floor_robot = full
            .iter()
            .filter(|p| geometry.side_of(p.x) != Some(Side::Left) || p.y < 1.5 || p.y > 1.5 + width)
            .copied()
            .collect();
        let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
        let c = search.candidates(Side::Left);
        let over = |x: &f64| x - half < 1.5 - 0.01 && x + half > 1.5 + width + 0.01;
        if spanned {
            assert_eq!(c, all, "a {width} m hole is within the gap allowed");
        } else {
            assert!(!c.iter().any(over), "a foot spans the {width} m hole: {c:?}");
            assert!(c.iter().any(|&x| x + half < 1.5) && c.iter().any(|&x| x - half > 1.5 + width));
            // A foot may still end over the hole's first or last centimetres.
            assert!(c.len() > all.iter().filter(|x| !over(x)).count() / 2);
        }
    }
}

/// A track whose seen floor is shorter than the foot holds no foothold; one a little
/// longer (by less than the candidates' spacing) holds exactly one, at its near end.
#[test]
fn a_seen_floor_shorter_than_the_foot_holds_no_foothold() {
    let (mut a, exo) = scene("", ExoParams::default());
    let foot = exo.foot_length_m;
    let geometry = perception::tracks::TrackGeometry::new(&exo);
    let full = a.floor_robot.clone();
    let floor = floor_of(&a, &exo, Side::Left);
    // A run of the left track's floor points from about 1 m that just holds a foot.
    let (lo, hi, short) = floor
        .iter()
        .enumerate()
        .filter(|(_, y)| **y > 1.0)
        .find_map(|(i, &lo)| {
            let j = i + floor[i..].iter().position(|&y| y - lo >= foot)?;
            (floor[j] - lo < foot + SPACING_M).then(|| (lo, floor[j], floor[j - 1]))
        })
        .unwrap();
    for (end, count) in [(short, 0), (hi, 1)] {
        a.floor_robot = full
            .iter()
            .filter(|p| geometry.side_of(p.x) != Some(Side::Left) || (p.y >= lo && p.y <= end))
            .copied()
            .collect();
        let c = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS).candidates(Side::Left);
        assert_eq!(c.len(), count, "{:.3} m of seen floor: {c:?}", end - lo);
        if let Some(&only) = c.first() {
            assert!((only - lo - foot / 2.0).abs() < 1e-12, "{only} on [{lo}, {end}]");
        }
    }
}

#[test]
fn no_toe_goes_nearer_a_drop_than_the_safe_distance() {
    let hole = "[[hole]]\ncenter_x_m = 0.0\nnear_y_m = 1.50\nlength_m = 3.0\nwidth_m = 2.0\ndepth_m = 0.15\n";
    let (a, exo) = scene(hole, ExoParams::default());
    let half = exo.foot_length_m / 2.0;
    let drop = a.track(Side::Left).drop_y_m.expect("the track sees the drop");
    assert!((drop - 1.50).abs() < 0.03, "drop at {drop}");
    let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
    let c = search.candidates(Side::Left);
    let last = c[c.len() - 1];
    assert!(
        last + half <= drop - exo.safe_dist_m + 1e-9,
        "a toe at {} m, the drop at {drop} m",
        last + half
    );
    assert!(
        last + half > drop - exo.safe_dist_m - SPACING_M,
        "stops short: {}",
        last + half
    );
}

/// Feet together at the origin, the left foot to swing.
const TOGETHER: Stance = Stance {
    swing: Side::Left,
    swing_heel_y_m: 0.0,
    support_heel_y_m: 0.0,
};

#[test]
fn a_step_is_admissible_up_to_its_length_its_least_advance_and_the_legs_reach() {
    let (a, exo) = scene("", ExoParams::default());
    let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
    let stance = Stance {
        swing: Side::Left,
        swing_heel_y_m: 0.0,
        support_heel_y_m: 0.25,
    };
    let pelvis = stance.pelvis_y_m();
    assert_eq!(pelvis, 0.125);
    let start = stance.swing_heel_y_m + exo.foot_length_m / 2.0;
    for (goal, ok) in [
        // The longest step and the least advance are allowed themselves.
        (pelvis + exo.max_step_length_m, true),
        (start + 0.05, true),
        (pelvis + exo.max_step_length_m - 0.001, true),
        (pelvis + exo.max_step_length_m + 0.001, false),
        (start + 0.051, true),
        (start + 0.049, false),
    ] {
        assert_eq!(search.admissible(&stance, goal), ok, "goal {goal}");
    }
    // The heels of a double support stay within the legs' reach at the hip's height.
    let long = ExoParams {
        max_step_length_m: 2.0,
        ..ExoParams::default()
    };
    let (a, exo) = scene("", long);
    let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
    let legs = exo.thigh_length_m + exo.shank_length_m;
    let spread = 2.0 * (legs * legs - exo.hip_height_m * exo.hip_height_m).sqrt();
    let goal = |share: f64| share * spread + exo.foot_length_m / 2.0;
    assert!(search.admissible(&TOGETHER, goal(0.9)));
    assert!(!search.admissible(&TOGETHER, goal(1.0)));
}

/// The right track's box, 0.90–1.00 m, `height_m` tall.
fn right_box(height_m: f64) -> String {
    format!(
        "[[box]]\ncenter_x_m = 0.10\nnear_y_m = 0.90\nlength_m = 0.10\nwidth_m = 0.12\nheight_m = {height_m}\n"
    )
}

/// The right foot behind the box, to swing over it.
const BEHIND: Stance = Stance {
    swing: Side::Right,
    swing_heel_y_m: 0.55,
    support_heel_y_m: 0.80,
};

#[test]
fn a_swing_over_a_box_keeps_the_step_and_obstacle_heights_and_never_lands_on_it() {
    let (a, exo) = scene(&right_box(0.15), ExoParams::default());
    let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
    assert!(search.admissible(&BEHIND, 1.25));
    // Onto the box, or from it.
    assert!(!search.admissible(&BEHIND, 0.95));
    let on_it = Stance {
        swing: Side::Right,
        swing_heel_y_m: 0.95 - exo.foot_length_m / 2.0,
        support_heel_y_m: 1.2,
    };
    assert!(!search.admissible(&on_it, 1.5));
    // The same frame taken with the pelvis 0.5 m farther: the same swings, 0.5 m farther.
    let moved = Lookahead::new(&a, &exo, 0.5, DEFAULT_LOOKAHEAD_STEPS);
    let shifted = |s: &Stance| Stance {
        swing: s.swing,
        swing_heel_y_m: s.swing_heel_y_m + 0.5,
        support_heel_y_m: s.support_heel_y_m + 0.5,
    };
    assert!(moved.admissible(&shifted(&BEHIND), 1.75));
    assert!(!moved.admissible(&shifted(&BEHIND), 1.45));
    assert!(!moved.admissible(&shifted(&on_it), 2.0));
    // The enlarged box against the max step height, the box against the obstacle height.
    let dz = exo.enlarge_dz_m();
    for (params, ok) in [
        (
            ExoParams {
                max_step_height_m: 0.15 + dz - 0.01,
                ..ExoParams::default()
            },
            false,
        ),
        (
            ExoParams {
                max_step_height_m: 0.15 + dz + 0.01,
                ..ExoParams::default()
            },
            true,
        ),
        (
            ExoParams {
                max_obstacle_height_m: 0.14,
                ..ExoParams::default()
            },
            false,
        ),
        (
            ExoParams {
                max_obstacle_height_m: 0.16,
                ..ExoParams::default()
            },
            true,
        ),
    ] {
        let (a, exo) = scene(&right_box(0.15), params);
        let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
        assert_eq!(search.admissible(&BEHIND, 1.25), ok, "{:?}", *exo);
    }
}

/// The stance after the swing of `s` to the centroid `goal`.
fn after(s: &Stance, goal: f64, foot_m: f64) -> Stance {
    Stance {
        swing: s.swing.other(),
        swing_heel_y_m: s.support_heel_y_m,
        support_heel_y_m: goal - foot_m / 2.0,
    }
}

/// The farthest pelvis of any `depth` admissible steps from `s`, by trying every sequence.
fn exhaustive(search: &Lookahead, s: &Stance, depth: usize, foot_m: f64) -> f64 {
    if depth == 0 {
        return s.pelvis_y_m();
    }
    search
        .candidates(s.swing)
        .into_iter()
        .filter(|&g| search.admissible(s, g))
        .map(|g| exhaustive(search, &after(s, g, foot_m), depth - 1, foot_m))
        .fold(s.pelvis_y_m(), f64::max)
}

#[test]
fn on_a_free_floor_a_single_step_search_ranks_the_longest_first() {
    let (a, exo) = scene("", ExoParams::default());
    // (Looking further ahead, steps of different lengths now can reach as far.)
    let search = Lookahead::new(&a, &exo, 0.0, 1);
    let mut admissible: Vec<f64> = search
        .candidates(Side::Left)
        .into_iter()
        .filter(|&g| search.admissible(&TOGETHER, g))
        .collect();
    admissible.reverse();
    assert!(admissible.len() > 10);
    assert_eq!(search.ranked(&TOGETHER), admissible);
    assert_eq!(search.choose(&TOGETHER), admissible.first().copied());
}

#[test]
fn the_choice_starts_the_best_sequence_an_exhaustive_search_finds() {
    // A long box on the right track: the step before it decides whether the next passes.
    let long =
        "[[box]]\ncenter_x_m = 0.10\nnear_y_m = 0.95\nlength_m = 0.30\nwidth_m = 0.12\nheight_m = 0.12\n";
    let (a, exo) = scene(long, ExoParams::default());
    let foot = exo.foot_length_m;
    let start = Stance {
        swing: Side::Left,
        swing_heel_y_m: 0.30,
        support_heel_y_m: 0.45,
    };
    let free = scene("", ExoParams::default());
    for (a, exo, steps) in [(&a, &exo, 1), (&a, &exo, 2), (&a, &exo, 3), (&free.0, &free.1, 3)] {
        let search = Lookahead::new(a, exo, 0.0, steps);
        let ranked = search.ranked(&start);
        assert!(!ranked.is_empty(), "{steps} steps");
        let progress: Vec<f64> = ranked
            .iter()
            .map(|&g| (exhaustive(&search, &after(&start, g, foot), steps - 1, foot) * 1000.0).round())
            .collect();
        let best = (exhaustive(&search, &start, steps, foot) * 1000.0).round();
        assert_eq!(progress[0], best, "{steps} steps: {ranked:?} {progress:?}");
        for w in progress.windows(2) {
            assert!(w[0] >= w[1], "{steps} steps: ranked out of order: {progress:?}");
        }
        assert_eq!(search.choose(&start), Some(ranked[0]));
    }
}

/// The thesis's score of the foothold at world centroid `goal`: the mean score of the
/// scored floor points under the foot.
fn thesis_score(a: &FootholdAnalysis, exo: &ExoParams, side: Side, goal: f64, origin_y_m: f64) -> f64 {
    let half = exo.foot_length_m / 2.0;
    let c = goal - origin_y_m;
    let under: Vec<f64> = a
        .track(side)
        .scored
        .iter()
        .filter(|p| p.1 >= c - half && p.1 < c + half)
        .map(|p| p.2)
        .collect();
    if under.is_empty() {
        0.0
    } else {
        under.iter().sum::<f64>() / under.len() as f64
    }
}

/// A wall across both tracks at 1.6 m, too tall to step over: three steps end with both
/// feet before it, whichever first foothold starts them, so the first footholds tie on
/// progress and the thesis's score orders them.
#[test]
fn equal_progress_is_ranked_by_the_thesis_score_of_the_foothold() {
    let wall =
        "[[box]]\ncenter_x_m = 0.0\nnear_y_m = 1.60\nlength_m = 0.10\nwidth_m = 0.80\nheight_m = 0.25\n";
    // A longer step puts the peak of the score (at half the step) inside the seen floor.
    let exo = ExoParams {
        max_step_length_m: 1.2,
        ..ExoParams::default()
    };
    let (a, exo) = scene(wall, exo);
    let foot = exo.foot_length_m;
    // The frame was taken with the pelvis at world y = 0.2.
    let origin = 0.2;
    let start = Stance {
        swing: Side::Left,
        swing_heel_y_m: origin - 0.10,
        support_heel_y_m: origin + 0.05,
    };
    for steps in 1..=3 {
        let search = Lookahead::new(&a, &exo, origin, steps);
        let mut expected: Vec<(f64, f64, f64)> = search
            .candidates(Side::Left)
            .into_iter()
            .filter(|&g| search.admissible(&start, g))
            .map(|g| {
                let progress =
                    (exhaustive(&search, &after(&start, g, foot), steps - 1, foot) * 1000.0).round();
                (progress, thesis_score(&a, &exo, Side::Left, g, origin), g)
            })
            .collect();
        expected.sort_by(|x, y| y.0.total_cmp(&x.0).then(y.1.total_cmp(&x.1)));
        let ranked = search.ranked(&start);
        assert_eq!(
            ranked,
            expected.iter().map(|k| k.2).collect::<Vec<_>>(),
            "{steps} steps: (progress mm, score, foothold) {expected:?}"
        );
        if steps == 3 {
            // The tie is real, and the score orders it neither nearest nor farthest first.
            let tied: Vec<f64> = expected
                .iter()
                .filter(|k| k.0 == expected[0].0)
                .map(|k| k.2)
                .collect();
            assert!(tied.len() > 10, "{expected:?}");
            assert!(
                tied.windows(2).any(|w| w[0] < w[1]) && tied.windows(2).any(|w| w[0] > w[1]),
                "{tied:?}"
            );
        }
    }
}
/// The footholds nearest the box, before and beyond it, are as near as eq. 2.10 and the
/// seen floor allow, to the candidates' spacing: the box's true faces are 0.90 and 1.00 m.
#[test]
fn the_footholds_nearest_a_box_keep_eq_2_10s_distance_and_no_more() {
    // The box's faces as the frame samples them, within this much of the true ones.
    const FACE_M: f64 = 0.005;
    for h in [0.05, 0.10, 0.15, 0.25] {
        let (a, exo) = analysis(h);
        let half = exo.foot_length_m / 2.0;
        let min = h + exo.safe_dist_m - half;
        let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS);
        let c = search.candidates(Side::Right);
        let toe = c
            .iter()
            .rfind(|&&c| c + half <= 0.95)
            .expect("a foothold before the box")
            + half;
        assert!(
            toe <= 0.90 - min + FACE_M && toe > 0.90 - min - SPACING_M - FACE_M,
            "{h} m box: the last toe before it at {toe:.3} m, eq. 2.10 allows {:.3} m",
            0.90 - min
        );
        // Beyond it the floor is seen again past the box's shadow.
        let seen = *floor_of(&a, &exo, Side::Right)
            .iter()
            .find(|&&y| y > 1.0)
            .unwrap();
        let nearest = (1.00 + min).max(seen - MAX_FLOOR_GAP_M);
        let heel = c
            .iter()
            .find(|&&c| c - half >= 0.95)
            .expect("a foothold beyond the box")
            - half;
        assert!(
            heel >= 1.00 + min - FACE_M && heel < nearest + SPACING_M + FACE_M,
            "{h} m box: the first heel beyond it at {heel:.3} m, eq. 2.10 and the floor seen from {seen:.3} m allow {nearest:.3} m"
        );
    }
}

/// The landing margin (`[memory] drift_margin_m` when planning from the terrain memory)
/// keeps every landing that much farther from an obstacle than the swing's enlargement,
/// before and beyond it, and leaves the swing's start as it was: a foot standing nearer
/// than the margin may still step over. A margin that is no finite value ≥ 0 lands
/// nowhere.
#[test]
fn the_landing_margin_keeps_every_landing_that_much_farther_from_an_obstacle() {
    let (a, exo) = analysis(0.03);
    let half = exo.foot_length_m / 2.0;
    let bin = planner_api::DEFAULT_BIN_M;
    // The right foot far behind the box (0.90–1.00 m), to land before or beyond it.
    let behind = Stance {
        swing: Side::Right,
        swing_heel_y_m: 0.30,
        support_heel_y_m: 0.75,
    };
    let goals: Vec<f64> = (0..1000).map(|k| 0.45 + f64::from(k) * 0.001).collect();
    // The nearest admissible toe before the box and heel beyond it, as gaps to the box.
    let gaps = |margin_m: f64| {
        let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS).with_landing_margin_m(margin_m);
        let ok: Vec<f64> = goals
            .iter()
            .copied()
            .filter(|&g| search.admissible(&behind, g))
            .collect();
        let before = ok
            .iter()
            .filter(|&&g| g + half <= 0.90)
            .map(|g| 0.90 - (g + half))
            .fold(f64::INFINITY, f64::min);
        let beyond = ok
            .iter()
            .filter(|&&g| g - half >= 1.00)
            .map(|g| (g - half) - 1.00)
            .fold(f64::INFINITY, f64::min);
        (before, beyond, ok.len())
    };
    let (before0, beyond0, _) = gaps(0.0);
    for margin in [0.02, 0.05] {
        let (before, beyond, _) = gaps(margin);
        for (what, gap, gap0) in [("before", before, before0), ("beyond", beyond, beyond0)] {
            assert!(
                gap >= exo.enlarge_margin_m + margin - 1e-9
                    && gap <= exo.enlarge_margin_m + margin + 2.0 * bin + 0.002,
                "{what} the box, margin {margin}: nearest landing {gap:.4} m from it"
            );
            assert!(
                gap > gap0 + margin - bin,
                "{what}: {gap:.4} vs {gap0:.4} without the margin"
            );
        }
    }
    // A foot standing 2 cm before the box, nearer than the margin: it still steps over.
    let near = Stance {
        swing: Side::Right,
        swing_heel_y_m: 0.90 - 0.02 - exo.foot_length_m,
        support_heel_y_m: 0.95,
    };
    let search = Lookahead::new(&a, &exo, 0.0, DEFAULT_LOOKAHEAD_STEPS).with_landing_margin_m(0.02);
    assert!(
        goals
            .iter()
            .any(|&g| g - half > 1.0 && search.admissible(&near, g))
    );
    for bad in [f64::NAN, -0.01, f64::INFINITY] {
        assert_eq!(gaps(bad).2, 0, "margin {bad}");
    }
}
