//! Voxel-grid downsampling with PCL `VoxelGrid` semantics.
//!
//! Convention (as PCL): the cell of a point is `floor(p · (1/leaf))` per axis, computed in
//! `f32` like PCL so boundary points fall in the same cell; the lattice is anchored at
//! multiples of the leaf. Each occupied cell yields the centroid of its points. Output
//! order is PCL's: by linear index `i + j·nx + k·nx·ny` relative to the min cell, i.e.
//! by (k, j, i). PCL gives up (returns the input) when that 32-bit index would overflow;
//! here the cells then go into a hash map (same cells, same order): no extent fails.
//! Integer cell indices stay apart from the metric centroids.

use rustc_hash::FxHashMap;

use crate::PointCloud;

/// One occupied voxel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Voxel {
    /// Integer cell (i, j, k) on the lattice.
    pub cell: [i64; 3],
    /// Centroid of its points (m, input frame).
    pub centroid: [f64; 3],
    /// Number of points in it.
    pub count: u32,
}

/// The downsampled cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    /// Leaf size (m).
    pub leaf_m: f64,
    /// Occupied voxels in PCL's order.
    pub voxels: Vec<Voxel>,
    /// For each input point, the index of its voxel in `voxels`.
    pub point_voxel: Vec<u32>,
}

/// 1.5 · 2²³: adding it to an `f32` of magnitude below 2²² rounds it to an integer held in
/// the low bits of the mantissa.
const ROUNDER: f32 = 12_582_912.0;

/// `floor` for `|v| < 2²²`, exact, in plain float and integer arithmetic that vectorises
/// (a float-to-int conversion does not: Rust's saturating cast needs scalar fix-ups).
fn floor_small(v: f32) -> i32 {
    let m = v + ROUNDER;
    let nearest = m.to_bits() as i32 - ROUNDER.to_bits() as i32;
    nearest - i32::from(m - ROUNDER > v)
}

/// `floor` for finite `f32` in the `i64` range, without a libm call.
fn floor_i64(v: f32) -> i64 {
    let t = v as i64;
    t - i64::from((t as f32) > v)
}

/// The smallest and largest coordinate per axis, or `None` for no points. (Eight points
/// at a time in independent lanes, so that the loop vectorises.)
fn bounds(points: &[[f32; 3]]) -> Option<([f32; 3], [f32; 3])> {
    const LANES: usize = 24;
    let first = *points.first()?;
    let flat = points.as_flattened();
    let mut lo = [0.0f32; LANES];
    let mut hi = [0.0f32; LANES];
    for l in 0..LANES {
        (lo[l], hi[l]) = (first[l % 3], first[l % 3]);
    }
    let mut chunks = flat.chunks_exact(LANES);
    for c in &mut chunks {
        for l in 0..LANES {
            lo[l] = if c[l] < lo[l] { c[l] } else { lo[l] };
            hi[l] = if c[l] > hi[l] { c[l] } else { hi[l] };
        }
    }
    let (mut lo3, mut hi3) = (first, first);
    for l in 0..LANES {
        lo3[l % 3] = lo3[l % 3].min(lo[l]);
        hi3[l % 3] = hi3[l % 3].max(hi[l]);
    }
    for (l, &v) in chunks.remainder().iter().enumerate() {
        lo3[l % 3] = lo3[l % 3].min(v);
        hi3[l % 3] = hi3[l % 3].max(v);
    }
    Some((lo3, hi3))
}

