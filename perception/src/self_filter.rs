//! The self-filter: a pelvis camera sees the walker's own legs in the lower part of its
//! image, above all during a swing. With the legs' pose known (forward kinematics of the
//! measured joint angles) and the camera's mount, every point within a margin of a leg's
//! solid, or behind one along its ray (the mixed pixels at the leg's silhouette lie
//! between the leg and what is behind it), is removed before perception, so a leg is never
//! an obstacle and never clears or hides one in the terrain memory.

use nalgebra::{Rotation3, Vector3};

use crate::PointCloud;
use crate::capsule::{Capsule, Cone, SeenCapsule};

/// The camera's mount: its pose in the robot frame (x right, y forward, z up, origin on the
/// floor under the camera).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    /// Rotation taking optical-frame vectors to the robot frame.
    pub robot_from_optical: Rotation3<f64>,
    /// The camera's height above the floor (m).
    pub height_m: f64,
}

/// What the self-filter removed.
#[derive(Debug, Clone, Default)]
pub struct Removed {
    /// Points removed.
    pub points: usize,
    /// Where the rays through them reach the floor, robot frame `(x, y)` (m): floor the
    /// legs hide, which the frame cannot see.
    pub shadow: Vec<[f64; 2]>,
}

/// `cloud` (optical frame) without the points within `margin_m` of any of `solids` (robot
/// frame), and what was removed.
pub fn remove_solids(
    cloud: &PointCloud,
    mount: &Mount,
    solids: &[Capsule],
    margin_m: f64,
) -> (PointCloud, Removed) {
    let (mut kept, mut removed) = (PointCloud::default(), Removed::default());
    remove_solids_into(
        cloud,
        (mount, solids, margin_m),
        &mut SelfFilterScratch::default(),
        &mut kept,
        &mut removed,
    );
    (kept, removed)
}

/// The buffers of [`remove_solids_into`], kept from frame to frame.
#[derive(Debug, Clone, Default)]
pub struct SelfFilterScratch {
    inflated: Vec<Capsule>,
    seen: Vec<SeenCapsule>,
    /// Per solid: its cone from the camera, and the range of its bounding spheres' cones.
    cones: Vec<(Cone, std::ops::Range<usize>)>,
    fine: Vec<Cone>,
    /// Per bin of the image plane, the solids it can meet (a bit each).
    bins: Vec<u64>,
    /// The directions of the last frame's points: the next frame's bins span them.
    extent: Option<Extent>,
}

/// Bins per side of the grid over the image plane's directions (optical `x/z`, `y/z`).
const BINS: usize = 128;

/// With no frame before, the grid reaches this far either way in `x/z` and `y/z` (±63°).
const BIN_REACH: f64 = 2.0;

/// The bins' span in the image plane (optical `x/z`, `y/z`): the directions of a frame's
/// points, so that a camera's view is cut into all the bins, not into the few of a grid
/// wider than it. A point beyond it is tested against every solid.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Extent {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Extent {
    const EMPTY: Self = Self {
        lo: [f64::INFINITY; 2],
        hi: [f64::NEG_INFINITY; 2],
    };

    /// The grid used before any frame.
    const DEFAULT: Self = Self {
        lo: [-BIN_REACH; 2],
        hi: [BIN_REACH; 2],
    };

    /// Widened to hold `t` (the direction `x/z`, `y/z`).
    fn include(&mut self, t: [f64; 2]) {
        for ((lo, hi), t) in self.lo.iter_mut().zip(&mut self.hi).zip(t) {
            *lo = lo.min(t);
            *hi = hi.max(t);
        }
    }

    /// One bin's side along each axis, a bin's worth wider than the points so that the
    /// last one is inside; `None` when the span is empty or not finite.
    fn bin_tan(&self) -> Option<[f64; 2]> {
        let side = |a: usize| (self.hi[a] - self.lo[a]) / (BINS - 1) as f64;
        let s = [side(0), side(1)];
        s.iter().all(|t| t.is_finite() && *t > 0.0).then_some(s)
    }
}

