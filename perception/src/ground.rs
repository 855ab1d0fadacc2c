//! The ground plane by RANSAC (thesis §2.3.4, algorithm 4), as PCL's `SACSegmentation`
//! does it: 3-point samples, inliers strictly within the threshold, PCL's adaptive stop
//! `k = log(1 − p) / log(1 − w³)`, then a least-squares refit (smallest eigenvector of
//! the inliers' covariance) and the inliers of the refit plane — repeated until the
//! inliers stop changing ([`GroundSettings::refits`]; `1` is PCL's single refit).
//!
//! Candidates are counted in `f32` columns, in chunks, and abandoned as soon as they have
//! more outliers than the best candidate allows, which makes hopeless candidates cheap.

use nalgebra::{Matrix3, SymmetricEigen, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::PerceptionError;

/// Refit rounds by default: until the inliers stop changing (2–6 rounds on the shared
/// clouds), capped.
const REFITS: u32 = 20;

/// The second refit phase's threshold, as a fraction of the inlier threshold.
const TIGHT_REFIT: f64 = 0.6;

/// RANSAC settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundSettings {
    /// Inlier distance (m). Thesis: 0.02.
    pub threshold_m: f64,
    /// Most iterations. Thesis: 3000.
    pub max_iterations: u32,
    /// Probability of drawing one outlier-free sample (PCL's adaptive stop). PCL: 0.99.
    pub probability: f64,
    /// Stop adaptively as PCL does (off: always `max_iterations`).
    pub adaptive: bool,
    /// Least fraction of the points that must be inliers. The thesis asks for half
    /// (algorithm 4's `minSetSize`), which rejects the real D435 basement frame whose
    /// floor holds 44 % of the voxels; a forward-looking camera or a corridor sees 10–30 %
    /// floor, so the default is 0.05: the mount (the camera height range, and the expected
    /// normal when given) is what tells the floor from a wall.
    pub min_inlier_fraction: f64,
    /// The camera's height above the floor must lie in this range (m): candidates whose
    /// plane passes nearer or farther from the camera are not the floor.
    pub camera_height_range_m: [f64; 2],
    /// Expected normal (any sign) in the input frame, if a prior is used.
    pub expected_normal: Option<[f64; 3]>,
    /// Largest angle between a candidate's normal and the expected one (deg).
    pub max_normal_angle_deg: f64,
    /// Least-squares refit rounds. PCL does one (refit on the best sample's inliers, then
    /// the inliers of the refit plane), so its plane depends on which random sample won:
    /// on the real basement cloud one refit lands −5 to +24 mm from PCL's own plane over
    /// seeds 0..100. More rounds repeat refit-and-select until the inliers stop changing,
    /// which reaches the same plane from nearly every sample, within 2 mm of the median of
    /// the single refits on every PCL reference cloud. `1` is PCL's method exactly.
    pub refits: u32,
    /// Seed of the sampling.
    pub seed: u64,
}

impl Default for GroundSettings {
    fn default() -> Self {
        Self {
            threshold_m: 0.02,
            max_iterations: 3000,
            probability: 0.99,
            adaptive: true,
            min_inlier_fraction: 0.05,
            camera_height_range_m: [0.2, 3.0],
            expected_normal: None,
            max_normal_angle_deg: 25.0,
            refits: REFITS,
            seed: 1,
        }
    }
}

/// A fitted plane `normal · p + offset_m = 0` in the input frame, oriented so that the
/// camera (the origin) is on the positive side.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundPlane {
    /// Unit normal, pointing to the camera.
    pub normal: Unit<Vector3<f64>>,
    /// Offset: the camera's distance to the plane (m).
    pub offset_m: f64,
    /// Indices of the inliers of the refit plane.
    pub inliers: Vec<usize>,
    /// Inliers of the best sample before the refit.
    pub inliers_before_refit: usize,
    /// RANSAC iterations run.
    pub iterations: u32,
}

