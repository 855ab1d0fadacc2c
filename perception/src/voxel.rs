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

use nalgebra::Isometry3;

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
    pub leaf_m: f64,
    /// Occupied voxels in PCL's order.
    pub voxels: Vec<Voxel>,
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

/// The key of a point out of range: above every cell's (packed in 63 bits).
const EXCLUDED: u64 = u64::MAX;

/// The key of a point in range in a cell the crop leaves out.
const CROPPED: u64 = u64::MAX - 1;

/// The squared ranges (m²) of the points a grid takes, inclusive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeFilter {
    /// Smallest squared range (m²).
    pub min_m2: f64,
    /// Largest squared range (m²).
    pub max_m2: f64,
}

impl RangeFilter {
    /// Points between `min_m` and `max_m` from the input frame's origin, both included.
    pub fn between(min_m: f64, max_m: f64) -> Self {
        Self {
            min_m2: min_m * min_m,
            max_m2: max_m * max_m,
        }
    }

    /// Every finite point.
    pub const ALL: Self = Self {
        min_m2: 0.0,
        max_m2: f64::MAX,
    };

    /// True when `p` is taken (never for a point with a NaN or infinite coordinate).
    fn takes(&self, p: &[f32; 3]) -> bool {
        // (The squares of finite `f32` stay finite in `f64`.)
        let r2 = p.iter().map(|&v| f64::from(v) * f64::from(v)).sum::<f64>();
        r2.is_finite() && self.min_m2 <= r2 && r2 <= self.max_m2
    }
}

/// The cells a grid keeps: every cell holding a point of a box in a frame of its own (a
/// robot frame), and some cells beside it (those whose centre lies within a cell's half
/// diagonal of the box). A cell is kept or left out whole, so every voxel kept is exactly
/// the full cloud's. (The test runs in `f32` with 1 mm to spare: exact within about 4 km
/// of the input frame's origin. Farther out, `f32` rounding may keep or leave out a cell
/// at the box's edge; both of the grid's paths test alike.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellCrop {
    /// Rows of the rotation from the input frame into the box's frame.
    rot: [[f64; 3]; 3],
    /// The translation.
    t: [f64; 3],
    /// The box's corners (m; unbounded sides are infinities).
    lo: [f64; 3],
    hi: [f64; 3],
}

impl CellCrop {
    /// The cells holding any point of the box `[lo, hi]` (m, unbounded sides as
    /// infinities) of the frame `box_from_input`.
    pub fn touching(box_from_input: &Isometry3<f64>, lo: [f64; 3], hi: [f64; 3]) -> Self {
        let m = box_from_input.rotation.to_rotation_matrix();
        Self {
            rot: std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])),
            t: box_from_input.translation.vector.into(),
            lo,
            hi,
        }
    }
}

/// One bounded axis of a crop for one lattice: `lo ≤ a · cell + b ≤ hi` on a cell's
/// integer index, which is the box axis at the cell's centre, the bounds widened by a
/// cell's half diagonal (and 1 mm for the `f32` arithmetic).
#[derive(Debug, Clone, Copy, Default)]
struct Slab {
    a: [f32; 3],
    b: f32,
    lo: f32,
    hi: f32,
    /// The same axis on a point, `point · p + offset` (m), and bounds beyond which every
    /// cell holding such a point is left out: `lo`, `hi` widened once more by a cell's half
    /// diagonal and by [`BLOCK_MARGIN_M`] for the `f32` arithmetic.
    point: [f32; 3],
    offset: f32,
    out_below: f32,
    out_above: f32,
}

/// What the crop's test on whole blocks of points keeps in hand beyond a cell's half
/// diagonal (m): far above the `f32` rounding of both tests while the points, and the
/// box's offset plus a leaf, lie within [`BLOCK_RANGE_M`] (every value below 2 km).
const BLOCK_MARGIN_M: f64 = 0.01;

/// The farthest range (m) up to which the block test is used, and the farthest offset of
/// the box's side plus a leaf (a side farther out never leaves out a block: the `f32`
/// rounding there outgrows the margin).
const BLOCK_RANGE_M: f64 = 1000.0;

/// What a grid takes: the points in range, in the cells the crop keeps.
#[derive(Debug, Clone, Copy)]
struct Select {
    range: RangeFilter,
    /// The crop's bounded axes: `slabs[..slab_count]`.
    slabs: [Slab; 3],
    slab_count: usize,
    /// `1 / leaf` in `f32`, as PCL.
    inv: f32,
}

