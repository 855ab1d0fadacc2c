//! Footstep policies. `greedy` is the thesis: the best-scoring window of the current frame
//! (perception's foothold). `lookahead` searches sequences of the next K footholds,
//! alternating feet, over the perceived tracks of the current frame, and takes the first
//! foothold of the sequence that gets the pelvis farthest (then the thesis's score): a
//! short step now can be what lets the next steps pass a long box.

use perception::FootholdAnalysis;
use perception::tracks::Track;
use planner_api::kinematics::Side;
use planner_api::{ExoParams, HeightProfile};

pub use crate::settings::{DEFAULT_LOOKAHEAD_STEPS, MAX_LOOKAHEAD_STEPS, Policy};

/// Spacing of the candidate footholds (m).
const CANDIDATE_STEP_M: f64 = 0.02;

/// Least forward motion of a step's foot centroid (m): no step in place.
pub const MIN_ADVANCE_M: f64 = 0.05;

/// Share of the legs' full reach a double-support heel may use.
const REACH_SHARE: f64 = 0.95;

/// How far ahead of the pelvis a heel may stand in double support, at the hip's height
/// (m): 95 % of the legs' full reach. Half the heels' spread.
pub fn double_support_reach_m(exo: &ExoParams) -> f64 {
    let legs = exo.thigh_length_m + exo.shank_length_m;
    REACH_SHARE
        * (legs * legs - exo.hip_height_m * exo.hip_height_m)
            .max(0.0)
            .sqrt()
}

/// Where the feet are, world frame: heels' y (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stance {
    /// The foot that swings next.
    pub swing: Side,
    /// Its heel.
    pub swing_heel_y_m: f64,
    /// The other heel.
    pub support_heel_y_m: f64,
}

impl Stance {
    /// The pelvis, midway between the heels.
    pub fn pelvis_y_m(&self) -> f64 {
        (self.swing_heel_y_m + self.support_heel_y_m) / 2.0
    }

    fn after(&self, goal_centroid_y_m: f64, foot_m: f64) -> Stance {
        Stance {
            swing: self.swing.other(),
            swing_heel_y_m: self.support_heel_y_m,
            support_heel_y_m: goal_centroid_y_m - foot_m / 2.0,
        }
    }
}

/// Largest gap between seen floor points under a foothold (m): a hole in the view (a
/// shadow, a drop) is no place for a foot.
pub const MAX_FLOOR_GAP_M: f64 = 0.08;

/// One track as the search sees it, in the frame of the pelvis that took the picture, over
/// the whole frame (perception's tracks keep only what the next step can reach).
struct TrackView<'a> {
    track: &'a Track,
    /// The obstacle points in the track, every distance.
    profile: HeightProfile,
    enlarged: Option<HeightProfile>,
    /// The obstacle points enlarged by the landing margin too: where no foot may land.
    landing: Option<HeightProfile>,
    /// Per cluster in the track: its sorted y and eq. 2.10's distance.
    clusters: Vec<(Vec<f64>, f64)>,
    /// The seen floor points' y in the track, sorted.
    floor: Vec<f64>,
    /// The farthest a toe may reach: a drop's edge less the safe distance (m).
    toe_limit_y_m: Option<f64>,
}

impl TrackView<'_> {
    /// Whether the foot on [a, b] stands on seen floor, off every obstacle and at eq.
    /// 2.10's distance from each.
    fn valid(&self, a: f64, b: f64) -> bool {
        let i = self.floor.partition_point(|&y| y < a);
        let Some(&first) = self.floor.get(i) else {
            return false;
        };
        let mut last = a;
        let mut gap_ok = first - a <= MAX_FLOOR_GAP_M;
        for &y in self.floor[i..].iter().take_while(|&&y| y <= b) {
            gap_ok &= y - last <= MAX_FLOOR_GAP_M;
            last = y;
        }
        gap_ok &= b - last <= MAX_FLOOR_GAP_M;
        gap_ok
            && self.toe_limit_y_m.is_none_or(|limit| b <= limit)
            && self.clusters.iter().all(|(ys, min)| {
                let k = ys.partition_point(|&y| y < a);
                let inside = ys.get(k).is_some_and(|&y| y <= b);
                let before = k.checked_sub(1).map_or(f64::INFINITY, |j| a - ys[j]);
                let after = ys.get(k).map_or(f64::INFINITY, |&y| y - b);
                !inside && before.min(after) >= *min
            })
    }
}

