//! Voxel-grid downsampling with PCL `VoxelGrid` semantics.
//!
//! Convention (as PCL): the cell of a point is `floor(p · (1/leaf))` per axis, computed in
//! `f32` like PCL so boundary points fall in the same cell; the lattice is anchored at
//! multiples of the leaf. Each occupied cell yields the centroid of its points. Output
//! order is PCL's: by linear index `i + j·nx + k·nx·ny` relative to the min cell, i.e.
//! by (k, j, i). PCL gives up (returns the input) when that 32-bit index would overflow;
//! here cells are keyed in 64 bits, and cells beyond ±2²⁰ of the origin go into a hash
//! map (same cells, same order): no extent fails.
//! Integer cell indices stay apart from the metric centroids.
//!
//! A grid keeps its buffers: [`VoxelGrid::rebuild`] on the next frame allocates nothing
//! once they have grown to a frame's size.

use std::ops::Range;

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
#[derive(Debug, Clone, Default)]
pub struct VoxelGrid {
    /// Leaf size (m).
    leaf_m: f64,
    /// Occupied voxels in PCL's order.
    voxels: Vec<Voxel>,
    /// Their centroids, in the same order.
    centroids: Vec<[f64; 3]>,
    /// Runs of consecutive input points in one voxel, `start..end`, grouped by voxel in
    /// voxel order and in point order within a voxel.
    runs: Vec<(u32, u32)>,
    /// Voxel `v`'s runs are `runs[first_run[v]..first_run[v + 1]]`.
    first_run: Vec<u32>,
    /// Input points.
    points: usize,
    /// Input points left out: outside the range asked for, or not finite.
    excluded: usize,
    /// Input points in range in the cells the crop left out.
    cropped: usize,
    /// Buffers reused from frame to frame.
    scratch: Scratch,
}

/// The grid's working buffers.
#[derive(Debug, Clone, Default)]
struct Scratch {
    /// The hash path's keys per point: the cell's rank ([`EXCLUDED`] or [`CROPPED`] for a
    /// point left out).
    keys: Vec<u64>,
    /// Per run: its key and the end of its points, exclusive (as long as the most points
    /// yet: written by index).
    run_keys: Vec<(u64, u32)>,
    /// The runs in range and kept by the crop: key (PCL's linear cell index once
    /// re-keyed) and run index; sorted by key when the keys do not fit 32 bits.
    kept: Vec<(u64, u32)>,
    /// The radix sort's other buffer.
    sort: Vec<(u64, u32)>,
    /// The kept runs as `key << 32 | run`, when every key is below 2³², and the sort's
    /// other buffer.
    packed: Vec<u64>,
    packed_sort: Vec<u64>,
    /// The dense path's slot per cell of the box (the slot plus one, 0 for none; zeroed
    /// again after each frame); per slot its key and the slot as `key << 32 | slot`
    /// (keys below [`DENSE_CELLS`]) and its runs (then where its next run goes); per kept
    /// run its slot.
    dense: Vec<u32>,
    slot_key: Vec<u64>,
    slot_runs: Vec<u32>,
    run_slot: Vec<u32>,
    /// Blocks of points the key pass left out whole (the last frame's).
    cropped_blocks: usize,
    /// The hash path's cells: slot per cell, cell and rank per slot.
    map: FxHashMap<[i64; 3], u32>,
    cells: Vec<[i64; 3]>,
    order: Vec<u32>,
    rank: Vec<u32>,
}

impl PartialEq for VoxelGrid {
    /// Same leaf, voxels and point-to-voxel runs (the buffers aside).
    fn eq(&self, other: &Self) -> bool {
        self.leaf_m == other.leaf_m
            && self.voxels == other.voxels
            && self.runs == other.runs
            && self.first_run == other.first_run
            && self.points == other.points
            && self.excluded == other.excluded
            && self.cropped == other.cropped
    }
}

mod key;
mod select;
mod sort;
mod sums;

use key::{NEAR, RunBuilder, cell_keys, floor_i64, linear_keys, unpack};
use select::{CROPPED, EXCLUDED, Select};
pub use select::{CellCrop, RangeFilter};
pub(crate) use sort::radix_sort;
use sums::{DENSE_CELLS, Sums, voxel_of};

