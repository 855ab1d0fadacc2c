//! The `exoplan` command line, as a library: [`main`] runs the whole CLI with a given
//! [`Registry`], so a lab's own binary with its backend added is a few lines (see
//! `examples/custom_backend/`). `anyhow` is confined to this edge.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Parser, Subcommand};
use gait::pipeline::{self, GaitState};
use gait::{DEFAULT_LOOKAHEAD_STEPS, MAX_LOOKAHEAD_STEPS, Policy};
use perception::io::load_cloud;
use planner_api::kinematics::{self, Side};
use robot::config::Config;
use world::{Scenario, plots};

use crate::registry::Registry;
use crate::report;

/// The gait state of `plan` on a cloud, before `--swing` and `--support-heel-m`.
const DEFAULT_GAIT: GaitState = GaitState {
    swing: kinematics::DEFAULT_SWING,
    support_heel_y_m: kinematics::DEFAULT_SUPPORT_HEEL_Y_M,
    goal_y_m: None,
};

/// The embedded default scenario: thesis experiment (a).
const DEFAULT_SCENARIO: &str = include_str!("../scenarios/thesis-a.toml");

#[derive(Parser)]
#[command(
    name = "exoplan",
    version,
    about = "Vision-based collision-free swing planning for a lower-limb exoskeleton"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The embedded default: thesis experiment (a) rendered, planned, reported and drawn.
    Demo(DemoArgs),
    /// Plan one step from a cloud or a scenario.
    Plan(PlanArgs),
    /// Render a scenario to a PCD file with its ground truth.
    Scene(SceneArgs),
    /// Walk a course, step after step, in simulated time.
    Walk(WalkArgs),
    /// The node's work on one frame, repeated warm: each stage's median and p95.
    Profile(ProfileArgs),
    /// The comparative study of trajectory generators.
    Bench(BenchArgs),
    /// Print the documented default configuration, or check a configuration file.
    Config(ConfigArgs),
    /// The planner process: clouds and gait state in, footholds, plans and joint trajectories out (LCM).
    Node(ProcessArgs),
    /// The joint PID controller process on simulated joints (LCM).
    Pid(PidArgs),
    /// The simulated world of a closed-loop walk: joint status in, camera frames and the referee's status out (LCM).
    Sim(SimArgs),
    /// Publish a scenario render, a cloud file or a depth image as a depth camera would (LCM).
    Camera(CameraArgs),
}

#[derive(Args)]
struct ProcessArgs {
    /// Configuration file.
    #[arg(long)]
    config: Option<PathBuf>,
    /// LCM URL (overrides the config and LCM_DEFAULT_URL).
    #[arg(long)]
    url: Option<String>,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long, allow_hyphen_values = true)]
    duration_s: Option<f64>,
    /// Planner backend (node only; overrides the config).
    #[arg(long)]
    backend: Option<String>,
}

/// One frame: a cloud, a depth image or a rendered scenario.
#[derive(Args)]
struct InputArgs {
    /// A .pcd or .ply cloud (camera frame of [perception] frame).
    #[arg(long, required_unless_present_any = ["scenario", "depth"], conflicts_with_all = ["scenario", "depth"])]
    cloud: Option<PathBuf>,
    /// A 16-bit depth PNG (with --intrinsics).
    #[arg(long, requires = "intrinsics", conflicts_with = "scenario")]
    depth: Option<PathBuf>,
    /// Intrinsics JSON of the depth image (Open3D layout or fx, fy, cx, cy; depth_scale m/unit).
    #[arg(long)]
    intrinsics: Option<PathBuf>,
    /// A scenario TOML: rendered by the synthetic camera.
    #[arg(long)]
    scenario: Option<PathBuf>,
}

