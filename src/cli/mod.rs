//! The `exoplan` command line, as a library: [`main`] runs the whole CLI with a given
//! [`Registry`], so a lab's own binary with its backend added is a few lines (see
//! `examples/custom_backend/`). `anyhow` is confined to this edge. The arguments are in
//! their own module; the commands on files, of studies and of the LCM processes each in
//! theirs.

mod args;
mod files;
mod processes;
mod study;

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use clap::{CommandFactory, Parser, Subcommand};
use robot::config::Config;

use crate::registry::Registry;
use args::{
    BenchArgs, CameraArgs, ConfigArgs, CoursesArgs, DemoArgs, NodeArgs, PidArgs, PlanArgs, ProfileArgs,
    SceneArgs, SimArgs, WalkArgs,
};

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
    /// Plan one step from a cloud, a depth image or a scenario.
    Plan(PlanArgs),
    /// Render a scenario to a PCD file with its ground truth.
    Scene(SceneArgs),
    /// Walk a course, step after step, in simulated time.
    Walk(WalkArgs),
    /// The node's work on one frame, repeated warm: each stage's median and p95.
    Profile(ProfileArgs),
    /// The comparative study of trajectory generators.
    Bench(BenchArgs),
    /// Random courses finishable by construction, with their certificates.
    Courses(CoursesArgs),
    /// Print the documented default configuration, or check a configuration file.
    Config(ConfigArgs),
    /// The planner process: clouds and gait state in, footholds, plans and joint trajectories out (LCM).
    Node(NodeArgs),
    /// The joint PID controller process on simulated joints (LCM).
    Pid(PidArgs),
    /// The simulated world of a closed-loop walk: joint status in, camera frames and the referee's status out (LCM).
    Sim(SimArgs),
    /// Publish a scenario render, a cloud file or a depth image as a depth camera would (LCM).
    Camera(CameraArgs),
}

/// The command line's definition: every subcommand, flag and help text (the reference in
/// `docs/reference/cli.md` is generated from it).
pub fn command() -> clap::Command {
    Cli::command()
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

fn run(cli: Cli, registry: &Registry) -> anyhow::Result<()> {
    let finished = |ok: bool| if ok { Ok(()) } else { Err(Unfinished.into()) };
    match cli.command {
        Command::Walk(a) => finished(study::walk(a, registry)?),
        Command::Sim(a) => finished(processes::sim(a, registry)?),
        Command::Bench(a) => study::bench(a, registry),
        Command::Courses(a) => study::courses(a, registry),
        Command::Profile(a) => files::profile(a, registry),
        Command::Demo(a) => files::demo(a, registry),
        Command::Plan(a) => files::plan(a, registry),
        Command::Scene(a) => files::scene(a),
        Command::Config(a) => files::config(a, registry),
        Command::Node(a) => processes::node(a, registry),
        Command::Pid(a) => processes::pid(a, registry),
        Command::Camera(a) => processes::camera(a, registry),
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