impl Select {
    fn new(range: RangeFilter, crop: Option<&CellCrop>, leaf_m: f64) -> Self {
        let inv = (1.0 / leaf_m) as f32;
        let leaf = f64::from(1.0 / inv);
        let widen = leaf * 3f64.sqrt() / 2.0 + 1e-3;
        let mut select = Self {
            range,
            slabs: [Slab::default(); 3],
            slab_count: 0,
            inv,
        };
        if let Some(c) = crop {
            for k in 0..3 {
                if c.lo[k] == f64::NEG_INFINITY && c.hi[k] == f64::INFINITY {
                    continue;
                }
                let r = c.rot[k];
                let beyond = widen + leaf * 3f64.sqrt() / 2.0 + BLOCK_MARGIN_M;
                let blocks = c.t[k].abs() + leaf <= BLOCK_RANGE_M;
                select.slabs[select.slab_count] = Slab {
                    a: r.map(|v| (v * leaf) as f32),
                    b: (0.5 * leaf * (r[0] + r[1] + r[2]) + c.t[k]) as f32,
                    lo: (c.lo[k] - widen) as f32,
                    hi: (c.hi[k] + widen) as f32,
                    point: r.map(|v| v as f32),
                    offset: c.t[k] as f32,
                    out_below: if blocks {
                        (c.lo[k] - beyond) as f32
                    } else {
                        f32::NEG_INFINITY
                    },
                    out_above: if blocks {
                        (c.hi[k] + beyond) as f32
                    } else {
                        f32::INFINITY
                    },
                };
                select.slab_count += 1;
            }
        }
        select
    }

    /// The bounded axes.
    fn slabs(&self) -> &[Slab] {
        &self.slabs[..self.slab_count]
    }

    /// True when the crop keeps the cell `cell` (integer index as `f32`).
    fn keeps(&self, cell: [f32; 3]) -> bool {
        self.slabs().iter().all(|s| {
            let v = s.a[0] * cell[0] + s.a[1] * cell[1] + s.a[2] * cell[2] + s.b;
            s.lo <= v && v <= s.hi
        })
    }

    /// True when the crop certainly leaves out the cell of every point of `block`, all of
    /// them certainly in range (`r2` above `inner_lo` and below `inner_hi`, as
    /// [`cell_keys`] tests them), within [`BLOCK_RANGE_M`], and all beyond the first side
    /// of the box its last point lies beyond. (A block with a non-finite point is not.)
    fn crops_block(&self, block: &[[f32; 3]; BLOCK], inner_lo: f32, inner_hi: f32) -> bool {
        if self.slab_count == 0 || self.range.max_m2 > BLOCK_RANGE_M * BLOCK_RANGE_M {
            return false;
        }
        // The first side of the box the last point lies beyond, as `a · p + b < bound`
        // (the side above negated, exactly): a block whose last point lies beyond none is
        // not left out, and most blocks kept fail here, on one point.
        let last = &block[BLOCK - 1];
        let value = |a: &[f32; 3], b: f32, p: &[f32; 3]| a[0] * p[0] + a[1] * p[1] + a[2] * p[2] + b;
        let Some((a, b, bound)) = self.slabs().iter().find_map(|s| {
            let v = value(&s.point, s.offset, last);
            if v < s.out_below {
                Some((s.point, s.offset, s.out_below))
            } else if v > s.out_above {
                Some((s.point.map(|x| -x), -s.offset, -s.out_above))
            } else {
                None
            }
        }) else {
            return false;
        };
        // Four lanes of independent tests (a chain of comparisons would wait on each
        // other): in range, and beyond that side.
        const LANES: usize = 4;
        let mask = |b: bool| u32::from(b).wrapping_neg();
        let mut taken = [u32::MAX; LANES];
        for c in block.as_chunks::<LANES>().0 {
            let f = c.as_flattened();
            let point = |q: usize| [f[3 * q], f[3 * q + 1], f[3 * q + 2]];
            for (q, t) in taken.iter_mut().enumerate() {
                let p = point(q);
                let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
                *t &= mask(inner_lo < r2) & mask(r2 < inner_hi) & mask(value(&a, b, &p) < bound);
            }
        }
        taken.iter().fold(u32::MAX, |all, &t| all & t) != 0
    }

    /// True when the crop leaves out the cell of `p` (a point in range).
    fn crops(&self, p: &[f32; 3]) -> bool {
        !self.keeps(p.map(|v| floor_i64(v * self.inv) as f32))
    }
}

/// 1.5 · 2²³: adding it to an `f32` of magnitude below 2²² rounds it to an integer held in
/// the low bits of the mantissa.
const ROUNDER: f32 = 12_582_912.0;

/// `floor` for `|v| < 2²²`, exact (garbage, but no overflow, beyond), in plain float and integer arithmetic that vectorises
/// (a float-to-int conversion does not: Rust's saturating cast needs scalar fix-ups).
fn floor_small(v: f32) -> i32 {
    let m = v + ROUNDER;
    let nearest = (m.to_bits() as i32).wrapping_sub(ROUNDER.to_bits() as i32);
    nearest.wrapping_sub(i32::from(m - ROUNDER > v))
}

/// `floor` of an `f32` as `i64`, without a libm call ([`planner_api::floor_i64`]).
fn floor_i64(v: f32) -> i64 {
    planner_api::floor_i64(f64::from(v))
}

/// Cells per axis whose index packs into a 64-bit key: `-2²⁰ ≤ floor(p · (1/leaf)) < 2²⁰`.
const NEAR: f32 = 1_048_576.0;

