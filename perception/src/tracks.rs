//! Tracks and footholds (thesis algorithms 6–9, as DESIGN.md fixes them).
//!
//! Each foot moves forward in its track (`gap/2 < |x| < gap/2 + foot width`, left at
//! x < 0). Per track: the obstacle height profile and max height; a score for each floor
//! point, a Gaussian in y (mean max step/2, σ 0.30 m) times a truncated linear ramp of the
//! distance to the nearest obstacle (0 closer than the minimum distance, 1 beyond it plus
//! 5 cm); and a foot-long window sliding in 1 cm steps, whose best mean score gives the
//! foothold (window centre). A window with a zero-score point, without floor points, or
//! closer to an obstacle than its minimum distance is invalid.
//!
//! Minimum distance (eq. 2.10, for the foot's edge): `height + safe − foot/2`, from each
//! obstacle cluster's own height (the thesis's proposed fix of case (e)), or from the
//! track's max height as the thesis does. Every height here — a cluster's, the track's
//! max, the one that blocks — is the cluster's inside the track: the lower of its own
//! height and its highest point there, never the whole cluster's alone. The nearest obstacle is found by binary search
//! in the cluster's sorted y values (algorithm 7 as printed does not take the nearest).

use nalgebra::Vector3;
use planner_api::kinematics::Side;
use planner_api::{ExoParams, HeightProfile, PlanError};
use serde::{Deserialize, Serialize};

use crate::Obstacle;

/// How the minimum distance is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MinDistance {
    /// From each cluster's own height.
    #[default]
    PerCluster,
    /// From the track's max obstacle height (the thesis).
    PerTrack,
}

/// Where the tracks are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackGeometry {
    /// Inner gap between the feet (m).
    pub gap_m: f64,
    /// Foot width (m).
    pub width_m: f64,
    /// Longest step (m).
    pub max_step_m: f64,
    /// Height of the camera over the robot frame's origin (m), when the floor points are
    /// a frame's: a drop's edge is then taken back along the camera's ray
    /// ([`Self::along_ray_to_floor`]).
    pub camera_height_m: Option<f64>,
}

impl TrackGeometry {
    /// From the user parameters.
    pub fn new(p: &ExoParams) -> Self {
        Self {
            gap_m: p.feet_gap_m,
            width_m: p.foot_width_m,
            max_step_m: p.max_step_length_m,
            camera_height_m: None,
        }
    }

    /// The same tracks, for floor points seen by a camera `camera_height_m` over the
    /// robot frame's origin (as [`crate::RobotFrame`] puts it).
    pub fn seen_from(self, camera_height_m: f64) -> Self {
        Self {
            camera_height_m: Some(camera_height_m),
            ..self
        }
    }

    /// How far ahead (y, m) the camera's ray through the floor point `p` meets the floor,
    /// for a point below it (`p.y` otherwise, and without a camera):
    /// [`crate::along_ray_to_floor`].
    pub fn along_ray_to_floor(&self, p: &Vector3<f64>) -> f64 {
        self.camera_height_m
            .map_or(p.y, |h| crate::along_ray_to_floor(h, p).y)
    }

    /// The track of a lateral position (algorithm 6), `None` outside both.
    pub fn side_of(&self, x: f64) -> Option<Side> {
        let a = x.abs();
        let side = if x >= 0.0 { Side::Right } else { Side::Left };
        (a > self.gap_m / 2.0 && a < self.gap_m / 2.0 + self.width_m).then_some(side)
    }

    /// The tracks an x extent overlaps, left first.
    pub fn touched(&self, x0: f64, x1: f64) -> Vec<Side> {
        let mut out = Vec::new();
        self.touched_into(x0, x1, &mut out);
        out
    }

    /// [`Self::touched`] into `out` (cleared first).
    pub fn touched_into(&self, x0: f64, x1: f64, out: &mut Vec<Side>) {
        let (inner, outer) = (self.gap_m / 2.0, self.gap_m / 2.0 + self.width_m);
        out.clear();
        if x0 < -inner && x1 > -outer {
            out.push(Side::Left);
        }
        if x1 > inner && x0 < outer {
            out.push(Side::Right);
        }
    }
}

/// The verdict on a track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// No obstacle in the track.
    Free,
    /// Obstacles to step over, and a foothold.
    Obstacle,
    /// An obstacle at or above the low-obstacle limit: no step into this track.
    Blocked,
    /// No window is valid.
    NoValidWindow,
    /// A drop (a hole, a kerb, a stair going down) within the step's reach, and no valid
    /// foothold before it.
    Drop,
}

impl Verdict {
    /// Its name in reports, JSON and messages (as it serialises): `free`, `obstacle`,
    /// `blocked`, `no-valid-window`, `drop`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Free => "free",
            Verdict::Obstacle => "obstacle",
            Verdict::Blocked => "blocked",
            Verdict::NoValidWindow => "no-valid-window",
            Verdict::Drop => "drop",
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One track's analysis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Track {
    /// Whose track.
    pub side: Side,
    /// Height of the highest obstacle cluster inside the track, from its points there (m).
    pub max_height_m: Option<f64>,
    /// The thesis's per-track minimum distance for the foot's edge (m).
    pub min_dist_m: Option<f64>,
    /// Per-cluster minimum distances `(cluster index, m)`.
    pub cluster_min_dist_m: Vec<(usize, f64)>,
    /// Chosen foothold: foot centroid y (m).
    pub foothold_y_m: Option<f64>,
    /// Its mean score.
    pub score: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// Obstacle height profile (robot frame y–z) of the track.
    #[serde(skip)]
    pub profile: HeightProfile,
    /// Scored floor points `(x, y, score)`.
    #[serde(skip)]
    pub scored: Vec<(f64, f64, f64)>,
    /// The obstacle clusters in the track, with their eq. 2.10 distances.
    #[serde(skip)]
    pub clusters: Vec<TrackCluster>,
    /// Where the nearest drop in the track begins: the last floor seen before its first
    /// point below the floor, or before a stretch of missing floor (m); no foothold window
    /// reaches it.
    pub drop_y_m: Option<f64>,
}