impl VoxelGrid {
    /// Downsamples `cloud` (its finite points) with cubic voxels of `leaf_m` (must be > 0).
    pub fn new(cloud: &PointCloud, leaf_m: f64) -> Self {
        Self::within(cloud, leaf_m, RangeFilter::ALL)
    }

    /// Downsamples the points of `cloud` that `range` takes.
    pub fn within(cloud: &PointCloud, leaf_m: f64, range: RangeFilter) -> Self {
        let mut grid = Self::default();
        grid.rebuild(cloud, leaf_m, range, None);
        grid
    }

    /// Downsamples the points of `cloud` that `range` takes, in the cells `crop` keeps
    /// (all without one), into this grid, reusing its buffers.
    ///
    /// A sensor cloud comes in scan order, so neighbouring points mostly share a cell: the
    /// key pass cuts the points into runs of one cell as it goes (and leaves out whole
    /// blocks of points beside the crop's box); the crop is tested once per run; the runs
    /// kept (several times fewer than the points) are grouped by PCL's linear cell index
    /// over the kept cells, and each cell sums the points of its runs. The grouping takes
    /// a slot per cell of the kept cells' box when it has at most 2²² cells (a frame
    /// cropped to the planner's region: only the distinct cells are sorted), and a radix
    /// sort of the runs otherwise. When a point taken lies beyond ±2²⁰ cells of the origin
    /// (26 km at 2.5 cm), a hash map orders the cells instead.
    pub fn rebuild(&mut self, cloud: &PointCloud, leaf_m: f64, range: RangeFilter, crop: Option<&CellCrop>) {
        self.build(cloud, leaf_m, range, crop, false, true);
    }

    /// [`Self::rebuild`], through the hash map when `hashed`; its cells ordered through a
    /// dense slot per cell of their box when `dense` and the box is small enough, by
    /// sorting the runs otherwise.
    fn build(
        &mut self,
        cloud: &PointCloud,
        leaf_m: f64,
        range: RangeFilter,
        crop: Option<&CellCrop>,
        hashed: bool,
        dense: bool,
    ) {
        let points = &cloud.points;
        self.points = points.len();
        self.leaf_m = leaf_m;
        self.voxels.clear();
        self.centroids.clear();
        self.runs.clear();
        self.first_run.clear();
        self.scratch.cropped_blocks = 0;
        self.scratch.slot_key.clear();
        let select = Select::new(range, crop, leaf_m);
        if !hashed {
            let Scratch {
                keys,
                run_keys,
                cropped_blocks,
                ..
            } = &mut self.scratch;
            // The hash path's keys stay empty on this path (tests read which one ran).
            keys.clear();
            let mut runs = RunBuilder::new(run_keys, points.len());
            if cell_keys(points, &select, &mut runs, cropped_blocks) {
                let count = runs.count();
                let (lo, hi) = self.keep_runs(count, Some(&select).filter(|s| s.slab_count > 0));
                let ([dx, dxy], cells) = linear_keys(&mut self.scratch.kept, lo, hi);
                self.sum(points, cells, dense, |key| {
                    let (k, rest) = (key / dxy, key % dxy);
                    let cell = [rest % dx, rest / dx, k];
                    std::array::from_fn(|a| (lo[a] + cell[a]) as i64 - NEAR as i64)
                });
                return;
            }
        }
        self.hash_keys(points, &select);
        let Scratch { keys, run_keys, .. } = &mut self.scratch;
        let mut runs = RunBuilder::new(run_keys, points.len());
        for (i, &k) in keys.iter().enumerate() {
            runs.push(i, k);
        }
        let count = runs.count();
        self.keep_runs(count, None);
        let cells = std::mem::take(&mut self.scratch.cells);
        let order = std::mem::take(&mut self.scratch.order);
        self.sum(points, cells.len() as u64, dense, |rank| {
            cells[order[rank as usize] as usize]
        });
        (self.scratch.cells, self.scratch.order) = (cells, order);
    }