/// One packed axis: the cell index plus 2²⁰, in 21 bits.
const FIELD: u64 = (1 << 21) - 1;

/// The 64-bit key of a near cell `[i, j, k]`: keys order as PCL orders its cells, by
/// (k, j, i), and stay below [`CROPPED`].
fn pack(f: [i32; 3]) -> u64 {
    let b = f.map(|v| u64::from(v.wrapping_add(NEAR as i32) as u32) & FIELD);
    (b[2] << 42) | (b[1] << 21) | b[0]
}

/// The cell of a key from [`pack`], its axes offset by 2²⁰ (so never negative).
fn unpack(key: u64) -> [u64; 3] {
    [0, 21, 42].map(|s| (key >> s) & FIELD)
}

/// The runs of consecutive points of one key, built point by point without a branch: a
/// cloud in scan order changes cell every two or three points.
struct RunBuilder<'a> {
    /// Per run: its key and the end of its points (exclusive); as long as the points.
    runs: &'a mut [(u64, u32)],
    /// The current run (`usize::MAX` before the first point).
    run: usize,
    prev: u64,
}

impl<'a> RunBuilder<'a> {
    /// A builder for `points` points over the buffer (grown, never shrunk or cleared).
    fn new(runs: &'a mut Vec<(u64, u32)>, points: usize) -> Self {
        if runs.len() < points {
            runs.resize(points, (0, 0));
        }
        Self {
            runs: &mut runs[..points],
            run: usize::MAX,
            prev: 0,
        }
    }

    /// Point `i` (in order from 0) has `key`.
    fn push(&mut self, i: usize, key: u64) {
        self.push_to(i + 1, key);
    }

    /// The points from the last pushed up to `end` (exclusive) have `key`.
    fn push_to(&mut self, end: usize, key: u64) {
        let new = key != self.prev || self.run == usize::MAX;
        self.run = self.run.wrapping_add(usize::from(new));
        self.prev = key;
        self.runs[self.run] = (key, end as u32);
    }

    /// The runs so far.
    fn count(&self) -> usize {
        self.run.wrapping_add(1)
    }
}

/// Points in a block the crop may leave out whole.
const BLOCK: usize = 16;

/// Into `runs`: the [`pack`]ed cell of every point in `select`'s range, [`EXCLUDED`] for
/// the others, [`CROPPED`] for the points of a block of [`BLOCK`] all in range and all
/// certainly in cells the crop leaves out (the other cells' crop is left to
/// [`VoxelGrid::keep_runs`], once per run). False (and the keys garbage) when a point taken
/// lies beyond the cells that pack (a point in a block left out whole is not taken). (Four
/// points at a time in independent lanes, so that the floors and the tests vectorise
/// without spilling; the range test in `f32`, exact only for a chunk with a point near one
/// of its spheres.)
fn cell_keys(
    points: &[[f32; 3]],
    select: &Select,
    runs: &mut RunBuilder,
    cropped_blocks: &mut usize,
) -> bool {
    // A range within 2²⁰ cells of the origin takes no point beyond them (the certain
    // range test's 1e-5 with room to spare): the lanes need not look.
    let reach_cells = select.range.max_m2.sqrt() * f64::from(select.inv);
    if reach_cells * 1.001 < f64::from(NEAR) {
        cell_keys_as::<false>(points, select, runs, cropped_blocks)
    } else {
        cell_keys_as::<true>(points, select, runs, cropped_blocks)
    }
}

/// [`cell_keys`], testing in the lanes whether a point lies beyond the cells that pack
/// when `FAR`.
fn cell_keys_as<const FAR: bool>(
    points: &[[f32; 3]],
    select: &Select,
    runs: &mut RunBuilder,
    cropped_blocks: &mut usize,
) -> bool {
    const POINTS: usize = 4;
    // Certain answers of the `f32` range test: inside above `inner_lo` and below
    // `inner_hi`, outside below `outer_lo` or above `outer_hi`.
    let [inner_lo, inner_hi, outer_lo, outer_hi] = [
        select.range.min_m2 * (1.0 + 1e-5),
        select.range.max_m2 * (1.0 - 1e-5),
        select.range.min_m2 * (1.0 - 1e-5),
        select.range.max_m2 * (1.0 + 1e-5),
    ]
    .map(|v| v as f32);
    // All-ones when `b`: selects without a branch.
    let mask = |b: bool| u64::from(b).wrapping_neg();
    let mut far = 0;
    *cropped_blocks = 0;
    let (blocks, rest) = points.as_chunks::<BLOCK>();
    for (b, block) in blocks.iter().enumerate() {
        if select.crops_block(block, inner_lo, inner_hi) {
            runs.push_to(BLOCK * (b + 1), CROPPED);
            *cropped_blocks += 1;
            continue;
        }
        for (n, c) in block.as_chunks::<POINTS>().0.iter().enumerate() {
            far |= chunk_keys::<FAR>(
                c,
                select,
                [inner_lo, inner_hi, outer_lo, outer_hi],
                BLOCK * b + POINTS * n,
                runs,
            );
        }
    }
    let rest_at = points.len() - rest.len();
    let (chunks, remainder) = rest.as_chunks::<POINTS>();
    for (n, c) in chunks.iter().enumerate() {
        far |= chunk_keys::<FAR>(
            c,
            select,
            [inner_lo, inner_hi, outer_lo, outer_hi],
            rest_at + POINTS * n,
            runs,
        );
    }
    let done = points.len() - remainder.len();
    for (q, p) in remainder.iter().enumerate() {
        let (key, packs) = pick(select, p);
        far |= mask(!packs);
        runs.push(done + q, key);
    }
    far == 0
}