impl GroundPlane {
    /// Signed distance of `p` from the plane (positive on the camera's side).
    pub fn distance(&self, p: &[f64; 3]) -> f64 {
        self.normal.dot(&Vector3::from(*p)) + self.offset_m
    }
}

fn plane_from(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> Option<(Vector3<f64>, f64)> {
    let (a, b, c) = (Vector3::from(*a), Vector3::from(*b), Vector3::from(*c));
    let n = Unit::try_new((b - a).cross(&(c - a)), 1e-12)?;
    Some((n.into_inner(), -n.dot(&a)))
}

/// The points as `f32` columns: the candidate test is a vectorisable loop. (Final
/// inliers and the refit use the `f64` points.)
#[derive(Debug, Clone, Default)]
struct Columns {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl Columns {
    /// The columns of `points`, in these buffers.
    fn fill(&mut self, points: &[[f64; 3]]) {
        for (k, column) in [&mut self.x, &mut self.y, &mut self.z].into_iter().enumerate() {
            column.clear();
            column.extend(points.iter().map(|p| p[k] as f32));
        }
    }

    /// Inliers of a candidate, or 0 once it has more than `give_up` outliers.
    fn count_within(&self, n: &Vector3<f64>, d: f64, threshold: f64, give_up: usize) -> usize {
        const CHUNK: usize = 1024;
        let (nx, ny, nz, d, t) = (n.x as f32, n.y as f32, n.z as f32, d as f32, threshold as f32);
        let (mut inliers, mut seen) = (0usize, 0usize);
        for ((xs, ys), zs) in self
            .x
            .chunks(CHUNK)
            .zip(self.y.chunks(CHUNK))
            .zip(self.z.chunks(CHUNK))
        {
            let c: usize = xs
                .iter()
                .zip(ys)
                .zip(zs)
                .map(|((x, y), z)| usize::from((nx * x + ny * y + nz * z + d).abs() < t))
                .sum();
            inliers += c;
            seen += xs.len();
            if seen - inliers > give_up {
                return 0;
            }
        }
        inliers
    }
}

/// The previous frame's floor, tried before any random sample: a walking exoskeleton's
/// floor barely moves between frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanePrior {
    /// Its unit normal (input frame).
    pub normal: Vector3<f64>,
    /// Its offset (m).
    pub offset_m: f64,
    /// The share of that frame's points it held.
    pub inlier_fraction: f64,
}

/// A prior is taken, without sampling, when it holds at least this share of its own
/// frame's inlier fraction in the new frame; otherwise the floor has changed (a step, a
/// slope, a camera knocked) and RANSAC searches from scratch.
pub const PRIOR_KEEP: f64 = 0.9;

impl PlanePrior {
    /// The prior a fitted plane gives for the next frame, `points` being the frame's
    /// point count.
    pub fn of(plane: &GroundPlane, points: usize) -> Self {
        Self {
            normal: plane.normal.into_inner(),
            offset_m: plane.offset_m,
            inlier_fraction: plane.inliers.len() as f64 / points.max(1) as f64,
        }
    }
}

/// Fits the ground plane to `points` (input frame).
pub fn fit_ground(points: &[[f64; 3]], s: &GroundSettings) -> Result<GroundPlane, PerceptionError> {
    fit_ground_from(points, s, None)
}

/// [`fit_ground`], trying `previous` (the last frame's floor) first: when it still holds [`PRIOR_KEEP`] of its inlier
/// fraction (and the mount allows it), it replaces the random search and only the refit
/// runs (`iterations` is 0); the refits reach the plane RANSAC's best sample reaches.
pub fn fit_ground_from(
    points: &[[f64; 3]],
    s: &GroundSettings,
    previous: Option<&PlanePrior>,
) -> Result<GroundPlane, PerceptionError> {
    fit_ground_in(points, s, previous, &mut GroundScratch::default())
}

/// The working buffers of the plane fit, and the inliers of an earlier frame's plane
/// handed back: kept from frame to frame, so that a fit allocates nothing once they have
/// grown to a frame's size (the search for a nearer level aside).
#[derive(Debug, Clone, Default)]
pub struct GroundScratch {
    columns: Columns,
    /// The next plane's inliers.
    inliers: Vec<usize>,
    /// Points above the floor nearer than it begins.
    above: Vec<usize>,
}

impl GroundScratch {
    /// Keeps `plane`'s buffer for the next frame.
    pub fn recycle(&mut self, plane: GroundPlane) {
        self.inliers = plane.inliers;
    }
}

/// [`fit_ground_from`] with `scratch`'s buffers.
fn fit_ground_in(
    points: &[[f64; 3]],
    s: &GroundSettings,
    previous: Option<&PlanePrior>,
    scratch: &mut GroundScratch,
) -> Result<GroundPlane, PerceptionError> {
    let n = points.len();
    if n < 3 {
        return Err(PerceptionError::TooFewPoints {
            stage: "ground plane",
            found: n,
            needed: 3,
        });
    }
    let prior = match s.expected_normal {
        Some(v) => Some(
            Unit::try_new(Vector3::from(v), 1e-12).ok_or(PerceptionError::Setting {
                field: "expected_normal",
                reason: "zero vector".into(),
            })?,
        ),
        None => None,
    };
    let min_cos = s.max_normal_angle_deg.to_radians().cos();
    let [min_h, max_h] = s.camera_height_range_m;
    // The mount: the camera at a height in range, the normal near the expected one.
    let mount_allows = |n: &Vector3<f64>, d: f64| {
        (min_h..=max_h).contains(&d.abs()) && prior.is_none_or(|e| e.dot(n).abs() >= min_cos)
    };
    scratch.columns.fill(points);
    let columns = &scratch.columns;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut best: Option<(Vector3<f64>, f64, usize)> = None;
    if let Some(p) = previous.filter(|p| p.normal.iter().chain([&p.offset_m]).all(|v| v.is_finite()))
        && mount_allows(&p.normal, p.offset_m)
    {
        let count = columns.count_within(&p.normal, p.offset_m, s.threshold_m, n);
        let share = count as f64 / n as f64;
        if share >= PRIOR_KEEP * p.inlier_fraction && share >= s.min_inlier_fraction {
            best = Some((p.normal, p.offset_m, count));
        }
    }
    let mut k = match best {
        Some(_) => 0.0,
        None => f64::from(s.max_iterations),
    };
    let mut iterations = 0u32;
    let mut skipped = 0u32;
    while f64::from(iterations) < k && iterations < s.max_iterations && skipped < 10 * s.max_iterations {
        let idx = [
            rng.random_range(0..n),
            rng.random_range(0..n),
            rng.random_range(0..n),
        ];
        if idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2] {
            skipped += 1;
            continue;
        }
        let Some((normal, d)) = plane_from(&points[idx[0]], &points[idx[1]], &points[idx[2]]) else {
            skipped += 1;
            continue;
        };
        iterations += 1;
        if !mount_allows(&normal, d) {
            continue;
        }
        let best_count = best.map_or(0, |b| b.2);
        let count = columns.count_within(&normal, d, s.threshold_m, n - best_count);
        if count > best_count {
            best = Some((normal, d, count));
            if s.adaptive {
                let w = count as f64 / n as f64;
                let p_no_outliers = (1.0 - w.powi(3)).clamp(f64::EPSILON, 1.0 - f64::EPSILON);
                k = (1.0 - s.probability).ln() / p_no_outliers.ln();
            }
        }
    }
    let Some((normal, d, before)) = best else {
        return Err(PerceptionError::NoPlane {
            reason: format!(
                "no plane candidate is consistent with the mount (camera {min_h}–{max_h} m above it{})",
                if prior.is_some() {
                    format!(", normal within {}° of the expected one", s.max_normal_angle_deg)
                } else {
                    String::new()
                }
            ),
        });
    };
    let inliers = &mut scratch.inliers;
    let (normal, d) = refine(points, s, (normal, d), mount_allows, inliers);
    if (inliers.len() as f64) < s.min_inlier_fraction * n as f64 {
        return Err(PerceptionError::NoPlane {
            reason: format!(
                "the best plane holds {} of {n} points, fewer than the required {:.0} %",
                inliers.len(),
                100.0 * s.min_inlier_fraction
            ),
        });
    }
    let (normal, d) = if d < 0.0 { (-normal, -d) } else { (normal, d) };
    Ok(GroundPlane {
        normal: Unit::new_unchecked(normal),
        offset_m: d,
        inliers: std::mem::take(inliers),
        inliers_before_refit: before,
        iterations,
    })
}

