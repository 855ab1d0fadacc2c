//! The arguments of every subcommand.

use std::path::PathBuf;

use clap::Args;
use gait::{DEFAULT_LOOKAHEAD_STEPS, Policy};
use planner_api::kinematics::Side;

/// What every LCM process takes.
#[derive(Args)]
pub(super) struct ProcessArgs {
    /// Configuration file.
    #[arg(long)]
    pub(super) config: Option<PathBuf>,
    /// LCM URL (overrides the config and LCM_DEFAULT_URL).
    #[arg(long)]
    pub(super) url: Option<String>,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long, allow_hyphen_values = true)]
    pub(super) duration_s: Option<f64>,
}

/// The planner node's arguments.
#[derive(Args)]
pub(super) struct NodeArgs {
    /// Planner backend (overrides the config).
    #[arg(long)]
    pub(super) backend: Option<String>,
    #[command(flatten)]
    pub(super) process: ProcessArgs,
}

/// One frame: a cloud, a depth image or a rendered scenario.
#[derive(Args)]
pub(super) struct InputArgs {
    /// A .pcd or .ply cloud (camera frame of [perception] frame).
    #[arg(long, required_unless_present_any = ["scenario", "depth"], conflicts_with_all = ["scenario", "depth"])]
    pub(super) cloud: Option<PathBuf>,
    /// A 16-bit depth PNG (with --intrinsics).
    #[arg(long, requires = "intrinsics", conflicts_with = "scenario")]
    pub(super) depth: Option<PathBuf>,
    /// Intrinsics JSON of the depth image (Open3D layout or fx, fy, cx, cy; depth_scale m/unit).
    #[arg(long)]
    pub(super) intrinsics: Option<PathBuf>,
    /// A scenario TOML: rendered by the synthetic camera.
    #[arg(long)]
    pub(super) scenario: Option<PathBuf>,
}

#[derive(Args)]
pub(super) struct ProfileArgs {
    #[command(flatten)]
    pub(super) input: InputArgs,
    /// Timed runs (after one warm-up).
    #[arg(long, default_value_t = 200)]
    pub(super) runs: usize,
    /// Configuration file.
    #[arg(long)]
    pub(super) config: Option<PathBuf>,
    /// Planner backend (overrides the config).
    #[arg(long)]
    pub(super) backend: Option<String>,
    /// Print one JSON document.
    #[arg(long)]
    pub(super) json: bool,
}

#[derive(Args)]
pub(super) struct PidArgs {
    /// Start the simulated legs standing as this course's walker stands (its heels at
    /// ±`support_heel_y_m`, the hip at `[exo] hip_height_m`) instead of straight.
    #[arg(long)]
    pub(super) scenario: Option<PathBuf>,
    #[command(flatten)]
    pub(super) process: ProcessArgs,
}

#[derive(Args)]
pub(super) struct SimArgs {
    /// The course: a scenario TOML (its `[walk]` table optional).
    #[arg(long)]
    pub(super) scenario: PathBuf,
    /// Publish point clouds instead of depth images.
    #[arg(long)]
    pub(super) clouds: bool,
    /// Render the walker's legs in the camera's view.
    #[arg(long)]
    pub(super) legs: bool,
    /// Stop the walk when no step starts for this long (s).
    #[arg(long, default_value_t = 10.0)]
    pub(super) stall_s: f64,
    /// Print the outcome as one JSON document (as `walk --json`).
    #[arg(long)]
    pub(super) json: bool,
    /// Also write walk.svg, footsteps.svg and steps.csv here.
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
    #[command(flatten)]
    pub(super) process: ProcessArgs,
}

