//! Obstacles: the voxels standing above the floor, grouped into Euclidean clusters
//! (cells of the voxel grid within `reach` cells of each other per axis), each measured
//! from its raw points in the robot frame: distance (nearest y), length (y extent), width
//! (x extent), height.
//!
//! Before clustering, a density test drops sparse voxels: one holding fewer points than a
//! share of what a surface facing the camera gives at its range. Flying pixels at a depth
//! edge spread a few pixels' depths along the rays between two surfaces, a few points per
//! voxel; a surface seen at any but a grazing angle fills its voxels. Clustering uses a
//! `cell_index::CellIndex`: time linear in the obstacle voxels.

use nalgebra::Vector3;
use planner_api::kinematics::Side;
use serde::Serialize;

use crate::tracks::TrackGeometry;
use crate::{PointCloud, RobotFrame, VoxelGrid};

/// One obstacle cluster.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Obstacle {
    /// Nearest y of its points (m).
    pub distance_m: f64,
    /// Extent along y (m).
    pub length_m: f64,
    /// Extent along x (m).
    pub width_m: f64,
    /// Height of its top above the floor (m): the 98th percentile of its points' heights,
    /// robust to depth noise and flying pixels.
    pub height_m: f64,
    /// Lowest and highest x (m).
    pub x_range_m: (f64, f64),
    /// Which tracks it touches, left first.
    pub tracks: Vec<Side>,
    /// Its raw points in the robot frame.
    #[serde(skip)]
    pub points_robot: Vec<Vector3<f64>>,
}

/// How obstacle voxels become clusters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusterLimits {
    /// Fewest voxels of a cluster kept.
    pub min_voxels: usize,
    /// Fewest raw points of a cluster kept.
    pub min_points: usize,
    /// Cells per axis within which two voxels join a cluster.
    pub reach: i64,
    /// The density test, when the camera's pixel pitch is known and the test is on.
    pub density: Option<Density>,
    /// Only obstacle voxels in this region are clustered.
    pub region: Region,
}

/// The region of the robot frame where obstacles can touch the next steps: the tracks
/// widened by a margin on each side, out to a horizon ahead. Obstacle voxels outside it
/// are not clustered (the thesis's §3.3: obstacles beside the tracks cost no time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Largest |x| (m).
    pub half_width_m: f64,
    /// Largest y (m).
    pub horizon_m: f64,
}

impl Region {
    /// True when the robot-frame point `p` is inside.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        p.x.abs() <= self.half_width_m && p.y <= self.horizon_m
    }
}

/// The density test: a voxel's points against a facing surface's at its range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Density {
    /// Fewest points, as a share of the facing surface's `(leaf / (range · pitch))²`.
    pub min_share: f64,
    /// The angle between neighbouring pixels' rays (rad).
    pub pixel_pitch_rad: f64,
}

impl Density {
    /// True when `voxel` holds enough points for a surface at its range (the camera at the
    /// input frame's origin).
    pub fn holds(&self, voxel: &crate::Voxel, leaf_m: f64) -> bool {
        let range2: f64 = voxel.centroid.iter().map(|v| v * v).sum();
        let facing = leaf_m * leaf_m / (range2 * self.pixel_pitch_rad * self.pixel_pitch_rad);
        f64::from(voxel.count) >= self.min_share * facing
    }
}

/// The obstacle voxels (indices into `grid.voxels()`) inside the region (by centroid) that
/// pass the density test.
pub fn select(
    grid: &VoxelGrid,
    frame: &RobotFrame,
    obstacle_voxels: &[usize],
    limits: &ClusterLimits,
) -> Vec<usize> {
    let mut out = Vec::new();
    select_into(grid, frame, obstacle_voxels, limits, &mut out);
    out
}