/// The key of one point, and false for a point taken beyond the cells that pack.
fn pick(select: &Select, p: &[f32; 3]) -> (u64, bool) {
    if !select.range.takes(p) {
        return (EXCLUDED, true);
    }
    let s = p.map(|v| v * select.inv);
    if !s.iter().all(|&v| (-NEAR..NEAR).contains(&v)) {
        return (EXCLUDED, false);
    }
    (pack(s.map(floor_small)), true)
}

/// [`cell_keys`] of the four points `c`, the first at `at`, under the certain answers of
/// the range test `[inner_lo, inner_hi, outer_lo, outer_hi]`; nonzero when a point taken
/// lies beyond the cells that pack.
#[inline(always)]
fn chunk_keys<const FAR: bool>(
    c: &[[f32; 3]; 4],
    select: &Select,
    certain: [f32; 4],
    at: usize,
    runs: &mut RunBuilder,
) -> u64 {
    const POINTS: usize = 4;
    let inv = select.inv;
    let near = |s: f32| (-NEAR..NEAR).contains(&s);
    let [inner_lo, inner_hi, outer_lo, outer_hi] = certain;
    let mask = |b: bool| u64::from(b).wrapping_neg();
    let mut far = 0;
    let mut out = [0u64; POINTS];
    // The four points' coordinates, axis by axis (from three loads, shuffled).
    let f = c.as_flattened();
    let axis = |k: usize| -> [f32; POINTS] { std::array::from_fn(|q| f[3 * q + k] * inv) };
    let (sx, sy, sz) = (axis(0), axis(1), axis(2));
    let (fx, fy, fz) = (sx.map(floor_small), sy.map(floor_small), sz.map(floor_small));
    let mut uncertain = false;
    for q in 0..POINTS {
        let p = c[q];
        let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        let inside = mask(inner_lo < r2) & mask(r2 < inner_hi);
        let within = mask(outer_lo <= r2) & mask(r2 <= outer_hi);
        uncertain |= (within & !inside) != 0;
        if FAR {
            far |= inside & !mask(near(sx[q]) & near(sy[q]) & near(sz[q]));
        }
        let k = pack([fx[q], fy[q], fz[q]]);
        out[q] = (k & inside) | (EXCLUDED & !inside);
    }
    if uncertain {
        for q in 0..POINTS {
            let (key, packs) = pick(select, &c[q]);
            out[q] = key;
            far |= mask(!packs);
        }
    }
    for (q, &k) in out.iter().enumerate() {
        runs.push(at + q, k);
    }
    far
}

/// Replaces the [`pack`]ed keys of `kept`, cells from `lo` to `hi` axis by axis, by PCL's
/// linear cell index `i + j·dx + k·dx·dy` relative to `lo`; returns `[dx, dx·dy]` and the
/// number of cells of the box, `dx·dy·dz`.
fn linear_keys(kept: &mut [(u64, u32)], lo: [u64; 3], hi: [u64; 3]) -> ([u64; 2], u64) {
    let dx = hi[0].wrapping_sub(lo[0]).wrapping_add(1);
    let dxy = dx.wrapping_mul(hi[1].wrapping_sub(lo[1]).wrapping_add(1));
    let cells = dxy.wrapping_mul(hi[2].wrapping_sub(lo[2]).wrapping_add(1));
    for (key, _) in kept.iter_mut() {
        let c = unpack(*key);
        *key = (c[0] - lo[0]) + (c[1] - lo[1]) * dx + (c[2] - lo[2]) * dxy;
    }
    ([dx, dxy], cells)
}

/// The most cells a grid's box may have for [`VoxelGrid::sum_dense`] (a slot of 4 bytes
/// each, zeroed by the allocator and touched only where a voxel lies): 16 MiB.
const DENSE_CELLS: u64 = 1 << 22;

/// Digits of at most this many bits per pass of [`radix_sort`].
const DIGIT_BITS: u32 = 11;

