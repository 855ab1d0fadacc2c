//! Sagittal height profiles z = f(y) of obstacles, binned along y.

use serde::{Deserialize, Serialize};

use crate::{PlanError, Result};

/// `v.floor() as i64` (saturating, 0 for NaN) without a libm call: a baseline x86-64 build
/// has no rounding instruction, and binning floors every point.
pub fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t.saturating_sub(i64::from((t as f64) > v))
}

/// Default bin width along y (1 cm).
pub const DEFAULT_BIN_M: f64 = 0.01;

/// Most bins a profile may hold (100 m at 1 cm): a guard against a stray far point.
const MAX_BINS: usize = 10_000;

/// Slack for floating-point bin edges (a coordinate within this of an edge is on it).
const EDGE_EPS: f64 = 1e-9;

/// An obstacle's shape in the sagittal plane: the highest point in each y bin.
///
/// Bins are `[origin + i·bin, origin + (i+1)·bin)`; the grid is anchored at multiples of
/// the bin width, so two profiles with the same bin width share their edges. A bin with
/// no obstacle point holds `None` (floor); `f(y)` is defined only on occupied bins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeightProfile {
    bin_m: f64,
    /// Index of bin 0 on the global lattice (bin `i` starts at `(first + i)·bin_m`).
    first: i64,
    heights_m: Vec<Option<f64>>,
}

impl HeightProfile {
    /// An empty profile (no obstacle) with the given bin width.
    pub fn empty(bin_m: f64) -> Result<Self> {
        check_bin(bin_m)?;
        Ok(Self {
            bin_m,
            first: 0,
            heights_m: Vec::new(),
        })
    }

    /// The max z of the points in each y bin. Points are `(y, z)` in metres.
    pub fn from_points(points: impl IntoIterator<Item = (f64, f64)>, bin_m: f64) -> Result<Self> {
        let points: Vec<(f64, f64)> = points.into_iter().collect();
        let mut profile = Self::empty(bin_m)?;
        profile.set_from_points(&points, bin_m)?;
        Ok(profile)
    }