/// PCL's linear cell index `i + j·dx + k·dx·dy` of every point, relative to the cell
/// `lo`. (The floors are taken eight points at a time, so that they vectorise.)
fn cell_keys(points: &[[f32; 3]], inv: f32, lo: [i32; 3], dx: u32, dxy: u32) -> Vec<u32> {
    const POINTS: usize = 8;
    let floor = |v: f32, lo: i32| (floor_small(v) - lo) as u32;
    let key = |c: [u32; 3]| c[0] + c[1] * dx + c[2] * dxy;
    let lo24: [i32; 3 * POINTS] = std::array::from_fn(|l| lo[l % 3]);
    let mut keys = Vec::with_capacity(points.len());
    let mut chunks = points.as_flattened().chunks_exact(3 * POINTS);
    for c in &mut chunks {
        let mut cell = [0u32; 3 * POINTS];
        for l in 0..3 * POINTS {
            cell[l] = floor(c[l] * inv, lo24[l]);
        }
        for q in 0..POINTS {
            keys.push(key([cell[3 * q], cell[3 * q + 1], cell[3 * q + 2]]));
        }
    }
    for p in chunks.remainder().chunks_exact(3) {
        keys.push(key([0, 1, 2].map(|k| floor(p[k] * inv, lo[k]))));
    }
    keys
}

impl VoxelGrid {
    /// Downsamples `cloud` with cubic voxels of `leaf_m` (must be > 0).
    ///
    /// A sensor cloud comes in scan order, so neighbouring points mostly share a cell: the
    /// points are first cut into runs of one cell, then the runs (several times fewer
    /// than the points) are sorted by PCL's 32-bit linear cell index (radix sort), and
    /// each cell's points are summed from its runs. When the extent overflows that index
    /// (where PCL gives up) or the cells lie beyond ±2²¹ of the origin, the cells go into
    /// a hash map instead.
    pub fn new(cloud: &PointCloud, leaf_m: f64) -> Self {
        let points = &cloud.points;
        let inv = (1.0 / leaf_m) as f32;
        let Some((lo, hi)) = bounds(points) else {
            return Self {
                leaf_m,
                voxels: Vec::new(),
                point_voxel: Vec::new(),
            };
        };
        // Scaling by a positive factor and floor are monotonic: the cells of the
        // coordinate extremes bound every cell.
        let lo = lo.map(|v| floor_i64(v * inv));
        let hi = hi.map(|v| floor_i64(v * inv));
        let dims = [0, 1, 2].map(|k| hi[k].abs_diff(lo[k]).saturating_add(1));
        let near = (0..3).all(|k| lo[k].unsigned_abs() < 1 << 21 && hi[k].unsigned_abs() < 1 << 21);
        let fits = dims
            .iter()
            .try_fold(1u64, |acc, &d| acc.checked_mul(d))
            .is_some_and(|cells| cells <= u64::from(u32::MAX));
        if !(fits && near) {
            return Self::with_hash(cloud, leaf_m);
        }
        let lo = lo.map(|v| v as i32);
        let (dx, dxy) = (dims[0] as u32, (dims[0] * dims[1]) as u32);
        let mut keys = cell_keys(points, inv, lo, dx, dxy);
        // Runs of consecutive points in one cell; `keys` becomes each point's run. (The
        // loop has no data-dependent branch: a cloud in scan order changes cell every
        // two or three points.) The points are summed later, run by run, per cell.
        let run_count = 1 + keys.windows(2).filter(|w| w[0] != w[1]).count();
        let mut runs: Vec<(u32, u32)> = vec![(0, 0); run_count];
        // Index of each run's last point: run r is `ends[r - 1] + 1 ..= ends[r]`.
        let mut ends: Vec<u32> = vec![0; run_count];
        let (mut run, mut prev) = (0usize, keys[0]);
        for (i, key) in keys.iter_mut().enumerate() {
            let new = *key != prev;
            prev = *key;
            run += usize::from(new);
            runs[run] = (prev, run as u32);
            ends[run] = i as u32;
            *key = run as u32;
        }
        let run_points = |r: usize| {
            let start = if r == 0 { 0 } else { ends[r - 1] as usize + 1 };
            &points[start..=ends[r] as usize]
        };
        radsort::sort_by_key(&mut runs, |r| r.0);
        let cells = 1 + runs.windows(2).filter(|w| w[0].0 != w[1].0).count();
        let mut voxels: Vec<Voxel> = Vec::with_capacity(cells);
        let mut run_voxel = vec![0u32; runs.len()];
        let mut at = 0;
        while at < runs.len() {
            let key = runs[at].0;
            let (mut sum, mut count) = ([0.0f64; 3], 0u32);
            while at < runs.len() && runs[at].0 == key {
                let r = runs[at].1 as usize;
                let run = run_points(r);
                for p in run {
                    sum = [
                        sum[0] + f64::from(p[0]),
                        sum[1] + f64::from(p[1]),
                        sum[2] + f64::from(p[2]),
                    ];
                }
                count += run.len() as u32;
                run_voxel[r] = voxels.len() as u32;
                at += 1;
            }
            let n = f64::from(count);
            let (k, rest) = (key / dxy, key % dxy);
            let (j, i) = (rest / dx, rest % dx);
            voxels.push(Voxel {
                cell: [
                    i64::from(lo[0]) + i64::from(i),
                    i64::from(lo[1]) + i64::from(j),
                    i64::from(lo[2]) + i64::from(k),
                ],
                centroid: [sum[0] / n, sum[1] / n, sum[2] / n],
                count,
            });
        }
        for r in &mut keys {
            *r = run_voxel[*r as usize];
        }
        Self {
            leaf_m,
            voxels,
            point_voxel: keys,
        }
    }