#[derive(Args)]
struct ProfileArgs {
    #[command(flatten)]
    input: InputArgs,
    /// Timed runs (after one warm-up).
    #[arg(long, default_value_t = 200)]
    runs: usize,
    /// Configuration file.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Planner backend (overrides the config).
    #[arg(long)]
    backend: Option<String>,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct PidArgs {
    /// Start the simulated legs standing as this course's walker stands (its heels at
    /// ±`support_heel_y_m`, the hip at `[exo] hip_height_m`) instead of straight.
    #[arg(long)]
    scenario: Option<PathBuf>,
    #[command(flatten)]
    process: ProcessArgs,
}

#[derive(Args)]
struct SimArgs {
    /// The course: a scenario TOML (its `[walk]` table optional).
    #[arg(long)]
    scenario: PathBuf,
    /// Publish point clouds instead of depth images.
    #[arg(long)]
    clouds: bool,
    /// Render the walker's legs in the camera's view.
    #[arg(long)]
    legs: bool,
    /// Stop the walk when no step starts for this long (s).
    #[arg(long, default_value_t = 10.0)]
    stall_s: f64,
    /// Print the outcome as one JSON document (as `walk --json`).
    #[arg(long)]
    json: bool,
    /// Also write walk.svg, footsteps.svg and steps.csv here.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    process: ProcessArgs,
}

#[derive(Args)]
struct CameraArgs {
    /// A scenario TOML, rendered once by the synthetic camera.
    #[arg(long, required_unless_present_any = ["cloud", "depth"], conflicts_with_all = ["cloud", "depth"])]
    scenario: Option<PathBuf>,
    /// A .pcd or .ply cloud.
    #[arg(long, conflicts_with = "depth")]
    cloud: Option<PathBuf>,
    /// A 16-bit depth PNG, published as depth images (with --intrinsics).
    #[arg(long, requires = "intrinsics")]
    depth: Option<PathBuf>,
    /// Intrinsics JSON of the depth image.
    #[arg(long)]
    intrinsics: Option<PathBuf>,
    /// Frames per second.
    #[arg(long, default_value_t = 30.0)]
    rate_hz: f64,
    /// Also publish the scenario's walker as the gait state with every frame.
    #[arg(long, requires = "scenario")]
    gait: bool,
    #[command(flatten)]
    process: ProcessArgs,
}

fn open_lcm(config: &Config, url: Option<&str>) -> anyhow::Result<lcm_transport::Lcm> {
    let url = url.map_or_else(|| config.lcm_url(), str::to_owned);
    lcm_transport::Lcm::new(&url).with_context(|| format!("opening LCM at {url}"))
}

fn duration(s: Option<f64>) -> anyhow::Result<Option<std::time::Duration>> {
    s.map(|s| {
        std::time::Duration::try_from_secs_f64(s)
            .map_err(|_| anyhow::anyhow!("--duration-s {s} is not a duration"))
    })
    .transpose()
}

fn node(args: ProcessArgs, registry: &Registry) -> anyhow::Result<()> {
    let mut config = load_config(args.config.as_deref(), registry)?;
    if let Some(b) = args.backend {
        config.planner.backend = b;
    }
    let planner = registry.build(&config.planner)?;
    let url = args.url.clone().unwrap_or_else(|| config.lcm_url());
    let lcm = lcm_transport::Lcm::with_recv_buffer(&url, Some(robot::node::RECV_BUF_BYTES))
        .with_context(|| format!("opening LCM at {url}"))?;
    robot::node::run(&config, &lcm, planner.as_ref(), duration(args.duration_s)?)
}

fn pid(args: PidArgs, registry: &Registry) -> anyhow::Result<()> {
    let config = load_config(args.process.config.as_deref(), registry)?;
    let q0 = match &args.scenario {
        Some(path) => {
            let w = Scenario::load(path)?.walker;
            gait::legs::standing_angles(&config.exo, gait::legs::start_heels(w.swing, w.support_heel_y_m))
                .with_context(|| format!("standing as {}", path.display()))?
        }
        None => [0.0; 6],
    };
    let lcm = open_lcm(&config, args.process.url.as_deref())?;
    let mut legs = controller::SimulatedLegs::new(q0, config.pid.max_torque_nm);
    robot::pid::run(&config, &lcm, &mut legs, duration(args.process.duration_s)?)
}

fn sim(args: SimArgs, registry: &Registry) -> anyhow::Result<bool> {
    let config = load_config(args.process.config.as_deref(), registry)?;
    let scenario = Scenario::load(&args.scenario)?;
    let options = world::sim::SimOptions {
        clouds: args.clouds,
        stall_s: args.stall_s,
        legs: args.legs,
    };
    options.validate()?;
    let lcm = open_lcm(&config, args.process.url.as_deref())?;
    let report = world::sim::run(
        &scenario,
        &config,
        &lcm,
        options,
        duration(args.process.duration_s)?,
    )
    .with_context(|| format!("simulating {}", args.scenario.display()))?;
    if args.json {
        say(&format!("{}\n", serde_json::to_string_pretty(&report)?))?;
    } else {
        for (i, s) in report.steps.iter().enumerate() {
            eprintln!("{}", world::walk::output::step_line(i, s));
        }
        say(&world::walk::output::table(&report))?;
    }
    if let Some(dir) = &args.out {
        world::walk::output::write(&report, &scenario, &config.exo, dir)?;
        eprintln!("wrote walk.svg, footsteps.svg and steps.csv to {}", dir.display());
    }
    Ok(report.outcome.exit_success(report.collisions))
}

fn camera(args: CameraArgs, registry: &Registry) -> anyhow::Result<()> {
    use robot::camera::Frame;
    let config = load_config(args.process.config.as_deref(), registry)?;
    let frames = if let Some(path) = &args.scenario {
        let s = Scenario::load(path)?;
        robot::camera::Frames {
            frame: Frame::cloud(&s.render().cloud, "camera_optical"),
            gait: args.gait.then_some(GaitState::from(&s.walker)),
        }
    } else if let Some(path) = &args.cloud {
        robot::camera::Frames {
            frame: Frame::cloud(&load_cloud(path)?, "camera"),
            gait: None,
        }
    } else if let (Some(path), Some(k)) = (&args.depth, &args.intrinsics) {
        let k = perception::io::DepthIntrinsics::load(k)?;
        let image = perception::io::read_depth_png(path)?;
        robot::camera::Frames {
            frame: Frame::depth(&image, &k, "camera_optical").with_context(|| path.display().to_string())?,
            gait: None,
        }
    } else {
        bail!("give --scenario, --cloud, or --depth with --intrinsics");
    };
    let lcm = open_lcm(&config, args.process.url.as_deref())?;
    robot::camera::run(
        &config,
        &lcm,
        frames,
        args.rate_hz,
        duration(args.process.duration_s)?,
    )
}

#[derive(Args)]
struct DemoArgs {
    /// Output folder for sagittal.svg and tracks.svg.
    #[arg(long, default_value = "exoplan-out")]
    out: PathBuf,
    /// Configuration file (default: the built-in defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Planner backend (overrides the config).
    #[arg(long)]
    backend: Option<String>,
}

#[derive(Args)]
struct PlanArgs {
    #[command(flatten)]
    input: InputArgs,
    /// Configuration file.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Planner backend (overrides the config).
    #[arg(long)]
    backend: Option<String>,
    /// The swing leg (default: the scenario's, else right).
    #[arg(long)]
    swing: Option<Side>,
    /// The support heel's y in m (default: the scenario's, else 0.2).
    #[arg(long, allow_hyphen_values = true)]
    support_heel_m: Option<f64>,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
    /// Also write sagittal.svg and tracks.svg here.
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct WalkArgs {
    /// The course: a scenario TOML (its `[walk]` table optional).
    #[arg(long)]
    scenario: PathBuf,
    /// Configuration file.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Planner backend (overrides the config).
    #[arg(long)]
    backend: Option<String>,
    /// How the next foothold is chosen.
    #[arg(long, value_enum, default_value_t = Policy::Lookahead)]
    footsteps: Policy,
    /// Footholds per look-ahead sequence (K).
    #[arg(long, default_value_t = DEFAULT_LOOKAHEAD_STEPS)]
    lookahead_steps: usize,
    /// Plan from the current frame alone (`[memory] enabled = false`).
    #[arg(long)]
    no_memory: bool,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
    /// Also write walk.svg, footsteps.svg, steps.csv (and memory.svg with the terrain
    /// memory) here.
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct BenchArgs {
    /// `thesis`, `random:N` or a folder of scenario TOML files.
    #[arg(long, default_value = "thesis")]
    suite: String,
    /// Comma-separated backends.
    #[arg(long, default_value = "random,qp", value_delimiter = ',')]
    backends: Vec<String>,
    /// Seed of the random suite.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Plans of each step by one planner, the solve and step times their median: the
    /// planner warm (1..=1000; scenario suites only: a folder of courses refuses more
    /// than one).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=1000))]
    repeats: u16,
    /// Output folder.
    #[arg(long, default_value = "exoplan-bench")]
    out: PathBuf,
    /// Configuration file.
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Args)]
struct SceneArgs {
    /// The scenario TOML.
    #[arg(long)]
    scenario: PathBuf,
    /// The PCD file to write.
    #[arg(long)]
    out: PathBuf,
    /// Also write the ground truth as JSON.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Override the scenario's noise seed.
    #[arg(long)]
    seed: Option<u64>,
}

#[derive(Args)]
#[group(required = true, multiple = false)]
struct ConfigArgs {
    /// Print the full default configuration, every key commented.
    #[arg(long)]
    print_default: bool,
    /// Check FILE: parse it and validate every value.
    #[arg(long, value_name = "FILE")]
    check: Option<PathBuf>,
}

/// Writes `text` to stdout; a reader that went away (`exoplan ... | head`) ends the
/// output quietly instead of failing the command.
fn say(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e).context("writing to stdout"),
        _ => Ok(()),
    }
}

