//! The LCM processes: the planner node, the joint controller, the simulated world and the
//! camera.

use anyhow::{Context, bail};
use gait::GaitState;
use perception::io::load_cloud;
use robot::config::Config;
use world::Scenario;

use super::args::{CameraArgs, NodeArgs, PidArgs, SimArgs};
use super::{load_config, say};
use crate::registry::Registry;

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

pub(super) fn node(args: NodeArgs, registry: &Registry) -> anyhow::Result<()> {
    let mut config = load_config(args.process.config.as_deref(), registry)?;
    if let Some(b) = args.backend {
        config.planner.backend = b;
    }
    let planner = registry.build(&config.planner)?;
    let url = args.process.url.clone().unwrap_or_else(|| config.lcm_url());
    let lcm = lcm_transport::Lcm::with_recv_buffer(&url, Some(robot::node::RECV_BUF_BYTES))
        .with_context(|| format!("opening LCM at {url}"))?;
    robot::node::run(
        &config,
        &lcm,
        planner.as_ref(),
        duration(args.process.duration_s)?,
    )
}

pub(super) fn pid(args: PidArgs, registry: &Registry) -> anyhow::Result<()> {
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

pub(super) fn sim(args: SimArgs, registry: &Registry) -> anyhow::Result<bool> {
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

pub(super) fn camera(args: CameraArgs, registry: &Registry) -> anyhow::Result<()> {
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
