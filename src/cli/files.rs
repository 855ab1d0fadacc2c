//! The commands on files: the demo, one step planned, a scenario rendered, the node's work
//! profiled, and the configuration printed or checked.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, bail};
use gait::pipeline::{self, GaitState};
use perception::io::load_cloud;
use planner_api::kinematics;
use robot::config::Config;
use world::{Scenario, plots};

use super::args::{ConfigArgs, DemoArgs, InputArgs, PlanArgs, ProfileArgs, SceneArgs};
use super::{load_config, say};
use crate::registry::Registry;
use crate::report;

/// The gait state of `plan` on a cloud, before `--swing` and `--support-heel-m`.
const DEFAULT_GAIT: GaitState = GaitState {
    swing: kinematics::DEFAULT_SWING,
    support_heel_y_m: kinematics::DEFAULT_SUPPORT_HEEL_Y_M,
    goal_y_m: None,
};

/// The embedded default scenario: thesis experiment (a).
const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/thesis-a.toml");

pub(super) fn demo(args: DemoArgs, registry: &Registry) -> anyhow::Result<()> {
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

pub(super) fn plan(args: PlanArgs, registry: &Registry) -> anyhow::Result<()> {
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

pub(super) fn profile(args: ProfileArgs, registry: &Registry) -> anyhow::Result<()> {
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

pub(super) fn scene(args: SceneArgs) -> anyhow::Result<()> {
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

/// `exoplan config`: the documented defaults (as TOML, or as the Markdown reference), or a
/// file checked.
pub(super) fn config(args: ConfigArgs, registry: &Registry) -> anyhow::Result<()> {
    if args.action.print_default {
        let toml = registry.default_toml();
        if args.markdown {
            say(&format!(
                "# Configuration\n\nOne TOML file; every key is optional and takes the value shown. \
                 Unknown keys and out-of-range values are errors naming the key. Generated by \
                 `exoplan config --print-default --markdown`; `exoplan config --print-default` \
                 prints the same as a file to start from, and `exoplan config --check FILE` \
                 validates one.\n\n```toml\n{toml}```\n"
            ))?;
        } else {
            say(&toml)?;
        }
    } else if let Some(path) = args.action.check {
        load_config(Some(&path), registry)
            .with_context(|| format!("config check failed for {}", path.display()))?;
        say(&format!("{}: ok\n", path.display()))?;
    }
    Ok(())
}