/// [`select`] into `out`.
fn select_into(
    grid: &VoxelGrid,
    frame: &RobotFrame,
    obstacle_voxels: &[usize],
    limits: &ClusterLimits,
    out: &mut Vec<usize>,
) {
    out.clear();
    out.extend(obstacle_voxels.iter().copied().filter(|&v| {
        let voxel = &grid.voxels()[v];
        limits.region.contains(&frame.to_robot(&voxel.centroid))
            && limits.density.is_none_or(|d| d.holds(voxel, grid.leaf_m()))
    }));
}

/// The working buffers of [`cluster_in`], and the obstacles of earlier frames handed back
/// to it: kept from frame to frame, so that clustering allocates nothing once they have
/// grown to a frame's size.
#[derive(Debug, Clone, Default)]
pub struct ObstacleScratch {
    selected: Vec<usize>,
    cells: Vec<[i64; 3]>,
    labels: Vec<usize>,
    clustering: crate::cell_index::ClusterScratch,
    /// Per cluster: its voxels, its raw points, and its obstacle's place (`usize::MAX`
    /// for a cluster dropped).
    group_voxels: Vec<usize>,
    group_points: Vec<usize>,
    group_obstacle: Vec<usize>,
    /// The kept clusters `(raw points, obstacle's place)`, largest first.
    slots: Vec<(usize, usize)>,
    /// The raw points above the floor (robot frame) of the selected voxels, voxel by
    /// voxel, and where each voxel's end.
    tagged: Vec<Vector3<f64>>,
    voxel_ends: Vec<usize>,
    /// The heights' [`crate::tracks::total_order_key`]s.
    heights: Vec<u64>,
    merge: MergeScratch,
    /// Obstacles handed back: their buffers hold the next frame's.
    spare: Vec<Obstacle>,
}

impl ObstacleScratch {
    /// Keeps the buffers of `obstacles` (left empty) for the next frame.
    pub fn recycle(&mut self, obstacles: &mut Vec<Obstacle>) {
        self.spare.append(obstacles);
    }

    /// Into `out` (empty): `count` obstacles to fill, their points and tracks empty, for
    /// the clusters kept (`group_obstacle`, `group_points`). They are the spares where
    /// there are some, the largest buffers for the largest clusters, so that a frame like
    /// the last grows none.
    fn fill_shells(&mut self, count: usize, out: &mut Vec<Obstacle>) {
        out.resize_with(count, empty_obstacle);
        let Self {
            group_points,
            group_obstacle,
            spare,
            slots,
            ..
        } = self;
        slots.clear();
        slots.extend(
            group_obstacle
                .iter()
                .zip(group_points.iter())
                .filter(|(o, _)| **o != usize::MAX)
                .map(|(&o, &n)| (n, o)),
        );
        slots.sort_unstable_by(|a, b| b.cmp(a));
        spare.sort_unstable_by_key(|o| o.points_robot.capacity());
        for &(points, slot) in slots.iter() {
            if let Some(o) = spare.pop() {
                out[slot] = o;
            }
            out[slot].points_robot.clear();
            out[slot].points_robot.reserve(points);
            out[slot].tracks.clear();
        }
        // One frame with many clusters does not hold its buffers for ever.
        spare.truncate(SPARE_OBSTACLES);
    }
}

/// Spare obstacles kept beyond a frame's own (the largest of those left over go).
const SPARE_OBSTACLES: usize = 64;

/// An obstacle with nothing in it yet.
fn empty_obstacle() -> Obstacle {
    Obstacle {
        distance_m: 0.0,
        length_m: 0.0,
        width_m: 0.0,
        height_m: 0.0,
        x_range_m: (0.0, 0.0),
        tracks: Vec::new(),
        points_robot: Vec::new(),
    }
}

/// The buffers of [`merge_contained`].
#[derive(Debug, Clone, Default)]
struct MergeScratch {
    by_area: Vec<usize>,
    kept: Vec<usize>,
    absorbed: Vec<bool>,
    floor_cells: Vec<(i64, i64)>,
    small_cells: Vec<bool>,
    big_cells: Vec<bool>,
}

