//! The pipeline: cloud (+ gait state) → foothold analysis → swing problem → plan → IK →
//! joint trajectory, returning every stage's result and time. The nodes, the study
//! harness, the CLI and the examples all call [`run`].

use std::time::Instant;

use perception::{FootholdAnalysis, PointCloud, Verdict, analyze};
use planner_api::kinematics::{Side, StepKinematics, solve_step};
use planner_api::referee::{LegClearance, leg_clearance};
use planner_api::{PlanError, SwingPlan, SwingPlanner, SwingProblem};

use crate::config::Config;

/// Samples of the joint trajectory (10 ms over a 1 s swing).
pub const JOINT_SAMPLES: usize = 101;

/// Where the walker stands when the step starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitState {
    /// The leg that swings.
    pub swing: Side,
    /// The support heel's y (m).
    pub support_heel_y_m: f64,
    /// A fixed goal for the swing centroid (m) instead of perception's foothold.
    pub goal_y_m: Option<f64>,
}

impl From<&perception::Walker> for GaitState {
    /// A scenario's walker: its swing leg, support heel and goal, if it fixes one.
    fn from(w: &perception::Walker) -> Self {
        Self {
            swing: w.swing,
            support_heel_y_m: w.support_heel_y_m,
            goal_y_m: w.goal_y_m,
        }
    }
}

/// The step, planned or not.
#[derive(Debug, Clone)]
pub enum Step {
    /// A trajectory, with its kinematics and the leg referee's verdict.
    Planned {
        /// The problem solved.
        problem: Box<SwingProblem>,
        /// The backend's plan.
        plan: Box<SwingPlan>,
        /// Both legs and the joint trajectory.
        kinematics: Box<StepKinematics>,
        /// Sole and shank against the raw obstacle.
        leg: LegClearance,
    },
    /// The swing track is blocked or has no valid foothold: no step is planned into it.
    Blocked {
        /// The track's verdict.
        verdict: Verdict,
    },
    /// No trajectory: the planner or the kinematics says why.
    Infeasible {
        /// The problem, when one was built.
        problem: Option<Box<SwingProblem>>,
        /// Why.
        error: PlanError,
    },
}

/// Wall time of the stages after perception (s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PipelineTimings {
    /// Building the swing problem.
    pub problem_s: f64,
    /// The backend's plan.
    pub plan_s: f64,
    /// IK and the leg referee.
    pub kinematics_s: f64,
    /// From the cloud in memory to the joint trajectory.
    pub total_s: f64,
}

/// Everything the pipeline produced.
#[derive(Debug, Clone)]
pub struct PipelineOutput {
    /// Perception's result.
    pub analysis: FootholdAnalysis,
    /// The gait state used.
    pub gait: GaitState,
    /// The step.
    pub step: Step,
    /// Timings.
    pub timings: PipelineTimings,
}

/// Runs the whole pipeline on `cloud` with `planner`.
pub fn run(
    cloud: &PointCloud,
    gait: &GaitState,
    config: &Config,
    planner: &dyn SwingPlanner,
) -> anyhow::Result<PipelineOutput> {
    anyhow::ensure!(
        gait.support_heel_y_m.is_finite(),
        "support heel y = {} is not finite",
        gait.support_heel_y_m
    );
    let t0 = Instant::now();
    let analysis = analyze(cloud, &config.exo, &config.perception)?;
    let (step, mut timings) = plan_step(&analysis, gait, config, planner)?;
    timings.total_s = t0.elapsed().as_secs_f64();
    Ok(PipelineOutput {
        analysis,
        gait: *gait,
        step,
        timings,
    })
}

/// The stages after perception: swing problem, plan, IK, leg referee. Borrows the
/// analysis, so a study can plan one analysis with several backends without copying it;
/// `total_s` of the timings covers only these stages.
pub fn plan_step(
    analysis: &FootholdAnalysis,
    gait: &GaitState,
    config: &Config,
    planner: &dyn SwingPlanner,
) -> anyhow::Result<(Step, PipelineTimings)> {
    let t0 = Instant::now();
    let track = &analysis.tracks[usize::from(gait.swing == Side::Right)];
    let mut timings = PipelineTimings::default();
    let goal = match (gait.goal_y_m, track.verdict, track.foothold_y_m) {
        (_, Verdict::Blocked, _) => None,
        (Some(g), _, _) => Some(g),
        (None, _, Some(y)) => Some(y),
        (None, _, None) => None,
    };
    let step = match goal {
        None => Step::Blocked {
            verdict: track.verdict,
        },
        Some(goal) => {
            let t1 = Instant::now();
            let problem =
                SwingProblem::from_gait(&config.exo, gait.support_heel_y_m, goal, track.profile.clone())?;
            let t2 = Instant::now();
            timings.problem_s = (t2 - t1).as_secs_f64();
            let planned = planner.plan(&problem);
            let t3 = Instant::now();
            timings.plan_s = (t3 - t2).as_secs_f64();
            let step = match planned {
                Err(error) => Step::Infeasible {
                    problem: Some(Box::new(problem)),
                    error,
                },
                Ok(plan) => {
                    let curve = plan.trajectory.curve();
                    match solve_step(
                        &config.exo,
                        gait.swing,
                        gait.support_heel_y_m,
                        curve,
                        JOINT_SAMPLES,
                    ) {
                        Err(error) => Step::Infeasible {
                            problem: Some(Box::new(problem)),
                            error,
                        },
                        Ok(kinematics) => {
                            let leg = leg_clearance(
                                kinematics.poses.iter().map(|p| (p.t_s, &p.swing)),
                                problem.profile(),
                            );
                            Step::Planned {
                                problem: Box::new(problem),
                                plan: Box::new(plan),
                                kinematics: Box::new(kinematics),
                                leg,
                            }
                        }
                    }
                }
            };
            timings.kinematics_s = t3.elapsed().as_secs_f64();
            step
        }
    };
    timings.total_s = t0.elapsed().as_secs_f64();
    Ok((step, timings))
}