/// The configuration file (or the defaults), its `[planner]` checked against `registry`.
fn load_config(path: Option<&Path>, registry: &Registry) -> anyhow::Result<Config> {
    let Some(path) = path else {
        return Ok(Config::default());
    };
    let config = Config::load(path)?;
    registry
        .check(&config.planner)
        .with_context(|| format!("{}: invalid value", path.display()))?;
    Ok(config)
}

fn demo(args: DemoArgs, registry: &Registry) -> anyhow::Result<()> {
    let mut config = load_config(args.config.as_deref(), registry)?;
    if let Some(b) = args.backend {
        config.planner.backend = b;
    }
    let scenario = Scenario::from_toml(DEFAULT_SCENARIO, "embedded thesis-a scenario")?;
    let render = scenario.render();
    let planner = registry.build(&config.planner)?;
    let gait = GaitState::from(&scenario.walker);
    let out = pipeline::run(&render.cloud, &gait, config.pipeline(), planner.as_ref())?;
    say(&format!(
        "exoplan demo: thesis experiment (a), {} points from the synthetic D455, backend {}\n\n",
        render.cloud.len(),
        planner.name()
    ))?;
    say(&report::table(&out, planner.name(), &render.boxes))?;
    write_plots(&out, &config, &args.out)?;
    Ok(())
}

