//! The commands of studies: a course walked, and the comparative study of backends.

use std::time::Instant;

use anyhow::{Context, bail};
use gait::MAX_LOOKAHEAD_STEPS;
use robot::config::Config;
use world::Scenario;

use super::args::{BenchAction, BenchArgs, CoursesAction, CoursesArgs, MergeArgs, ObstacleKind, WalkArgs};
use super::{load_config, say};
use crate::registry::Registry;

pub(super) fn bench(args: BenchArgs, registry: &Registry) -> anyhow::Result<()> {
    use world::study::{self, output};
    if let Some(BenchAction::Merge(merge)) = &args.action {
        return bench_merge(merge);
    }
    let mut config = load_config(args.config.as_deref(), registry)?;
    let scenarios = study::suite::load(&args.suite, args.seed, &config)?;
    if study::suite::is_course_suite(&args.suite) {
        if args.no_memory {
            config.memory = config.memory.with(|s| s.enabled = false)?;
        }
        return bench_walks(&args, &config, registry, &scenarios);
    }
    anyhow::ensure!(
        args.shard.is_all() && !args.resume,
        "--shard and --resume split and resume walk studies; {} is a scenario suite, which runs in one go",
        args.suite
    );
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
        ..config.gait.footstep_options(&config.memory)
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

/// `bench` on a folder of courses: walks, each row on disk as its walk ends.
fn bench_walks(
    args: &BenchArgs,
    config: &Config,
    registry: &Registry,
    courses: &[(String, Scenario)],
) -> anyhow::Result<()> {
    use world::study::folder::{Identity, Running};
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
    let mut seen = std::collections::BTreeSet::new();
    if let Some(twice) = args.backends.iter().find(|b| !seen.insert(b.as_str())) {
        bail!("--backends names {twice} twice: each backend walks every course once");
    }
    let list = walks::jobs(courses, &args.backends, args.shard);
    anyhow::ensure!(
        !list.is_empty(),
        "--shard {} holds no course: {} has {} courses",
        args.shard,
        args.suite,
        courses.len()
    );
    let identity = Identity {
        version: env!("CARGO_PKG_VERSION").to_owned(),
        suite: args.suite.clone(),
        seed: args.seed,
        courses: courses.iter().map(|(name, _)| name.clone()).collect(),
        backends: args.backends.clone(),
        shard: args.shard,
        config: config.clone(),
    };
    let running = Running::start(&args.out, &identity, &list, args.resume)?;
    let done = running.done();
    if !done.is_empty() {
        eprintln!(
            "resuming: {} of {} walks already in {}",
            done.len(),
            list.len(),
            args.out.display()
        );
    }
    let new = walks::run(&list, &done, config, &planners, jobs, true, &|row| {
        running.append(row)
    })?;
    let walked = new.len();
    let rows = running.finish(new)?;
    let shard = if args.shard.is_all() {
        String::new()
    } else {
        format!(" --shard {}", args.shard)
    };
    let header = format!(
        "`exoplan bench --suite {} --backends {}{shard} --jobs {jobs}`: {} walks of {} courses, {walked} walked in {:.1} s.",
        args.suite,
        args.backends.join(","),
        rows.len(),
        list.len() / (2 * args.backends.len()).max(1),
        started.elapsed().as_secs_f64()
    );
    write_walk_summary(&args.out, &rows, &args.backends, &header)
}

/// `bench merge`: the shards' folders as one study.
pub(super) fn bench_merge(args: &MergeArgs) -> anyhow::Result<()> {
    use world::study::folder;
    let (identity, rows) = folder::merge(&args.dirs)?;
    let rows = folder::write(&args.out, &identity, &rows)?;
    let header = format!(
        "`exoplan bench --suite {} --backends {}`: {} walks, merged from {} shards.",
        identity.suite,
        identity.backends.join(","),
        rows.len(),
        args.dirs.len()
    );
    write_walk_summary(&args.out, &rows, &identity.backends, &header)
}

/// `walks.md` and `finished.svg` of a walk study whose `walks.csv` is written.
fn write_walk_summary(
    out: &std::path::Path,
    rows: &[world::study::walks::WalkRow],
    backends: &[String],
    header: &str,
) -> anyhow::Result<()> {
    use world::study::walks_summary;
    let summary = walks_summary::summary(rows, backends, header);
    std::fs::write(out.join("walks.md"), &summary)?;
    walks_summary::plot_finished(rows, backends, &out.join("finished.svg"))?;
    say(&summary)?;
    eprintln!(
        "wrote study.toml, walks.csv, walks.md and finished.svg to {}",
        out.display()
    );
    Ok(())
}

/// `courses generate`.
pub(super) fn courses(args: CoursesArgs, registry: &Registry) -> anyhow::Result<()> {
    use world::courses::{self, CourseOptions, Kinds};
    let CoursesAction::Generate(g) = args.action;
    let config = load_config(g.config.as_deref(), registry)?;
    let options = CourseOptions {
        pitch_deg: g.pitch_deg,
        kinds: Kinds {
            boxes: g.kinds.contains(&ObstacleKind::Boxes),
            cables: g.kinds.contains(&ObstacleKind::Cables),
        },
        impassable_share: g.impassable_share,
        run_up_m: g.run_up_m,
        lowest_m: config.perception.obstacle_min_height_m + courses::SEEN_MARGIN_M,
    };
    let made = courses::generate(g.count, g.seed, &options, &config.exo).map_err(anyhow::Error::msg)?;
    courses::write(&g.out, &made)?;
    let finishable = made.iter().filter(|c| c.certificate.finishable).count();
    eprintln!(
        "wrote {} courses ({finishable} finishable, {} impassable) and certificates.json to {}",
        made.len(),
        made.len() - finishable,
        g.out.display()
    );
    Ok(())
}
