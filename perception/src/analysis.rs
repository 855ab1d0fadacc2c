//! The whole module: cloud in, [`FootholdAnalysis`] out, with stage timings.

use std::time::Instant;

use nalgebra::Vector3;
use planner_api::{Checked, ExoParams, SettingError, Validate};
use serde::{Deserialize, Serialize};

use crate::ground::fit_standing_floor_in;
use crate::tracks::{self, MinDistance, ScoreSettings, Track, TrackGeometry};
use crate::{
    FrameConvention, GroundPlane, GroundSettings, Obstacle, PerceptionError, PointCloud, RobotFrame, Split,
    VoxelGrid, obstacles,
};

/// The density test's default share: a quarter of a facing surface's density. On the
/// thesis scenes with flying pixels at half the edge pixels, 97 % of the obstacle voxels
/// off the boxes fall below it, and 47 % of the boxes' own (partly covered edge voxels,
/// tops seen obliquely) while their measures hold; 1/8 leaves 13–16 cm of trail behind low
/// boxes seen from a 1 m camera at 30–45°, 1 loses a 3 cm cable seen from 0.5 m at 10°.
pub const DEFAULT_MIN_VOXEL_DENSITY: f64 = 0.25;

/// Settings of the perception module.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionSettings {
    /// Axes of the input cloud.
    pub frame: FrameConvention,
    /// Voxel leaf (m). Thesis: 0.025.
    pub leaf_m: f64,
    /// Nearest valid point: points closer to the camera (Euclidean range) are invalid,
    /// counted and dropped before anything else (m).
    pub min_range_m: f64,
    /// Farthest valid point (m); a depth image's 65535 (65.5 m at 1 mm units) and other
    /// far garbage fall beyond it.
    pub max_range_m: f64,
    /// RANSAC.
    pub ground: GroundSettings,
    /// Points this far above the floor are obstacle points (m).
    pub obstacle_min_height_m: f64,
    /// Voxels this far below the floor are a drop (a hole, a kerb, a stair going down): no
    /// foothold may include or lie beyond one in a track (m).
    pub max_drop_m: f64,
    /// Smallest cluster kept (voxels); smaller ones are noise.
    pub cluster_min_voxels: usize,
    /// Cells per axis within which two obstacle voxels join a cluster (2: 5 cm at the
    /// default leaf; 1 breaks boxes whose side faces the camera sees at a grazing angle).
    pub cluster_reach_cells: u32,
    /// Fewest raw points of a cluster kept; fewer are fragments at an obstacle's foot,
    /// where voxels mixing floor and face points fall inside the floor's threshold.
    pub cluster_min_points: usize,
    /// The density test on obstacle voxels: a voxel holding fewer points than this share
    /// of what a surface facing the camera at its range gives, `(leaf / (range ·
    /// pixel pitch))²`, is dropped before clustering (flying pixels at depth edges, sparse
    /// noise); 0 turns it off.
    pub min_voxel_density: f64,
    /// The camera's pixel pitch (rad) for the density test; 0: the cloud's own (a depth
    /// image's or the synthetic camera's), and no density test for a cloud that does not
    /// know it (a PCD file, an LCM point cloud) unless this is set.
    pub pixel_pitch_rad: f64,
    /// Obstacles are clustered only this far beside the tracks' outer edges (m): where a
    /// cluster can reach into a track. `inf`: everywhere.
    pub region_margin_m: f64,
    /// Obstacles are clustered only this far ahead (m, robot y): beyond the tracks' reach
    /// (the longest step plus the largest obstacle and the safe distance, 1.05 m by
    /// default) and the footstep look-ahead's (three steps). `inf`: everywhere.
    pub region_horizon_m: f64,
    /// Once a floor is known (a [`FrameStream`]'s previous frame), only the cells this far
    /// beyond the region (`region_margin_m` beside the tracks, `region_horizon_m` ahead) in
    /// that floor's robot frame are voxelised (m): the floor is fitted to them, and the
    /// floor and drops are reported within them. The frame is analysed whole when the new
    /// floor has moved so far from the last that the region might reach beyond them.
    /// `inf`: every frame whole.
    pub crop_margin_m: f64,
    /// σ of the step-length Gaussian (m). Thesis: 0.30.
    pub score_sigma_m: f64,
    /// Extra distance of full score beyond the minimum distance (m). Thesis: 0.05.
    pub score_ramp_m: f64,
    /// Sliding-window step (m). Thesis: 0.01.
    pub window_step_m: f64,
    /// Minimum distance per obstacle cluster or per track.
    pub min_distance: MinDistance,
}