/// Stable LSD radix sort of `items` by `key`: as few passes as the keys' significant bits
/// need, with digits of up to [`DIGIT_BITS`] (the histograms counted in one pass first),
/// skipping the digits all keys share; `buffer` is the other half of the double buffer.
pub(crate) fn radix_sort<T: Copy + Default>(
    items: &mut Vec<T>,
    buffer: &mut Vec<T>,
    key: impl Fn(&T) -> u64,
) {
    let bits = 64 - items.iter().fold(0, |acc, it| acc | key(it)).leading_zeros();
    let passes = bits.div_ceil(DIGIT_BITS) as usize;
    if passes == 0 {
        return;
    }
    let width = bits.div_ceil(passes as u32);
    let digit = |key: u64, pass: usize| (key >> (width as usize * pass)) as usize & ((1 << width) - 1);
    let mut counts = [[0u32; 1 << DIGIT_BITS]; 64usize.div_ceil(DIGIT_BITS as usize)];
    for it in items.iter() {
        let k = key(it);
        for (pass, c) in counts[..passes].iter_mut().enumerate() {
            c[digit(k, pass)] += 1;
        }
    }
    buffer.clear();
    buffer.resize(items.len(), T::default());
    for (pass, count) in counts[..passes].iter().enumerate() {
        if count.iter().any(|&c| c as usize == items.len()) {
            continue;
        }
        let mut offsets = [0u32; 1 << DIGIT_BITS];
        let mut sum = 0;
        for (o, &c) in offsets.iter_mut().zip(count) {
            (*o, sum) = (sum, sum + c);
        }
        for it in items.iter() {
            let d = digit(key(it), pass);
            buffer[offsets[d] as usize] = *it;
            offsets[d] += 1;
        }
        std::mem::swap(items, buffer);
    }
}

/// The voxel at `cell` of the points of `runs`: their number, and their centroid summed
/// in `f64` in the runs' order.
fn voxel_of(points: &[[f32; 3]], runs: &[(u32, u32)], cell: [i64; 3]) -> Voxel {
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
struct Sums<'a> {
    voxels: &'a mut Vec<Voxel>,
    centroids: &'a mut Vec<[f64; 3]>,
    runs: &'a mut Vec<(u32, u32)>,
    first_run: &'a mut Vec<u32>,
}