/// An obstacle cluster's points inside one track, along y.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackCluster {
    /// The cluster's index in the analysis's obstacles.
    pub index: usize,
    /// The y of its points in the track, sorted (m).
    pub sorted_y: Vec<f64>,
    /// Its height inside the track: the lower of the cluster's height and its highest
    /// point there (m).
    pub height_m: f64,
    /// The least distance a foot's edge keeps from it, eq. 2.10 (m).
    pub min_dist_m: f64,
}

impl TrackCluster {
    /// Distance from `y` to the nearest of the points along y (m).
    pub fn nearest(&self, y: f64) -> f64 {
        let i = self.sorted_y.partition_point(|&v| v < y);
        let after = self.sorted_y.get(i).map_or(f64::INFINITY, |v| v - y);
        let before = i.checked_sub(1).map_or(f64::INFINITY, |j| y - self.sorted_y[j]);
        after.min(before)
    }

    /// Distance from the interval [a, b] to the cluster's points along y.
    pub fn interval_distance(&self, a: f64, b: f64) -> f64 {
        if self.any_within(a, b) {
            return 0.0;
        }
        self.nearest(a).min(self.nearest(b))
    }

    /// Whether a point's y lies in [a, b].
    pub fn any_within(&self, a: f64, b: f64) -> bool {
        let i = self.sorted_y.partition_point(|&v| v < a);
        self.sorted_y.get(i).is_some_and(|&v| v <= b)
    }
}

/// Gaussian density (algorithm 7's `gaussianDensity`).
fn gaussian(y: f64, mean: f64, sigma: f64) -> f64 {
    (-(y - mean).powi(2) / (2.0 * sigma * sigma)).exp() / (sigma * (2.0 * std::f64::consts::PI).sqrt())
}

/// Settings of the track scoring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoreSettings {
    /// σ of the Gaussian (m). Thesis: 0.30.
    pub sigma_m: f64,
    /// Extra distance of full score beyond the minimum distance (m). Thesis: 0.05.
    pub ramp_m: f64,
    /// Window step (m). Thesis: 0.01.
    pub window_step_m: f64,
    /// Minimum distance mode.
    pub min_distance: MinDistance,
}

/// Where a drop begins in the `side` track: the last floor point before the nearest drop
/// point ahead of the feet, among the floor points in the drop's strip of the track (its x
/// within a cell of the drop points near the nearest), or that drop point when no floor is
/// seen before it there. Floor beside a narrow hole does not move its edge. A floor point
/// below the floor counts where its camera ray meets the floor
/// ([`TrackGeometry::along_ray_to_floor`]): the edge is not found past the true one.
fn drop_edge(
    geometry: &TrackGeometry,
    floor: &[Vector3<f64>],
    drops: &[Vector3<f64>],
    side: Side,
) -> Option<f64> {
    let in_track = |p: &&Vector3<f64>| geometry.side_of(p.x) == Some(side) && p.y >= 0.0;
    let nearest = drops.iter().filter(in_track).map(|p| p.y).reduce(f64::min)?;
    let (x0, x1) = drops
        .iter()
        .filter(in_track)
        .filter(|p| p.y < nearest + 0.1)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.x), hi.max(p.x))
        });
    let floor_before = floor
        .iter()
        .filter(in_track)
        .filter(|p| p.x >= x0 && p.x <= x1 && p.y < nearest)
        .map(|p| geometry.along_ray_to_floor(p))
        .reduce(f64::max);
    Some(floor_before.unwrap_or(nearest))
}

/// Longest stretch of a track without floor that is not a drop (m): 5 % dropouts and the
/// voxels' spacing leave none as long near the feet.
pub const MAX_FLOOR_GAP_M: f64 = 0.1;

/// Where the floor goes missing in the `side` track within `to_y` (a hole too deep or dark
/// to return depth): the last floor point before a stretch of more than
/// [`MAX_FLOOR_GAP_M`] without floor, unless points of one of the track's `clusters` lie
/// under or just before it — the obstacle's footprint or its shadow.
fn missing_floor(
    geometry: &TrackGeometry,
    floor: &[Vector3<f64>],
    clusters: &[TrackCluster],
    side: Side,
    to_y: f64,
    ys: &mut Vec<f64>,
) -> Option<f64> {
    ys.clear();
    ys.extend(
        floor
            .iter()
            .filter(|p| geometry.side_of(p.x) == Some(side) && p.y >= 0.0 && p.y <= to_y)
            .map(|p| p.y),
    );
    ys.sort_unstable_by(f64::total_cmp);
    ys.windows(2)
        .find(|w| w[1] - w[0] > MAX_FLOOR_GAP_M && !clusters.iter().any(|c| c.any_within(w[0] - 0.05, w[1])))
        .map(|w| w[0])
}

/// Sorts `values` as `sort_unstable_by(f64::total_cmp)` does, bit for bit, through their
/// `u64` keys in that order (`keys` a buffer): integer comparisons, about a quarter faster
/// on a track's thousands of obstacle ys.
pub fn sort_by_total_order(values: &mut [f64], keys: &mut Vec<u64>) {
    keys.clear();
    keys.extend(values.iter().map(|&v| total_order_key(v)));
    keys.sort_unstable();
    for (v, &k) in values.iter_mut().zip(keys.iter()) {
        *v = from_total_order_key(k);
    }
}

