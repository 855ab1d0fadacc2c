//! Scenario files: a camera mounting, a walker's gait state, boxes on the floor and holes
//! in it.
//!
//! ```toml
//! [camera]
//! preset = "d455"       # or "d455-small", "d455-hd" (1280x720), "d415"
//! height_m = 1.0
//! pitch_deg = 60.0      # downward from horizontal
//! roll_deg = 0.0
//! noise = "d455"        # or "none"
//! seed = 1
//! flying_pixel_share = 0.5  # optional: pixels near depth edges that fly (d455 preset: 0.5)
//! rate_hz = 30.0            # optional: frames per second while `walk` remembers terrain
//! [walker]
//! swing = "right"
//! support_heel_y_m = 0.235
//! [[box]]
//! center_x_m = 0.10     # robot frame: x right, y forward, origin on the floor under the camera
//! near_y_m = 0.15       # from the origin to the box's nearest face
//! length_m = 0.17       # along y
//! width_m = 0.17        # along x
//! height_m = 0.17
//! yaw_deg = 0.0
//! [[hole]]              # a hole or a step down cut into the floor (optional)
//! center_x_m = 0.10
//! near_y_m = 0.50       # its near edge
//! length_m = 0.30       # along y (a long one is a kerb or a stair going down)
//! width_m = 0.30        # along x
//! depth_m = 0.15        # its bottom below the floor
//! [walk]                # the scenario as a course for `exoplan walk` (optional)
//! finish_y_m = 1.2      # finished when both heels are at or beyond it
//! max_steps = 20
//! odometry_sigma_m = 0.01  # the terrain memory's odometry error per step along y (σ)
//! odometry_yaw_sigma_deg = 0.5  # and in heading (σ)
//! odometry_seed = 1
//! [[removal]]           # a moving object: box 0 is taken away 2 s into the walk
//! box = 0
//! after_s = 2.0
//! ```
//!
//! Every key but those of `[[box]]` and `[[hole]]` entries has a default; unknown keys are errors. The robot frame
//! of a scenario is the world frame of its walk: the walker's pose at the start.

use std::path::Path;

use planner_api::kinematics::{self, Side};
use serde::{Deserialize, Serialize};

use perception::Capsule;
use perception::io::LoadError;

use crate::synth::{CameraSpec, Render, SceneBox, SceneHole, render_scene, render_with};

/// The walker's gait state at the start of the step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Walker {
    /// The leg that swings.
    pub swing: Side,
    /// The support heel's y (m).
    pub support_heel_y_m: f64,
    /// Goal of the swing foot centroid (m), when the scenario fixes it (the thesis
    /// tables give it); otherwise perception's foothold is used.
    pub goal_y_m: Option<f64>,
}

impl Default for Walker {
    fn default() -> Self {
        Self {
            swing: kinematics::DEFAULT_SWING,
            support_heel_y_m: kinematics::DEFAULT_SUPPORT_HEEL_Y_M,
            goal_y_m: None,
        }
    }
}

/// The scenario as a course: where the walk is finished, and how many steps it may take.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WalkSpec {
    /// Both heels at or beyond this y finish the walk (m); `None`: 0.5 m past the farthest
    /// box, or 2 m without boxes ([`Scenario::finish_y_m`]).
    pub finish_y_m: Option<f64>,
    /// Most steps before the walk is stopped.
    pub max_steps: usize,
    /// Odometry error added per step along y (σ, m): where the terrain memory believes
    /// the pelvis is drifts from where it is by a seeded random walk.
    pub odometry_sigma_m: f64,
    /// Heading error added per step (σ, deg): the memory's heading drifts the same way.
    pub odometry_yaw_sigma_deg: f64,
    /// Seed of those random walks.
    pub odometry_seed: u64,
}

impl Default for WalkSpec {
    fn default() -> Self {
        Self {
            finish_y_m: None,
            max_steps: 20,
            odometry_sigma_m: 0.01,
            odometry_yaw_sigma_deg: 0.5,
            odometry_seed: 1,
        }
    }
}