    /// The hash path's keys: each taken point's cell's rank in PCL's order.
    fn hash_keys(&mut self, points: &[[f32; 3]], select: &Select) {
        let Scratch {
            keys,
            map,
            cells,
            order,
            rank,
            ..
        } = &mut self.scratch;
        map.clear();
        cells.clear();
        keys.clear();
        // Sensor clouds come in scan order, so a point usually shares its neighbour's cell.
        let mut last: Option<([i64; 3], u32)> = None;
        for p in points {
            if !select.range.takes(p) {
                keys.push(EXCLUDED);
                continue;
            }
            if select.crops(p) {
                keys.push(CROPPED);
                continue;
            }
            let cell = p.map(|v| floor_i64(v * select.inv));
            let slot = match last {
                Some((c, s)) if c == cell => s,
                _ => *map.entry(cell).or_insert_with(|| {
                    cells.push(cell);
                    cells.len() as u32 - 1
                }),
            };
            last = Some((cell, slot));
            keys.push(u64::from(slot));
        }
        order.clear();
        order.extend(0..cells.len() as u32);
        order.sort_unstable_by_key(|&i| {
            let c = cells[i as usize];
            (c[2], c[1], c[0])
        });
        rank.clear();
        rank.resize(cells.len(), 0);
        for (r, &i) in order.iter().enumerate() {
            rank[i as usize] = r as u32;
        }
        for k in keys.iter_mut().filter(|k| **k < CROPPED) {
            *k = u64::from(rank[*k as usize]);
        }
    }

    /// Into `scratch.kept`: of the first `run_count` runs, those in range and kept by the
    /// crop; the others are counted and dropped. With `packed` the keys are [`pack`]ed
    /// cells, and its crop is tested here; otherwise the keys say [`CROPPED`] already, or
    /// nothing is cropped. Returns the smallest and the largest cell kept, axis by axis,
    /// of keys that [`pack`]ed cells (`[u64::MAX; 3]` and `[0; 3]` when none is kept).
    fn keep_runs(&mut self, run_count: usize, packed: Option<&Select>) -> ([u64; 3], [u64; 3]) {
        let Scratch { run_keys, kept, .. } = &mut self.scratch;
        (self.cropped, self.excluded) = (0, 0);
        kept.clear();
        let (mut lo, mut hi) = ([u64::MAX; 3], [0; 3]);
        let mut start = 0;
        for (r, &(key, end)) in run_keys[..run_count].iter().enumerate() {
            let points = (end - start) as usize;
            start = end;
            let c = unpack(key);
            let cropped =
                || packed.is_some_and(|select| !select.keeps(c.map(|v| (v as i64 - NEAR as i64) as f32)));
            match key {
                EXCLUDED => self.excluded += points,
                CROPPED => self.cropped += points,
                _ if cropped() => self.cropped += points,
                _ => {
                    kept.push((key, r as u32));
                    for k in 0..3 {
                        (lo[k], hi[k]) = (lo[k].min(c[k]), hi[k].max(c[k]));
                    }
                }
            }
        }
        (lo, hi)
    }

    /// The kept runs' voxels, their keys in `[0, cells)`: through [`Self::sum_dense`] when
    /// `dense` and there are at most [`DENSE_CELLS`], else [`Self::sum_voxels`].
    fn sum(&mut self, points: &[[f32; 3]], cells: u64, dense: bool, cell_of: impl Fn(u64) -> [i64; 3]) {
        if dense && cells <= DENSE_CELLS {
            self.sum_dense(points, cells as usize, cell_of);
        } else {
            self.sum_voxels(points, cell_of);
        }
    }

