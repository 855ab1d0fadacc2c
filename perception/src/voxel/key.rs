//! The key pass: each point's cell packed into 64 bits in PCL's order, runs of consecutive
//! points of one cell, and PCL's linear cell index for the kept cells' box. Four points at
//! a time in independent lanes, so that the floors and the tests vectorise.

use super::select::{CROPPED, EXCLUDED, Select};

/// 1.5 · 2²³: adding it to an `f32` of magnitude below 2²² rounds it to an integer held in
/// the low bits of the mantissa.
pub(super) const ROUNDER: f32 = 12_582_912.0;

/// `floor` for `|v| < 2²²`, exact (garbage, but no overflow, beyond), in plain float and integer arithmetic that vectorises
/// (a float-to-int conversion does not: Rust's saturating cast needs scalar fix-ups).
pub(super) fn floor_small(v: f32) -> i32 {
    let m = v + ROUNDER;
    let nearest = (m.to_bits() as i32).wrapping_sub(ROUNDER.to_bits() as i32);
    nearest.wrapping_sub(i32::from(m - ROUNDER > v))
}

/// `floor` of an `f32` as `i64`, without a libm call ([`planner_api::floor_i64`]).
pub(super) fn floor_i64(v: f32) -> i64 {
    planner_api::floor_i64(f64::from(v))
}

/// Cells per axis whose index packs into a 64-bit key: `-2²⁰ ≤ floor(p · (1/leaf)) < 2²⁰`.
pub(super) const NEAR: f32 = 1_048_576.0;

/// One packed axis: the cell index plus 2²⁰, in 21 bits.
pub(super) const FIELD: u64 = (1 << 21) - 1;

/// The 64-bit key of a near cell `[i, j, k]`: keys order as PCL orders its cells, by
/// (k, j, i), and stay below [`CROPPED`].
pub(super) fn pack(f: [i32; 3]) -> u64 {
    let b = f.map(|v| u64::from(v.wrapping_add(NEAR as i32) as u32) & FIELD);
    (b[2] << 42) | (b[1] << 21) | b[0]
}

/// The cell of a key from [`pack`], its axes offset by 2²⁰ (so never negative).
pub(super) fn unpack(key: u64) -> [u64; 3] {
    [0, 21, 42].map(|s| (key >> s) & FIELD)
}

/// The runs of consecutive points of one key, built point by point without a branch: a
/// cloud in scan order changes cell every two or three points.
pub(super) struct RunBuilder<'a> {
    /// Per run: its key and the end of its points (exclusive); as long as the points.
    pub(super) runs: &'a mut [(u64, u32)],
    /// The current run (`usize::MAX` before the first point).
    pub(super) run: usize,
    pub(super) prev: u64,
}

impl<'a> RunBuilder<'a> {
    /// A builder for `points` points over the buffer (grown, never shrunk or cleared).
    pub(super) fn new(runs: &'a mut Vec<(u64, u32)>, points: usize) -> Self {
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
    pub(super) fn push(&mut self, i: usize, key: u64) {
        self.push_to(i + 1, key);
    }

    /// The points from the last pushed up to `end` (exclusive) have `key`.
    pub(super) fn push_to(&mut self, end: usize, key: u64) {
        let new = key != self.prev || self.run == usize::MAX;
        self.run = self.run.wrapping_add(usize::from(new));
        self.prev = key;
        self.runs[self.run] = (key, end as u32);
    }

    /// The runs so far.
    pub(super) fn count(&self) -> usize {
        self.run.wrapping_add(1)
    }
}

/// Points in a block the crop may leave out whole.
pub(super) const BLOCK: usize = 16;

/// Into `runs`: the [`pack`]ed cell of every point in `select`'s range, [`EXCLUDED`] for
/// the others, [`CROPPED`] for the points of a block of [`BLOCK`] all in range and all
/// certainly in cells the crop leaves out (the other cells' crop is left to
/// [`VoxelGrid::keep_runs`], once per run). False (and the keys garbage) when a point taken
/// lies beyond the cells that pack (a point in a block left out whole is not taken). (Four
/// points at a time in independent lanes, so that the floors and the tests vectorise
/// without spilling; the range test in `f32`, exact only for a chunk with a point near one
/// of its spheres.)
pub(super) fn cell_keys(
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
pub(super) fn cell_keys_as<const FAR: bool>(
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
pub(super) fn pick(select: &Select, p: &[f32; 3]) -> (u64, bool) {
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
pub(super) fn chunk_keys<const FAR: bool>(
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
pub(super) fn linear_keys(kept: &mut [(u64, u32)], lo: [u64; 3], hi: [u64; 3]) -> ([u64; 2], u64) {
    let dx = hi[0].wrapping_sub(lo[0]).wrapping_add(1);
    let dxy = dx.wrapping_mul(hi[1].wrapping_sub(lo[1]).wrapping_add(1));
    let cells = dxy.wrapping_mul(hi[2].wrapping_sub(lo[2]).wrapping_add(1));
    for (key, _) in kept.iter_mut() {
        let c = unpack(*key);
        *key = (c[0] - lo[0]) + (c[1] - lo[1]) * dx + (c[2] - lo[2]) * dxy;
    }
    ([dx, dxy], cells)
}