fn write_plots(out: &pipeline::PipelineOutput, config: &Config, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (s, t) = (dir.join("sagittal.svg"), dir.join("tracks.svg"));
    plots::sagittal(out, &s)?;
    plots::tracks(
        out,
        config.exo.foot_length_m,
        config.exo.foot_width_m,
        config.exo.feet_gap_m,
        &t,
    )?;
    eprintln!("wrote {} and {}", s.display(), t.display());
    Ok(())
}

fn plan(args: PlanArgs, registry: &Registry) -> anyhow::Result<()> {
    let mut config = load_config(args.config.as_deref(), registry)?;
    if let Some(b) = args.backend {
        config.planner.backend = b;
    }
    let planner = registry.build(&config.planner)?;
    let t = Instant::now();
    let (cloud, mut gait, truth) = load_input(&args.input)?;
    let load_s = t.elapsed().as_secs_f64();
    if let Some(side) = args.swing {
        gait.swing = side;
    }
    if let Some(y) = args.support_heel_m {
        gait.support_heel_y_m = y;
    }
    let out = pipeline::run(&cloud, &gait, config.pipeline(), planner.as_ref())?;
    if args.json {
        say(&format!(
            "{}\n",
            serde_json::to_string_pretty(&report::json(&out, planner.name(), load_s))?
        ))?;
    } else {
        say(&report::table(&out, planner.name(), &truth))?;
    }
    if let Some(dir) = &args.out {
        write_plots(&out, &config, dir)?;
    }
    Ok(())
}

/// A cloud, a depth image or a rendered scenario, with the gait it comes with (the
/// scenario's walker, else the defaults) and the scenario's true boxes.
fn load_input(
    input: &InputArgs,
) -> anyhow::Result<(perception::PointCloud, GaitState, Vec<world::synth::BoxTruth>)> {
    if let Some(path) = &input.cloud {
        Ok((load_cloud(path)?, DEFAULT_GAIT, Vec::new()))
    } else if let (Some(path), Some(k)) = (&input.depth, &input.intrinsics) {
        let k = perception::io::DepthIntrinsics::load(k)?;
        Ok((
            perception::io::load_depth_png(path, &k)?,
            DEFAULT_GAIT,
            Vec::new(),
        ))
    } else if let Some(path) = &input.scenario {
        let s = Scenario::load(path)?;
        let r = s.render();
        Ok((r.cloud, GaitState::from(&s.walker), r.boxes))
    } else {
        bail!("give --cloud, --depth with --intrinsics, or --scenario");
    }
}

