//! The walk's world: the course's true boxes on each leg's track (world frame: the robot
//! frame at the start) and the ground-truth referee. The referee judges the measured legs
//! against these boxes and the floor; it never sees perception's estimates.

use crate::Scenario;
use perception::tracks::TrackGeometry;
use planner_api::kinematics::{LegPose, Side};
use planner_api::referee::leg_clearance;
use planner_api::{ExoParams, HeightProfile, PlanError};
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

/// A measured instant, world frame: the legs as the referee judged them (a landed swing leg
/// in its touch-down pose).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracePoint {
    /// Simulated time since the start (s).
    pub t_s: f64,
    /// The left leg.
    pub left: LegPose,
    /// The right leg.
    pub right: LegPose,
}

/// The step being judged.
#[derive(Debug, Clone)]
struct Judging {
    /// 0-based.
    index: usize,
    swing: Side,
    /// The swing leg's pose when it was last in the air.
    touchdown: Option<LegPose>,
    /// The swing foot centroid's highest point in the air (m).
    peak_m: Option<f64>,
    /// The legs as judged, per side, `(s, pose)`, for the step's clearance.
    poses: [Vec<(f64, LegPose)>; 2],
    /// Its clearance is still being measured (it has not landed).
    open: bool,
}

/// What the referee found of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepVerdict {
    /// The legs' least distance from the true boxes during the step (m); `None` without a
    /// box on either track.
    pub leg_clearance_m: Option<f64>,
    /// The swing foot centroid's highest point in the air (m).
    pub peak_m: Option<f64>,
}

/// The ground-truth referee of a walk. Every judged instant, both legs are checked
/// against the true boxes of their tracks, and the swing leg against the floor while it
/// is in the air; after its touch-down the swing leg is judged in its touch-down pose (the
/// simulated joints have no ground contact to stop the controller's settling, which would
/// swing a landed leg back and below the floor). At the end of a step it gives the step's
/// least leg clearance.
#[derive(Debug, Clone)]
pub struct Referee {
    world: World,
    profiles: [Option<HeightProfile>; 2],
    collisions: usize,
    first_penetration: Option<(usize, Penetration)>,
    min_clearance_m: Option<f64>,
    trace: Vec<TracePoint>,
    step: Option<Judging>,
}

impl Referee {
    /// The referee of `scenario`'s true boxes on the tracks of `exo`'s feet.
    pub fn new(scenario: &Scenario, exo: &ExoParams) -> Result<Self, PlanError> {
        Self::of(World::new(scenario, exo))
    }

    /// The referee of `world`.
    pub fn of(world: World) -> Result<Self, PlanError> {
        let profiles = [world.profile(Side::Left)?, world.profile(Side::Right)?];
        Ok(Self {
            world,
            profiles,
            collisions: 0,
            first_penetration: None,
            min_clearance_m: None,
            trace: Vec::new(),
            step: None,
        })
    }

    /// The true world it judges against.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Step `index` (0-based) of `swing` starts being judged; the one before ends.
    pub fn begin_step(&mut self, index: usize, swing: Side) {
        self.end_step();
        self.step = Some(Judging {
            index,
            swing,
            touchdown: None,
            peak_m: None,
            poses: [Vec::new(), Vec::new()],
            open: true,
        });
    }

