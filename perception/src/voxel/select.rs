//! What a grid takes: the points in range ([`RangeFilter`]), in the cells a crop keeps
//! ([`CellCrop`]), tested whole blocks at a time where that is certain.

use nalgebra::Isometry3;

use super::key::{BLOCK, floor_i64};

/// The key of a point out of range: above every cell's (packed in 63 bits).
pub(super) const EXCLUDED: u64 = u64::MAX;

/// The key of a point in range in a cell the crop leaves out.
pub(super) const CROPPED: u64 = u64::MAX - 1;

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
    pub(super) fn takes(&self, p: &[f32; 3]) -> bool {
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
    pub(super) rot: [[f64; 3]; 3],
    /// The translation.
    pub(super) t: [f64; 3],
    /// The box's corners (m; unbounded sides are infinities).
    pub(super) lo: [f64; 3],
    pub(super) hi: [f64; 3],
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
pub(super) struct Slab {
    pub(super) a: [f32; 3],
    pub(super) b: f32,
    pub(super) lo: f32,
    pub(super) hi: f32,
    /// The same axis on a point, `point · p + offset` (m), and bounds beyond which every
    /// cell holding such a point is left out: `lo`, `hi` widened once more by a cell's half
    /// diagonal and by [`BLOCK_MARGIN_M`] for the `f32` arithmetic.
    pub(super) point: [f32; 3],
    pub(super) offset: f32,
    pub(super) out_below: f32,
    pub(super) out_above: f32,
}

/// What the crop's test on whole blocks of points keeps in hand beyond a cell's half
/// diagonal (m): far above the `f32` rounding of both tests while the points, and the
/// box's offset plus a leaf, lie within [`BLOCK_RANGE_M`] (every value below 2 km).
pub(super) const BLOCK_MARGIN_M: f64 = 0.01;

/// The farthest range (m) up to which the block test is used, and the farthest offset of
/// the box's side plus a leaf (a side farther out never leaves out a block: the `f32`
/// rounding there outgrows the margin).
pub(super) const BLOCK_RANGE_M: f64 = 1000.0;

/// What a grid takes: the points in range, in the cells the crop keeps.
#[derive(Debug, Clone, Copy)]
pub(super) struct Select {
    pub(super) range: RangeFilter,
    /// The crop's bounded axes: `slabs[..slab_count]`.
    pub(super) slabs: [Slab; 3],
    pub(super) slab_count: usize,
    /// `1 / leaf` in `f32`, as PCL.
    pub(super) inv: f32,
}

impl Select {
    pub(super) fn new(range: RangeFilter, crop: Option<&CellCrop>, leaf_m: f64) -> Self {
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
    pub(super) fn slabs(&self) -> &[Slab] {
        &self.slabs[..self.slab_count]
    }

    /// True when the crop keeps the cell `cell` (integer index as `f32`).
    pub(super) fn keeps(&self, cell: [f32; 3]) -> bool {
        self.slabs().iter().all(|s| {
            let v = s.a[0] * cell[0] + s.a[1] * cell[1] + s.a[2] * cell[2] + s.b;
            s.lo <= v && v <= s.hi
        })
    }

    /// True when the crop certainly leaves out the cell of every point of `block`, all of
    /// them certainly in range (`r2` above `inner_lo` and below `inner_hi`, as
    /// [`cell_keys`] tests them), within [`BLOCK_RANGE_M`], and all beyond the first side
    /// of the box its last point lies beyond. (A block with a non-finite point is not.)
    pub(super) fn crops_block(&self, block: &[[f32; 3]; BLOCK], inner_lo: f32, inner_hi: f32) -> bool {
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
    pub(super) fn crops(&self, p: &[f32; 3]) -> bool {
        !self.keeps(p.map(|v| floor_i64(v * self.inv) as f32))
    }
}