#[derive(Args)]
pub(super) struct CameraArgs {
    /// A scenario TOML, rendered once by the synthetic camera.
    #[arg(long, required_unless_present_any = ["cloud", "depth"], conflicts_with_all = ["cloud", "depth"])]
    pub(super) scenario: Option<PathBuf>,
    /// A .pcd or .ply cloud.
    #[arg(long, conflicts_with = "depth")]
    pub(super) cloud: Option<PathBuf>,
    /// A 16-bit depth PNG, published as depth images (with --intrinsics).
    #[arg(long, requires = "intrinsics")]
    pub(super) depth: Option<PathBuf>,
    /// Intrinsics JSON of the depth image.
    #[arg(long)]
    pub(super) intrinsics: Option<PathBuf>,
    /// Frames per second.
    #[arg(long, default_value_t = 30.0)]
    pub(super) rate_hz: f64,
    /// Also publish the scenario's walker as the gait state with every frame.
    #[arg(long, requires = "scenario")]
    pub(super) gait: bool,
    #[command(flatten)]
    pub(super) process: ProcessArgs,
}

#[derive(Args)]
pub(super) struct DemoArgs {
    /// Output folder for sagittal.svg and tracks.svg.
    #[arg(long, default_value = "exoplan-out")]
    pub(super) out: PathBuf,
    /// Configuration file (default: the built-in defaults).
    #[arg(long)]
    pub(super) config: Option<PathBuf>,
    /// Planner backend (overrides the config).
    #[arg(long)]
    pub(super) backend: Option<String>,
}

#[derive(Args)]
pub(super) struct PlanArgs {
    #[command(flatten)]
    pub(super) input: InputArgs,
    /// Configuration file.
    #[arg(long)]
    pub(super) config: Option<PathBuf>,
    /// Planner backend (overrides the config).
    #[arg(long)]
    pub(super) backend: Option<String>,
    /// The swing leg (default: the scenario's, else right).
    #[arg(long)]
    pub(super) swing: Option<Side>,
    /// The support heel's y in m (default: the scenario's, else 0.2).
    #[arg(long, allow_hyphen_values = true)]
    pub(super) support_heel_m: Option<f64>,
    /// Print one JSON document.
    #[arg(long)]
    pub(super) json: bool,
    /// Also write sagittal.svg and tracks.svg here.
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
}

#[derive(Args)]
pub(super) struct WalkArgs {
    /// The course: a scenario TOML (its `[walk]` table optional).
    #[arg(long)]
    pub(super) scenario: PathBuf,
    /// Configuration file.
    #[arg(long)]
    pub(super) config: Option<PathBuf>,
    /// Planner backend (overrides the config).
    #[arg(long)]
    pub(super) backend: Option<String>,
    /// How the next foothold is chosen.
    #[arg(long, value_enum, default_value_t = Policy::Lookahead)]
    pub(super) footsteps: Policy,
    /// Footholds per look-ahead sequence (K).
    #[arg(long, default_value_t = DEFAULT_LOOKAHEAD_STEPS)]
    pub(super) lookahead_steps: usize,
    /// Plan from the current frame alone (`[memory] enabled = false`).
    #[arg(long)]
    pub(super) no_memory: bool,
    /// Print one JSON document.
    #[arg(long)]
    pub(super) json: bool,
    /// Also write walk.svg, footsteps.svg, steps.csv (and memory.svg with the terrain
    /// memory) here.
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
}

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub(super) struct BenchArgs {
    /// `thesis`, `random:N`, `random-courses:N` (generated courses, walked) or a folder of
    /// scenario or course TOML files.
    #[arg(long, default_value = "thesis")]
    pub(super) suite: String,
    /// Comma-separated backends.
    #[arg(long, default_value = "random,qp", value_delimiter = ',')]
    pub(super) backends: Vec<String>,
    /// Seed of the random suite.
    #[arg(long, default_value_t = 1)]
    pub(super) seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(super) jobs: Option<usize>,
    /// Plans of each step by one planner, the solve and step times their median: the
    /// planner warm (1..=1000; scenario suites only: a folder of courses refuses more
    /// than one).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=1000))]
    pub(super) repeats: u16,
    /// Walk the courses planning every step from its frame alone (`[memory] enabled =
    /// false`; a folder of courses only).
    #[arg(long)]
    pub(super) no_memory: bool,
    /// The K-th of N deterministic shards of a suite of courses (course i, in the suite's
    /// order, in shard i mod N + 1); `bench merge` joins the shards' folders.
    #[arg(long, default_value = "1/1")]
    pub(super) shard: world::study::shard::Shard,
    /// Keep the walks of the same study already in --out (finished, or interrupted in
    /// walks.partial.csv) and walk only the rest (a suite of courses only).
    #[arg(long)]
    pub(super) resume: bool,
    /// Output folder.
    #[arg(long, default_value = "exoplan-bench")]
    pub(super) out: PathBuf,
    /// Configuration file.
    #[arg(long)]
    pub(super) config: Option<PathBuf>,
    #[command(subcommand)]
    pub(super) action: Option<BenchAction>,
}

