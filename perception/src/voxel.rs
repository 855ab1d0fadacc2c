//! Voxel-grid downsampling with PCL `VoxelGrid` semantics.
//!
//! Convention (as PCL): the cell of a point is `floor(p · (1/leaf))` per axis, computed in
//! `f32` like PCL so boundary points fall in the same cell; the lattice is anchored at
//! multiples of the leaf. Each occupied cell yields the centroid of its points. Output
//! order is PCL's: by linear index `i + j·nx + k·nx·ny` relative to the min cell, i.e.
//! by (k, j, i). PCL gives up (returns the input) when that 32-bit index would overflow;
//! here the index is 64-bit, and past that the cells go into a hash map: no extent fails.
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

/// `floor` for finite `f32` in the `i64` range, without a libm call.
fn floor_i64(v: f32) -> i64 {
    let t = v as i64;
    t - i64::from((t as f32) > v)
}

impl VoxelGrid {
    /// Downsamples `cloud` with cubic voxels of `leaf_m` (must be > 0).
    ///
    /// Sorts the points by PCL's linear cell index (radix sort) and averages each run;
    /// when the cloud's extent would overflow even a 64-bit index, falls back to a hash
    /// map of cells.
    pub fn new(cloud: &PointCloud, leaf_m: f64) -> Self {
        let inv = (1.0 / leaf_m) as f32;
        let cells: Vec<[i64; 3]> = cloud
            .points
            .iter()
            .map(|p| {
                [
                    floor_i64(p[0] * inv),
                    floor_i64(p[1] * inv),
                    floor_i64(p[2] * inv),
                ]
            })
            .collect();
        let mut lo = [i64::MAX; 3];
        let mut hi = [i64::MIN; 3];
        for c in &cells {
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        let dims = [0, 1, 2].map(|k| {
            u64::try_from(hi[k].saturating_sub(lo[k]))
                .ok()
                .and_then(|d| d.checked_add(1))
        });
        let (Some(dx), Some(dy), Some(dz)) = (dims[0], dims[1], dims[2]) else {
            return Self::with_hash(cloud, leaf_m);
        };
        if cells.is_empty() || dx.checked_mul(dy).and_then(|v| v.checked_mul(dz)).is_none() {
            return Self::with_hash(cloud, leaf_m);
        }
        let key = |c: &[i64; 3]| {
            let (a, b, d) = (
                (c[0] - lo[0]) as u64,
                (c[1] - lo[1]) as u64,
                (c[2] - lo[2]) as u64,
            );
            a + b * dx + d * dx * dy
        };
        // Most clouds fit a 32-bit index (as PCL requires): half the radix passes.
        let order: Vec<u32> = if dx * dy * dz <= u64::from(u32::MAX) {
            let mut keyed: Vec<(u32, u32)> = cells
                .iter()
                .enumerate()
                .map(|(i, c)| (key(c) as u32, i as u32))
                .collect();
            radsort::sort_by_key(&mut keyed, |k| k.0);
            keyed.into_iter().map(|k| k.1).collect()
        } else {
            let mut keyed: Vec<(u64, u32)> = cells
                .iter()
                .enumerate()
                .map(|(i, c)| (key(c), i as u32))
                .collect();
            radsort::sort_by_key(&mut keyed, |k| k.0);
            keyed.into_iter().map(|k| k.1).collect()
        };
        let mut voxels: Vec<Voxel> = Vec::new();
        let mut point_voxel = vec![0u32; cells.len()];
        let mut start = 0;
        while start < order.len() {
            let cell = cells[order[start] as usize];
            let mut end = start;
            let mut sum = [0.0f64; 3];
            while end < order.len() && cells[order[end] as usize] == cell {
                let i = order[end] as usize;
                let p = cloud.points[i];
                sum[0] += f64::from(p[0]);
                sum[1] += f64::from(p[1]);
                sum[2] += f64::from(p[2]);
                point_voxel[i] = voxels.len() as u32;
                end += 1;
            }
            let n = (end - start) as f64;
            voxels.push(Voxel {
                cell,
                centroid: [sum[0] / n, sum[1] / n, sum[2] / n],
                count: (end - start) as u32,
            });
            start = end;
        }
        Self {
            leaf_m,
            voxels,
            point_voxel,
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
        let cloud = PointCloud {
            points: vec![
                [0.01, 0.01, 0.01],
                [0.02, 0.0, 0.0],
                [0.03, 0.0, 0.0],
                [-0.01, 0.0, 0.0],
                [0.0, 0.0, 0.03],
            ],
        };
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
        // 8e7 cells per axis: the 64-bit index overflows, the hash path takes over.
        let cloud = PointCloud {
            points: vec![
                [-1e6, -1e6, -1e6],
                [1e6, 1e6, 1e6],
                [1e6, 1e6, 1e6],
                [0.01, 0.0, 0.0],
            ],
        };
        let g = VoxelGrid::new(&cloud, 0.025);
        assert_eq!(g.len(), 3);
        assert_eq!(g.voxels[2].count, 2);
        assert_eq!(g.point_voxel, vec![0, 2, 2, 1]);
    }

    #[test]
    fn both_paths_agree() {
        let cloud = PointCloud {
            points: (0..5000)
                .map(|i| {
                    let t = i as f32 * 0.37;
                    [t.sin() * 2.0, (t * 0.7).cos(), (t * 0.13).sin() * 3.0]
                })
                .collect(),
        };
        assert_eq!(VoxelGrid::new(&cloud, 0.025), VoxelGrid::with_hash(&cloud, 0.025));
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