    /// Makes this the profile [`Self::from_points`] gives, in this profile's buffer
    /// (nothing allocated once it holds as many bins); unchanged on an error.
    pub fn set_from_points(&mut self, points: &[(f64, f64)], bin_m: f64) -> Result<()> {
        check_bin(bin_m)?;
        let (mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(y, z) in points {
            if !y.is_finite() {
                return Err(PlanError::problem("profile point y", y, "not finite"));
            }
            if !z.is_finite() {
                return Err(PlanError::problem("profile point z", z, "not finite"));
            }
            (y_lo, y_hi) = (y_lo.min(y), y_hi.max(y));
        }
        // A point's bin, `floor(y / bin)`, grows with y: the first and last bins are the
        // lowest and highest point's.
        let (lo, hi) = (floor_i64(y_lo / bin_m), floor_i64(y_hi / bin_m));
        let bins = if points.is_empty() {
            0
        } else {
            span(lo, hi, bin_m)?
        };
        self.bin_m = bin_m;
        self.first = if points.is_empty() { 0 } else { lo };
        self.heights_m.clear();
        self.heights_m.resize(bins, None);
        for &(y, z) in points {
            let slot = &mut self.heights_m[(floor_i64(y / bin_m) - lo) as usize];
            *slot = Some(slot.map_or(z, |h| h.max(z)));
        }
        Ok(())
    }

    /// A profile of axis-aligned boxes `(near_y_m, far_y_m, height_m)`: every bin that
    /// overlaps `[near, far]` (by more than a rounding error) gets the box's height.
    pub fn from_boxes(boxes: &[(f64, f64, f64)], bin_m: f64) -> Result<Self> {
        check_bin(bin_m)?;
        let mut ranges = Vec::with_capacity(boxes.len());
        for &(near, far, h) in boxes {
            for (field, v) in [("box near_y_m", near), ("box far_y_m", far), ("box height_m", h)] {
                if !v.is_finite() {
                    return Err(PlanError::problem(field, v, "not finite"));
                }
            }
            if far <= near {
                return Err(PlanError::problem("box far_y_m", far, "must exceed near_y_m"));
            }
            let lo = (near / bin_m + EDGE_EPS).floor() as i64;
            let hi = (far / bin_m - EDGE_EPS).ceil() as i64 - 1;
            ranges.push((lo, hi.max(lo), h));
        }
        let mut profile = Self::empty(bin_m)?;
        let (Some(lo), Some(hi)) = (ranges.iter().map(|r| r.0).min(), ranges.iter().map(|r| r.1).max())
        else {
            return Ok(profile);
        };
        profile.first = lo;
        profile.heights_m = vec![None; span(lo, hi, bin_m)?];
        for (a, b, h) in ranges {
            for cell in a..=b {
                let slot = &mut profile.heights_m[(cell - lo) as usize];
                *slot = Some(slot.map_or(h, |old| old.max(h)));
            }
        }
        Ok(profile)
    }

    /// Bin width (m).
    pub fn bin_m(&self) -> f64 {
        self.bin_m
    }

    /// True when no bin is occupied.
    pub fn is_empty(&self) -> bool {
        self.heights_m.iter().all(Option::is_none)
    }

    /// Highest obstacle point, `None` for an empty profile.
    pub fn max_height_m(&self) -> Option<f64> {
        self.heights_m.iter().flatten().copied().reduce(f64::max)
    }

    /// f(y): the height of the bin holding `y`, `None` where there is no obstacle.
    pub fn height_at(&self, y_m: f64) -> Option<f64> {
        if !y_m.is_finite() {
            return None;
        }
        let offset = (y_m / self.bin_m).floor() - self.first as f64;
        if offset < 0.0 || offset >= self.heights_m.len() as f64 {
            return None;
        }
        self.heights_m[offset as usize]
    }

    /// The occupied bins as `(y_lo_m, y_hi_m, height_m)`, in increasing y.
    pub fn bins(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        self.heights_m.iter().enumerate().filter_map(|(i, h)| {
            let lo = (self.first + i as i64) as f64 * self.bin_m;
            h.map(|h| (lo, lo + self.bin_m, h))
        })
    }

    /// Runs of consecutive occupied bins of equal height, `(y_lo_m, y_hi_m, height_m)`.
    pub fn runs(&self) -> Vec<(f64, f64, f64)> {
        let mut runs: Vec<(f64, f64, f64)> = Vec::new();
        for (lo, hi, h) in self.bins() {
            match runs.last_mut() {
                Some(last) if (last.1 - lo).abs() < EDGE_EPS * self.bin_m && last.2 == h => {
                    last.1 = hi;
                }
                _ => runs.push((lo, hi, h)),
            }
        }
        runs
    }

    /// The y extent `[lo, hi]` of the occupied bins.
    pub fn support(&self) -> Option<(f64, f64)> {
        let mut bins = self.bins();
        let first = bins.next()?;
        let last = bins.last().unwrap_or(first);
        Some((first.0, last.1))
    }

    /// Highest value over the bins that overlap `[y_a, y_b]` (in either order).
    pub fn max_height_between(&self, y_a: f64, y_b: f64) -> Option<f64> {
        let (lo, hi) = if y_a <= y_b { (y_a, y_b) } else { (y_b, y_a) };
        self.bins()
            .filter(|&(b_lo, b_hi, _)| b_hi > lo && b_lo <= hi)
            .map(|b| b.2)
            .reduce(f64::max)
    }

    /// The enlarged profile f2 of thesis §2.4: every occupied bin spreads `dy_m` to both
    /// sides and rises by `dz_m`. A bin of f2 takes the largest raised height of the bins
    /// that come within `dy_m` of it, so f2 bounds the continuous dilation from above and
    /// equals it on the bin grid.
    pub fn enlarge(&self, dy_m: f64, dz_m: f64) -> Result<Self> {
        if !(dy_m.is_finite() && dy_m >= 0.0) {
            return Err(PlanError::problem(
                "enlarge dy_m",
                dy_m,
                "must be finite and >= 0",
            ));
        }
        if !dz_m.is_finite() {
            return Err(PlanError::problem("enlarge dz_m", dz_m, "must be finite"));
        }
        let k = ((dy_m / self.bin_m) - EDGE_EPS).ceil().max(0.0) as usize;
        let n = self.heights_m.len() + 2 * k;
        if n > MAX_BINS {
            return Err(PlanError::problem(
                "enlarge dy_m",
                dy_m,
                "spreads past the profile limit",
            ));
        }
        let mut heights_m = vec![None; n];
        for (i, h) in self.heights_m.iter().enumerate() {
            let Some(h) = h else { continue };
            let raised = h + dz_m;
            for slot in &mut heights_m[i..=i + 2 * k] {
                *slot = Some(slot.map_or(raised, |old: f64| old.max(raised)));
            }
        }
        Ok(Self {
            bin_m: self.bin_m,
            first: self.first - k as i64,
            heights_m,
        })
    }
}

fn check_bin(bin_m: f64) -> Result<()> {
    if bin_m.is_finite() && bin_m > 1e-4 {
        Ok(())
    } else {
        Err(PlanError::problem("bin_m", bin_m, "must be finite and > 0.1 mm"))
    }
}

fn span(lo: i64, hi: i64, bin_m: f64) -> Result<usize> {
    let n = (hi - lo + 1) as usize;
    if n > MAX_BINS {
        return Err(PlanError::problem(
            "profile extent",
            n as f64 * bin_m,
            format!("spans more than {MAX_BINS} bins; is a stray point far away?"),
        ));
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_floor_is_floor() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            -1.0,
            2.999_999_999_999,
            -2.000_000_000_001,
            1e-300,
            -1e-300,
            4_503_599_627_370_497.0,
            2_251_799_813_685_248.5,
            -2_251_799_813_685_248.5,
            -4.503_599_627_370_495_5e15,
            i64::MAX as f64,
            i64::MIN as f64,
            -9.3e18,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        // Bin edges of 1 cm, and either side of them.
        values.extend((-500..500).flat_map(|k| {
            let y = f64::from(k) * 0.01;
            [y / 0.01, (y - 1e-12) / 0.01, (y + 1e-12) / 0.01]
        }));
        for v in values {
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
    }

    #[test]
    fn points_take_the_max_per_bin() {
        let p = HeightProfile::from_points([(0.101, 0.05), (0.109, 0.07), (0.125, 0.02)], 0.01).unwrap();
        assert_eq!(p.height_at(0.105), Some(0.07));
        assert_eq!(p.height_at(0.115), None);
        assert_eq!(p.height_at(0.12), Some(0.02));
        assert_eq!(p.max_height_m(), Some(0.07));
        let (lo, hi) = p.support().unwrap();
        assert!((lo - 0.10).abs() < 1e-12 && (hi - 0.13).abs() < 1e-12);
    }

    proptest::proptest! {
        /// Each point in the bin `floor(y / bin)`, each bin the highest of its points', the
        /// first bin the lowest point's: ys on both sides of 0 and on bin edges.
        #[test]
        fn points_bin_by_their_own_floor(
            raw in proptest::collection::vec((-300i32..300, 0u8..3, 0.0f64..0.5), 1..60),
            bin_m in proptest::sample::select(vec![0.01, 0.025, 0.1]),
        ) {
            // Exactly on an edge, a little past it, or anywhere in the bin.
            let points: Vec<(f64, f64)> = raw
                .iter()
                .map(|&(k, at, z)| {
                    let edge = f64::from(k) * bin_m;
                    (edge + [0.0, 1e-12, 0.37 * bin_m][usize::from(at)], z)
                })
                .collect();
            let profile = HeightProfile::from_points(points.iter().copied(), bin_m).unwrap();
            let cells: Vec<i64> = points.iter().map(|&(y, _)| (y / bin_m).floor() as i64).collect();
            let first = *cells.iter().min().unwrap();
            proptest::prop_assert_eq!(profile.first, first);
            proptest::prop_assert_eq!(profile.heights_m.len() as i64, cells.iter().max().unwrap() - first + 1);
            for (b, h) in profile.heights_m.iter().enumerate() {
                let want = cells
                    .iter()
                    .zip(&points)
                    .filter(|(c, _)| **c - first == b as i64)
                    .map(|(_, p)| p.1)
                    .reduce(f64::max);
                proptest::prop_assert_eq!(*h, want, "bin {}", b);
            }
        }
    }

    #[test]
    fn non_finite_points_and_bad_bins_are_errors() {
        assert!(HeightProfile::from_points([(f64::NAN, 0.1)], 0.01).is_err());
        assert!(HeightProfile::from_points([(0.1, f64::INFINITY)], 0.01).is_err());
        assert!(HeightProfile::from_points([(0.1, 0.1)], 0.0).is_err());
        assert!(HeightProfile::from_points([(0.0, 0.1), (1e6, 0.1)], 0.01).is_err());
    }

    #[test]
    fn boxes_cover_exactly_their_bins() {
        // 15 cm to 32 cm: bins 15..=31.
        let p = HeightProfile::from_boxes(&[(0.15, 0.32, 0.17)], 0.01).unwrap();
        assert_eq!(p.bins().count(), 17);
        assert_eq!(p.height_at(0.1499), None);
        assert_eq!(p.height_at(0.15), Some(0.17));
        assert_eq!(p.height_at(0.3199), Some(0.17));
        assert_eq!(p.height_at(0.32), None);
    }

    #[test]
    fn enlarge_hand_computed() {
        // One 10 cm tall box over [0.20, 0.30); enlarge by 5 cm and 3 cm.
        let p = HeightProfile::from_boxes(&[(0.20, 0.30, 0.10)], 0.01).unwrap();
        let f2 = p.enlarge(0.05, 0.03).unwrap();
        let (lo, hi) = f2.support().unwrap();
        assert!((lo - 0.15).abs() < 1e-12, "{lo}");
        assert!((hi - 0.35).abs() < 1e-12, "{hi}");
        assert!((f2.height_at(0.16).unwrap() - 0.13).abs() < 1e-12);
        assert_eq!(f2.height_at(0.149), None);
        assert_eq!(f2.height_at(0.351), None);
    }

    #[test]
    fn enlarge_with_a_fractional_spread_rounds_out() {
        // 13.5 cm over 1 cm bins reaches into the 14th bin on each side.
        let p = HeightProfile::from_boxes(&[(0.20, 0.21, 0.10)], 0.01).unwrap();
        let f2 = p.enlarge(0.135, 0.0).unwrap();
        let (lo, hi) = f2.support().unwrap();
        assert!(
            (lo - 0.06).abs() < 1e-12 && (hi - 0.35).abs() < 1e-12,
            "{lo} {hi}"
        );
    }

    #[test]
    fn enlarge_keeps_the_taller_neighbour() {
        // A 5 cm box next to a 15 cm one: the spread of the tall one dominates the short one.
        let p = HeightProfile::from_boxes(&[(0.10, 0.15, 0.05), (0.15, 0.20, 0.15)], 0.01).unwrap();
        let f2 = p.enlarge(0.02, 0.01).unwrap();
        assert!((f2.height_at(0.135).unwrap() - 0.16).abs() < 1e-12);
        assert!((f2.height_at(0.125).unwrap() - 0.06).abs() < 1e-12);
        assert!((f2.height_at(0.085).unwrap() - 0.06).abs() < 1e-12);
        assert!((f2.height_at(0.215).unwrap() - 0.16).abs() < 1e-12);
    }

    #[test]
    fn runs_merge_equal_neighbours() {
        let p = HeightProfile::from_boxes(&[(0.10, 0.15, 0.05), (0.15, 0.20, 0.15)], 0.01).unwrap();
        let runs = p.runs();
        assert_eq!(runs.len(), 2);
        assert!((runs[0].1 - 0.15).abs() < 1e-12 && runs[1].2 == 0.15);
        assert_eq!(p.max_height_between(0.0, 0.12), Some(0.05));
        assert_eq!(p.max_height_between(0.3, 0.12), Some(0.15));
        assert_eq!(p.max_height_between(0.3, 0.4), None);
    }
}