/// What `bench` does besides running a study.
#[derive(clap::Subcommand)]
pub(super) enum BenchAction {
    /// Join the folders of a walk study's shards into the study one run writes:
    /// walks.csv, walks.md and finished.svg.
    Merge(MergeArgs),
}

#[derive(Args)]
pub(super) struct MergeArgs {
    /// The shards' output folders, every shard of the study once.
    #[arg(required = true)]
    pub(super) dirs: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "exoplan-bench")]
    pub(super) out: PathBuf,
}

#[derive(Args)]
pub(super) struct SceneArgs {
    /// The scenario TOML.
    #[arg(long)]
    pub(super) scenario: PathBuf,
    /// The PCD file to write.
    #[arg(long)]
    pub(super) out: PathBuf,
    /// Also write the ground truth as JSON.
    #[arg(long)]
    pub(super) truth: Option<PathBuf>,
    /// Override the scenario's noise seed.
    #[arg(long)]
    pub(super) seed: Option<u64>,
}

#[derive(Args)]
pub(super) struct ConfigArgs {
    #[command(flatten)]
    pub(super) action: ConfigAction,
    /// With --print-default: the configuration reference as Markdown
    /// (`docs/reference/configuration.md`).
    #[arg(long, requires = "print_default")]
    pub(super) markdown: bool,
}

/// What `config` does: one of the two.
#[derive(Args)]
#[group(required = true, multiple = false)]
pub(super) struct ConfigAction {
    /// Print the full default configuration, every key commented.
    #[arg(long)]
    pub(super) print_default: bool,
    /// Check FILE: parse it and validate every value.
    #[arg(long, value_name = "FILE")]
    pub(super) check: Option<PathBuf>,
}

/// `courses`: what it does.
#[derive(clap::Subcommand)]
pub(super) enum CoursesAction {
    /// Write random courses finishable by construction under the configured exoskeleton,
    /// each with its certificate, and a share of impassable ones labelled so.
    Generate(GenerateArgs),
}

#[derive(Args)]
pub(super) struct CoursesArgs {
    #[command(subcommand)]
    pub(super) action: CoursesAction,
}

#[derive(Args)]
pub(super) struct GenerateArgs {
    /// How many courses.
    #[arg(long, default_value_t = 100)]
    pub(super) count: usize,
    /// Seed of the courses.
    #[arg(long, default_value_t = 1)]
    pub(super) seed: u64,
    /// The camera's pitch below the horizontal (deg).
    #[arg(long, default_value_t = 60.0)]
    pub(super) pitch_deg: f64,
    /// Obstacle kinds, comma-separated.
    #[arg(long, default_value = "boxes,cables", value_delimiter = ',')]
    pub(super) kinds: Vec<ObstacleKind>,
    /// Share of impassable courses (a wall above the blocking height across both tracks).
    #[arg(long, default_value_t = 0.1)]
    pub(super) impassable_share: f64,
    /// No obstacle nearer the start than this (m): a run-up in which the first steps are seen.
    #[arg(long, default_value_t = 0.0)]
    pub(super) run_up_m: f64,
    /// Configuration file (its [exo] is the exoskeleton the courses are built for).
    #[arg(long)]
    pub(super) config: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub(super) out: PathBuf,
}

/// An obstacle kind of generated courses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum ObstacleKind {
    /// Boxes on one track, 1 cm above perception's obstacle height to 16 cm tall.
    Boxes,
    /// Cables across both tracks, 1–3 cm above perception's obstacle height.
    Cables,
}