impl Default for PerceptionSettings {
    fn default() -> Self {
        Self {
            frame: FrameConvention::Optical,
            leaf_m: 0.025,
            min_range_m: 0.1,
            max_range_m: 20.0,
            ground: GroundSettings::default(),
            obstacle_min_height_m: 0.02,
            max_drop_m: 0.05,
            cluster_min_voxels: 2,
            cluster_min_points: 10,
            cluster_reach_cells: 2,
            min_voxel_density: DEFAULT_MIN_VOXEL_DENSITY,
            pixel_pitch_rad: 0.0,
            region_margin_m: 0.3,
            region_horizon_m: 3.0,
            crop_margin_m: 0.25,
            score_sigma_m: 0.30,
            score_ramp_m: 0.05,
            window_step_m: 0.01,
            min_distance: MinDistance::PerCluster,
        }
    }
}

impl PerceptionSettings {
    /// The clustering limits for [`obstacles::cluster`] on `cloud` with the tracks of
    /// `params`.
    pub fn cluster_limits(&self, cloud: &PointCloud, params: &ExoParams) -> obstacles::ClusterLimits {
        let pitch = if self.pixel_pitch_rad > 0.0 {
            Some(self.pixel_pitch_rad)
        } else {
            cloud.pixel_pitch_rad
        };
        obstacles::ClusterLimits {
            min_voxels: self.cluster_min_voxels,
            min_points: self.cluster_min_points,
            reach: i64::from(self.cluster_reach_cells),
            density: pitch
                .filter(|_| self.min_voxel_density > 0.0)
                .map(|pixel_pitch_rad| obstacles::Density {
                    min_share: self.min_voxel_density,
                    pixel_pitch_rad,
                }),
            region: self.region(params),
        }
    }

    /// Where obstacles are clustered: the tracks of `params` widened by `region_margin_m`,
    /// out to `region_horizon_m`.
    pub fn region(&self, params: &ExoParams) -> obstacles::Region {
        obstacles::Region {
            half_width_m: params.feet_gap_m / 2.0 + params.foot_width_m + self.region_margin_m,
            horizon_m: self.region_horizon_m,
        }
    }

    /// The track-scoring settings for [`tracks::evaluate`].
    pub fn score(&self) -> ScoreSettings {
        ScoreSettings {
            sigma_m: self.score_sigma_m,
            ramp_m: self.score_ramp_m,
            window_step_m: self.window_step_m,
            min_distance: self.min_distance,
        }
    }
}

impl Validate for PerceptionSettings {
    const SECTION: &'static str = "perception";

    /// Checks every setting (the ground's too); errors name the key.
    fn validate(&self) -> Result<(), SettingError> {
        for (key, v) in [
            ("leaf_m", self.leaf_m),
            ("score_sigma_m", self.score_sigma_m),
            ("window_step_m", self.window_step_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Self::invalid(key, v, "a finite value > 0"));
            }
        }
        for (key, v) in [
            ("obstacle_min_height_m", self.obstacle_min_height_m),
            ("min_voxel_density", self.min_voxel_density),
            ("pixel_pitch_rad", self.pixel_pitch_rad),
            ("max_drop_m", self.max_drop_m),
            ("score_ramp_m", self.score_ramp_m),
            ("min_range_m", self.min_range_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Self::invalid(key, v, "a finite value >= 0"));
            }
        }
        for (key, v) in [
            ("region_margin_m", self.region_margin_m),
            ("region_horizon_m", self.region_horizon_m),
        ] {
            if v.is_nan() || v < 0.0 {
                return Err(Self::invalid(key, v, "a value >= 0 (inf: no limit)"));
            }
        }
        if self.crop_margin_m.is_nan() || self.crop_margin_m <= 0.0 {
            return Err(Self::invalid(
                "crop_margin_m",
                self.crop_margin_m,
                "a value > 0 (inf: no crop; 0 would analyse every frame twice)",
            ));
        }
        if !(self.max_range_m.is_finite() && self.max_range_m > self.min_range_m) {
            return Err(Self::invalid(
                "max_range_m",
                self.max_range_m,
                format!("finite and above min_range_m = {}", self.min_range_m),
            ));
        }
        self.frame
            .validate()
            .map_err(|reason| Self::invalid("frame", format!("{:?}", self.frame), reason))?;
        self.ground.validate()
    }
}

/// Wall time of each stage (s).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StageTimings {
    /// Voxel grid.
    pub voxel_s: f64,
    /// RANSAC plane.
    pub ground_s: f64,
    /// Robot frame and obstacle points.
    pub frame_s: f64,
    /// Clusters.
    pub obstacles_s: f64,
    /// Track scores and footholds.
    pub tracks_s: f64,
    /// All of it.
    pub total_s: f64,
}