/// Groups the obstacle voxels (indices into `grid.voxels()`) into clusters and measures them.
pub fn cluster(
    grid: &VoxelGrid,
    cloud: &PointCloud,
    frame: &RobotFrame,
    obstacle_voxels: &[usize],
    min_height_m: f64,
    limits: &ClusterLimits,
    tracks: &TrackGeometry,
) -> Vec<Obstacle> {
    let mut out = Vec::new();
    let mut scratch = ObstacleScratch::default();
    cluster_in(
        grid,
        cloud,
        frame,
        obstacle_voxels,
        min_height_m,
        limits,
        tracks,
        &mut scratch,
        &mut out,
    );
    out
}

/// [`cluster`] into `out` (cleared first, its obstacles kept as spares), with `scratch`'s
/// buffers.
#[allow(clippy::too_many_arguments)]
pub fn cluster_in(
    grid: &VoxelGrid,
    cloud: &PointCloud,
    frame: &RobotFrame,
    obstacle_voxels: &[usize],
    min_height_m: f64,
    limits: &ClusterLimits,
    tracks: &TrackGeometry,
    scratch: &mut ObstacleScratch,
    out: &mut Vec<Obstacle>,
) {
    scratch.spare.append(out);
    select_into(grid, frame, obstacle_voxels, limits, &mut scratch.selected);
    let (min_voxels, min_points) = (limits.min_voxels, limits.min_points);
    let ObstacleScratch {
        selected,
        cells,
        labels,
        clustering,
        group_voxels,
        group_points,
        group_obstacle,
        tagged,
        voxel_ends,
        ..
    } = scratch;
    cells.clear();
    cells.extend(selected.iter().map(|&v| grid.voxels()[v].cell));
    crate::cell_index::clusters_in(cells, limits.reach, clustering, labels);
    let groups = labels.iter().max().map_or(0, |m| m + 1);
    group_voxels.clear();
    group_voxels.resize(groups, 0);
    for &l in labels.iter() {
        group_voxels[l] += 1;
    }
    // The clustered voxels' raw points above the floor in the robot frame, voxel by voxel
    // (each voxel's in the cloud's order), and where each voxel's end.
    let rotation = frame.robot_from_camera.rotation.to_rotation_matrix();
    let shift = frame.robot_from_camera.translation.vector;
    tagged.clear();
    voxel_ends.clear();
    group_points.clear();
    group_points.resize(groups, 0);
    for (&v, &g) in selected.iter().zip(labels.iter()) {
        let before = tagged.len();
        for range in grid.points_of(v) {
            for p in &cloud.points[range] {
                let r = rotation * Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) + shift;
                if r.z > min_height_m {
                    tagged.push(r);
                }
            }
        }
        group_points[g] += tagged.len() - before;
        voxel_ends.push(tagged.len());
    }
    group_obstacle.clear();
    group_obstacle.resize(groups, usize::MAX);
    let mut kept = 0;
    for g in 0..groups {
        if group_voxels[g] >= min_voxels && group_points[g] >= min_points.max(1) {
            group_obstacle[g] = kept;
            kept += 1;
        }
    }
    scratch.fill_shells(kept, out);
    let mut start = 0;
    for (&g, &end) in scratch.labels.iter().zip(&scratch.voxel_ends) {
        if let Some(o) = out.get_mut(scratch.group_obstacle[g]) {
            o.points_robot.extend_from_slice(&scratch.tagged[start..end]);
        }
        start = end;
    }
    for o in out.iter_mut() {
        measure_into(o, tracks, &mut scratch.heights);
    }
    merge_contained(out, tracks, scratch);
}

/// Measures one cluster from its raw points (not empty) in the robot frame.
pub(crate) fn measure(pts: Vec<Vector3<f64>>, tracks: &TrackGeometry) -> Obstacle {
    let mut o = empty_obstacle();
    o.points_robot = pts;
    measure_into(&mut o, tracks, &mut Vec::new());
    o
}