/// A scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The camera.
    #[serde(default)]
    pub camera: CameraSpec,
    /// The gait state.
    #[serde(default)]
    pub walker: Walker,
    /// The boxes.
    #[serde(default, rename = "box")]
    pub boxes: Vec<SceneBox>,
    /// Holes and steps down cut into the floor.
    #[serde(default, rename = "hole")]
    pub holes: Vec<SceneHole>,
    /// The course.
    #[serde(default)]
    pub walk: WalkSpec,
    /// Boxes taken away during a walk.
    #[serde(default, rename = "removal")]
    pub removals: Vec<Removal>,
}

/// A box taken away during a walk (a moving object): from `after_s` of the walk's time on,
/// it is neither seen nor met.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Removal {
    /// The box, by its place among the `[[box]]` tables (0 first).
    #[serde(rename = "box")]
    pub box_index: usize,
    /// When it goes (s).
    pub after_s: f64,
}

impl Scenario {
    /// Parses a scenario; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, LoadError> {
        let s: Scenario = toml::from_str(text).map_err(|e| LoadError::Format {
            path: origin.into(),
            reason: e.to_string(),
        })?;
        s.validate().map_err(|reason| LoadError::Format {
            path: origin.into(),
            reason,
        })?;
        Ok(s)
    }

    /// Reads a scenario file.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        let text = std::fs::read_to_string(path).map_err(|source| LoadError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }

    fn validate(&self) -> Result<(), String> {
        let c = &self.camera;
        let checks = [
            ("camera.height_m", c.height_m, 0.2, 3.0),
            ("camera.pitch_deg", c.pitch_deg, 5.0, 89.0),
            ("camera.roll_deg", c.roll_deg, -45.0, 45.0),
            ("camera.min_range_m", c.min_range_m, 0.0, 10.0),
            ("camera.max_range_m", c.max_range_m, 0.1, 20.0),
            (
                "walker.support_heel_y_m",
                self.walker.support_heel_y_m,
                -kinematics::MAX_SUPPORT_HEEL_Y_M,
                kinematics::MAX_SUPPORT_HEEL_Y_M,
            ),
        ];
        for (key, v, lo, hi) in checks {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(format!("`{key}` = {v} is outside [{lo}, {hi}]"));
            }
        }
        if !(1..=1000).contains(&self.walk.max_steps) {
            return Err(format!(
                "`walk.max_steps` = {} is outside [1, 1000]",
                self.walk.max_steps
            ));
        }
        for (i, r) in self.removals.iter().enumerate() {
            if r.box_index >= self.boxes.len() {
                return Err(format!(
                    "removal {i}: `box` = {} names no box (the scenario has {})",
                    r.box_index,
                    self.boxes.len()
                ));
            }
            if !(r.after_s.is_finite() && r.after_s >= 0.0) {
                return Err(format!(
                    "removal {i}: `after_s` = {} is not a time >= 0",
                    r.after_s
                ));
            }
        }
        let sigma = self.walk.odometry_sigma_m;
        if !(sigma.is_finite() && (0.0..=0.5).contains(&sigma)) {
            return Err(format!("`walk.odometry_sigma_m` = {sigma} is outside [0, 0.5]"));
        }
        let yaw = self.walk.odometry_yaw_sigma_deg;
        if !(yaw.is_finite() && (0.0..=30.0).contains(&yaw)) {
            return Err(format!(
                "`walk.odometry_yaw_sigma_deg` = {yaw} is outside [0, 30]"
            ));
        }
        if let Some(f) = self.walk.finish_y_m {
            // The heels start at ±support_heel_y_m around the pelvis.
            let ahead = self.walker.support_heel_y_m.abs();
            if !(f.is_finite() && f > ahead) {
                return Err(format!(
                    "`walk.finish_y_m` = {f} must be finite and ahead of the start (beyond the leading heel at {ahead} m)"
                ));
            }
        }
        if let Some(share) = self.camera.flying_pixel_share
            && !(0.0..=1.0).contains(&share)
        {
            return Err(format!(
                "camera: `flying_pixel_share` = {share} must be in [0, 1]"
            ));
        }
        let rate = self.camera.rate_hz;
        if !(rate.is_finite() && (0.1..=1000.0).contains(&rate)) {
            return Err(format!("camera: `rate_hz` = {rate} must be in [0.1, 1000]"));
        }
        for (i, h) in self.holes.iter().enumerate() {
            for (key, v) in [
                ("length_m", h.length_m),
                ("width_m", h.width_m),
                ("depth_m", h.depth_m),
            ] {
                if !(v.is_finite() && v > 0.0 && v < 20.0) {
                    return Err(format!("hole {}: `{key}` = {v} must be in (0, 20) m", i + 1));
                }
            }
            for (key, v) in [("center_x_m", h.center_x_m), ("near_y_m", h.near_y_m)] {
                if !v.is_finite() {
                    return Err(format!("hole {}: `{key}` = {v} is not finite", i + 1));
                }
            }
        }
        for (i, b) in self.boxes.iter().enumerate() {
            for (key, v) in [
                ("length_m", b.length_m),
                ("width_m", b.width_m),
                ("height_m", b.height_m),
            ] {
                if !(v.is_finite() && v > 0.0 && v < 5.0) {
                    return Err(format!("box {}: `{key}` = {v} must be in (0, 5) m", i + 1));
                }
            }
            for (key, v) in [
                ("center_x_m", b.center_x_m),
                ("near_y_m", b.near_y_m),
                ("yaw_deg", b.yaw_deg),
            ] {
                if !v.is_finite() {
                    return Err(format!("box {}: `{key}` = {v} is not finite", i + 1));
                }
            }
        }
        Ok(())
    }

    /// Renders the scene.
    pub fn render(&self) -> Render {
        render_scene(&self.camera, &self.boxes, &self.holes)
    }

    /// Renders the scene from a camera moved `forward_m` along the world's y and raised by
    /// `rise_m` (the pelvis walked there, at that height): the boxes as that camera's robot
    /// frame sees them, from the mount's pitch and roll.
    pub fn render_from(&self, forward_m: f64, rise_m: f64) -> Render {
        self.render_from_with(forward_m, rise_m, 0.0, &[])
    }

    /// Until when box `i` stands (s): its removal's time, else forever.
    pub fn box_until_s(&self, i: usize) -> f64 {
        self.removals
            .iter()
            .filter(|r| r.box_index == i)
            .map(|r| r.after_s)
            .fold(f64::INFINITY, f64::min)
    }

    /// As [`Scenario::render_from`], at the walk's time `t_s` (boxes removed by then are
    /// gone), with `solids` given in the world frame (the walker's legs) in the view too.
    pub fn render_from_with(&self, forward_m: f64, rise_m: f64, t_s: f64, solids: &[Capsule]) -> Render {
        let boxes: Vec<SceneBox> = self
            .boxes
            .iter()
            .enumerate()
            .filter(|&(i, _)| t_s < self.box_until_s(i))
            .map(|(_, b)| SceneBox {
                near_y_m: b.near_y_m - forward_m,
                ..*b
            })
            .collect();
        let holes: Vec<SceneHole> = self
            .holes
            .iter()
            .map(|h| SceneHole {
                near_y_m: h.near_y_m - forward_m,
                ..*h
            })
            .collect();
        let camera = CameraSpec {
            height_m: self.camera.height_m + rise_m,
            ..self.camera
        };
        let solids: Vec<Capsule> = solids.iter().map(|c| c.moved_back(forward_m)).collect();
        render_with(&camera, &boxes, &holes, &solids)
    }

    /// Where the course is finished (m): `[walk] finish_y_m`, else 0.5 m past the farthest
    /// box, else 2 m — and never behind a stride past the leading heel (boxes behind the
    /// walker make no finish behind it).
    pub fn finish_y_m(&self) -> f64 {
        self.walk.finish_y_m.unwrap_or_else(|| {
            let past_boxes = self
                .boxes
                .iter()
                .map(|b| b.truth())
                .map(|t| t.distance_m + t.length_m + 0.5)
                .reduce(f64::max)
                .unwrap_or(2.0);
            past_boxes.max(self.walker.support_heel_y_m.abs() + 0.5)
        })
    }
}

impl Walker {
    /// The heels' world y at the start of the walk, `[left, right]`: the support heel at
    /// `support_heel_y_m`, the swing heel as far behind the pelvis (at 0).
    pub fn start_heels(&self) -> [f64; 2] {
        gait::legs::start_heels(self.swing, self.support_heel_y_m)
    }
}

impl From<&Walker> for gait::GaitState {
    /// A scenario's walker: its swing leg, support heel and goal, if it fixes one.
    fn from(w: &Walker) -> Self {
        Self {
            swing: w.swing,
            support_heel_y_m: w.support_heel_y_m,
            goal_y_m: w.goal_y_m,
        }
    }
}