/// `v`'s bits as a `u64` that orders as `f64::total_cmp` orders the values: negatives
/// flipped whole, positives above them.
pub(crate) fn total_order_key(v: f64) -> u64 {
    let b = v.to_bits();
    b ^ ((((b as i64) >> 63) as u64) | (1 << 63))
}

/// The value of a [`total_order_key`].
pub(crate) fn from_total_order_key(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k ^ (1 << 63) } else { !k })
}

/// Evaluates both tracks. `floor` are the robot-frame floor points (voxel centroids),
/// `drops` those more than the drop limit below the floor.
pub fn evaluate(
    params: &ExoParams,
    geometry: &TrackGeometry,
    settings: &ScoreSettings,
    obstacles: &[Obstacle],
    floor: &[Vector3<f64>],
    drops: &[Vector3<f64>],
) -> Result<[Track; 2], PlanError> {
    evaluate_in(
        params,
        geometry,
        settings,
        obstacles,
        floor,
        drops,
        &mut TrackScratch::default(),
    )
}

/// The working buffers of [`evaluate_in`], and the tracks of earlier frames handed back to
/// it: kept from frame to frame, so that scoring allocates nothing once they have grown to
/// a frame's size.
#[derive(Debug, Clone, Default)]
pub struct TrackScratch {
    /// A track's obstacle points `(y, z)`.
    points: Vec<(f64, f64)>,
    /// Floor ys of a track, sorted.
    floor_y: Vec<f64>,
    /// [`sort_by_total_order`]'s keys.
    keys: Vec<u64>,
    /// Tracks handed back, and clusters of theirs.
    spare: Vec<Track>,
    clusters: Vec<TrackCluster>,
}

impl TrackScratch {
    /// Keeps `tracks`' buffers for the next frame.
    pub fn recycle(&mut self, tracks: [Track; 2]) {
        self.spare.extend(tracks);
        // A frame takes two: more handed back than taken are not kept.
        self.spare.truncate(2);
    }

    /// A blocked track of `side` with nothing in it, from the spares when there is one.
    fn track(&mut self, side: Side) -> Result<Track, PlanError> {
        let Some(mut t) = self.spare.pop() else {
            return Ok(Track {
                side,
                max_height_m: None,
                min_dist_m: None,
                cluster_min_dist_m: Vec::new(),
                foothold_y_m: None,
                score: 0.0,
                verdict: Verdict::Blocked,
                profile: HeightProfile::empty(planner_api::DEFAULT_BIN_M)?,
                scored: Vec::new(),
                clusters: Vec::new(),
                drop_y_m: None,
            });
        };
        t.side = side;
        (t.max_height_m, t.min_dist_m, t.foothold_y_m, t.drop_y_m) = (None, None, None, None);
        t.score = 0.0;
        t.verdict = Verdict::Blocked;
        t.cluster_min_dist_m.clear();
        t.scored.clear();
        self.clusters.append(&mut t.clusters);
        Ok(t)
    }

    /// A cluster with no points, from the spares when there is one.
    fn cluster(&mut self) -> TrackCluster {
        let mut c = self.clusters.pop().unwrap_or_else(|| TrackCluster {
            index: 0,
            sorted_y: Vec::new(),
            height_m: 0.0,
            min_dist_m: 0.0,
        });
        c.sorted_y.clear();
        c
    }
}

/// [`evaluate`] with `scratch`'s buffers.
pub fn evaluate_in(
    params: &ExoParams,
    geometry: &TrackGeometry,
    settings: &ScoreSettings,
    obstacles: &[Obstacle],
    floor: &[Vector3<f64>],
    drops: &[Vector3<f64>],
    scratch: &mut TrackScratch,
) -> Result<[Track; 2], PlanError> {
    let [left, right] = Side::BOTH;
    let left = evaluate_track(params, geometry, settings, obstacles, floor, drops, left, scratch)?;
    let right = evaluate_track(
        params, geometry, settings, obstacles, floor, drops, right, scratch,
    )?;
    Ok([left, right])
}

