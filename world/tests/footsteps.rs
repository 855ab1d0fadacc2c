//! The look-ahead footstep search on rendered frames: it sees boxes beyond the step range
//! of the frame, refuses a swing over a box at the blocking height, and never puts a foot
//! on a box, too near one or in the floor a box hides.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use gait::DEFAULT_LOOKAHEAD_STEPS;
use gait::footsteps::{Lookahead, MAX_FLOOR_GAP_M, Stance};
use perception::FootholdAnalysis;
use planner_api::ExoParams;
use planner_api::kinematics::Side;
use world::Scenario;

fn analysis(box_height_m: f64) -> (FootholdAnalysis, planner_api::Checked<ExoParams>) {
    let text = format!(
        "[camera]\npreset = \"d455\"\nheight_m = 1.0\npitch_deg = 45.0\nnoise = \"none\"\n\
         [[box]]\ncenter_x_m = 0.10\nnear_y_m = 0.90\nlength_m = 0.10\nwidth_m = 0.12\nheight_m = {box_height_m}\n"
    );
    let s = Scenario::from_toml(&text, "t.toml").unwrap();
    let exo = planner_api::Checked::<ExoParams>::default();
    let a = perception::analyze(
        &s.render().cloud,
        &exo,
        &planner_api::Checked::<perception::PerceptionSettings>::default(),
    )
    .unwrap();
    (a, exo)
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