    /// Judges the measured legs `poses` (world frame) at `t_s` (s since the start): the
    /// current step's swing leg is in the air while `airborne`. At a `sample` instant it
    /// also keeps the legs for the step's clearance, its peak, its touch-down pose and the
    /// trace. Returns the legs as judged.
    pub fn judge(&mut self, t_s: f64, poses: &[LegPose; 2], airborne: bool, sample: bool) -> [LegPose; 2] {
        let mut judged = *poses;
        let (swing, index) = match &mut self.step {
            Some(s) => {
                // The touch-down pose and the peak are kept at the sampled instants, as
                // every judge samples them alike (the walk's ticks and the sim's joint
                // statuses meet there).
                if airborne && sample {
                    s.touchdown = Some(poses[s.swing.index()]);
                    let c = poses[s.swing.index()].centroid().y;
                    s.peak_m = Some(s.peak_m.map_or(c, |p| p.max(c)));
                } else if let (false, Some(t)) = (airborne, s.touchdown) {
                    judged[s.swing.index()] = t;
                }
                (Some(s.swing), s.index)
            }
            None => (None, 0),
        };
        let mut hit = false;
        for side in Side::BOTH {
            let floor = airborne && swing == Some(side);
            if let Some(p) = penetration(&self.world, side, &judged[side.index()], floor, t_s) {
                hit = true;
                if self
                    .first_penetration
                    .is_none_or(|(i, f)| i == index && p.depth_m > f.depth_m)
                {
                    self.first_penetration = Some((index, p));
                }
            }
        }
        self.collisions += usize::from(hit);
        if sample {
            if let Some(s) = self.step.as_mut().filter(|s| s.open) {
                for side in Side::BOTH {
                    s.poses[side.index()].push((t_s, judged[side.index()]));
                }
            }
            self.trace.push(TracePoint {
                t_s,
                left: judged[0],
                right: judged[1],
            });
        }
        judged
    }

    /// Ends the current step (if any) at its landing: its least leg clearance and peak.
    /// Until the next step begins, its swing leg stays judged in its touch-down pose.
    pub fn end_step(&mut self) -> Option<StepVerdict> {
        let s = self.step.as_mut().filter(|s| s.open)?;
        s.open = false;
        let poses = std::mem::take(&mut s.poses);
        let peak_m = s.peak_m;
        let clearance = Side::BOTH
            .into_iter()
            .filter_map(|side| {
                let profile = self.profiles[side.index()].as_ref()?;
                leg_clearance(poses[side.index()].iter().map(|(t, p)| (*t, p)), profile).min_distance_m
            })
            .reduce(f64::min);
        if let Some(c) = clearance {
            self.min_clearance_m = Some(self.min_clearance_m.map_or(c, |m| m.min(c)));
        }
        Some(StepVerdict {
            leg_clearance_m: clearance,
            peak_m,
        })
    }

    /// Judged instants with a penetrating leg.
    pub fn collisions(&self) -> usize {
        self.collisions
    }

    /// The first step with a penetration (0-based) and its deepest one.
    pub fn first_penetration(&self) -> Option<(usize, Penetration)> {
        self.first_penetration
    }

    /// The least leg clearance over the steps ended so far (m).
    pub fn min_clearance_m(&self) -> Option<f64> {
        self.min_clearance_m
    }

    /// The sampled instants, as judged.
    pub fn trace(&self) -> &[TracePoint] {
        &self.trace
    }