/// One track of [`evaluate_in`].
#[allow(clippy::too_many_arguments)]
fn evaluate_track(
    params: &ExoParams,
    geometry: &TrackGeometry,
    settings: &ScoreSettings,
    obstacles: &[Obstacle],
    floor: &[Vector3<f64>],
    drops: &[Vector3<f64>],
    side: Side,
    scratch: &mut TrackScratch,
) -> Result<Track, PlanError> {
    // Obstacles beyond the longest step still constrain the windows near its end: keep
    // every point that could be within a minimum distance of one. Blocking, as the
    // thesis's insideTracks, looks only up to the longest step.
    let reach = geometry.max_step_m + params.max_obstacle_height_m + params.safe_dist_m;
    let mut track = scratch.track(side)?;
    // Only the points inside the track count: a cluster's height there is the lower of
    // its own (robust) height and its highest point inside the track, so a low fringe of
    // a tall cluster beside the track is low, while a post merged into a low box's cluster
    // keeps its height where it stands.
    scratch.points.clear();
    let mut blocking = f64::NEG_INFINITY;
    for (index, o) in obstacles.iter().enumerate() {
        let mut cluster = scratch.cluster();
        let (mut top, mut near_top) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in &o.points_robot {
            if geometry.side_of(p.x) == Some(side) && p.y < reach {
                cluster.sorted_y.push(p.y);
                scratch.points.push((p.y, p.z));
                top = top.max(p.z);
                if p.y < geometry.max_step_m {
                    near_top = near_top.max(p.z);
                }
            }
        }
        blocking = blocking.max(o.height_m.min(near_top));
        if cluster.sorted_y.is_empty() {
            scratch.clusters.push(cluster);
            continue;
        }
        sort_by_total_order(&mut cluster.sorted_y, &mut scratch.keys);
        let h = o.height_m.min(top);
        cluster.index = index;
        cluster.height_m = h;
        cluster.min_dist_m = params.min_obstacle_distance_m(h);
        track.clusters.push(cluster);
    }
    track
        .profile
        .set_from_points(&scratch.points, planner_api::DEFAULT_BIN_M)?;
    let max_height = track.clusters.iter().map(|c| c.height_m).reduce(f64::max);
    let track_min = max_height.map(|h| params.min_obstacle_distance_m(h));
    track
        .cluster_min_dist_m
        .extend(track.clusters.iter().map(|c| (c.index, c.min_dist_m)));
    if settings.min_distance == MinDistance::PerTrack
        && let Some(m) = track_min
    {
        track.clusters.iter_mut().for_each(|c| c.min_dist_m = m);
    }
    let blocked = blocking >= params.max_obstacle_height_m;
    (track.max_height_m, track.min_dist_m) = (max_height, track_min);
    let reach_y = geometry.max_step_m + params.foot_length_m;
    track.drop_y_m = [
        drop_edge(geometry, floor, drops, side),
        missing_floor(
            geometry,
            floor,
            &track.clusters,
            side,
            reach_y,
            &mut scratch.floor_y,
        ),
    ]
    .into_iter()
    .flatten()
    .reduce(f64::min);
    if !blocked {
        score_points(
            geometry,
            settings,
            &track.clusters,
            floor,
            side,
            &mut track.scored,
        );
        // The foot's toe keeps the safe distance from a drop's edge.
        let limit = track.drop_y_m.map(|y| y - params.safe_dist_m);
        match best_window(params, geometry, settings, &track.clusters, &track.scored, limit) {
            Some((y, s)) => {
                track.foothold_y_m = Some(y);
                track.score = s;
                track.verdict = if track.clusters.is_empty() {
                    Verdict::Free
                } else {
                    Verdict::Obstacle
                };
            }
            // A drop within the windows' reach is what left none.
            None if limit.is_some_and(|l| l < geometry.max_step_m) => track.verdict = Verdict::Drop,
            None => track.verdict = Verdict::NoValidWindow,
        }
    }
    Ok(track)
}

/// Into `scored` (cleared first): the track's floor points within the longest step with
/// their scores `(x, y, score)`, sorted by y (then x, then score: a total order, so the
/// windows' sums do not depend on the floor's order).
fn score_points(
    geometry: &TrackGeometry,
    settings: &ScoreSettings,
    clusters: &[TrackCluster],
    floor: &[Vector3<f64>],
    side: Side,
    scored: &mut Vec<(f64, f64, f64)>,
) {
    let mean = geometry.max_step_m / 2.0;
    scored.clear();
    scored.extend(
        floor
            .iter()
            .filter(|p| geometry.side_of(p.x) == Some(side) && p.y >= 0.0 && p.y <= geometry.max_step_m)
            .map(|p| {
                let ramp = clusters
                    .iter()
                    .map(|c| {
                        let d = c.nearest(p.y);
                        let max = c.min_dist_m + settings.ramp_m;
                        if d < c.min_dist_m {
                            0.0
                        } else if d > max {
                            1.0
                        } else {
                            d / max
                        }
                    })
                    .fold(1.0, f64::min);
                (p.x, p.y, ramp * gaussian(p.y, mean, settings.sigma_m))
            }),
    );
    scored.sort_unstable_by(|a, b| {
        a.1.total_cmp(&b.1)
            .then(a.0.total_cmp(&b.0))
            .then(a.2.total_cmp(&b.2))
    });
}