fn profile(args: ProfileArgs, registry: &Registry) -> anyhow::Result<()> {
    let mut config = load_config(args.config.as_deref(), registry)?;
    if let Some(b) = args.backend {
        config.planner.backend = b;
    }
    let planner = registry.build(&config.planner)?;
    let (cloud, gait, _) = load_input(&args.input)?;
    let p = crate::profile::run(&cloud, &gait, &config, planner.as_ref(), args.runs)?;
    if args.json {
        say(&format!("{}\n", serde_json::to_string_pretty(&p)?))?;
    } else {
        say(&crate::profile::table(&p))?;
    }
    Ok(())
}

fn scene(args: SceneArgs) -> anyhow::Result<()> {
    let mut s = Scenario::load(&args.scenario)?;
    if let Some(seed) = args.seed {
        s.camera.seed = seed;
    }
    let r = s.render();
    perception::io::write_pcd(&args.out, &r.cloud)
        .with_context(|| format!("writing {}", args.out.display()))?;
    if let Some(path) = &args.truth {
        let truth = serde_json::json!({
            "frame": "camera optical (x right, y down, z forward), metres",
            "floor_normal_camera": r.floor_optical.0,
            "floor_offset_m": r.floor_optical.1,
            "boxes_robot_frame": r.boxes,
            "points": r.cloud.len(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&truth)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    eprintln!("wrote {} ({} points)", args.out.display(), r.cloud.len());
    Ok(())
}

fn bench(args: BenchArgs, registry: &Registry) -> anyhow::Result<()> {
    use world::study::{self, output};
    let config = load_config(args.config.as_deref(), registry)?;
    let scenarios = study::suite::load(&args.suite, args.seed)?;
    if study::suite::is_course_folder(&args.suite) {
        return bench_walks(&args, &config, registry, &scenarios);
    }
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let started = Instant::now();
    let planners = |name: &str| -> anyhow::Result<Box<dyn planner_api::SwingPlanner>> {
        Ok(registry.build_named(name, &config.planner)?)
    };
    let rows = study::run(
        &scenarios,
        &config,
        &planners,
        &args.backends,
        jobs,
        usize::from(args.repeats),
        scenarios.len() > 20,
    )?;
    let elapsed = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let header = format!(
        "`exoplan bench --suite {} --backends {} --seed {} --jobs {jobs} --repeats {}`: {} scenarios in {elapsed:.1} s.",
        args.suite,
        args.backends.join(","),
        args.seed,
        args.repeats,
        scenarios.len()
    );
    let summary = output::summary(&rows, &args.backends, &header);
    std::fs::write(args.out.join("results.csv"), output::csv(&rows))?;
    std::fs::write(args.out.join("summary.md"), &summary)?;
    output::ecdf(
        &rows,
        &args.backends,
        |r| r.peak_m.map(|p| p * 100.0),
        "peak height (cm)",
        "Peak height per backend (ECDF)",
        &args.out.join("peak_height.svg"),
    )?;
    output::ecdf(
        &rows,
        &args.backends,
        |r| r.solve_time_s.map(|t| t * 1e3),
        "solve time (ms)",
        "Solve time per backend (ECDF)",
        &args.out.join("solve_time.svg"),
    )?;
    let most = output::most_different(&rows, &args.backends, &args.out.join("most_different.svg"))?;
    say(&summary)?;
    if let Some(name) = most {
        say(&format!(
            "\nLargest peak difference: {name} (most_different.svg)\n"
        ))?;
    }
    eprintln!(
        "wrote results.csv, summary.md and plots to {}",
        args.out.display()
    );
    Ok(())
}

fn walk(args: WalkArgs, registry: &Registry) -> anyhow::Result<bool> {
    use world::walk::{self, WalkOptions, output};
    let mut config = load_config(args.config.as_deref(), registry)?;
    if let Some(b) = args.backend {
        config.planner.backend = b;
    }
    if args.no_memory {
        config.memory.enabled = false;
    }
    let planner = registry.build(&config.planner)?;
    let scenario = Scenario::load(&args.scenario)?;
    let max = MAX_LOOKAHEAD_STEPS;
    if !(1..=max).contains(&args.lookahead_steps) {
        bail!("--lookahead-steps {} is outside [1, {max}]", args.lookahead_steps);
    }
    let options = WalkOptions {
        policy: args.footsteps,
        lookahead_steps: args.lookahead_steps,
    };
    let report = walk::run(&scenario, &config, planner.as_ref(), options)
        .with_context(|| format!("walking {}", args.scenario.display()))?;
    if args.json {
        say(&format!("{}\n", serde_json::to_string_pretty(&report)?))?;
    } else {
        for (i, s) in report.steps.iter().enumerate() {
            eprintln!("{}", output::step_line(i, s));
        }
        say(&output::table(&report))?;
    }
    if let Some(dir) = &args.out {
        output::write(&report, &scenario, &config.exo, dir)?;
        let memory = if report.map_snapshots.is_empty() {
            ""
        } else {
            ", memory.svg"
        };
        eprintln!(
            "wrote walk.svg, footsteps.svg{memory} and steps.csv to {}",
            dir.display()
        );
    }
    Ok(report.outcome.exit_success(report.collisions))
}

/// `bench` on a folder of courses: walks.
fn bench_walks(
    args: &BenchArgs,
    config: &Config,
    registry: &Registry,
    courses: &[(String, Scenario)],
) -> anyhow::Result<()> {
    use world::study::walks;
    // A course is walked once per backend: repeating it would only walk it again.
    anyhow::ensure!(
        args.repeats == 1,
        "--repeats {} times the plans of a scenario suite; {} is a folder of courses, each walked once per \
         backend (drop --repeats, or point --suite at scenarios)",
        args.repeats,
        args.suite
    );
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let started = Instant::now();
    let planners = |name: &str| -> anyhow::Result<Box<dyn planner_api::SwingPlanner>> {
        Ok(registry.build_named(name, &config.planner)?)
    };
    let rows = walks::run(courses, config, &planners, &args.backends, jobs)?;
    let header = format!(
        "`exoplan bench --suite {} --backends {} --jobs {jobs}`: {} courses, {} walks in {:.1} s.",
        args.suite,
        args.backends.join(","),
        courses.len(),
        rows.len(),
        started.elapsed().as_secs_f64()
    );
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let summary = walks::summary(&rows, &args.backends, &header);
    std::fs::write(args.out.join("walks.csv"), walks::csv(&rows))?;
    std::fs::write(args.out.join("walks.md"), &summary)?;
    say(&summary)?;
    eprintln!("wrote walks.csv and walks.md to {}", args.out.display());
    Ok(())
}

fn run(cli: Cli, registry: &Registry) -> anyhow::Result<()> {
    match cli.command {
        Command::Walk(a) => {
            if walk(a, registry)? {
                Ok(())
            } else {
                Err(Unfinished.into())
            }
        }
        Command::Sim(a) => {
            if sim(a, registry)? {
                Ok(())
            } else {
                Err(Unfinished.into())
            }
        }
        Command::Bench(a) => bench(a, registry),
        Command::Profile(a) => profile(a, registry),
        Command::Demo(a) => demo(a, registry),
        Command::Plan(a) => plan(a, registry),
        Command::Scene(a) => scene(a),
        Command::Node(a) => node(a, registry),
        Command::Pid(a) => pid(a, registry),
        Command::Camera(a) => camera(a, registry),
        Command::Config(args) => {
            if args.print_default {
                say(&registry.default_toml())?;
            } else if let Some(path) = args.check {
                load_config(Some(&path), registry)
                    .with_context(|| format!("config check failed for {}", path.display()))?;
                say(&format!("{}: ok\n", path.display()))?;
            }
            Ok(())
        }
    }
}

/// A walk that did not finish, or collided: its report is printed, the exit is non-zero.
#[derive(Debug)]
struct Unfinished;

impl std::fmt::Display for Unfinished {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the walk did not finish without collision")
    }
}

impl std::error::Error for Unfinished {}

/// Runs the `exoplan` command line (arguments from the process) with the backends of
/// `registry`; prints the error chain and fails on error.
pub fn main(registry: &Registry) -> ExitCode {
    match run(Cli::parse(), registry) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