    /// The hash-map path for extents beyond a 64-bit linear index.
    fn with_hash(cloud: &PointCloud, leaf_m: f64) -> Self {
        let inv = (1.0 / leaf_m) as f32;
        let mut map: FxHashMap<[i64; 3], usize> = FxHashMap::default();
        let mut acc: Vec<([i64; 3], [f64; 3], u32)> = Vec::new();
        let mut point_slot: Vec<u32> = Vec::with_capacity(cloud.points.len());
        // Sensor clouds come in scan order, so a point usually shares its neighbour's cell.
        let mut last: Option<([i64; 3], usize)> = None;
        for p in &cloud.points {
            let cell = [
                floor_i64(p[0] * inv),
                floor_i64(p[1] * inv),
                floor_i64(p[2] * inv),
            ];
            let slot = match last {
                Some((c, s)) if c == cell => s,
                _ => *map.entry(cell).or_insert_with(|| {
                    acc.push((cell, [0.0; 3], 0));
                    acc.len() - 1
                }),
            };
            last = Some((cell, slot));
            point_slot.push(slot as u32);
            let a = &mut acc[slot];
            a.1[0] += f64::from(p[0]);
            a.1[1] += f64::from(p[1]);
            a.1[2] += f64::from(p[2]);
            a.2 += 1;
        }
        let mut order: Vec<u32> = (0..acc.len() as u32).collect();
        order.sort_unstable_by_key(|&i| {
            let c = acc[i as usize].0;
            (c[2], c[1], c[0])
        });
        let mut rank = vec![0u32; acc.len()];
        for (r, &i) in order.iter().enumerate() {
            rank[i as usize] = r as u32;
        }
        let voxels = order
            .iter()
            .map(|&i| {
                let (cell, sum, count) = acc[i as usize];
                let n = f64::from(count);
                Voxel {
                    cell,
                    centroid: [sum[0] / n, sum[1] / n, sum[2] / n],
                    count,
                }
            })
            .collect();
        let point_voxel = point_slot.into_iter().map(|s| rank[s as usize]).collect();
        Self {
            leaf_m,
            voxels,
            point_voxel,
        }
    }

    /// Number of voxels.
    pub fn len(&self) -> usize {
        self.voxels.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.voxels.is_empty()
    }