/// Everything perception found in one cloud.
#[derive(Debug, Clone)]
pub struct FootholdAnalysis {
    /// Points in the input.
    pub input_points: usize,
    /// Points or pixels the input dropped as invalid (NaN, zero, a depth of 0 or 65535).
    pub invalid_points: usize,
    /// Input points outside `[min_range_m, max_range_m]`, dropped.
    pub out_of_range_points: usize,
    /// Voxels in the grid (of the crop, when `cropped`).
    pub voxels: usize,
    /// The ground plane (input frame).
    pub ground: GroundPlane,
    /// The robot frame.
    pub frame: RobotFrame,
    /// Obstacle clusters.
    pub obstacles: Vec<Obstacle>,
    /// Left and right track.
    pub tracks: [Track; 2],
    /// Robot-frame floor points (voxel centroids).
    pub floor_robot: Vec<Vector3<f64>>,
    /// Robot-frame voxel centroids more than `max_drop_m` below the floor.
    pub drops_robot: Vec<Vector3<f64>>,
    /// Whether only the cells around the region were voxelised
    /// ([`PerceptionSettings::crop_margin_m`]): `voxels`, the floor, the drops and the
    /// plane's inliers are then those of the crop.
    pub cropped: bool,
    /// Input points in range in the cells the crop left out (0 for a whole frame).
    pub cropped_points: usize,
    /// Stage timings.
    pub timings: StageTimings,
}

impl FootholdAnalysis {
    /// The track of the `side` foot.
    pub fn track(&self, side: planner_api::kinematics::Side) -> &Track {
        &self.tracks[side.index()]
    }
}

/// Runs the module on a cloud in the input frame.
pub fn analyze(
    cloud: &PointCloud,
    params: &Checked<ExoParams>,
    settings: &Checked<PerceptionSettings>,
) -> Result<FootholdAnalysis, PerceptionError> {
    analyze_from(cloud, params, settings, None)
}

/// Perception over a stream of frames: each frame's floor is tried first in the next
/// ([`crate::fit_ground_from`]), so a view with little floor in it does not pay RANSAC's
/// full search every frame, and the next frame is voxelised only around the region in
/// that floor's frame ([`PerceptionSettings::crop_margin_m`]); a frame perception
/// refuses forgets it. A frame whose floor moved beyond the crop's margin is analysed
/// whole; its prior then holds the crop's floor share, so RANSAC usually searches again.
///
/// A stream keeps the buffers of a frame's analysis; an analysis handed back with
/// [`FrameStream::recycle`] lends its own to the next frame. A stream whose analyses are
/// handed back allocates nothing per frame once its buffers have grown to the frames'
/// size (a view searched for a nearer level, and a frame analysed whole after its crop
/// was refused, aside).
#[derive(Debug, Clone, Default)]
pub struct FrameStream {
    prior: Option<crate::PlanePrior>,
    /// The voxel grid, its buffers kept from frame to frame.
    grid: VoxelGrid,
    work: Workspace,
}

/// The buffers of the stages after the voxel grid, kept from frame to frame.
#[derive(Debug, Clone, Default)]
struct Workspace {
    ground: crate::ground::GroundScratch,
    inlier: Vec<bool>,
    split: Split,
    obstacles: obstacles::ObstacleScratch,
    /// The next frame's obstacle list.
    obstacle_list: Vec<Obstacle>,
    tracks: tracks::TrackScratch,
}

impl Workspace {
    /// Keeps `a`'s buffers for the next frame.
    fn recycle(&mut self, a: FootholdAnalysis) {
        self.ground.recycle(a.ground);
        self.split.floor = a.floor_robot;
        self.split.drops = a.drops_robot;
        self.obstacle_list = a.obstacles;
        self.obstacles.recycle(&mut self.obstacle_list);
        self.tracks.recycle(a.tracks);
    }
}