    /// The sampled instants, as judged, taken out.
    pub fn take_trace(&mut self) -> Vec<TracePoint> {
        std::mem::take(&mut self.trace)
    }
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
        // The shank ends at the heel, as deep as the sole there: the first part found at
        // the deepest is reported (thigh, shank, sole).
        assert_eq!(p.part, Part::Shank, "{p:?}");
        assert_eq!(p.box_y0_m, Some(0.2));
        assert!((p.depth_m - 0.04).abs() < 1e-9, "{p:?}");
        assert!(penetration(&w, Side::Left, &pose((0.25, 0.06), (0.5, 0.06)), true, 0.0).is_none());
        // Above the box: nothing.
        assert!(penetration(&w, Side::Right, &pose((0.25, 0.11), (0.5, 0.11)), true, 0.0).is_none());
    }

    #[test]
    fn touching_a_face_the_top_or_the_floor_tolerance_is_no_penetration() {
        let w = world();
        // A shank straight down on the far face (x = 0.4), a sole lying on the top, a leg
        // lying exactly at the floor's tolerance.
        let on_face = LegPose {
            hip: Vector2::new(0.4, 0.9),
            knee: Vector2::new(0.4, 0.45),
            heel: Vector2::new(0.4, 0.0),
            toe: Vector2::new(0.65, 0.0),
        };
        let on_top = pose((0.2, 0.1), (0.4, 0.1));
        let z = -FLOOR_TOLERANCE_M;
        let at_tolerance = LegPose {
            hip: Vector2::new(-0.4, z),
            knee: Vector2::new(-0.3, z),
            heel: Vector2::new(-0.2, z),
            toe: Vector2::new(-0.05, z),
        };
        for (what, p) in [("face", on_face), ("top", on_top), ("floor", at_tolerance)] {
            assert_eq!(penetration(&w, Side::Right, &p, true, 0.0), None, "{what}");
        }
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

    /// Box 0 on the right track (removed at 2 s), box 1 on the left, box 2 across both,
    /// box 3 beside both tracks.
    const COURSE: &str = "[[box]]\ncenter_x_m = 0.10\nnear_y_m = 0.50\nlength_m = 0.20\nwidth_m = 0.10\nheight_m = 0.10\n\
        [[box]]\ncenter_x_m = -0.10\nnear_y_m = 1.00\nlength_m = 0.10\nwidth_m = 0.10\nheight_m = 0.05\n\
        [[box]]\ncenter_x_m = 0.0\nnear_y_m = 2.00\nlength_m = 0.05\nwidth_m = 0.60\nheight_m = 0.03\n\
        [[box]]\ncenter_x_m = 1.0\nnear_y_m = 0.50\nlength_m = 0.20\nwidth_m = 0.10\nheight_m = 0.30\n\
        [[removal]]\nbox = 0\nafter_s = 2.0\n";

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn the_world_puts_each_box_on_the_tracks_it_reaches() {
        let scenario = Scenario::from_toml(COURSE, "course.toml").unwrap();
        let w = World::new(&scenario, &ExoParams::default());
        let spans = |side: Side| -> Vec<(f64, f64, f64, f64)> {
            w.boxes(side)
                .iter()
                .map(|b| (b.y0_m, b.y1_m, b.height_m, b.until_s))
                .collect()
        };
        let (right, left) = (spans(Side::Right), spans(Side::Left));
        assert_eq!(right.len(), 2, "{right:?}");
        assert_eq!(left.len(), 2, "{left:?}");
        for (got, want) in right
            .iter()
            .zip([(0.50, 0.70, 0.10, 2.0), (2.00, 2.05, 0.03, f64::INFINITY)])
        {
            assert!(
                close(got.0, want.0) && close(got.1, want.1) && close(got.2, want.2),
                "{got:?}"
            );
            assert_eq!(got.3, want.3);
        }
        for (got, want) in left.iter().zip([(1.00, 1.10, 0.05), (2.00, 2.05, 0.03)]) {
            assert!(
                close(got.0, want.0) && close(got.1, want.1) && close(got.2, want.2),
                "{got:?}"
            );
            assert_eq!(got.3, f64::INFINITY);
        }
        // The profile holds the boxes that stay: the removed one is not in it.
        let profile = w.profile(Side::Right).unwrap().unwrap();
        assert_eq!(profile.height_at(0.60), None);
        assert!(close(profile.height_at(2.02).unwrap(), 0.03));
        let beside = Scenario::from_toml(
            &COURSE[COURSE.find("[[box]]\ncenter_x_m = 1.0").unwrap()..COURSE.find("[[removal]]").unwrap()],
            "beside.toml",
        )
        .unwrap();
        let empty = World::new(&beside, &ExoParams::default());
        assert!(empty.boxes(Side::Left).is_empty() && empty.boxes(Side::Right).is_empty());
        assert_eq!(empty.profile(Side::Right).unwrap(), None);
    }

    #[test]
    fn a_foot_stands_in_a_box_only_when_it_overlaps_it() {
        let w = world();
        let foot = 0.25;
        for (heel, inside) in [
            (0.4, false),
            (0.4 - 1e-6, true),
            (0.2 - foot, false),
            (0.2 - foot + 1e-6, true),
            (0.25, true),
        ] {
            assert_eq!(
                w.box_under_foot(Side::Right, heel, foot).is_some(),
                inside,
                "heel at {heel}"
            );
            assert!(w.box_under_foot(Side::Left, heel, foot).is_none());
        }
    }

    #[test]
    fn the_depth_is_to_the_nearest_face_and_the_deepest_wins() {
        let w = world();
        // A shank straight down into the box 2 cm before its far face, 1 cm after its near
        // face (the knee 45 cm above the heel, the heel on the floor).
        for (x, toe, depth) in [(0.38, 0.381, 0.02), (0.21, 0.209, 0.01)] {
            let p = penetration(&w, Side::Right, &pose((x, 0.0), (toe, 0.0)), false, 0.0).unwrap();
            assert!(close(p.depth_m, depth), "{x}: {p:?}");
        }
        // 3 cm into the floor beats 1 cm into the box.
        let both = pose((-0.2, -0.03), (0.21, -0.03));
        let p = penetration(&w, Side::Right, &both, true, 0.0).unwrap();
        assert!(close(p.depth_m, 0.03) && p.box_y0_m.is_none(), "{p:?}");
        // A removed box is met until it goes.
        let mut gone = world();
        gone.tracks[1][0].until_s = 2.0;
        let inside = pose((0.25, 0.06), (0.5, 0.06));
        assert!(penetration(&gone, Side::Right, &inside, true, 1.99).is_some());
        assert!(penetration(&gone, Side::Right, &inside, true, 2.0).is_none());
    }

    #[test]
    fn a_penetration_says_where_it_went() {
        let into_box = Penetration {
            side: Side::Right,
            part: Part::Sole,
            depth_m: 0.04,
            box_y0_m: Some(0.2),
        };
        assert_eq!(
            into_box.reason(2),
            "step 3: the right sole went 40.0 mm into the box at y = 0.200 m"
        );
        let into_floor = Penetration {
            box_y0_m: None,
            part: Part::Thigh,
            ..into_box
        };
        assert_eq!(
            into_floor.reason(0),
            "step 1: the right thigh went 40.0 mm into the floor"
        );
        assert_eq!(Part::Shank.as_str(), "shank");
    }

    #[test]
    fn the_referee_counts_instants_and_keeps_the_first_step_hit_at_its_deepest() {
        let mut r = Referee::of(world()).unwrap();
        let clear = pose((-0.3, 0.0), (-0.05, 0.0));
        let shallow = pose((0.25, 0.08), (0.5, 0.08));
        let deep = pose((0.25, 0.05), (0.5, 0.05));
        let deeper = pose((0.25, 0.02), (0.5, 0.02));
        r.begin_step(0, Side::Right);
        r.judge(0.0, &[clear, clear], true, true);
        assert_eq!((r.collisions(), r.first_penetration()), (0, None));
        // Both legs in at one instant count once; the left track has no box.
        r.judge(0.1, &[shallow, shallow], true, true);
        r.judge(0.2, &[deep, deep], true, false);
        r.judge(0.3, &[shallow, shallow], true, true);
        assert_eq!(r.collisions(), 3);
        let (step, p) = r.first_penetration().unwrap();
        assert_eq!((step, p.side), (0, Side::Right));
        assert!(close(p.depth_m, 0.05), "{p:?}");
        // A deeper one in a later step does not replace the first step's.
        r.begin_step(1, Side::Left);
        r.judge(1.0, &[clear, deeper], true, true);
        assert_eq!(r.collisions(), 4);
        let (step, p) = r.first_penetration().unwrap();
        assert_eq!(step, 0);
        assert!(close(p.depth_m, 0.05), "{p:?}");
    }

    #[test]
    fn the_floor_is_judged_for_the_swing_leg_in_the_air_only_and_ties_keep_the_first() {
        // The support leg's sole 2 cm below the floor: on the floor by construction.
        let mut r = Referee::of(world()).unwrap();
        let sunk = pose((-0.3, -0.02), (-0.05, -0.02));
        let up = pose((-0.3, 0.05), (-0.05, 0.05));
        r.begin_step(0, Side::Right);
        r.judge(0.0, &[sunk, up], true, true);
        assert_eq!(r.collisions(), 0);
        // The swing leg down there while in the air is a collision.
        r.judge(0.1, &[up, sunk], true, true);
        assert_eq!(r.collisions(), 1);
        // A box on each track and both legs as deep in theirs: the left, judged first, is
        // kept.
        let both = World {
            tracks: [world().tracks[1].clone(), world().tracks[1].clone()],
        };
        let mut r = Referee::of(both).unwrap();
        let inside = pose((0.25, 0.05), (0.5, 0.05));
        r.begin_step(0, Side::Right);
        r.judge(0.0, &[inside, inside], true, true);
        assert_eq!(r.first_penetration().map(|(_, p)| p.side), Some(Side::Left));
    }

    #[test]
    fn a_landed_leg_is_judged_in_its_touch_down_pose() {
        let mut r = Referee::of(world()).unwrap();
        let support = pose((0.0, 0.0), (0.25, 0.0));
        let high = pose((0.2, 0.2), (0.45, 0.2));
        let low = pose((0.5, 0.01), (0.75, 0.01));
        // Settling after touch-down swings the measured leg back into the box.
        let settled = pose((0.25, 0.05), (0.5, 0.05));
        r.begin_step(0, Side::Right);
        r.judge(0.0, &[support, high], true, true);
        // An unsampled instant keeps no peak nor touch-down.
        r.judge(0.05, &[support, pose((0.2, 0.3), (0.45, 0.3))], true, false);
        r.judge(0.1, &[support, low], true, true);
        let judged = r.judge(0.2, &[support, settled], false, true);
        assert_eq!(judged, [support, low]);
        assert_eq!(r.collisions(), 0);
        let trace: Vec<(f64, LegPose)> = r.trace().iter().map(|t| (t.t_s, t.right)).collect();
        assert_eq!(trace, vec![(0.0, high), (0.1, low), (0.2, low)]);
        let verdict = r.end_step().unwrap();
        assert!(close(verdict.peak_m.unwrap(), 0.2), "{verdict:?}");
        assert_eq!(r.take_trace().len(), 3);
        assert!(r.trace().is_empty());
    }

    #[test]
    fn a_step_ends_once_with_its_least_clearance_and_the_walk_keeps_the_least() {
        let mut r = Referee::of(world()).unwrap();
        assert_eq!(r.end_step(), None, "no step to end");
        // The right sole 3 cm over the box's top, then 5 cm in the next step.
        let over = |dz: f64| pose((0.15, 0.1 + dz), (0.45, 0.1 + dz));
        let support = pose((0.0, 0.0), (0.25, 0.0));
        r.begin_step(0, Side::Right);
        r.judge(0.0, &[support, over(0.03)], true, true);
        r.judge(0.1, &[support, over(0.01)], true, false);
        let v = r.end_step().unwrap();
        assert!(close(v.leg_clearance_m.unwrap(), 0.03), "{v:?}");
        assert_eq!(r.end_step(), None, "a step ends once");
        r.begin_step(1, Side::Right);
        r.judge(1.0, &[support, over(0.05)], true, true);
        // Beginning the next step ends this one.
        r.begin_step(2, Side::Left);
        assert!(close(r.min_clearance_m().unwrap(), 0.03));
        assert_eq!(r.world(), &world());
    }
}
