//! What the walk tests judge footholds by: the thesis's minimum distance (eq. 2.10) of a
//! landed foot from the true boxes on its track.

use planner_api::ExoParams;
use planner_api::kinematics::Side;
use world::referee::World;

/// Perception's error on a box's distance, as the accuracy tests bound it (m): a landed
/// foot keeps eq. 2.10's distance from the true box up to it.
pub const PERCEPTION_ALLOWANCE_M: f64 = 0.015;

/// For each true box on `side`'s track, a foot landed with its heel at `heel_y_m`: the gap
/// between them, the gap eq. 2.10 asks (`h + d_s − L/2`, at least 0), and the box's near
/// end (m).
pub fn thesis_gaps(world: &World, exo: &ExoParams, side: Side, heel_y_m: f64) -> Vec<(f64, f64, f64)> {
    world
        .boxes(side)
        .iter()
        .map(|b| {
            let gap = if heel_y_m + exo.foot_length_m <= b.y0_m {
                b.y0_m - (heel_y_m + exo.foot_length_m)
            } else if heel_y_m >= b.y1_m {
                heel_y_m - b.y1_m
            } else {
                0.0
            };
            let min = (b.height_m + exo.safe_dist_m - exo.foot_length_m / 2.0).max(0.0);
            (gap, min, b.y0_m)
        })
        .collect()
}