impl FrameStream {
    /// A stream with no floor known yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// [`analyze`] with the previous frame's floor as the prior.
    pub fn analyze(
        &mut self,
        cloud: &PointCloud,
        params: &Checked<ExoParams>,
        settings: &Checked<PerceptionSettings>,
    ) -> Result<FootholdAnalysis, PerceptionError> {
        let a = analyze_in(
            cloud,
            params,
            settings,
            self.prior.as_ref(),
            &mut self.grid,
            &mut self.work,
        );
        self.prior = a.as_ref().ok().map(|a| {
            let prior = crate::PlanePrior::of(&a.ground, a.voxels);
            // The next frame is cropped around this floor: after a whole frame, its share
            // is the one inside that crop, so that like is compared with like.
            let inside = (!a.cropped)
                .then(|| Crop::of(&prior, params, settings))
                .flatten()
                .and_then(|c| c.share_inside(self.grid.centroids(), &a.ground.inliers, &a.frame));
            crate::PlanePrior {
                inlier_fraction: inside.unwrap_or(prior.inlier_fraction),
                ..prior
            }
        });
        a
    }

    /// Hands `analysis` (one of this stream's) back: the next frame fills its buffers
    /// instead of allocating its own.
    pub fn recycle(&mut self, analysis: FootholdAnalysis) {
        self.work.recycle(analysis);
    }

    /// The floor the next frame tries first.
    pub fn prior(&self) -> Option<&crate::PlanePrior> {
        self.prior.as_ref()
    }
}

/// [`analyze`], trying `prior` (the previous frame's floor) before RANSAC's random search,
/// and voxelising only the cells around the region in its frame when
/// [`PerceptionSettings::crop_margin_m`] is finite (the whole frame when the floor found
/// there moved beyond the margin, or the crop is refused). `timings.voxel_s` then includes
/// a refused crop's work.
pub fn analyze_from(
    cloud: &PointCloud,
    params: &Checked<ExoParams>,
    settings: &Checked<PerceptionSettings>,
    prior: Option<&crate::PlanePrior>,
) -> Result<FootholdAnalysis, PerceptionError> {
    analyze_in(
        cloud,
        params,
        settings,
        prior,
        &mut VoxelGrid::default(),
        &mut Workspace::default(),
    )
}

/// [`analyze_from`] into `grid`'s buffers.
fn analyze_in(
    cloud: &PointCloud,
    params: &Checked<ExoParams>,
    settings: &Checked<PerceptionSettings>,
    prior: Option<&crate::PlanePrior>,
    grid: &mut VoxelGrid,
    work: &mut Workspace,
) -> Result<FootholdAnalysis, PerceptionError> {
    if cloud.is_empty() {
        return Err(PerceptionError::TooFewPoints {
            stage: "input",
            found: 0,
            needed: 3,
        });
    }
    let t0 = Instant::now();
    let range = crate::RangeFilter::between(settings.min_range_m, settings.max_range_m);
    if let Some(crop) = prior.and_then(|p| Crop::of(p, params, settings)) {
        grid.rebuild(cloud, settings.leaf_m, range, Some(&crop.cells));
        if let Ok(Some(a)) = analyze_grid(cloud, params, settings, prior, grid, work, t0, Some(&crop)) {
            return Ok(a);
        }
    }
    grid.rebuild(cloud, settings.leaf_m, range, None);
    analyze_grid(cloud, params, settings, prior, grid, work, t0, None)?.ok_or_else(|| {
        PerceptionError::NoPlane {
            reason: "no crop was asked for, yet the frame was refused as one".into(),
        }
    })
}

/// The cells around the region in the previous floor's robot frame
/// ([`PerceptionSettings::crop_margin_m`]).
struct Crop {
    cells: crate::CellCrop,
    /// The previous floor's robot frame.
    frame: RobotFrame,
    margin_m: f64,
    /// The box in that frame: `|x| <= half_width_m`, `y <= ahead_m`.
    half_width_m: f64,
    ahead_m: f64,
}

impl Crop {
    /// The crop around `settings`' region in `prior`'s frame; `None` when the margin or
    /// the region is unbounded, or the prior gives no frame.
    fn of(prior: &crate::PlanePrior, params: &ExoParams, settings: &PerceptionSettings) -> Option<Self> {
        let region = settings.region(params);
        let margin_m = settings.crop_margin_m;
        let half_width_m = region.half_width_m + margin_m;
        let ahead_m = region.horizon_m + margin_m;
        if !(half_width_m.is_finite() && ahead_m.is_finite()) {
            return None;
        }
        let normal = nalgebra::Unit::try_new(prior.normal, 1e-9)?;
        let frame = RobotFrame::from_normal(&normal, prior.offset_m, settings.frame).ok()?;
        let cells = crate::CellCrop::touching(
            &frame.robot_from_camera,
            [-half_width_m, f64::NEG_INFINITY, f64::NEG_INFINITY],
            [half_width_m, ahead_m, f64::INFINITY],
        );
        Some(Self {
            cells,
            frame,
            margin_m,
            half_width_m,
            ahead_m,
        })
    }