    /// The centroids.
    pub fn centroids(&self) -> Vec<[f64; 3]> {
        self.voxels.iter().map(|v| v.centroid).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centroids_per_cell_and_pcl_order() {
        let cloud = PointCloud::new(vec![
            [0.01, 0.01, 0.01],
            [0.02, 0.0, 0.0],
            [0.03, 0.0, 0.0],
            [-0.01, 0.0, 0.0],
            [0.0, 0.0, 0.03],
        ]);
        let g = VoxelGrid::new(&cloud, 0.025);
        assert_eq!(g.len(), 4);
        let cells: Vec<[i64; 3]> = g.voxels.iter().map(|v| v.cell).collect();
        assert_eq!(cells, vec![[-1, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 1]]);
        let c = g.voxels[1];
        assert_eq!(c.count, 2);
        assert!((c.centroid[0] - 0.015).abs() < 1e-8 && (c.centroid[1] - 0.005).abs() < 1e-8);
    }

    #[test]
    fn a_huge_extent_does_not_overflow() {
        // 8e7 cells per axis: the 32-bit index overflows, the hash path takes over.
        let cloud = PointCloud::new(vec![
            [-1e6, -1e6, -1e6],
            [1e6, 1e6, 1e6],
            [1e6, 1e6, 1e6],
            [0.01, 0.0, 0.0],
        ]);
        let g = VoxelGrid::new(&cloud, 0.025);
        assert_eq!(g.len(), 3);
        assert_eq!(g.voxels[2].count, 2);
        assert_eq!(g.point_voxel, vec![0, 2, 2, 1]);
    }

    #[test]
    fn a_cloud_far_from_the_origin() {
        // 60 km out (2.4e6 cells): beyond the fast floor's range, a small extent.
        let cloud = PointCloud::new(vec![
            [60_000.0, 1.0, 2.0],
            [60_000.01, 1.0, 2.0],
            [60_000.05, 1.0, 2.0],
        ]);
        let g = VoxelGrid::new(&cloud, 0.025);
        assert_eq!(g.voxels.iter().map(|v| v.count).collect::<Vec<_>>(), vec![2, 1]);
        assert_eq!(g.voxels[0].cell, [2_400_000, 40, 80]);
        assert_eq!(g, VoxelGrid::with_hash(&cloud, 0.025));
    }

    proptest::proptest! {
        /// The run-and-sort path and the hash path give the same cells, centroids, counts,
        /// order and point-to-voxel map: on random walks (scan-order clouds, long runs)
        /// and scattered points, across the origin.
        #[test]
        fn both_paths_agree(
            walk in proptest::collection::vec((-0.03f32..0.03, -0.03f32..0.03, -0.03f32..0.03), 1..2000),
            scatter in proptest::collection::vec((-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0), 0..500),
            leaf_m in 0.005f64..0.2,
        ) {
            let mut p = [0.0f32; 3];
            let mut points: Vec<[f32; 3]> = walk
                .iter()
                .map(|d| {
                    p = [p[0] + d.0, p[1] + d.1, p[2] + d.2];
                    p
                })
                .collect();
            points.extend(scatter.iter().map(|s| [s.0, s.1, s.2]));
            let cloud = PointCloud::new(points);
            proptest::prop_assert_eq!(VoxelGrid::new(&cloud, leaf_m), VoxelGrid::with_hash(&cloud, leaf_m));
        }
    }

    #[test]
    fn small_floor_is_floor() {
        // Integers, half-integers and their float neighbours at every magnitude up to 2²².
        let mut m = 1e-3f32;
        while m < 4_194_304.0 {
            for base in [m, m.round(), m.round() + 0.5, m.floor() - 0.5] {
                for w in [base, base.next_down(), base.next_up()] {
                    for w in [w, -w] {
                        if w.abs() < 4_194_304.0 {
                            assert_eq!(floor_small(w), w.floor() as i32, "{w}");
                        }
                    }
                }
            }
            m *= 1.07;
        }
        for w in [
            0.0f32,
            -0.0,
            1e-30,
            -1e-30,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.999_999_94,
        ] {
            assert_eq!(floor_small(w), w.floor() as i32, "{w}");
        }
    }

    #[test]
    fn fast_floor_is_floor() {
        for v in [
            -2.5f32,
            -2.0,
            -1.0e-7,
            0.0,
            1.0e-7,
            0.999_999,
            1.0,
            39.999_996,
            -39.999_996,
        ] {
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
    }
}