/// The search over the current frame.
pub struct Lookahead<'a> {
    exo: &'a ExoParams,
    views: [TrackView<'a>; 2],
    /// The pelvis's world y when the frame was taken (m).
    origin_y_m: f64,
    steps: usize,
}

/// The track's obstacles as the swing's start and goal must avoid them: enlarged by half
/// the foot and the margin, the goal's by `landing_margin_m` more.
fn enlarged(profile: &HeightProfile, exo: &ExoParams, landing_margin_m: f64) -> Option<HeightProfile> {
    profile
        .enlarge(exo.enlarge_dy_m() + landing_margin_m, exo.enlarge_dz_m())
        .ok()
}

impl<'a> Lookahead<'a> {
    /// The search over `analysis`, taken with the pelvis at world `origin_y_m`.
    pub fn new(analysis: &'a FootholdAnalysis, exo: &'a ExoParams, origin_y_m: f64, steps: usize) -> Self {
        let geometry = perception::tracks::TrackGeometry::new(exo);
        let views = Side::BOTH.map(|side| {
            let track = analysis.track(side);
            let mut points = Vec::new();
            let mut clusters = Vec::new();
            let mut keys = Vec::new();
            for o in &analysis.obstacles {
                let mut ys = Vec::new();
                let mut top = f64::NEG_INFINITY;
                for p in o
                    .points_robot
                    .iter()
                    .filter(|p| geometry.side_of(p.x) == Some(side))
                {
                    ys.push(p.y);
                    points.push((p.y, p.z));
                    top = top.max(p.z);
                }
                if !ys.is_empty() {
                    perception::tracks::sort_by_total_order(&mut ys, &mut keys);
                    // The cluster's height inside the track, as perception's tracks judge it.
                    let h = o.height_m.min(top);
                    clusters.push((ys, exo.min_obstacle_distance_m(h)));
                }
            }
            // A profile that cannot be built (or enlarged) leaves the track without
            // footholds: nothing is planned on what was not understood.
            let profile = HeightProfile::from_points(points, planner_api::DEFAULT_BIN_M);
            let enlarged = profile.as_ref().ok().and_then(|p| enlarged(p, exo, 0.0));
            let mut floor: Vec<f64> = analysis
                .floor_robot
                .iter()
                .filter(|p| geometry.side_of(p.x) == Some(side))
                .map(|p| p.y)
                .collect();
            floor.sort_unstable_by(f64::total_cmp);
            if enlarged.is_none() {
                floor.clear();
            }
            TrackView {
                track,
                profile: profile.unwrap_or_else(|_| track.profile.clone()),
                landing: enlarged.clone(),
                enlarged,
                clusters,
                floor,
                toe_limit_y_m: track.drop_y_m.map(|d| d - exo.safe_dist_m),
            }
        });
        Self {
            exo,
            views,
            origin_y_m,
            steps: steps.clamp(1, MAX_LOOKAHEAD_STEPS),
        }
    }

    /// The same search, its footholds kept `margin_m` more from every obstacle than the
    /// swing's enlargement asks (a landing the next swing must start from, when the map it
    /// is planned from may have drifted by that much): [`FootstepOptions::landing_margin_m`].
    /// A margin that is not a finite value ≥ 0 leaves no foothold.
    ///
    /// [`FootstepOptions::landing_margin_m`]: crate::FootstepOptions::landing_margin_m
    pub fn with_landing_margin_m(mut self, margin_m: f64) -> Self {
        for view in &mut self.views {
            view.landing = match margin_m.is_finite() && margin_m >= 0.0 && view.enlarged.is_some() {
                true => enlarged(&view.profile, self.exo, margin_m),
                false => None,
            };
        }
        self
    }

    /// The valid footholds of `side` (world centroid y), in increasing y: the foot inside
    /// the seen floor, no obstacle under it, eq. 2.10's distance from every cluster.
    pub fn candidates(&self, side: Side) -> Vec<f64> {
        let view = &self.views[side.index()];
        let (Some(&lo), Some(&hi)) = (view.floor.first(), view.floor.last()) else {
            return Vec::new();
        };
        let half = self.exo.foot_length_m / 2.0;
        let n = ((hi - lo - 2.0 * half) / CANDIDATE_STEP_M).floor();
        if n.is_nan() || n < 0.0 {
            return Vec::new();
        }
        (0..=n as usize)
            .map(|k| lo + half + k as f64 * CANDIDATE_STEP_M)
            .filter(|&c| view.valid(c - half, c + half))
            .map(|c| c + self.origin_y_m)
            .collect()
    }

