//! The commands of studies: a course walked, and the comparative study of backends.

use std::time::Instant;

use anyhow::{Context, bail};
use gait::MAX_LOOKAHEAD_STEPS;
use robot::config::Config;
use world::Scenario;

use super::args::{BenchArgs, WalkArgs};
use super::{load_config, say};
use crate::registry::Registry;

pub(super) fn bench(args: BenchArgs, registry: &Registry) -> anyhow::Result<()> {
    use world::study::{self, output};
    let mut config = load_config(args.config.as_deref(), registry)?;
    let scenarios = study::suite::load(&args.suite, args.seed)?;
    if study::suite::is_course_folder(&args.suite) {
        if args.no_memory {
            config.memory = config.memory.with(|s| s.enabled = false)?;
        }
        return bench_walks(&args, &config, registry, &scenarios);
    }
    anyhow::ensure!(
        !args.no_memory,
        "--no-memory plans a folder of courses' walks from single frames; {} is a scenario suite, \
         planned one frame per scene already",
        args.suite
    );
    let jobs = args.jobs.unwrap_or_else(all_cores);
    let started = Instant::now();
    let planners = |name: &str| planners(registry, &config, name);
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

pub(super) fn walk(args: WalkArgs, registry: &Registry) -> anyhow::Result<bool> {
    use world::walk::{self, WalkOptions, output};
    let mut config = load_config(args.config.as_deref(), registry)?;
    if let Some(b) = args.backend {
        config.planner.backend = b;
    }
    if args.no_memory {
        config.memory = config.memory.with(|s| s.enabled = false)?;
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

/// Worker threads when `--jobs` is not given.
fn all_cores() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

/// The study's planner of backend `name`, from `config`'s settings.
fn planners(
    registry: &Registry,
    config: &Config,
    name: &str,
) -> anyhow::Result<Box<dyn planner_api::SwingPlanner>> {
    Ok(registry.build_named(name, &config.planner)?)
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
    let jobs = args.jobs.unwrap_or_else(all_cores);
    let started = Instant::now();
    let planners = |name: &str| planners(registry, config, name);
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