impl Sums<'_> {
    /// Each key's runs of `sorted` (`(key, run)`, grouped by key) make a voxel at
    /// `cell_of(key)`; `ends` are the runs' `(key, end)`.
    fn sum(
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

    /// The centroids, in voxel order.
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
mod tests {
    use super::*;

    impl VoxelGrid {
        /// The grid through the hash path.
        fn with_hash(cloud: &PointCloud, leaf_m: f64) -> Self {
            Self::through(cloud, leaf_m, true, true)
        }

        /// The grid through the hash path or not, and through the dense slots where the
        /// box is small enough or by sorting the runs.
        fn through(cloud: &PointCloud, leaf_m: f64, hashed: bool, dense: bool) -> Self {
            let mut grid = Self::default();
            grid.build(cloud, leaf_m, RangeFilter::ALL, None, hashed, dense);
            grid
        }

        /// Whether the last build went through the dense slots.
        fn went_dense(&self) -> bool {
            !self.scratch.slot_key.is_empty()
        }
    }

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
        // 4e7 cells from the origin (PCL's 32-bit index would overflow): beyond the packed
        // keys' ±2²⁰ cells, the hash path takes over.
        let cloud = PointCloud::new(vec![
            [-1e6, -1e6, -1e6],
            [1e6, 1e6, 1e6],
            [1e6, 1e6, 1e6],
            [0.01, 0.0, 0.0],
        ]);
        let g = VoxelGrid::new(&cloud, 0.025);
        assert!(!g.scratch.keys.is_empty(), "the hash path");
        assert_eq!(g.len(), 3);
        assert_eq!(g.voxels[2].count, 2);
        assert_eq!(g.point_voxels(), vec![0, 2, 2, 1]);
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
        assert!(!g.scratch.keys.is_empty(), "beyond 2²⁰ cells: the hash path");
        assert_eq!(g.voxels.iter().map(|v| v.count).collect::<Vec<_>>(), vec![2, 1]);
        assert_eq!(g.voxels[0].cell, [2_400_000, 40, 80]);
        let mean = (f64::from(60_000.0f32) + f64::from(60_000.01f32)) / 2.0;
        assert_eq!(g.voxels[0].centroid, [mean, f64::from(1.0f32), f64::from(2.0f32)]);
    }

    #[test]
    fn a_small_box_goes_through_the_dense_slots_and_a_huge_one_sorts() {
        let small = PointCloud::new(vec![[0.01, 0.02, 1.0], [0.3, -0.2, 1.5], [0.012, 0.021, 1.001]]);
        let grid = VoxelGrid::new(&small, 0.025);
        assert!(grid.went_dense());
        assert_eq!(
            grid.voxels.iter().map(|v| v.count).collect::<Vec<_>>(),
            vec![2, 1]
        );
        assert!(!VoxelGrid::through(&small, 0.025, false, false).went_dense());
        // 400 m at 2.5 cm on each axis: 2.6·10¹³ cells in the box.
        let huge = PointCloud::new(vec![[-200.0, -200.0, -200.0], [200.0, 200.0, 200.0]]);
        let grid = VoxelGrid::new(&huge, 0.025);
        assert!(!grid.went_dense());
        assert_eq!(grid.len(), 2);
        // A grid that went dense and then sorts does not look dense.
        let mut grid = VoxelGrid::new(&small, 0.025);
        grid.rebuild(&huge, 0.025, RangeFilter::ALL, None);
        assert!(!grid.went_dense());
    }

    proptest::proptest! {
        /// The run-and-sort path and the hash path, each through the dense slots or by
        /// sorting the runs, give the same cells, centroids, counts, order and
        /// point-to-voxel map: on random walks (scan-order clouds, long runs) and
        /// scattered points, across the origin.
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
            let grid = VoxelGrid::new(&cloud, leaf_m);
            proptest::prop_assert_eq!(&grid, &VoxelGrid::through(&cloud, leaf_m, false, false));
            proptest::prop_assert_eq!(&grid, &VoxelGrid::with_hash(&cloud, leaf_m));
            proptest::prop_assert_eq!(&grid, &VoxelGrid::through(&cloud, leaf_m, true, false));
        }
    }

    #[test]
    fn a_scan_cropped_by_blocks_is_cropped_cell_by_cell() {
        // The shared 848×480 frame in scan order, cropped around boxes seen from a camera
        // 60° down: the key pass leaves out whole blocks of points, the hash path tests
        // every point's cell; both give the same grid, and the same as the full grid's
        // voxels in the cells kept.
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../shared/data/synthetic/scene_r848x480_binary.pcd"
        );
        let cloud = crate::io::load_cloud(path.as_ref()).unwrap();
        let range = RangeFilter::between(0.3, 6.0);
        let full = VoxelGrid::within(&cloud, 0.025, range);
        let mut blocks = 0;
        let runs_in_order = |grid: &VoxelGrid| {
            (0..grid.len()).all(|v| {
                let runs: Vec<Range<usize>> = grid.points_of(v).collect();
                runs.iter().all(|r| r.start < r.end) && runs.windows(2).all(|w| w[0].end < w[1].start)
            })
        };
        for (pitch, half_width_m, ahead_m) in [
            (-1.05, 0.45, 1.5),
            (-0.6, 0.2, 2.0),
            (-0.9, 1.0, 3.0),
            (-1.2, 0.6, 4.0),
        ] {
            let box_from_input = Isometry3::new(
                nalgebra::Vector3::new(0.0, 0.0, 1.0),
                nalgebra::Vector3::new(pitch, 0.0, 0.0),
            );
            let crop = CellCrop::touching(
                &box_from_input,
                [-half_width_m, f64::NEG_INFINITY, f64::NEG_INFINITY],
                [half_width_m, ahead_m, f64::INFINITY],
            );
            let mut packed = VoxelGrid::default();
            packed.rebuild(&cloud, 0.025, range, Some(&crop));
            blocks += packed.scratch.cropped_blocks;
            let mut hashed = VoxelGrid::default();
            hashed.build(&cloud, 0.025, range, Some(&crop), true, true);
            assert!(packed.scratch.keys.is_empty() && !hashed.scratch.keys.is_empty());
            assert_eq!(packed, hashed, "pitch {pitch}");
            assert!(packed.cropped() > 0 && packed.len() > 1000, "pitch {pitch}");
            assert!(runs_in_order(&packed), "pitch {pitch}");
            let mut from = 0;
            for voxel in &packed.voxels {
                from += full.voxels[from..].iter().position(|f| f == voxel).unwrap() + 1;
            }
        }
        assert!(blocks > 1000, "{blocks} blocks left out whole");
        // The 424×240 frame with its invalid pixels as NaN points among the blocks.
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../shared/data/synthetic/scene_r424x240_organized_nan.pcd"
        );
        let cloud = crate::io::load_cloud(path.as_ref()).unwrap();
        let crop = CellCrop::touching(
            &Isometry3::new(
                nalgebra::Vector3::new(0.0, 0.0, 1.0),
                nalgebra::Vector3::new(-1.05, 0.0, 0.0),
            ),
            [-0.45, f64::NEG_INFINITY, f64::NEG_INFINITY],
            [0.45, 1.5, f64::INFINITY],
        );
        let mut packed = VoxelGrid::default();
        packed.rebuild(&cloud, 0.025, range, Some(&crop));
        let mut hashed = VoxelGrid::default();
        hashed.build(&cloud, 0.025, range, Some(&crop), true, true);
        assert_eq!(packed, hashed);
        assert!(
            packed.scratch.cropped_blocks > 100 && packed.excluded() > 1000,
            "{} blocks, {} excluded",
            packed.scratch.cropped_blocks,
            packed.excluded()
        );
        assert!(runs_in_order(&packed));
    }

    #[test]
    fn a_box_far_from_the_input_frame_crops_alike_on_both_paths() {
        // A box side 1000 km along x, a cell's centre near it: in `f32` there the block
        // test's rounding would outgrow its margin, so such a side leaves out no block, and
        // the per-run test keeps or leaves out each cell as the hash path's per-point test
        // does. Near the origin the side leaves out the blocks beyond it.
        let mut points = vec![[0.5333f32, 0.3, 0.3]; 32];
        points.extend((0..64).map(|i| [1.5 + 0.01 * i as f32, 0.3, 0.3]));
        let cloud = PointCloud::new(points);
        let range = RangeFilter::between(0.5, 3.0);
        for (t, hi) in [(1e6, 1e6 + 0.425), (3e5, 3e5 + 0.425), (0.0, 0.425)] {
            let crop = CellCrop::touching(
                &Isometry3::translation(t, 0.0, 0.0),
                [f64::NEG_INFINITY; 3],
                [hi, f64::INFINITY, f64::INFINITY],
            );
            let mut packed = VoxelGrid::default();
            packed.rebuild(&cloud, 0.05, range, Some(&crop));
            let mut hashed = VoxelGrid::default();
            hashed.build(&cloud, 0.05, range, Some(&crop), true, true);
            assert_eq!(packed, hashed, "box side at {hi} m");
            assert!(packed.cropped() >= 64, "{hi}");
            assert_eq!(packed.scratch.cropped_blocks > 0, t == 0.0, "{hi}");
        }
    }

    #[test]
    fn cells_at_the_edge_of_the_packed_keys() {
        // Points on both sides of ±2²⁰ cells on each axis, with a range that takes them
        // all: one cell beyond sends the frame to the hash path, those within pack; both
        // give the hash path's grid.
        let leaf_m = 0.25;
        let edge = NEAR * leaf_m as f32;
        let within = [-edge, (-edge).next_up(), edge.next_down()];
        for (beyond, hashed) in [
            (None, false),
            (Some(edge), true),
            (Some((-edge).next_down()), true),
        ] {
            for axis in 0..3 {
                let mut points = vec![[0.1, 0.2, 0.3]];
                for v in within.iter().chain(&beyond) {
                    let mut p = [0.5f32; 3];
                    p[axis] = *v;
                    points.push(p);
                    // A second point in the same cell.
                    p[(axis + 1) % 3] += 0.1;
                    points.push(p);
                }
                let cloud = PointCloud::new(points);
                let g = VoxelGrid::new(&cloud, leaf_m);
                assert_eq!(!g.scratch.keys.is_empty(), hashed, "{beyond:?} on axis {axis}");
                assert_eq!(g, VoxelGrid::with_hash(&cloud, leaf_m));
                assert_eq!(g.len(), 1 + within.len() - 1 + usize::from(beyond.is_some()));
            }
        }
    }

    proptest::proptest! {
        /// Points out of range, NaN or infinite are left out exactly as if the cloud had
        /// been filtered first: the same voxels, each holding the same points; a grid
        /// rebuilt over another frame's buffers equals a fresh one.
        #[test]
        fn the_range_filter_is_a_filtered_cloud(
            points in proptest::collection::vec((-4.0f32..4.0, -4.0f32..4.0, -4.0f32..4.0, 0u8..20), 1..1500),
            min_m in 0.0f64..1.0,
            span_m in 0.5f64..6.0,
        ) {
            let points: Vec<[f32; 3]> = points
                .iter()
                .map(|&(x, y, z, kind)| match kind {
                    0 => [f32::NAN, y, z],
                    1 => [x, f32::INFINITY, z],
                    _ => [x, y, z],
                })
                .collect();
            let range = RangeFilter::between(min_m, min_m + span_m);
            let kept: Vec<usize> = (0..points.len()).filter(|&i| range.takes(&points[i])).collect();
            let filtered = PointCloud::new(kept.iter().map(|&i| points[i]).collect());
            let cloud = PointCloud::new(points);
            let mut grid = VoxelGrid::new(&filtered, 0.05);
            let reference = grid.clone();
            grid.rebuild(&cloud, 0.025, range, None);
            grid.rebuild(&cloud, 0.05, range, None);
            proptest::prop_assert_eq!(&grid.voxels, &reference.voxels);
            proptest::prop_assert_eq!(grid.excluded(), cloud.len() - kept.len());
            let map = grid.point_voxels();
            let mut expected = vec![u32::MAX; cloud.len()];
            for (k, &v) in reference.point_voxels().iter().enumerate() {
                expected[kept[k]] = v;
            }
            proptest::prop_assert_eq!(map, expected);
            proptest::prop_assert_eq!(grid, VoxelGrid::within(&cloud, 0.05, range));
        }
    }

    proptest::proptest! {
        /// A cropped grid is a subsequence of the full grid, voxel for voxel the same
        /// (cell, centroid, count, points); it holds every voxel with a point in the box;
        /// the hash path crops alike.
        #[test]
        fn a_crop_keeps_whole_voxels_and_every_one_touching_the_box(
            points in proptest::collection::vec((-2.0f32..2.0, -2.0f32..2.0, 0.2f32..4.0), 1..1500),
            (roll, pitch, yaw) in (-0.5f64..0.5, -1.2f64..0.2, -0.5f64..0.5),
            t in (-0.5f64..0.5, -0.5f64..0.5, 0.0f64..1.5),
            half_width_m in 0.1f64..1.5,
            ahead_m in 0.5f64..3.0,
            sorted in proptest::bool::ANY,
        ) {
            let box_from_input = Isometry3::new(
                nalgebra::Vector3::new(t.0, t.1, t.2),
                nalgebra::Vector3::new(roll, pitch, yaw),
            );
            let (lo, hi) = ([-half_width_m, f64::NEG_INFINITY, -0.3], [half_width_m, ahead_m, f64::INFINITY]);
            let crop = CellCrop::touching(&box_from_input, lo, hi);
            // Every fifth point moved onto one of the range's spheres, where the key pass's
            // `f32` range test is uncertain and the exact one decides; or, in order along x
            // as a scan's neighbours lie together, every point well in range, so that whole
            // blocks beside the box are left out.
            let range = if sorted { RangeFilter::between(0.1, 10.0) } else { RangeFilter::between(0.5, 3.0) };
            let mut points: Vec<[f32; 3]> = points
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let p = [p.0, p.1, p.2];
                    let r = p.iter().map(|v| v * v).sum::<f32>().sqrt();
                    match i % 10 {
                        0 if !sorted => p.map(|v| v * (0.5 / r)),
                        5 if !sorted => p.map(|v| v * (3.0 / r)),
                        _ => p,
                    }
                })
                .collect();
            if sorted {
                points.sort_by(|a, b| a[0].total_cmp(&b[0]));
            }
            let cloud = PointCloud::new(points);
            let full = VoxelGrid::within(&cloud, 0.05, range);
            let mut cropped = VoxelGrid::default();
            cropped.rebuild(&cloud, 0.05, range, Some(&crop));
            let mut from = 0;
            for (v, voxel) in cropped.voxels.iter().enumerate() {
                let at = from + full.voxels[from..].iter().position(|f| f.cell == voxel.cell).unwrap();
                proptest::prop_assert_eq!(voxel, &full.voxels[at]);
                proptest::prop_assert_eq!(cropped.points_of(v).collect::<Vec<_>>(), full.points_of(at).collect::<Vec<_>>());
                from = at + 1;
            }
            let inside = |p: &[f32; 3]| {
                let b = box_from_input * nalgebra::Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
                (0..3).all(|k| lo[k] <= b[k] && b[k] <= hi[k])
            };
            for (v, voxel) in full.voxels.iter().enumerate() {
                if full.points_of(v).flatten().any(|i| inside(&cloud.points[i])) {
                    proptest::prop_assert!(cropped.voxels.iter().any(|c| c.cell == voxel.cell), "{:?} touches the box", voxel.cell);
                }
            }
            let kept: usize = cropped.voxels.iter().map(|v| v.count as usize).sum();
            proptest::prop_assert_eq!(cropped.excluded(), full.excluded());
            proptest::prop_assert_eq!(cropped.cropped(), cloud.len() - full.excluded() - kept);
            let mut hashed = VoxelGrid::default();
            hashed.build(&cloud, 0.05, range, Some(&crop), true, true);
            proptest::prop_assert_eq!(hashed, cropped);
        }
    }

    #[test]
    fn infinite_points_are_left_out() {
        // Nine finite points and three more (the key pass's lanes take four at a time).
        let finite: Vec<[f32; 3]> = (0..9).map(|i| [0.01 * i as f32, 0.0, 0.5]).collect();
        let mut points = vec![[f32::NEG_INFINITY, 0.0, 0.0], [0.0, f32::INFINITY, 0.0]];
        points.extend(&finite);
        points.push([f32::NAN, 0.0, 0.0]);
        let mut reference = PointCloud::new(vec![[f32::NAN; 3]; 2]);
        reference.points.extend(&finite);
        reference.points.push([f32::NAN; 3]);
        for range in [
            RangeFilter::ALL,
            RangeFilter::between(0.0, f64::INFINITY),
            RangeFilter::between(0.0, 20.0),
        ] {
            let g = VoxelGrid::within(&PointCloud::new(points.clone()), 0.025, range);
            assert_eq!(g, VoxelGrid::within(&reference, 0.025, range), "{range:?}");
            assert_eq!(g.excluded(), 3);
            assert!(g.centroids().iter().flatten().all(|v| v.is_finite()));
            // No point taken lies far: the fast path, not the hash map.
            assert!(g.scratch.keys.is_empty(), "{range:?}");
        }
    }

    #[test]
    fn no_point_in_range_is_an_empty_grid() {
        let cloud = PointCloud::new(vec![[0.01, 0.0, 0.0], [30.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0]]);
        let g = VoxelGrid::within(&cloud, 0.025, RangeFilter::between(0.1, 20.0));
        assert!(g.is_empty());
        assert_eq!(g.excluded(), 3);
        assert_eq!(g.points_of(0).count(), 0);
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
            f32::NEG_INFINITY,
            f32::INFINITY,
            -1e30,
            1e30,
        ] {
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
    }
}