/// Algorithm 9: the best valid window `(centroid y, mean score)`, ending before `limit_y`
/// when given.
fn best_window(
    params: &ExoParams,
    geometry: &TrackGeometry,
    settings: &ScoreSettings,
    clusters: &[TrackCluster],
    scored: &[(f64, f64, f64)],
    limit_y: Option<f64>,
) -> Option<(f64, f64)> {
    let foot = params.foot_length_m;
    let steps = ((geometry.max_step_m - foot) / settings.window_step_m + 1e-9).floor() as usize;
    let mut best: Option<(f64, f64)> = None;
    let (mut lo, mut hi) = (0usize, 0usize);
    for k in 0..=steps {
        let w = k as f64 * settings.window_step_m;
        while lo < scored.len() && scored[lo].1 <= w {
            lo += 1;
        }
        hi = hi.max(lo);
        while hi < scored.len() && scored[hi].1 < w + foot {
            hi += 1;
        }
        let window = &scored[lo..hi];
        if window.is_empty() || window.iter().any(|p| p.2 == 0.0) || limit_y.is_some_and(|l| w + foot > l) {
            continue;
        }
        if clusters
            .iter()
            .any(|c| c.interval_distance(w, w + foot) < c.min_dist_m)
        {
            continue;
        }
        let mean = window.iter().map(|p| p.2).sum::<f64>() / window.len() as f64;
        if best.is_none_or(|b| mean > b.1) {
            best = Some((w + foot / 2.0, mean));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_below_the_floor_is_taken_back_along_its_ray() {
        let params = ExoParams::default();
        let g = TrackGeometry::new(&params);
        let seen = g.seen_from(1.0);
        // On the ray from the camera (1 m up) that grazes an edge 1 m ahead, 2 cm past it.
        let past = Vector3::new(0.1, 1.02, -0.02);
        assert!((seen.along_ray_to_floor(&past) - 1.0).abs() < 1e-12);
        // Without a camera, and for a point on or above the floor, where it is.
        assert_eq!(g.along_ray_to_floor(&past), 1.02);
        assert_eq!(seen.along_ray_to_floor(&Vector3::new(0.1, 1.02, 0.003)), 1.02);
        // A drop whose last floor point is such a point begins at the edge.
        let floor = [Vector3::new(0.1, 0.98, 0.0), past];
        let drops = [Vector3::new(0.1, 1.05, -0.2)];
        assert_eq!(drop_edge(&g, &floor, &drops, Side::Right), Some(1.02));
        let edge = drop_edge(&seen, &floor, &drops, Side::Right).unwrap();
        assert!((edge - 1.0).abs() < 1e-12, "{edge}");
    }

    #[test]
    fn the_key_sort_is_total_cmp_bit_for_bit() {
        let mut values = vec![
            0.0,
            -0.0,
            1.5,
            -1.5,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        // Obstacle-like ys: bands, both sides of 0, repeats.
        values.extend((0..3000).map(|i| f64::from(i % 97) * 0.013 - 0.4 + f64::from(i % 5) * 1e-9));
        let mut expected = values.clone();
        expected.sort_unstable_by(f64::total_cmp);
        let mut keys = Vec::new();
        sort_by_total_order(&mut values, &mut keys);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&values), bits(&expected));
    }

    #[test]
    fn a_point_is_in_a_track_strictly_between_its_inner_and_outer_edges() {
        // Feet 12.5 cm apart and wide (edges exact in binary): the right track is x in
        // (0.0625, 0.1875).
        let g = TrackGeometry::new(&ExoParams {
            feet_gap_m: 0.125,
            foot_width_m: 0.125,
            ..ExoParams::default()
        });
        for (x, side) in [
            (0.0, None),
            (0.0625, None),
            (0.0626, Some(Side::Right)),
            (0.1874, Some(Side::Right)),
            (0.1875, None),
            (-0.0625, None),
            (-0.0626, Some(Side::Left)),
            (-0.1874, Some(Side::Left)),
            (-0.1875, None),
        ] {
            assert_eq!(g.side_of(x), side, "x = {x}");
        }
        for ((x0, x1), sides) in [
            ((-0.3, -0.1875), vec![]),
            ((-0.3, -0.1874), vec![Side::Left]),
            ((-0.0625, 0.0625), vec![]),
            ((-0.0626, 0.0626), vec![Side::Left, Side::Right]),
            ((0.0626, 0.3), vec![Side::Right]),
            ((0.1875, 0.3), vec![]),
            ((0.1874, 0.3), vec![Side::Right]),
            ((-0.0625, 0.0626), vec![Side::Right]),
            ((-1.0, 1.0), vec![Side::Left, Side::Right]),
        ] {
            assert_eq!(g.touched(x0, x1), sides, "[{x0}, {x1}]");
        }
        assert_eq!(g.max_step_m, ExoParams::default().max_step_length_m);
        assert_eq!(g.seen_from(1.2).camera_height_m, Some(1.2));
    }

    #[test]
    fn a_cluster_is_as_far_as_its_nearest_point_and_touches_a_closed_interval() {
        let c = TrackCluster {
            index: 0,
            sorted_y: vec![0.5, 0.6, 0.9],
            height_m: 0.1,
            min_dist_m: 0.075,
        };
        for (y, d) in [
            (0.55, 0.05),
            (0.0, 0.5),
            (1.0, 0.1),
            (0.6, 0.0),
            (0.58, 0.02),
            (0.62, 0.02),
        ] {
            assert!((c.nearest(y) - d).abs() < 1e-12, "{y}: {}", c.nearest(y));
        }
        assert!(c.any_within(0.6, 0.6) && c.any_within(0.55, 0.6) && c.any_within(0.9, 2.0));
        assert!(!c.any_within(0.61, 0.89) && !c.any_within(0.0, 0.49) && !c.any_within(0.91, 2.0));
        assert!((c.interval_distance(0.62, 0.8) - 0.02).abs() < 1e-12);
        assert!((c.interval_distance(0.0, 0.45) - 0.05).abs() < 1e-12);
        assert_eq!(c.interval_distance(0.55, 0.65), 0.0);
    }

    /// Floor points of a track at x = `x`, every 2 cm over `[from, to)` m.
    fn strip(x: f64, from: f64, to: f64) -> Vec<Vector3<f64>> {
        let n = ((to - from) / 0.02).round() as usize;
        (0..n)
            .map(|i| Vector3::new(x, from + 0.02 * i as f64, 0.0))
            .collect()
    }

    #[test]
    fn floor_goes_missing_after_a_gap_longer_than_allowed_unless_an_obstacle_explains_it() {
        let g = TrackGeometry::new(&ExoParams::default());
        let mut ys = Vec::new();
        let missing = |floor: &[Vector3<f64>], clusters: &[TrackCluster], to_y: f64, ys: &mut Vec<f64>| {
            missing_floor(&g, floor, clusters, Side::Right, to_y, ys)
        };
        // 12 cm without floor after 0.50 m in the right track; behind the feet and in the
        // left track, longer gaps that do not count.
        let mut floor = strip(0.1, 0.0, 0.52);
        floor.extend(strip(0.1, 0.62, 1.0));
        floor.push(Vector3::new(0.1, -0.3, 0.0));
        floor.extend(strip(-0.1, 0.0, 0.2));
        floor.extend(strip(-0.1, 0.6, 1.0));
        let edge = missing(&floor, &[], 1.0, &mut ys).unwrap();
        assert!((edge - 0.50).abs() < 1e-9, "{edge}");
        // Only within `to_y`.
        assert_eq!(missing(&floor, &[], 0.45, &mut ys), None);
        // A gap of exactly the longest allowed is no missing floor.
        let exact = [0.0, 0.1, 0.12, 0.14].map(|y| Vector3::new(0.1, y, 0.0));
        assert_eq!(missing(&exact, &[], 1.0, &mut ys), None);
        // An obstacle's points under the gap or up to 5 cm before it: its footprint or
        // its shadow, not a hole.
        let cluster = |y: f64| TrackCluster {
            index: 0,
            sorted_y: vec![y],
            height_m: 0.1,
            min_dist_m: 0.075,
        };
        assert_eq!(missing(&floor, &[cluster(0.55)], 1.0, &mut ys), None);
        assert_eq!(missing(&floor, &[cluster(0.47)], 1.0, &mut ys), None);
        let far = missing(&floor, &[cluster(0.44)], 1.0, &mut ys).unwrap();
        assert!((far - 0.50).abs() < 1e-9, "{far}");
    }

    #[test]
    fn a_drop_begins_at_the_last_floor_before_it_in_its_own_strip() {
        let g = TrackGeometry::new(&ExoParams::default());
        // The right track's drop at 1.05 m over x 0.09–0.11; a nearer drop point in the
        // left track and one behind the feet do not count.
        let drops = [
            Vector3::new(0.09, 1.05, -0.2),
            Vector3::new(0.11, 1.07, -0.2),
            Vector3::new(-0.1, 0.60, -0.2),
            Vector3::new(0.1, -0.5, -0.2),
        ];
        let floor = [
            Vector3::new(0.10, 0.98, 0.0),
            // Beside the drop's strip, nearer its edge: floor beside a narrow hole.
            Vector3::new(0.13, 1.03, 0.0),
            // At the drop's own y: not before it.
            Vector3::new(0.10, 1.05, 0.0),
        ];
        assert_eq!(drop_edge(&g, &floor, &drops, Side::Right), Some(0.98));
        // With no floor before it in its strip, the drop point itself.
        assert_eq!(drop_edge(&g, &floor[1..], &drops, Side::Right), Some(1.05));
        assert_eq!(drop_edge(&g, &floor, &drops[3..], Side::Right), None);
    }

    #[test]
    fn the_score_is_the_normal_density() {
        let sigma: f64 = 0.3;
        let peak = 1.0 / (sigma * (2.0 * std::f64::consts::PI).sqrt());
        assert!((gaussian(0.375, 0.375, sigma) - peak).abs() < 1e-12);
        for y in [0.375 + sigma, 0.375 - sigma] {
            assert!((gaussian(y, 0.375, sigma) - peak * (-0.5f64).exp()).abs() < 1e-12);
        }
        assert!((gaussian(0.375 + 2.0 * sigma, 0.375, sigma) - peak * (-2.0f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn a_verdict_is_spelt_one_way() {
        for v in [
            Verdict::Free,
            Verdict::Obstacle,
            Verdict::Blocked,
            Verdict::NoValidWindow,
            Verdict::Drop,
        ] {
            assert_eq!(serde_json::to_value(v).unwrap(), v.as_str());
            assert_eq!(v.to_string(), v.as_str());
        }
    }
    use proptest::prelude::{ProptestConfig, prop_assert, proptest};

    fn obstacle(x: f64, y0: f64, len: f64, h: f64) -> Obstacle {
        let mut pts = Vec::new();
        let n = (len / 0.01).ceil() as usize;
        for i in 0..=n {
            for j in 0..5 {
                pts.push(Vector3::new(
                    x + 0.01 * j as f64,
                    y0 + len * i as f64 / n as f64,
                    h,
                ));
            }
        }
        Obstacle {
            distance_m: y0,
            length_m: len,
            width_m: 0.04,
            height_m: h,
            x_range_m: (x, x + 0.04),
            tracks: vec![],
            points_robot: pts,
        }
    }

    fn floor() -> Vec<Vector3<f64>> {
        let mut f = Vec::new();
        for i in 0..80 {
            for x in [-0.12, -0.08, 0.08, 0.12] {
                f.push(Vector3::new(x, i as f64 * 0.0125, 0.0));
            }
        }
        f
    }

    /// Both tracks of `obstacles` over `floor`, default feet, no drop points.
    fn tracks_of(obstacles: &[Obstacle], floor: &[Vector3<f64>]) -> [Track; 2] {
        let params = ExoParams::default();
        evaluate(
            &params,
            &TrackGeometry::new(&params),
            &SETTINGS,
            obstacles,
            floor,
            &[],
        )
        .unwrap()
    }

    const SETTINGS: ScoreSettings = ScoreSettings {
        sigma_m: 0.3,
        ramp_m: 0.05,
        window_step_m: 0.01,
        min_distance: MinDistance::PerCluster,
    };

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        /// No chosen foothold window lies closer to an obstacle than its minimum distance.
        #[test]
        fn footholds_keep_the_minimum_distance(
            boxes in proptest::collection::vec((0.06f64..0.12, 0.0f64..1.2, 0.02f64..0.2, 0.02f64..0.19), 0..4),
            per_track in proptest::bool::ANY,
        ) {
            let params = ExoParams::default();
            let obstacles: Vec<Obstacle> = boxes.iter().enumerate()
                .map(|(i, &(x, y, l, h))| obstacle(if i % 2 == 0 { x } else { -x - 0.04 }, y, l, h))
                .collect();
            let settings = ScoreSettings {
                min_distance: if per_track { MinDistance::PerTrack } else { MinDistance::PerCluster },
                ..SETTINGS
            };
            let tracks = evaluate(&params, &TrackGeometry::new(&params), &settings, &obstacles, &floor(), &[]).unwrap();
            for t in &tracks {
                let side = t.side;
                let Some(y) = t.foothold_y_m else { continue };
                let (a, b) = (y - params.foot_length_m / 2.0, y + params.foot_length_m / 2.0);
                for o in &obstacles {
                    for p in o.points_robot.iter().filter(|p| TrackGeometry::new(&params).side_of(p.x) == Some(side)) {
                        let min_dist = if per_track { t.min_dist_m.unwrap_or(o.height_m + params.safe_dist_m - params.foot_length_m / 2.0) } else { o.height_m + params.safe_dist_m - params.foot_length_m / 2.0 };
                        let d = if p.y < a { a - p.y } else if p.y > b { p.y - b } else { 0.0 };
                        prop_assert!(d >= min_dist - 1e-12, "{} foothold {y}: obstacle point at {} closer than {min_dist}", t.side, p.y);
                    }
                }
            }
        }
    }

    #[test]
    fn free_track_centres_on_the_gaussian_and_tall_obstacles_block() {
        let t = tracks_of(&[], &floor());
        assert_eq!(t[0].verdict, Verdict::Free);
        // The window whose mean Gaussian is highest is centred on max_step/2.
        assert!(
            (t[0].foothold_y_m.unwrap() - 0.375).abs() <= 0.011,
            "{:?}",
            t[0].foothold_y_m
        );
        let tall = [obstacle(0.07, 0.3, 0.1, 0.25)];
        let t = tracks_of(&tall, &floor());
        assert_eq!((t[0].verdict, t[1].verdict), (Verdict::Free, Verdict::Blocked));
        assert_eq!(t[1].foothold_y_m, None);
    }

    #[test]
    fn obstacles_count_up_to_what_the_last_windows_must_keep_clear_of() {
        let params = ExoParams::default();
        let g = TrackGeometry::new(&params);
        // Beyond the longest step a box still constrains the last windows, as far as the
        // tallest steppable box's eq. 2.10 distance reaches.
        let reach = g.max_step_m + params.max_obstacle_height_m + params.safe_dist_m;
        for (y0, counted) in [(reach - 0.06, true), (reach + 0.01, false)] {
            let t = tracks_of(&[obstacle(0.08, y0, 0.05, 0.1)], &floor());
            assert_eq!(!t[1].clusters.is_empty(), counted, "a box from {y0} m");
        }
        // The track's minimum distance is eq. 2.10's for its tallest cluster.
        let t = tracks_of(&[obstacle(0.08, 0.5, 0.05, 0.1)], &floor());
        let want = 0.1 + params.safe_dist_m - params.foot_length_m / 2.0;
        assert!(
            (t[1].min_dist_m.unwrap() - want).abs() < 1e-9,
            "{:?}",
            t[1].min_dist_m
        );
        assert_eq!(t[1].cluster_min_dist_m.len(), 1);
        assert!((t[1].cluster_min_dist_m[0].1 - want).abs() < 1e-9);
    }

    #[test]
    fn a_floor_point_scores_the_gaussian_ramped_by_its_distance_from_a_cluster() {
        let g = TrackGeometry::new(&ExoParams::default());
        let c = TrackCluster {
            index: 0,
            sorted_y: vec![0.5],
            height_m: 0.1,
            min_dist_m: 0.075,
        };
        let mean = g.max_step_m / 2.0;
        let full = c.min_dist_m + SETTINGS.ramp_m;
        // Too near (0), on the ramp (d / (min + ramp)), past it (1); behind the feet, past
        // the longest step and in the other track: not scored.
        let floor = [
            Vector3::new(0.1, 0.45, 0.0),
            Vector3::new(0.1, 0.40, 0.0),
            Vector3::new(0.1, 0.30, 0.0),
            Vector3::new(0.1, -0.1, 0.0),
            Vector3::new(0.1, g.max_step_m + 0.01, 0.0),
            Vector3::new(-0.1, 0.30, 0.0),
        ];
        let mut scored = Vec::new();
        score_points(
            &g,
            &SETTINGS,
            std::slice::from_ref(&c),
            &floor,
            Side::Right,
            &mut scored,
        );
        let want = [
            (0.30, gaussian(0.30, mean, SETTINGS.sigma_m)),
            (0.40, 0.10 / full * gaussian(0.40, mean, SETTINGS.sigma_m)),
            (0.45, 0.0),
        ];
        assert_eq!(scored.len(), want.len(), "{scored:?}");
        for ((x, y, score), (wy, ws)) in scored.iter().zip(want) {
            assert!(
                *x == 0.1 && (y - wy).abs() < 1e-12 && (score - ws).abs() < 1e-12,
                "{scored:?}"
            );
        }
    }

    #[test]
    fn a_drop_within_reach_keeps_the_toe_back_and_names_itself() {
        let params = ExoParams::default();
        // The right track's floor missing for 12 cm from 0.80 m (past the longest step,
        // within a foot of it): a drop there.
        let gap = |from: f64| -> Vec<Vector3<f64>> {
            floor()
                .into_iter()
                .filter(|p| p.x < 0.0 || p.y < from || p.y >= from + 0.12)
                .collect()
        };
        let t = tracks_of(&[], &gap(0.80));
        let last = gap(0.80)
            .iter()
            .filter(|p| p.x > 0.0 && p.y < 0.80)
            .map(|p| p.y)
            .fold(0.0, f64::max);
        assert_eq!(t[1].drop_y_m, Some(last));
        assert_eq!(t[0].drop_y_m, None);
        // Nearer, the foothold's toe keeps the safe distance from it.
        let t = tracks_of(&[], &gap(0.55));
        let drop = t[1].drop_y_m.unwrap();
        let toe = t[1].foothold_y_m.unwrap() + params.foot_length_m / 2.0;
        assert!(toe <= drop - params.safe_dist_m + 1e-9, "toe {toe}, drop {drop}");
        assert_eq!(t[1].verdict, Verdict::Free);
        // So near that no window fits: the drop is the verdict.
        let t = tracks_of(&[], &gap(0.25));
        assert_eq!((t[1].verdict, t[1].foothold_y_m), (Verdict::Drop, None));
        // Low boxes every 15 cm leave no window at their distance: no valid window.
        let boxes: Vec<Obstacle> = (0..6)
            .map(|i| obstacle(0.08, 0.15 * f64::from(i), 0.02, 0.1))
            .collect();
        let t = tracks_of(&boxes, &floor());
        assert_eq!((t[1].verdict, t[1].foothold_y_m), (Verdict::NoValidWindow, None));
    }

    #[test]
    fn the_last_window_ends_at_the_longest_step_and_none_goes_past_it() {
        let params = ExoParams::default();
        let g = TrackGeometry::new(&params);
        // A 10 cm box from the feet to 0.425 m: only the window ending at the longest step
        // keeps eq. 2.10's 7.5 cm from it.
        let t = tracks_of(&[obstacle(0.08, 0.0, 0.425, 0.1)], &floor());
        let last = g.max_step_m - params.foot_length_m / 2.0;
        assert!(
            (t[1].foothold_y_m.unwrap() - last).abs() < 1e-9,
            "{:?}",
            t[1].foothold_y_m
        );
        // To 0.5 m: the first window that keeps it would end past the longest step.
        let t = tracks_of(&[obstacle(0.08, 0.0, 0.5, 0.1)], &floor());
        assert_eq!((t[1].verdict, t[1].foothold_y_m), (Verdict::NoValidWindow, None));
    }

    #[test]
    fn a_window_stands_on_seen_floor_and_scores_its_mean() {
        let params = ExoParams::default();
        // No floor seen in the right track: no window there, however free.
        let left_only: Vec<Vector3<f64>> = floor().into_iter().filter(|p| p.x < 0.0).collect();
        let t = tracks_of(&[], &left_only);
        assert_eq!((t[1].verdict, t[1].foothold_y_m), (Verdict::NoValidWindow, None));
        // The chosen window's score is the mean of its floor points' scores.
        let t = tracks_of(&[obstacle(0.08, 0.5, 0.05, 0.1)], &floor());
        let (c, half) = (t[1].foothold_y_m.unwrap(), params.foot_length_m / 2.0);
        let under: Vec<f64> = t[1]
            .scored
            .iter()
            .filter(|p| p.1 > c - half && p.1 < c + half)
            .map(|p| p.2)
            .collect();
        let mean = under.iter().sum::<f64>() / under.len() as f64;
        assert!((t[1].score - mean).abs() < 1e-12, "{} vs {mean}", t[1].score);
    }

    #[test]
    fn only_the_points_inside_a_track_decide_it() {
        // One cluster: a 30 cm wall beside the right track (x 0.25..0.3) joined to a 5 cm
        // fringe reaching into it (x 0.07..0.11), measured as a whole at 30 cm.
        let params = ExoParams::default();
        let mut wall = obstacle(0.25, 0.3, 0.3, 0.30);
        let fringe = obstacle(0.07, 0.3, 0.1, 0.05);
        wall.points_robot.extend(fringe.points_robot);
        wall.height_m = 0.30;
        let t = tracks_of(&[wall], &floor());
        let right = &t[1];
        assert_eq!(
            right.verdict,
            Verdict::Obstacle,
            "the fringe is a low obstacle, not a wall"
        );
        assert!((right.max_height_m.unwrap() - 0.05).abs() < 1e-12);
        let want = 0.05 + params.safe_dist_m - params.foot_length_m / 2.0;
        assert!((right.cluster_min_dist_m[0].1 - want.max(0.0)).abs() < 1e-12);
        assert_eq!(t[0].verdict, Verdict::Free);
    }

    #[test]
    fn a_post_merged_into_a_low_box_keeps_its_height_in_the_track() {
        // A 5 cm box with a 25 cm post on it: one cluster (as merge_contained makes it) of
        // height 0.25, the post 1 % of its points. The track is blocked.
        let mut low = obstacle(0.07, 0.4, 0.3, 0.05);
        let post = obstacle(0.08, 0.5, 0.01, 0.25);
        low.points_robot.extend(post.points_robot.iter().take(2));
        low.height_m = 0.25;
        let t = tracks_of(&[low], &floor());
        assert_eq!(t[1].verdict, Verdict::Blocked);
    }

    #[test]
    fn per_cluster_distance_is_less_conservative_than_per_track() {
        // Thesis case (e): a low obstacle near, a tall one far, the foothold between them.
        let params = ExoParams::default();
        let g = TrackGeometry::new(&params);
        let obs = [obstacle(0.07, 0.12, 0.10, 0.10), obstacle(0.07, 0.79, 0.17, 0.17)];
        let per_cluster = tracks_of(&obs, &floor());
        let per_track = evaluate(
            &params,
            &g,
            &ScoreSettings {
                min_distance: MinDistance::PerTrack,
                ..SETTINGS
            },
            &obs,
            &floor(),
            &[],
        )
        .unwrap();
        assert!(per_cluster[1].foothold_y_m.is_some());
        let (c, t) = (
            per_cluster[1].cluster_min_dist_m[0].1,
            per_track[1].min_dist_m.unwrap(),
        );
        assert!(c < t, "{c} vs {t}");
    }
}