/// Measures `o` from its raw points (not empty) in the robot frame, `heights` a buffer.
fn measure_into(o: &mut Obstacle, tracks: &TrackGeometry, heights: &mut Vec<u64>) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    heights.clear();
    heights.extend(o.points_robot.iter().map(|p| {
        (lo, hi) = ([lo[0].min(p.x), lo[1].min(p.y)], [hi[0].max(p.x), hi[1].max(p.y)]);
        crate::tracks::total_order_key(p.z)
    }));
    let ([x0, y0], [x1, y1]) = (lo, hi);
    o.distance_m = y0;
    o.length_m = y1 - y0;
    o.width_m = x1 - x0;
    o.height_m = percentile_98_of(heights);
    o.x_range_m = (x0, x1);
    tracks.touched_into(x0, x1, &mut o.tracks);
}

/// The 98th percentile of `values` (0 when empty): robust to depth noise and flying
/// pixels.
pub fn percentile_98(values: Vec<f64>) -> f64 {
    let mut keys: Vec<u64> = values.into_iter().map(crate::tracks::total_order_key).collect();
    percentile_98_of(&mut keys)
}

/// [`percentile_98`] of values given as their [`crate::tracks::total_order_key`]s, in
/// place (reordered): integer comparisons, the same value as `f64::total_cmp`'s order
/// gives.
fn percentile_98_of(keys: &mut [u64]) -> f64 {
    if keys.is_empty() {
        return 0.0;
    }
    let k = planner_api::metrics::quantile_rank(keys.len(), 0.98);
    crate::tracks::from_total_order_key(*keys.select_nth_unstable(k).1)
}

/// Cells of the floor (m) on which [`merge_contained`] compares footprints.
const FOOTPRINT_CELL_M: f64 = 0.025;

/// The floor cell of a robot-frame point (without a libm call: every obstacle point is
/// floored).
fn floor_cell(p: &Vector3<f64>) -> (i64, i64) {
    let cell = |v: f64| planner_api::floor_i64(v / FOOTPRINT_CELL_M);
    (cell(p.x), cell(p.y))
}

/// Whether every floor cell `small` stands on is next to (or is) one `big` stands on. Only
/// the cells within one of `small`'s bounding cells are looked at, on a grid of flags
/// (`small_cells` and `big_cells` are its buffers, `floor_cells` holds `small`'s cells): a
/// wall of 40 k points costs one pass, and its points beyond the grid no division.
fn on_cells(
    small: &Obstacle,
    big: &Obstacle,
    floor_cells: &mut Vec<(i64, i64)>,
    small_cells: &mut Vec<bool>,
    big_cells: &mut Vec<bool>,
) -> bool {
    floor_cells.clear();
    floor_cells.extend(small.points_robot.iter().map(floor_cell));
    let Some((lo, hi)) = floor_cells
        .iter()
        .fold(None, |b: Option<((i64, i64), (i64, i64))>, &(x, y)| {
            Some(b.map_or(((x, y), (x, y)), |(lo, hi)| {
                ((lo.0.min(x), lo.1.min(y)), (hi.0.max(x), hi.1.max(y)))
            }))
        })
    else {
        return true;
    };
    // The grid: `small`'s cells and one around them.
    let (x0, y0) = (lo.0 - 1, lo.1 - 1);
    let (nx, ny) = (hi.0 - lo.0 + 3, hi.1 - lo.1 + 3);
    let Some(len) = usize::try_from(nx)
        .ok()
        .zip(usize::try_from(ny).ok())
        .and_then(|(a, b)| a.checked_mul(b))
    else {
        return false;
    };
    let at = |(x, y): (i64, i64)| {
        let (dx, dy) = (x - x0, y - y0);
        ((0..nx).contains(&dx) && (0..ny).contains(&dy)).then(|| (dy * nx + dx) as usize)
    };
    for flags in [&mut *small_cells, &mut *big_cells] {
        flags.clear();
        flags.resize(len, false);
    }
    for &c in floor_cells.iter() {
        if let Some(i) = at(c) {
            small_cells[i] = true;
        }
    }
    // A cell's width beyond the grid on each side: points there are off it, however the
    // division rounds.
    let edge = |cell: i64| cell as f64 * FOOTPRINT_CELL_M;
    let (xs, ys) = (edge(x0 - 1)..=edge(x0 + nx + 1), edge(y0 - 1)..=edge(y0 + ny + 1));
    for p in &big.points_robot {
        if xs.contains(&p.x)
            && ys.contains(&p.y)
            && let Some(i) = at(floor_cell(p))
        {
            big_cells[i] = true;
        }
    }
    // Every cell of `small` (none on the grid's border) has one of `big`'s beside it.
    let nx = nx as usize;
    small_cells.iter().enumerate().filter(|&(_, &s)| s).all(|(i, _)| {
        [i - nx, i, i + nx]
            .into_iter()
            .any(|row| big_cells[row - 1] || big_cells[row] || big_cells[row + 1])
    })
}

