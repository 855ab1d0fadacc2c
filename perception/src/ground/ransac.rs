//! RANSAC as PCL's `SACSegmentation` does it: 3-point samples counted in `f32` columns,
//! PCL's adaptive stop, then least-squares refits until the inliers stop changing.

use nalgebra::{Matrix3, SymmetricEigen, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{GroundPlane, GroundScratch, GroundSettings, PRIOR_KEEP, PlanePrior, TIGHT_REFIT};
use planner_api::Validate;

use crate::PerceptionError;

pub(super) fn plane_from(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> Option<(Vector3<f64>, f64)> {
    let (a, b, c) = (Vector3::from(*a), Vector3::from(*b), Vector3::from(*c));
    let n = Unit::try_new((b - a).cross(&(c - a)), 1e-12)?;
    Some((n.into_inner(), -n.dot(&a)))
}

/// The points as `f32` columns: the candidate test is a vectorisable loop. (Final
/// inliers and the refit use the `f64` points.)
#[derive(Debug, Clone, Default)]
pub(super) struct Columns {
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

/// [`fit_ground_from`] with `scratch`'s buffers.
pub(super) fn fit_ground_in(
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
        Some(v) => Some(Unit::try_new(Vector3::from(v), 1e-12).ok_or_else(|| {
            PerceptionError::Setting(GroundSettings::invalid(
                "expected_normal",
                format!("{v:?}"),
                "a finite, non-zero vector",
            ))
        })?),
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
pub(super) fn refine(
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

/// Into `inliers` (cleared first): the inliers of the plane `n · p + d = 0`; and, from the
/// same pass, the least-squares plane through them (normal = smallest eigenvector of their
/// covariance), if they span one.
pub(super) fn select_and_fit(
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
pub(super) fn signature_and_fit(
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
pub(super) fn scan(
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
