//! The ground plane by RANSAC (thesis §2.3.4, algorithm 4), as PCL's `SACSegmentation`
//! does it: 3-point samples, inliers strictly within the threshold, PCL's adaptive stop
//! `k = log(1 − p) / log(1 − w³)`, then a least-squares refit (smallest eigenvector of
//! the inliers' covariance) and the inliers of the refit plane — repeated until the
//! inliers stop changing ([`GroundSettings::refits`]; `1` is PCL's single refit).
//!
//! Candidates are counted in `f32` columns, in chunks, and abandoned as soon as they have
//! more outliers than the best candidate allows, which makes hopeless candidates cheap.

use nalgebra::{Unit, Vector3};
use serde::{Deserialize, Serialize};

use planner_api::{SettingError, Validate};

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

impl Validate for GroundSettings {
    const SECTION: &'static str = "perception.ground";

    fn validate(&self) -> Result<(), SettingError> {
        if !(self.threshold_m.is_finite() && self.threshold_m > 0.0) {
            return Err(Self::invalid(
                "threshold_m",
                self.threshold_m,
                "a finite value > 0",
            ));
        }
        if self.max_iterations == 0 {
            return Err(Self::invalid("max_iterations", 0, "at least 1"));
        }
        if !(self.probability > 0.0 && self.probability < 1.0) {
            return Err(Self::invalid("probability", self.probability, "in (0, 1)"));
        }
        if !(0.0..=1.0).contains(&self.min_inlier_fraction) {
            return Err(Self::invalid(
                "min_inlier_fraction",
                self.min_inlier_fraction,
                "in [0, 1]",
            ));
        }
        let [lo, hi] = self.camera_height_range_m;
        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi > lo) {
            return Err(Self::invalid(
                "camera_height_range_m",
                format!("[{lo}, {hi}]"),
                "a finite range with 0 <= min < max",
            ));
        }
        if !(0.0..=90.0).contains(&self.max_normal_angle_deg) {
            return Err(Self::invalid(
                "max_normal_angle_deg",
                self.max_normal_angle_deg,
                "in [0, 90]",
            ));
        }
        if let Some(n) = self.expected_normal
            && !(n.iter().all(|v| v.is_finite()) && n.iter().any(|v| *v != 0.0))
        {
            return Err(Self::invalid(
                "expected_normal",
                format!("{n:?}"),
                "a finite, non-zero vector",
            ));
        }
        Ok(())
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

mod floor;
mod ransac;

pub(crate) use floor::fit_standing_floor_in;
pub use floor::{fit_standing_floor, fit_standing_floor_from};
use ransac::{Columns, fit_ground_in};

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

/// [`fit_ground`], trying `previous` (the last frame's floor) first: when it still holds `PRIOR_KEEP` of its inlier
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

#[cfg(test)]
mod tests;