    /// True when every point within `max_range_m` of the camera moves along the floor by
    /// at most the margin between the crop's frame and `frame` (the floor fitted in it):
    /// the region in `frame` then lies inside the crop (which has no height limit).
    fn holds(&self, frame: &RobotFrame, settings: &PerceptionSettings) -> bool {
        let change = self.frame.robot_from_camera * frame.robot_from_camera.inverse();
        let reach_m = settings.max_range_m + frame.camera_height_m.abs();
        let t = change.translation.vector;
        let moved_m = 2.0 * (change.rotation.angle() / 2.0).sin() * reach_m + t.x.hypot(t.y);
        moved_m <= self.margin_m
    }

    /// The floor's share of the voxels whose centroid lies in the crop's box (unwidened),
    /// of a whole frame analysed with `frame` from its `plane`: the share a cropped next
    /// frame is compared with. `None` when no voxel lies there.
    fn share_inside(&self, centroids: &[[f64; 3]], inliers: &[usize], frame: &RobotFrame) -> Option<f64> {
        let inside = |c: &[f64; 3]| {
            let r = frame.to_robot(c);
            r.x.abs() <= self.half_width_m && r.y <= self.ahead_m
        };
        let voxels = centroids.iter().filter(|c| inside(c)).count();
        let floor = inliers.iter().filter(|&&i| inside(&centroids[i])).count();
        (voxels > 0).then(|| floor as f64 / voxels as f64)
    }
}

/// The rest of [`analyze_in`] on the voxelised `grid`; `t0` is when the frame began.
/// `None` when `crop` (the grid's) does not hold for the floor found.
#[allow(clippy::too_many_arguments)]
fn analyze_grid(
    cloud: &PointCloud,
    params: &ExoParams,
    settings: &PerceptionSettings,
    prior: Option<&crate::PlanePrior>,
    grid: &VoxelGrid,
    work: &mut Workspace,
    t0: Instant,
    crop: Option<&Crop>,
) -> Result<Option<FootholdAnalysis>, PerceptionError> {
    let out_of_range = grid.excluded();
    if cloud.len() - out_of_range < 3 {
        return Err(PerceptionError::TooFewPoints {
            stage: "input within [min_range_m, max_range_m]",
            found: cloud.len() - out_of_range,
            needed: 3,
        });
    }
    let centroids = grid.centroids();
    let t1 = Instant::now();
    let ground = fit_standing_floor_in(
        centroids,
        &settings.ground,
        settings.max_drop_m,
        prior,
        &mut work.ground,
    )?;
    let t2 = Instant::now();
    let frame = RobotFrame::from_plane(&ground, settings.frame)?;
    if crop.is_some_and(|c| !c.holds(&frame, settings)) {
        work.ground.recycle(ground);
        return Ok(None);
    }
    frame.split_into(
        centroids,
        &ground,
        settings.obstacle_min_height_m,
        settings.max_drop_m,
        &mut work.inlier,
        &mut work.split,
    );
    let floor_robot = std::mem::take(&mut work.split.floor);
    let drops_robot = std::mem::take(&mut work.split.drops);
    let t3 = Instant::now();
    let geometry = TrackGeometry::new(params).seen_from(frame.camera_height_m);
    let mut obstacles = std::mem::take(&mut work.obstacle_list);
    obstacles::cluster_in(
        grid,
        cloud,
        &frame,
        &work.split.obstacle_voxels,
        settings.obstacle_min_height_m,
        &settings.cluster_limits(cloud, params),
        &geometry,
        &mut work.obstacles,
        &mut obstacles,
    );
    let t4 = Instant::now();
    let tracks = tracks::evaluate_in(
        params,
        &geometry,
        &settings.score(),
        &obstacles,
        &floor_robot,
        &drops_robot,
        &mut work.tracks,
    )?;
    let t5 = Instant::now();
    let s = |a: Instant, b: Instant| (b - a).as_secs_f64();
    Ok(Some(FootholdAnalysis {
        input_points: cloud.len(),
        invalid_points: cloud.invalid,
        out_of_range_points: out_of_range,
        voxels: grid.len(),
        ground,
        frame,
        obstacles,
        tracks,
        floor_robot,
        drops_robot,
        cropped: crop.is_some(),
        cropped_points: grid.cropped(),
        timings: StageTimings {
            voxel_s: s(t0, t1),
            ground_s: s(t1, t2),
            frame_s: s(t2, t3),
            obstacles_s: s(t3, t4),
            tracks_s: s(t4, t5),
            total_s: s(t0, t5),
        },
    }))
}