/// The plane `(normal, d)` refit to `points` under `s`, and its inliers (into `inliers`).
///
/// Refit and select until the inliers stop changing: at the threshold, then at
/// [`TIGHT_REFIT`] of it, which lets go of the voxels 1–2 cm off the floor that would
/// tilt the plane towards them where little floor is seen (above it: the foot of a wall,
/// a box's lowest voxels; below it: the voxels across a drop's edge, part floor, part
/// flying pixels); the inliers are then those of the final plane at the threshold. With
/// `refits` ≤ 1, PCL's method: one refit at the threshold, its inliers those of the refit
/// plane. A refit that `accept` refuses has drifted off the floor: the last is kept.
fn refine(
    points: &[[f64; 3]],
    s: &GroundSettings,
    (mut normal, mut d): (Vector3<f64>, f64),
    accept: impl Fn(&Vector3<f64>, f64) -> bool,
    inliers: &mut Vec<usize>,
) -> (Vector3<f64>, f64) {
    if s.refits <= 1 {
        let fit = select_and_fit(points, &normal, d, s.threshold_m, inliers);
        if let Some(plane) = fit.filter(|(n, d)| accept(n, *d)) {
            (normal, d) = plane;
            select_and_fit(points, &normal, d, s.threshold_m, inliers);
        }
        return (normal, d);
    }
    for threshold in [s.threshold_m, s.threshold_m * TIGHT_REFIT] {
        let (mut current, mut fit) = signature_and_fit(points, &normal, d, threshold);
        for _ in 0..s.refits {
            let Some(plane) = fit.filter(|(n, d)| accept(n, *d)) else {
                break;
            };
            (normal, d) = plane;
            let (next, next_fit) = signature_and_fit(points, &normal, d, threshold);
            let same = next == current;
            (current, fit) = (next, next_fit);
            if same {
                break;
            }
        }
    }
    select_and_fit(points, &normal, d, s.threshold_m, inliers);
    (normal, d)
}

