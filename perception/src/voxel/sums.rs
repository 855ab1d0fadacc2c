//! A voxel's centroid from its runs of points, summed in `f64` in the runs' order, and the
//! grid's outputs written voxel by voxel.

use super::Voxel;

/// The most cells a grid's box may have for [`VoxelGrid::sum_dense`] (a slot of 4 bytes
/// each, zeroed by the allocator and touched only where a voxel lies): 16 MiB.
pub(super) const DENSE_CELLS: u64 = 1 << 22;

/// The voxel at `cell` of the points of `runs`: their number, and their centroid summed
/// in `f64` in the runs' order.
pub(super) fn voxel_of(points: &[[f32; 3]], runs: &[(u32, u32)], cell: [i64; 3]) -> Voxel {
    let (mut sum, mut count) = ([0.0f64; 3], 0u32);
    for &(start, end) in runs {
        count += end - start;
        for p in &points[start as usize..end as usize] {
            sum = [
                sum[0] + f64::from(p[0]),
                sum[1] + f64::from(p[1]),
                sum[2] + f64::from(p[2]),
            ];
        }
    }
    let n = f64::from(count);
    Voxel {
        cell,
        centroid: sum.map(|v| v / n),
        count,
    }
}

/// Where [`VoxelGrid::sum_voxels`] writes: the grid's voxels, their centroids and runs.
pub(super) struct Sums<'a> {
    pub(super) voxels: &'a mut Vec<Voxel>,
    pub(super) centroids: &'a mut Vec<[f64; 3]>,
    pub(super) runs: &'a mut Vec<(u32, u32)>,
    pub(super) first_run: &'a mut Vec<u32>,
}

impl Sums<'_> {
    /// Each key's runs of `sorted` (`(key, run)`, grouped by key) make a voxel at
    /// `cell_of(key)`; `ends` are the runs' `(key, end)`.
    pub(super) fn sum(
        &mut self,
        points: &[[f32; 3]],
        ends: &[(u64, u32)],
        sorted: impl Iterator<Item = (u64, u32)>,
        cell_of: impl Fn(u64) -> [i64; 3],
    ) {
        let start = |r: usize| if r == 0 { 0 } else { ends[r - 1].1 };
        let mut sorted = sorted.peekable();
        while let Some(&(key, _)) = sorted.peek() {
            let first = self.runs.len();
            self.first_run.push(first as u32);
            while let Some((_, r)) = sorted.next_if(|&(k, _)| k == key) {
                let r = r as usize;
                self.runs.push((start(r), ends[r].1));
            }
            let voxel = voxel_of(points, &self.runs[first..], cell_of(key));
            self.voxels.push(voxel);
            self.centroids.push(voxel.centroid);
        }
        self.first_run.push(self.runs.len() as u32);
    }
}