/// [`remove_solids`] into `kept` and `removed`, their buffers and `scratch`'s kept: a
/// stream of frames filtered so allocates nothing once they have grown.
pub fn remove_solids_into(
    cloud: &PointCloud,
    (mount, solids, margin_m): (&Mount, &[Capsule], f64),
    scratch: &mut SelfFilterScratch,
    kept: &mut PointCloud,
    removed: &mut Removed,
) {
    removed.points = 0;
    removed.shadow.clear();
    kept.points.clear();
    kept.invalid = cloud.invalid;
    kept.pixel_pitch_rad = cloud.pixel_pitch_rad;
    if solids.is_empty() {
        kept.points.extend_from_slice(&cloud.points);
        return;
    }
    let origin = Vector3::new(0.0, 0.0, mount.height_m);
    let SelfFilterScratch {
        inflated,
        seen,
        cones,
        fine,
        bins,
        extent,
    } = scratch;
    let (grid, bin_tan) = extent
        .and_then(|e| e.bin_tan().map(|t| (e, t)))
        .unwrap_or((Extent::DEFAULT, [2.0 * BIN_REACH / (BINS - 1) as f64; 2]));
    inflated.clear();
    inflated.extend(solids.iter().map(|c| Capsule {
        radius_m: c.radius_m + margin_m,
        ..*c
    }));
    seen.clear();
    seen.extend(inflated.iter().map(|c| c.seen_from(&origin)));
    // The inflated solids' directions from the camera: a cone around each, and the cones
    // of its bounding spheres within, to test a ray against a solid only where it can
    // pass. A point behind a solid along its ray, or inside one, lies in them.
    cones.clear();
    fine.clear();
    for c in inflated.iter() {
        let first = fine.len();
        fine.extend(c.bounding_spheres().map(|(o, r)| Cone::of_sphere(&origin, &o, r)));
        let mid = (c.a + c.b) / 2.0;
        let reach = (c.b - c.a).norm() / 2.0 + c.radius_m;
        cones.push((Cone::of_sphere(&origin, &mid, reach), first..fine.len()));
    }
    // Which solids each bin of the image plane's directions can meet: a point whose bin
    // meets none is kept without a test.
    bins.clear();
    bins.extend((0..BINS * BINS).map(|b| {
        let (i, j) = (b % BINS, b / BINS);
        let at = |k: usize, a: usize| grid.lo[a] + k as f64 * bin_tan[a];
        let corners = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)]
            .map(|(x, y)| (mount.robot_from_optical * Vector3::new(at(x, 0), at(y, 1), 1.0)).normalize());
        let axis = corners.iter().sum::<Vector3<f64>>().normalize();
        let half = corners
            .iter()
            .map(|c| c.dot(&axis).clamp(-1.0, 1.0).acos())
            .fold(0.0, f64::max);
        let bin = Cone::around(axis, half);
        cones.iter().enumerate().fold(0u64, |mask, (k, (cone, pieces))| {
            let meets = cone.meets(&bin) && fine[pieces.clone()].iter().any(|c| c.meets(&bin));
            mask | (u64::from(meets) << k.min(63))
        })
    }));
    let everything = match inflated.len() {
        n if n >= 64 => u64::MAX,
        n => (1u64 << n) - 1,
    };
    let mut seen_extent = Extent::EMPTY;
    let per_tan = bin_tan.map(|t| 1.0 / t);
    // The bin of `t` along axis `a`, if on the grid.
    let bin = |t: f64, a: usize| {
        let f = (t - grid.lo[a]) * per_tan[a];
        (0.0..BINS as f64).contains(&f).then_some(f as usize)
    };
    for p in &cloud.points {
        let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        let mask = match z > 0.0 {
            true => {
                let per_z = 1.0 / z;
                let t = [x * per_z, y * per_z];
                seen_extent.include(t);
                match (bin(t[0], 0), bin(t[1], 1)) {
                    (Some(bx), Some(by)) => bins[by * BINS + bx],
                    // Beside the grid: every solid is tested.
                    _ => everything,
                }
            }
            // Behind the camera: every solid is tested.
            false => everything,
        };
        if mask == 0 {
            kept.points.push(*p);
            continue;
        }
        let ray = mount.robot_from_optical * Vector3::new(x, y, z);
        let robot = ray + origin;
        let len = ray.norm();
        let unit = ray / len;
        // Inside a solid first: the points of a leg's own surface, the most of those
        // tested, are found there without casting their ray.
        let behind_or_on = inflated
            .iter()
            .zip(seen.iter().zip(cones.iter()))
            .enumerate()
            .any(|(k, (c, (from_camera, (cone, pieces))))| {
                mask & (1 << k.min(63)) != 0
                    && cone.contains(&unit)
                    && fine[pieces.clone()].iter().any(|k| k.contains(&unit))
                    && (c.distance(&robot) <= 0.0
                        || from_camera.hit_along(&unit, len).is_some_and(|s| s <= 1.0))
            });
        if behind_or_on {
            removed.points += 1;
            if ray.z < 0.0 {
                let t = -origin.z / ray.z;
                removed.shadow.push([ray.x * t, ray.y * t]);
            }
        } else {
            kept.points.push(*p);
        }
    }
    *extent = Some(seen_extent);
}