    /// [`Self::sum_voxels`] without sorting the runs: each kept run (keys below `cells`)
    /// finds its voxel's slot through a slot per cell, only the slots are sorted by key,
    /// and the runs are placed by a counting sort; then each voxel sums its points run by
    /// run, as there.
    fn sum_dense(&mut self, points: &[[f32; 3]], cells: usize, cell_of: impl Fn(u64) -> [i64; 3]) {
        let Scratch {
            kept,
            run_keys: ends,
            dense,
            slot_key,
            slot_runs,
            run_slot,
            packed_sort,
            ..
        } = &mut self.scratch;
        if dense.len() < cells {
            // Fresh from the allocator: zeroed pages, mapped only where a voxel lies.
            *dense = vec![0; cells.next_power_of_two()];
        }
        slot_key.clear();
        slot_runs.clear();
        run_slot.clear();
        for &(key, _) in kept.iter() {
            let cell = &mut dense[key as usize];
            if *cell == 0 {
                slot_key.push((key << 32) | slot_runs.len() as u64);
                slot_runs.push(0);
                *cell = slot_runs.len() as u32;
            }
            let slot = *cell - 1;
            run_slot.push(slot);
            slot_runs[slot as usize] += 1;
        }
        // The slots in key order (the keys are distinct); each slot's run count becomes
        // where its next run goes.
        radix_sort(slot_key, packed_sort, |it| it >> 32);
        let mut at = 0;
        for &it in slot_key.iter() {
            let (key, slot) = (it >> 32, it as u32);
            dense[key as usize] = 0;
            self.first_run.push(at);
            let runs = &mut slot_runs[slot as usize];
            (*runs, at) = (at, at + *runs);
        }
        self.first_run.push(at);
        let start = |r: usize| if r == 0 { 0 } else { ends[r - 1].1 };
        self.runs.resize(kept.len(), (0, 0));
        for (&(_, r), &slot) in kept.iter().zip(run_slot.iter()) {
            let r = r as usize;
            let next = &mut slot_runs[slot as usize];
            self.runs[*next as usize] = (start(r), ends[r].1);
            *next += 1;
        }
        for (v, &it) in slot_key.iter().enumerate() {
            let runs = &self.runs[self.first_run[v] as usize..self.first_run[v + 1] as usize];
            let voxel = voxel_of(points, runs, cell_of(it >> 32));
            self.voxels.push(voxel);
            self.centroids.push(voxel.centroid);
        }
    }

    /// The kept runs (in scratch) sorted by key; each key's runs make a voxel at
    /// `cell_of(key)`, its points summed run by run. When every key is below 2³², keys are
    /// sorted packed with their run in one `u64` (half the bytes through the sort),
    /// otherwise as pairs.
    fn sum_voxels(&mut self, points: &[[f32; 3]], cell_of: impl Fn(u64) -> [i64; 3]) {
        let Scratch {
            kept,
            sort,
            packed,
            packed_sort,
            run_keys: ends,
            ..
        } = &mut self.scratch;
        let mut out = Sums {
            voxels: &mut self.voxels,
            centroids: &mut self.centroids,
            runs: &mut self.runs,
            first_run: &mut self.first_run,
        };
        if kept.iter().all(|&(key, _)| key >> 32 == 0) {
            packed.clear();
            packed.extend(kept.iter().map(|&(key, r)| (key << 32) | u64::from(r)));
            // By the key alone: a key's runs stay in point order.
            radix_sort(packed, packed_sort, |it| it >> 32);
            out.sum(
                points,
                ends,
                packed.iter().map(|&it| (it >> 32, it as u32)),
                cell_of,
            );
        } else {
            radix_sort(kept, sort, |it| it.0);
            out.sum(points, ends, kept.iter().copied(), cell_of);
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

    /// The occupied voxels, in PCL's order.
    pub fn voxels(&self) -> &[Voxel] {
        &self.voxels
    }

    /// Leaf size (m).
    pub fn leaf_m(&self) -> f64 {
        self.leaf_m
    }

    /// The voxels' centroids, in their order.
    pub fn centroids(&self) -> &[[f64; 3]] {
        &self.centroids
    }

    /// Input points left out: outside the range, or not finite.
    pub fn excluded(&self) -> usize {
        self.excluded
    }

    /// Input points in range in the cells the crop left out.
    pub fn cropped(&self) -> usize {
        self.cropped
    }

    /// The input points of voxel `v` (an index into `voxels`), as ranges of point indices
    /// in increasing order.
    pub fn points_of(&self, v: usize) -> impl Iterator<Item = Range<usize>> + '_ {
        let runs = match (self.first_run.get(v), self.first_run.get(v + 1)) {
            (Some(&a), Some(&b)) => &self.runs[a as usize..b as usize],
            _ => &[],
        };
        runs.iter().map(|&(a, b)| a as usize..b as usize)
    }

    /// For each input point, its voxel's index, `u32::MAX` for a point left out.
    pub fn point_voxels(&self) -> Vec<u32> {
        let mut out = vec![u32::MAX; self.points];
        for v in 0..self.len() {
            for r in self.points_of(v) {
                out[r].fill(v as u32);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests;
