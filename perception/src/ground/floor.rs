//! The choice of the floor stood on, among the planes RANSAC finds: a nearer, higher level
//! is the floor when it begins nearer the camera (a step down ahead), and the previous
//! frame's floor is held against a lower level (the floor stood on does not drop between
//! frames).

use nalgebra::{Unit, Vector3};

use super::ransac::{fit_ground_in, refine};
use super::{GroundPlane, GroundScratch, GroundSettings, PlanePrior, fit_ground};
use crate::PerceptionError;

/// Fewest points nearer than the floor begins that are searched for a nearer level.
pub(super) const LEVEL_MIN_NEAR_POINTS: usize = 100;

/// How much nearer (horizontally, from the camera) a higher level's floor must begin to be
/// the floor stood on (m).
pub(super) const LEVEL_NEARER_M: f64 = 0.1;

/// Smallest horizontal distance from the camera of the plane's inliers (m).
pub(super) fn nearest_inlier(points: &[[f64; 3]], plane: &GroundPlane, inliers: &[usize]) -> f64 {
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

/// [`fit_standing_floor`] with the previous frame's floor tried first ([`super::fit_ground_from`]),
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
pub(super) fn lies_below(plane: &GroundPlane, prior: &PlanePrior, max_drop_m: f64) -> bool {
    parallel(&plane.normal, &prior.normal) && plane.offset_m > prior.offset_m + max_drop_m
}

/// Most a level's normal may turn from the floor's to count as parallel (°).
pub(super) const LEVEL_PARALLEL_DEG: f64 = 5.0;

/// True when the normals `a` and `b` (unit) are parallel within [`LEVEL_PARALLEL_DEG`],
/// either way round.
pub(super) fn parallel(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
    a.dot(b).abs() > LEVEL_PARALLEL_DEG.to_radians().cos()
}

/// The plane `n · p + d = 0` with its normal towards the camera (`d` ≥ 0).
pub(super) fn facing_camera((normal, d): (Vector3<f64>, f64)) -> (Vector3<f64>, f64) {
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
pub(super) fn hold_prior(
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
pub(super) fn fit_nearer_level(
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