    /// Whether the swing of `stance` to the world centroid `goal` is admissible: within the
    /// longest step of the pelvis, forward, reachable, over an obstacle below the blocking
    /// height whose enlargement stays under the max step height, off it at both ends.
    pub fn admissible(&self, stance: &Stance, goal: f64) -> bool {
        let exo = self.exo;
        let pelvis = stance.pelvis_y_m();
        let start = stance.swing_heel_y_m + exo.foot_length_m / 2.0;
        if goal - pelvis > exo.max_step_length_m || goal < start + MIN_ADVANCE_M {
            return false;
        }
        let reach = double_support_reach_m(exo);
        let new_heel = goal - exo.foot_length_m / 2.0;
        if (new_heel - stance.support_heel_y_m) / 2.0 > reach {
            return false;
        }
        let view = &self.views[stance.swing.index()];
        let Some(enlarged) = &view.enlarged else {
            return false;
        };
        let (s, g) = (start - self.origin_y_m, goal - self.origin_y_m);
        let lands_clear = view.landing.as_ref().is_some_and(|l| l.height_at(g).is_none());
        if enlarged.height_at(s).is_some() || !lands_clear {
            return false;
        }
        if enlarged
            .max_height_between(s, g)
            .is_some_and(|h| h > exo.max_step_height_m)
        {
            return false;
        }
        view.profile
            .max_height_between(s, g)
            .is_none_or(|h| h < exo.max_obstacle_height_m)
    }

    /// The thesis's score of a foothold: the mean score of the floor points under the foot.
    fn score(&self, side: Side, goal: f64) -> f64 {
        let half = self.exo.foot_length_m / 2.0;
        let c = goal - self.origin_y_m;
        let under: Vec<f64> = self.views[side.index()]
            .track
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

    /// The farthest pelvis any sequence of up to `depth` admissible steps from `stance`
    /// reaches.
    fn best_progress(&self, stance: &Stance, depth: usize, candidates: &[Vec<f64>; 2]) -> f64 {
        let here = stance.pelvis_y_m();
        if depth == 0 {
            return here;
        }
        let reach = stance.pelvis_y_m() + self.exo.max_step_length_m;
        let mine = &candidates[stance.swing.index()];
        if depth == 1 {
            // The last step: the pelvis ends farther the farther the foot lands, so the
            // farthest admissible foothold is the best one.
            return mine
                .iter()
                .rev()
                .filter(|&&g| g <= reach)
                .find(|&&g| self.admissible(stance, g))
                .map_or(here, |&g| {
                    stance.after(g, self.exo.foot_length_m).pelvis_y_m().max(here)
                });
        }
        mine.iter()
            .take_while(|&&g| g <= reach)
            .filter(|&&g| self.admissible(stance, g))
            .map(|&g| self.best_progress(&stance.after(g, self.exo.foot_length_m), depth - 1, candidates))
            .fold(here, f64::max)
    }

    /// The first foothold (world centroid y) of the best sequence from `stance`, `None`
    /// when no admissible step exists.
    pub fn choose(&self, stance: &Stance) -> Option<f64> {
        self.ranked(stance).first().copied()
    }

    /// Every admissible first foothold (world centroid y), best first: by the progress of
    /// the best sequence it starts (to the millimetre), then by the thesis's score. The
    /// walk plans the first and falls back on the next when the planner or a gate refuses
    /// it (the search does not model every constraint of the swing).
    pub fn ranked(&self, stance: &Stance) -> Vec<f64> {
        let candidates = Side::BOTH.map(|s| self.candidates(s));
        let mut keyed: Vec<(f64, f64, f64)> = candidates[stance.swing.index()]
            .iter()
            .filter(|&&g| self.admissible(stance, g))
            .map(|&g| {
                let progress = self.best_progress(
                    &stance.after(g, self.exo.foot_length_m),
                    self.steps - 1,
                    &candidates,
                );
                ((progress * 1000.0).round(), self.score(stance.swing, g), g)
            })
            .collect();
        // Stable: among equal keys the nearer foothold stays first.
        keyed.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.total_cmp(&a.1)));
        keyed.into_iter().map(|k| k.2).collect()
    }
}