/// A cluster whose footprint lies inside another's is part of the same obstacle in the
/// floor's 2.5-D view — typically a side face seen at a grazing angle, whose points fall in
/// lines of constant depth more than the clustering reach below the top face. Inside means
/// within the other's extent and on its occupied floor cells (each of the smaller one's
/// cells next to one of them): a box standing between two walls lies within the walls'
/// extent but not on their cells. It joins the larger cluster (largest footprint first),
/// which is measured again and keeps the greater of the two heights. The obstacles merged
/// away go to `scratch`'s spares.
fn merge_contained(obstacles: &mut Vec<Obstacle>, tracks: &TrackGeometry, scratch: &mut ObstacleScratch) {
    let area = |o: &Obstacle| o.length_m * o.width_m;
    let within = |small: &Obstacle, big: &Obstacle| {
        small.x_range_m.0 >= big.x_range_m.0
            && small.x_range_m.1 <= big.x_range_m.1
            && small.distance_m >= big.distance_m
            && small.distance_m + small.length_m <= big.distance_m + big.length_m
    };
    let MergeScratch {
        by_area,
        kept,
        absorbed,
        floor_cells,
        small_cells,
        big_cells,
    } = &mut scratch.merge;
    // Largest first (ties in the clustering's order).
    by_area.clear();
    by_area.extend(0..obstacles.len());
    by_area.sort_unstable_by(|&a, &b| {
        area(&obstacles[b])
            .total_cmp(&area(&obstacles[a]))
            .then(a.cmp(&b))
    });
    kept.clear();
    absorbed.clear();
    absorbed.resize(obstacles.len(), false);
    for &o in by_area.iter() {
        let into = kept.iter().copied().find(|&k| {
            within(&obstacles[o], &obstacles[k])
                && on_cells(&obstacles[o], &obstacles[k], floor_cells, small_cells, big_cells)
        });
        match into {
            Some(k) => {
                let pts = std::mem::take(&mut obstacles[o].points_robot);
                obstacles[k].points_robot.extend_from_slice(&pts);
                obstacles[o].points_robot = pts;
                // Never lower than either part: a small tall part (a post inside a wide low
                // box's footprint) keeps its height, which decides blocking.
                let height_m = obstacles[k].height_m.max(obstacles[o].height_m);
                measure_into(&mut obstacles[k], tracks, &mut scratch.heights);
                obstacles[k].height_m = obstacles[k].height_m.max(height_m);
                absorbed[o] = true;
            }
            None => kept.push(o),
        }
    }
    // The survivors keep the clustering's order.
    let mut w = 0;
    for (r, &gone) in absorbed.iter().enumerate() {
        if !gone {
            obstacles.swap(w, r);
            w += 1;
        }
    }
    scratch.spare.extend(obstacles.drain(w..));
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner_api::ExoParams;

    fn slab(x: (f64, f64), y: (f64, f64), z: f64, n: usize, tracks: &TrackGeometry) -> Obstacle {
        let pts = (0..n)
            .map(|i| {
                let s = i as f64 / (n - 1) as f64;
                Vector3::new(x.0 + s * (x.1 - x.0), y.0 + s * (y.1 - y.0), z)
            })
            .collect();
        measure(pts, tracks)
    }

    #[test]
    fn a_cluster_inside_another_joins_it_and_keeps_the_greater_height() {
        let tracks = TrackGeometry::new(&ExoParams::default());
        // A wide low box, a short post inside its footprint (1 % of the points, so the
        // merged 98th percentile alone would lose it), and a box beside them.
        let low = slab((0.0, 0.4), (0.5, 0.9), 0.05, 990, &tracks);
        let post = slab((0.1, 0.12), (0.6, 0.62), 0.25, 10, &tracks);
        let beside = slab((-0.4, -0.2), (0.5, 0.7), 0.1, 50, &tracks);
        let mut all = vec![post, beside.clone(), low];
        merge_contained(&mut all, &tracks, &mut ObstacleScratch::default());
        assert_eq!(all.len(), 2);
        // The clustering's order is kept among the survivors: the box beside, then the low
        // box with the post in it.
        assert_eq!(all[0], beside);
        let m = &all[1];
        assert!(
            (m.height_m - 0.25).abs() < 1e-12 && m.points_robot.len() == 1000,
            "height {}",
            m.height_m
        );
        assert!((m.width_m - 0.4).abs() < 1e-12 && (m.length_m - 0.4).abs() < 1e-12);
    }

    proptest::proptest! {
        /// `on_cells` is its definition: each floor cell of the small one's points has a
        /// cell of the big one's points within one cell per axis (the grid it uses is
        /// reused from call to call).
        #[test]
        fn on_cells_is_its_definition(
            small in proptest::collection::vec((-0.2f64..0.2, -0.2f64..0.2), 0..40),
            big in proptest::collection::vec((-0.3f64..0.3, -0.3f64..0.3), 0..200),
            shift in -0.1f64..0.1,
        ) {
            let obstacle = |pts: &[(f64, f64)], dx: f64| {
                let mut o = empty_obstacle();
                o.points_robot = pts.iter().map(|&(x, y)| Vector3::new(x + dx, y, 0.1)).collect();
                o
            };
            let (small, big) = (obstacle(&small, shift), obstacle(&big, 0.0));
            let bigs: std::collections::HashSet<(i64, i64)> = big.points_robot.iter().map(floor_cell).collect();
            let expected = small.points_robot.iter().map(floor_cell).all(|(x, y)| {
                (-1..=1).any(|dx| (-1..=1).any(|dy| bigs.contains(&(x + dx, y + dy))))
            });
            let (mut cells, mut a, mut b) = (vec![(3, 4)], vec![true; 7], Vec::new());
            proptest::prop_assert_eq!(on_cells(&small, &big, &mut cells, &mut a, &mut b), expected);
            proptest::prop_assert_eq!(on_cells(&small, &big, &mut cells, &mut a, &mut b), expected);
        }
    }

    #[test]
    fn a_used_scratch_merges_as_a_fresh_one() {
        let tracks = TrackGeometry::new(&ExoParams::default());
        let low = slab((0.0, 0.4), (0.5, 0.9), 0.05, 990, &tracks);
        let post = slab((0.1, 0.12), (0.6, 0.62), 0.25, 10, &tracks);
        let beside = slab((-0.4, -0.2), (0.5, 0.7), 0.1, 50, &tracks);
        // A frame where the post and the box beside are merged into a wide slab, then one
        // where nothing merges: nothing of the first may decide the second.
        let wide = slab((-0.5, 0.5), (0.4, 1.0), 0.05, 2000, &tracks);
        let first = vec![post.clone(), beside.clone(), low.clone(), wide];
        let second = vec![beside.clone(), post, low];
        let mut used = ObstacleScratch::default();
        let mut merged = first;
        merge_contained(&mut merged, &tracks, &mut used);
        assert!(merged.len() < 4, "the first frame merges");
        let (mut a, mut b) = (second.clone(), second);
        merge_contained(&mut a, &tracks, &mut used);
        merge_contained(&mut b, &tracks, &mut ObstacleScratch::default());
        assert_eq!(a, b);
    }
}
