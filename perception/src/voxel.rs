//! Voxel-grid downsampling with PCL `VoxelGrid` semantics.
//!
//! Convention (as PCL): the cell of a point is `floor(p · (1/leaf))` per axis, computed in
//! `f32` like PCL so boundary points fall in the same cell; the lattice is anchored at
//! multiples of the leaf. Each occupied cell yields the centroid of its points. Output
//! order is PCL's: by linear index `i + j·nx + k·nx·ny` relative to the min cell, i.e.
//! by (k, j, i). PCL gives up (returns the input) when that 32-bit index would overflow;
//! here the cell is a tuple of `i64`s hashed into a map, so no extent overflows.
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

impl VoxelGrid {
    /// Downsamples `cloud` with cubic voxels of `leaf_m` (must be > 0).
    pub fn new(cloud: &PointCloud, leaf_m: f64) -> Self {
        let inv = (1.0 / leaf_m) as f32;
        let mut map: FxHashMap<[i64; 3], usize> = FxHashMap::default();
        let mut acc: Vec<([i64; 3], [f64; 3], u32)> = Vec::new();
        let mut point_slot: Vec<u32> = Vec::with_capacity(cloud.points.len());
        for p in &cloud.points {
            let cell = [
                (p[0] * inv).floor() as i64,
                (p[1] * inv).floor() as i64,
                (p[2] * inv).floor() as i64,
            ];
            let slot = *map.entry(cell).or_insert_with(|| {
                acc.push((cell, [0.0; 3], 0));
                acc.len() - 1
            });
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
        let cloud = PointCloud {
            points: vec![[-1e6, -1e6, -1e6], [1e6, 1e6, 1e6], [1e6, 1e6, 1e6]],
        };
        let g = VoxelGrid::new(&cloud, 0.025);
        assert_eq!(g.len(), 2);
        assert_eq!(g.voxels[1].count, 2);
    }
}