/// Fewest points nearer than the floor begins that are searched for a nearer level.
const LEVEL_MIN_NEAR_POINTS: usize = 100;

/// How much nearer (horizontally, from the camera) a higher level's floor must begin to be
/// the floor stood on (m).
const LEVEL_NEARER_M: f64 = 0.1;

/// Smallest horizontal distance from the camera of the plane's inliers (m).
fn nearest_inlier(points: &[[f64; 3]], plane: &GroundPlane, inliers: &[usize]) -> f64 {
    let n = plane.normal.into_inner();
    inliers
        .iter()
        .map(|&i| {
            let p = Vector3::from(points[i]);
            (p - n * n.dot(&p)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The floor the walker stands on: [`fit_ground`]'s plane, unless a second level parallel
/// to it (within 5°) and more than `max_drop_m` higher holds a floor's share of the points
/// (`min_inlier_fraction`) and begins nearer the camera — a step down ahead whose lower floor fills more of the view than the
/// floor under the feet. That level is then the floor (the lower one a drop).
pub fn fit_standing_floor(
    points: &[[f64; 3]],
    s: &GroundSettings,
    max_drop_m: f64,
) -> Result<GroundPlane, PerceptionError> {
    fit_standing_floor_from(points, s, max_drop_m, None)
}

/// [`fit_standing_floor`] with the previous frame's floor tried first ([`fit_ground_from`]),
/// and held when the plane found lies more than `max_drop_m` below it, parallel: the floor
/// stood on does not drop between two frames (a lower level ahead, the floor before it
/// hidden, is a drop).
pub fn fit_standing_floor_from(
    points: &[[f64; 3]],
    s: &GroundSettings,
    max_drop_m: f64,
    prior: Option<&PlanePrior>,
) -> Result<GroundPlane, PerceptionError> {
    fit_standing_floor_in(points, s, max_drop_m, prior, &mut GroundScratch::default())
}

/// [`fit_standing_floor_from`] with `scratch`'s buffers.
pub(crate) fn fit_standing_floor_in(
    points: &[[f64; 3]],
    s: &GroundSettings,
    max_drop_m: f64,
    prior: Option<&PlanePrior>,
    scratch: &mut GroundScratch,
) -> Result<GroundPlane, PerceptionError> {
    let found = fit_nearer_level(points, s, max_drop_m, prior, scratch)?;
    Ok(match prior.filter(|p| lies_below(&found, p, max_drop_m)) {
        Some(p) => hold_prior(points, s, max_drop_m, p, found),
        None => found,
    })
}

/// True when `plane` is parallel to the `prior`'s floor (within 5°) and more than
/// `max_drop_m` below it.
fn lies_below(plane: &GroundPlane, prior: &PlanePrior, max_drop_m: f64) -> bool {
    parallel(&plane.normal, &prior.normal) && plane.offset_m > prior.offset_m + max_drop_m
}

/// Most a level's normal may turn from the floor's to count as parallel (°).
const LEVEL_PARALLEL_DEG: f64 = 5.0;

/// True when the normals `a` and `b` (unit) are parallel within [`LEVEL_PARALLEL_DEG`],
/// either way round.
fn parallel(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
    a.dot(b).abs() > LEVEL_PARALLEL_DEG.to_radians().cos()
}

/// The plane `n · p + d = 0` with its normal towards the camera (`d` ≥ 0).
fn facing_camera((normal, d): (Vector3<f64>, f64)) -> (Vector3<f64>, f64) {
    if d < 0.0 { (-normal, -d) } else { (normal, d) }
}

/// The floor stood on does not drop between two frames: the camera rides at its mount's
/// height above it. A plane found more than `max_drop_m` below the last frame's floor
/// (parallel to it) is a lower level — a step down ahead, while the floor before its edge
/// is hidden (by the walker's own legs, or below the view) or too little of the view for
/// the nearer-level search. The floor is then the prior's, refit on what the frame shows
/// of it (staying parallel, within `max_drop_m`), or kept as it was when the frame shows
/// none; the lower level is a drop. (A camera that really rose above its floor, which a
/// walker's cannot, keeps that floor and sees drops: the safe side.)
fn hold_prior(
    points: &[[f64; 3]],
    s: &GroundSettings,
    max_drop_m: f64,
    prior: &PlanePrior,
    found: GroundPlane,
) -> GroundPlane {
    let accept = |n: &Vector3<f64>, d: f64| {
        parallel(n, &prior.normal) && (d.abs() - prior.offset_m).abs() <= max_drop_m
    };
    let mut inliers = Vec::new();
    let (normal, offset) = facing_camera(refine(
        points,
        s,
        (prior.normal, prior.offset_m),
        accept,
        &mut inliers,
    ));
    // The prior's normal, kept when nothing refits it, is a unit one (a caller's own prior
    // is normalised, and one with no direction leaves the plane found).
    match Unit::try_new(normal, 1e-12) {
        Some(unit) => GroundPlane {
            normal: unit,
            offset_m: offset / normal.norm(),
            inliers,
            ..found
        },
        None => found,
    }
}

/// [`fit_standing_floor_in`] without the prior's floor held: RANSAC's plane, or the
/// nearer level it finds.
fn fit_nearer_level(
    points: &[[f64; 3]],
    s: &GroundSettings,
    max_drop_m: f64,
    prior: Option<&PlanePrior>,
    scratch: &mut GroundScratch,
) -> Result<GroundPlane, PerceptionError> {
    let plane = fit_ground_in(points, s, prior, scratch)?;
    // Only points nearer the camera than the plane's floor begins can start a nearer
    // level: the search costs nothing where none are (the usual frame).
    let n = plane.normal.into_inner();
    let horizontal = |p: &[f64; 3]| {
        let p = Vector3::from(*p);
        (p - n * n.dot(&p)).norm()
    };
    let floor_begins = nearest_inlier(points, &plane, &plane.inliers);
    let above = &mut scratch.above;
    above.clear();
    above.extend((0..points.len()).filter(|&i| {
        let h = plane.distance(&points[i]);
        h > max_drop_m
            && h < plane.offset_m - s.camera_height_range_m[0]
            && horizontal(&points[i]) + LEVEL_NEARER_M < floor_begins
    }));
    if above.len() < LEVEL_MIN_NEAR_POINTS {
        return Ok(plane);
    }
    let subset: Vec<[f64; 3]> = above.iter().map(|&i| points[i]).collect();
    let level_settings = GroundSettings {
        expected_normal: Some(plane.normal.into_inner().into()),
        max_normal_angle_deg: LEVEL_PARALLEL_DEG,
        // Most of what stands nearer than the floor is the level, if there is one.
        min_inlier_fraction: 0.5,
        ..s.clone()
    };
    let Ok(mut level) = fit_ground(&subset, &level_settings) else {
        return Ok(plane);
    };
    // The level's floor over the whole frame, not only its near part: refit on it, as the
    // floor is, staying parallel to the lower one.
    let mut inliers = Vec::new();
    let stays_parallel = |n: &Vector3<f64>, _: f64| parallel(n, &plane.normal);
    let (normal, offset) = refine(
        points,
        s,
        (level.normal.into_inner(), level.offset_m),
        stays_parallel,
        &mut inliers,
    );
    if (inliers.len() as f64) < s.min_inlier_fraction * points.len() as f64 {
        return Ok(plane);
    }
    let (normal, offset) = facing_camera((normal, offset));
    level.normal = Unit::new_unchecked(normal);
    level.offset_m = offset;
    level.inliers = inliers;
    Ok(level)
}

/// Into `inliers` (cleared first): the inliers of the plane `n · p + d = 0`; and, from the
/// same pass, the least-squares plane through them (normal = smallest eigenvector of their
/// covariance), if they span one.
fn select_and_fit(
    points: &[[f64; 3]],
    n: &Vector3<f64>,
    d: f64,
    threshold: f64,
    inliers: &mut Vec<usize>,
) -> Option<(Vector3<f64>, f64)> {
    inliers.clear();
    scan(points, n, d, threshold, |i| inliers.push(i))
}

/// What identifies an inlier set without storing it: its size and a hash of its indices
/// in order (sets that differ collide with probability about 2⁻⁶⁴).
type Signature = (usize, u64);

/// [`select_and_fit`] without the index list: the refit rounds only ask whether the
/// inliers changed.
fn signature_and_fit(
    points: &[[f64; 3]],
    n: &Vector3<f64>,
    d: f64,
    threshold: f64,
) -> (Signature, Option<(Vector3<f64>, f64)>) {
    let (mut count, mut hash) = (0usize, 0u64);
    let fit = scan(points, n, d, threshold, |i| {
        count += 1;
        hash = (hash.rotate_left(5) ^ i as u64).wrapping_mul(0x517c_c1b7_2722_0a95);
    });
    ((count, hash), fit)
}

/// The inliers of the plane `n · p + d = 0`, each handed to `inlier`, and in the same pass
/// the least-squares plane through them (normal = smallest eigenvector of their
/// covariance), if they span one.
fn scan(
    points: &[[f64; 3]],
    n: &Vector3<f64>,
    d: f64,
    threshold: f64,
    mut inlier: impl FnMut(usize),
) -> Option<(Vector3<f64>, f64)> {
    // Moments about a point on the plane, near the data (the foot of the origin), which
    // keeps the one-pass covariance well conditioned.
    let o = -d * n;
    let mut count = 0usize;
    let mut m1 = [0.0f64; 3];
    let mut m2 = [0.0f64; 6];
    for (i, p) in points.iter().enumerate() {
        if (n.x * p[0] + n.y * p[1] + n.z * p[2] + d).abs() < threshold {
            inlier(i);
            count += 1;
            let (x, y, z) = (p[0] - o.x, p[1] - o.y, p[2] - o.z);
            m1 = [m1[0] + x, m1[1] + y, m1[2] + z];
            m2 = [
                m2[0] + x * x,
                m2[1] + x * y,
                m2[2] + x * z,
                m2[3] + y * y,
                m2[4] + y * z,
                m2[5] + z * z,
            ];
        }
    }
    if count < 3 {
        return None;
    }
    let k = count as f64;
    let mean = Vector3::from(m1) / k;
    let cov = Matrix3::new(m2[0], m2[1], m2[2], m2[1], m2[3], m2[4], m2[2], m2[4], m2[5]) / k
        - mean * mean.transpose();
    let eig = SymmetricEigen::new(cov);
    eig.eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .and_then(|(j, _)| Unit::try_new(eig.eigenvectors.column(j).into_owned(), 1e-12))
        .map(|normal| (normal.into_inner(), -normal.dot(&(mean + o))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{ProptestConfig, prop_assert, proptest};

    fn plane_cloud(normal: Vector3<f64>, d: f64, n: usize, outliers: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let nn = normal.normalize();
        let u = nn
            .cross(&if nn.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            })
            .normalize();
        let v = nn.cross(&u);
        let mut pts: Vec<[f64; 3]> = (0..n)
            .map(|_| {
                let p = u * rng.random_range(-2.0..2.0) + v * rng.random_range(-2.0..2.0) - nn * d
                    + nn * rng.random_range(-0.005..0.005);
                [p.x, p.y, p.z]
            })
            .collect();
        pts.extend((0..outliers).map(|_| {
            let p = u * rng.random_range(-1.0..1.0) + nn * (rng.random_range(0.05..0.5) - d);
            [p.x, p.y, p.z]
        }));
        pts
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn recovers_a_known_plane(nx in -0.5f64..0.5, nz in -1.0f64..-0.3, d in 0.5f64..2.0, seed in 0u64..1000) {
            let normal = Vector3::new(nx, -1.0, nz).normalize();
            let pts = plane_cloud(normal, d, 2000, 300, seed);
            let g = fit_ground(&pts, &GroundSettings { seed, ..Default::default() }).unwrap();
            let angle = g.normal.dot(&normal).abs().min(1.0).acos().to_degrees();
            prop_assert!(angle < 0.5, "angle {}", angle);
            prop_assert!((g.offset_m - d).abs() < 0.005);
            prop_assert!(g.inliers.len() >= 1990 && g.inliers.len() <= 2000);
        }
    }

    #[test]
    fn too_few_points_and_no_plane_are_errors() {
        assert!(matches!(
            fit_ground(&[[0.0; 3]; 2], &GroundSettings::default()),
            Err(PerceptionError::TooFewPoints { .. })
        ));
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // Uniform in a 2 m cube: a 4 cm slab holds ~2 % of it, below the 5 % floor share.
        let blob: Vec<[f64; 3]> = (0..2000)
            .map(|_| [0, 1, 2].map(|_| 2.0 * rng.random::<f64>()))
            .collect();
        assert!(matches!(
            fit_ground(&blob, &GroundSettings::default()),
            Err(PerceptionError::NoPlane { .. })
        ));
    }

    #[test]
    fn the_prior_rejects_a_dominant_wall() {
        // A wall (normal x) with more points than the floor (normal y).
        let mut pts = plane_cloud(Vector3::x(), 1.0, 3000, 0, 1);
        pts.extend(plane_cloud(Vector3::y(), 1.0, 2000, 0, 2));
        let s = GroundSettings {
            expected_normal: Some([0.0, 1.0, 0.0]),
            min_inlier_fraction: 0.3,
            ..Default::default()
        };
        let g = fit_ground(&pts, &s).unwrap();
        assert!(g.normal.y.abs() > 0.999, "{:?}", g.normal);
    }
}
