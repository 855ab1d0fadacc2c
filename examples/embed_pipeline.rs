//! exoplan as a library inside another program: load a cloud, run the pipeline with the
//! settings it needs (no LCM, PID or node sections), and match on its typed outcome.
//!
//! ```text
//! cargo run --example embed_pipeline -- CLOUD.pcd [SUPPORT_HEEL_Y_M]
//! ```
//!
//! Exit status: 0 when a step is planned, 2 when the track is blocked or no safe step
//! exists, 1 when the input cannot be used (unreadable file, no floor, bad heel).

use std::path::PathBuf;
use std::process::ExitCode;

use exoplan::pipeline::{self, GaitState, Settings, Step};
use perception::PerceptionSettings;
use perception::io::load_cloud;
use planner_api::kinematics::Side;
use planner_api::{ExoParams, JointLimits};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next().map(PathBuf::from) else {
        eprintln!("usage: embed_pipeline CLOUD.pcd [SUPPORT_HEEL_Y_M]");
        return ExitCode::FAILURE;
    };
    let support_heel_y_m = match args.next().map(|s| s.parse::<f64>()) {
        None => 0.2,
        Some(Ok(y)) => y,
        Some(Err(e)) => {
            eprintln!("support heel: {e}");
            return ExitCode::FAILURE;
        }
    };
    let cloud = match load_cloud(&path) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("cannot load {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    };
    // The exoskeleton, its joints and its camera: here the defaults; a lab sets its own.
    let (exo, joints, perception) = (
        planner_api::Checked::<ExoParams>::default(),
        planner_api::Checked::<JointLimits>::default(),
        planner_api::Checked::<PerceptionSettings>::default(),
    );
    let settings = Settings {
        exo: &exo,
        joints: &joints,
        perception: &perception,
    };
    let planner = match backend_qp::QpPlanner::new(backend_qp::Config::default()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("planner: {e}");
            return ExitCode::FAILURE;
        }
    };
    let gait = GaitState {
        swing: Side::Right,
        support_heel_y_m,
        goal_y_m: None,
    };
    match pipeline::run(&cloud, &gait, settings, &planner) {
        Ok(out) => match out.step {
            Step::Planned(step) => {
                let plan = step.plan();
                println!(
                    "planned: {} swing to y = {:.3} m, peak {:.3} m, {} joint samples",
                    gait.swing,
                    step.problem().goal_y_m(),
                    plan.peak_height_m(),
                    step.kinematics().joints.t_s.len()
                );
                ExitCode::SUCCESS
            }
            Step::Blocked { verdict } => {
                println!("blocked: the {} track is {verdict}", gait.swing);
                ExitCode::from(2)
            }
            Step::Infeasible { error, .. } => {
                println!("infeasible: {error}");
                ExitCode::from(2)
            }
        },
        Err(pipeline::Error::Perception(e)) => {
            println!("perception refused the cloud: {e}");
            ExitCode::FAILURE
        }
        Err(e) => {
            println!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
