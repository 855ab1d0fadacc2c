//! The walk's world: the course's true boxes on each leg's track (world frame: the robot
//! frame at the start) and the ground-truth referee. The referee judges the measured legs
//! against these boxes and the floor; it never sees perception's estimates.

use crate::Scenario;
use perception::tracks::TrackGeometry;
use planner_api::kinematics::{LegPose, Side};
use planner_api::{ExoParams, HeightProfile};
use serde::Serialize;

/// Points checked along each leg segment.
const POINTS_PER_SEGMENT: usize = 24;

/// The swing leg may touch the floor this far below it (m): the sole lands on the floor
/// and the controller's tracking error puts the measured sole a little under it at
/// touch-down (the bound the LCM end-to-end test also allows).
pub const FLOOR_TOLERANCE_M: f64 = 0.01;

/// A true box as one track sees it: its extent along y and its height (m, world frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrackBox {
    /// Near face (m).
    pub y0_m: f64,
    /// Far face (m).
    pub y1_m: f64,
    /// Height (m).
    pub height_m: f64,
    /// It stands until then (s of the walk; infinite unless the scenario removes it).
    pub until_s: f64,
}

/// The course's boxes per track, `[left, right]`.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Boxes overlapping each track in x.
    pub tracks: [Vec<TrackBox>; 2],
}

impl World {
    /// The boxes of `scenario` on the tracks of `params`'s feet.
    pub fn new(scenario: &Scenario, params: &ExoParams) -> Self {
        let geometry = TrackGeometry::new(params);
        let tracks = Side::BOTH.map(|side| {
            scenario
                .boxes
                .iter()
                .enumerate()
                .map(|(i, b)| (b.truth(), scenario.box_until_s(i)))
                .filter(|(t, _)| geometry.touched(t.x_range_m.0, t.x_range_m.1).contains(&side))
                .map(|(t, until_s)| TrackBox {
                    y0_m: t.distance_m,
                    y1_m: t.distance_m + t.length_m,
                    height_m: t.height_m,
                    until_s,
                })
                .collect()
        });
        Self { tracks }
    }

    /// The boxes on `side`'s track.
    pub fn boxes(&self, side: Side) -> &[TrackBox] {
        &self.tracks[side.index()]
    }

    /// The true profile of `side`'s track at 1 mm bins (world frame), `None` without boxes:
    /// the boxes that stay (a removed one is judged by [`penetration`] while it stands).
    pub fn profile(&self, side: Side) -> Result<Option<HeightProfile>, planner_api::PlanError> {
        let boxes: Vec<(f64, f64, f64)> = self
            .boxes(side)
            .iter()
            .filter(|b| b.until_s.is_infinite())
            .map(|b| (b.y0_m, b.y1_m, b.height_m))
            .collect();
        if boxes.is_empty() {
            return Ok(None);
        }
        HeightProfile::from_boxes(&boxes, 0.001).map(Some)
    }

    /// The box a foot resting with its heel at `heel_y_m` stands in, if any.
    pub fn box_under_foot(&self, side: Side, heel_y_m: f64, foot_m: f64) -> Option<&TrackBox> {
        self.boxes(side)
            .iter()
            .find(|b| heel_y_m < b.y1_m && heel_y_m + foot_m > b.y0_m)
    }
}

/// The parts of a leg the referee checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Part {
    /// Hip to knee.
    Thigh,
    /// Knee to heel.
    Shank,
    /// Heel to toe.
    Sole,
}

impl Part {
    /// Its name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Part::Thigh => "thigh",
            Part::Shank => "shank",
            Part::Sole => "sole",
        }
    }
}

/// A penetration the referee found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Penetration {
    /// Whose leg.
    pub side: Side,
    /// Which part.
    pub part: Part,
    /// How deep (m).
    pub depth_m: f64,
    /// Into what: a box (its near face's y) or `None` for the floor.
    pub box_y0_m: Option<f64>,
}

impl Penetration {
    /// The walk's reason for a collision in step `step` (0-based).
    pub fn reason(&self, step: usize) -> String {
        let into = self
            .box_y0_m
            .map_or("the floor".to_owned(), |y| format!("the box at y = {y:.3} m"));
        format!(
            "step {}: the {} {} went {:.1} mm into {into}",
            step + 1,
            self.side,
            self.part.as_str(),
            self.depth_m * 1e3
        )
    }
}

