//! What a walk produces: how it ended, each step, and the terrain memory as it was.

use gait::{Policy, StepStatus};
use planner_api::kinematics::Side;
use serde::{Deserialize, Serialize};

use crate::referee::TracePoint;

/// How the walk ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Both heels at or beyond the finish.
    Finished,
    /// No admissible step (blocked, no window, infeasible), or the step limit.
    Stopped,
    /// A measured leg went into a box or the floor.
    Collided,
}

impl Outcome {
    /// Its name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Finished => "finished",
            Outcome::Stopped => "stopped",
            Outcome::Collided => "collided",
        }
    }
}

/// One step of the walk.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    /// The swing leg.
    pub side: Side,
    /// The plan's status, or why there was none.
    pub status: StepStatus,
    /// The support heel, world y (m).
    pub support_heel_y_m: f64,
    /// The landed swing heel from the measured angles, world y (m); `None` without a step.
    pub heel_y_m: Option<f64>,
    /// The swing foot centroid's highest point in the air, as the referee measured it (m).
    pub peak_height_m: Option<f64>,
    /// The measured legs' least distance from the true boxes during the step (m); `None`
    /// without a box on either track.
    pub leg_clearance_m: Option<f64>,
    /// Perception, footstep choice, planning and gates (s, wall time; the synthetic
    /// camera's rendering is not counted).
    pub plan_s: f64,
    /// Of which the footstep choice (s, wall time).
    pub footstep_s: f64,
}

impl StepRecord {
    /// A step of `side` from the support heel at `support_heel_y_m`, nothing measured yet.
    pub fn new(side: Side, support_heel_y_m: f64) -> Self {
        Self {
            side,
            status: StepStatus::Planned,
            support_heel_y_m,
            heel_y_m: None,
            peak_height_m: None,
            leg_clearance_m: None,
            plan_s: 0.0,
            footstep_s: 0.0,
        }
    }
}

/// Everything a walk produced.
#[derive(Debug, Clone, Serialize)]
pub struct WalkReport {
    /// How it ended.
    pub outcome: Outcome,
    /// Why it stopped or collided; `None` when finished.
    pub reason: Option<String>,
    /// The steps, the last one unmade when the walk stopped.
    pub steps: Vec<StepRecord>,
    /// Judged instants with a penetrating leg (controller ticks in `walk`, joint statuses
    /// in `sim`).
    pub collisions: usize,
    /// The least distance of the measured legs from the true boxes over the walk (m).
    pub min_leg_clearance_m: Option<f64>,
    /// How far the pelvis moved (m).
    pub distance_m: f64,
    /// The finish (m).
    pub finish_y_m: f64,
    /// The footstep policy.
    pub footsteps: Policy,
    /// The backend.
    pub backend: String,
    /// Whether the terrain memory planned the steps.
    pub memory: bool,
    /// How far a remembered obstacle stood from the true one when it was used, at most
    /// (m, along y; 0 without memory): the largest odometry drift over two consecutive
    /// steps — an obstacle leaves the view at most about two steps before it is passed.
    pub max_odometry_error_m: f64,
    /// The same for the heading (deg): a remembered obstacle d metres away stands
    /// d·sin(error) aside.
    pub max_heading_error_deg: f64,
    /// The measured legs over the walk, as the referee judged them.
    #[serde(skip)]
    pub trace: Vec<TracePoint>,
    /// The terrain memory at each double support (empty without memory).
    #[serde(skip)]
    pub map_snapshots: Vec<MapSnapshot>,
}

/// The terrain memory as it was when a step was planned.
#[derive(Debug, Clone)]
pub struct MapSnapshot {
    /// The step about to be planned (0-based).
    pub step: usize,
    /// The true pelvis's world y (m).
    pub pelvis_y_m: f64,
    /// Where the frame's view began (the nearest floor it saw), world y (m).
    pub view_starts_y_m: Option<f64>,
    /// The map's cell (m).
    pub cell_m: f64,
    /// Every cell held: world x, world y (true frame), terrain, age (s; 0: the frame's).
    pub cells: Vec<(f64, f64, perception::memory::Terrain, f64)>,
}

impl MapSnapshot {
    /// `map` as it is when step `index` is planned from `frame`, taken with the true
    /// pelvis at `pelvis_y_m`: every cell drawn in the true frame, where the map believes
    /// it is less the odometry's `drift` (along y in m, heading in rad).
    pub fn of(
        map: &perception::memory::TerrainMap,
        index: usize,
        frame: &perception::FootholdAnalysis,
        pelvis_y_m: f64,
        drift: (f64, f64),
    ) -> Self {
        // From where the map believes the pelvis is to where it is.
        let (sin, cos) = drift.1.sin_cos();
        let believed = pelvis_y_m + drift.0;
        Self {
            step: index,
            pelvis_y_m,
            view_starts_y_m: frame
                .floor_robot
                .iter()
                .map(|p| p.y + pelvis_y_m)
                .reduce(f64::min),
            cell_m: map.settings().cell_m,
            cells: map
                .cells()
                .into_iter()
                .map(|(x, y, t, age)| {
                    let dy = y - believed;
                    (cos * x + sin * dy, -sin * x + cos * dy + pelvis_y_m, t, age)
                })
                .collect(),
        }
    }
}

/// Why a walk cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WalkError {
    /// A foot starts inside a box.
    #[error(
        "the course starts the {side} foot (heel y = {heel_y_m:.3} m) inside the box at y = {box_y0_m:.3} m"
    )]
    StartInBox {
        /// Which foot.
        side: Side,
        /// Its heel.
        heel_y_m: f64,
        /// The box's near face.
        box_y0_m: f64,
    },
    /// The course's boxes do not make a profile.
    #[error("the course's boxes: {0}")]
    Course(#[from] planner_api::PlanError),
    /// The controller refuses the plant or its settings.
    #[error("joint controller: {0}")]
    Controller(#[from] controller::Error),
    /// The terrain memory's settings.
    #[error("terrain memory: {0}")]
    Memory(#[from] perception::PerceptionError),
}

impl WalkReport {
    /// The steps actually made (a stopped walk's last record has no landed heel).
    pub fn steps_made(&self) -> usize {
        self.steps.iter().filter(|s| s.heel_y_m.is_some()).count()
    }
}