fn segments(pose: &LegPose) -> [(Part, nalgebra::Vector2<f64>, nalgebra::Vector2<f64>); 3] {
    [
        (Part::Thigh, pose.hip, pose.knee),
        (Part::Shank, pose.knee, pose.heel),
        (Part::Sole, pose.heel, pose.toe),
    ]
}

/// The deepest penetration of `pose` (world frame) into the boxes of its track, and into
/// the floor when `floor` (the support sole is on the floor by construction: not judged).
pub fn penetration(
    world: &World,
    side: Side,
    pose: &LegPose,
    floor: bool,
    now_s: f64,
) -> Option<Penetration> {
    let mut worst: Option<Penetration> = None;
    let mut consider = |p: Penetration| {
        if worst.is_none_or(|w| p.depth_m > w.depth_m) {
            worst = Some(p);
        }
    };
    for (part, a, b) in segments(pose) {
        for k in 0..=POINTS_PER_SEGMENT {
            let q = a + (b - a) * (k as f64 / POINTS_PER_SEGMENT as f64);
            for bx in world.boxes(side).iter().filter(|b| now_s < b.until_s) {
                if q.x > bx.y0_m && q.x < bx.y1_m && q.y < bx.height_m {
                    let depth = (q.x - bx.y0_m).min(bx.y1_m - q.x).min(bx.height_m - q.y);
                    consider(Penetration {
                        side,
                        part,
                        depth_m: depth,
                        box_y0_m: Some(bx.y0_m),
                    });
                }
            }
            if floor && q.y < -FLOOR_TOLERANCE_M {
                consider(Penetration {
                    side,
                    part,
                    depth_m: -q.y,
                    box_y0_m: None,
                });
            }
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn world() -> World {
        World {
            tracks: [
                Vec::new(),
                vec![TrackBox {
                    until_s: f64::INFINITY,
                    y0_m: 0.2,
                    y1_m: 0.4,
                    height_m: 0.1,
                }],
            ],
        }
    }

    fn pose(heel: (f64, f64), toe: (f64, f64)) -> LegPose {
        LegPose {
            hip: Vector2::new(0.0, 0.75),
            knee: Vector2::new(heel.0, heel.1 + 0.45),
            heel: Vector2::new(heel.0, heel.1),
            toe: Vector2::new(toe.0, toe.1),
        }
    }

    #[test]
    fn a_sole_through_a_box_is_found_with_its_depth() {
        let w = world();
        // The sole passes 4 cm under the box's top, in the right track only.
        let p = penetration(&w, Side::Right, &pose((0.25, 0.06), (0.5, 0.06)), true, 0.0).unwrap();
        // The shank ends at the heel, as deep as the sole there.
        assert!(matches!(p.part, Part::Sole | Part::Shank), "{p:?}");
        assert_eq!(p.box_y0_m, Some(0.2));
        assert!((p.depth_m - 0.04).abs() < 1e-9, "{p:?}");
        assert!(penetration(&w, Side::Left, &pose((0.25, 0.06), (0.5, 0.06)), true, 0.0).is_none());
        // Above the box: nothing.
        assert!(penetration(&w, Side::Right, &pose((0.25, 0.11), (0.5, 0.11)), true, 0.0).is_none());
    }

    #[test]
    fn the_floor_counts_beyond_its_tolerance_and_only_for_the_swing_leg() {
        let w = world();
        let below = pose((0.0, -0.02), (0.1, -0.02));
        let p = penetration(&w, Side::Left, &below, true, 0.0).unwrap();
        assert!(matches!(p.part, Part::Sole | Part::Shank), "{p:?}");
        assert_eq!(p.box_y0_m, None);
        assert!((p.depth_m - 0.02).abs() < 1e-9);
        assert!(penetration(&w, Side::Left, &below, false, 0.0).is_none());
        let grazing = pose((0.0, -0.009), (0.1, -0.009));
        assert!(penetration(&w, Side::Left, &grazing, true, 0.0).is_none());
    }
}
