//! The pipeline: cloud (+ gait state) → foothold analysis → swing problem → plan → IK →
//! joint trajectory, returning every stage's result and time. The nodes, the study
//! harness, the CLI and the examples all call [`run`] (or [`plan_step`] on an analysis).
//! It takes only what it needs ([`Settings`]: the exoskeleton, its joint limits and
//! perception) and returns a typed [`Error`], so a program embedding it can match on why.

use std::time::Instant;

use perception::{FootholdAnalysis, PerceptionError, PerceptionSettings, PointCloud, Verdict, analyze};
use planner_api::kinematics::Side;
use planner_api::safe_step::{SafeStep, StepRequest, plan_safe_step};
use planner_api::{Checked, ExoParams, JointLimits, PlanError, SwingPlanner, SwingProblem};

/// What the pipeline reads: the `[exo]`, `[joints]` and `[perception]` sections (see
/// `robot::config::Config::pipeline`).
#[derive(Debug, Clone, Copy)]
pub struct Settings<'a> {
    /// The user's and the exoskeleton's parameters.
    pub exo: &'a Checked<ExoParams>,
    /// The joint limits the gates enforce.
    pub joints: &'a Checked<JointLimits>,
    /// Perception's settings.
    pub perception: &'a Checked<PerceptionSettings>,
}

/// Why the pipeline produced no result at all. A blocked track or an infeasible step is
/// not an error: it is a [`Step`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The gait state's support heel is not a finite number within
    /// [`planner_api::kinematics::MAX_SUPPORT_HEEL_Y_M`] of the pelvis.
    #[error("gait state: support heel y = {0} m is not a finite number within ±1 m of the pelvis")]
    SupportHeel(f64),
    /// Perception refused the cloud (too few points, no floor, bad settings, ...).
    #[error("perception: {0}")]
    Perception(#[from] PerceptionError),
    /// The step cannot even be posed (a goal beyond any step, bad parameters).
    #[error("the step cannot be posed: {0}")]
    Problem(#[source] PlanError),
}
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

/// The step, planned or not.
#[derive(Debug, Clone)]
pub enum Step {
    /// A step that passed every gate (legs, floor, joint limits and rates): its problem,
    /// plan, kinematics and what the gates measured.
    Planned(Box<SafeStep>),
    /// The swing track is blocked or has no valid foothold: no step is planned into it.
    Blocked {
        /// The track's verdict.
        verdict: Verdict,
    },
    /// No admissible step: the planner, the kinematics or a gate says why.
    Infeasible {
        /// The problem as first posed, when one could be built.
        problem: Option<Box<SwingProblem>>,
        /// Why.
        error: PlanError,
    },
}

/// Wall time of the stages after perception (s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PipelineTimings {
    /// Planning, IK and the gates, re-plans included.
    pub plan_s: f64,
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
    settings: Settings<'_>,
    planner: &dyn SwingPlanner,
) -> Result<PipelineOutput, Error> {
    let max = planner_api::kinematics::MAX_SUPPORT_HEEL_Y_M;
    if !(gait.support_heel_y_m.is_finite() && gait.support_heel_y_m.abs() <= max) {
        return Err(Error::SupportHeel(gait.support_heel_y_m));
    }
    let t0 = Instant::now();
    let analysis = analyze(cloud, settings.exo, settings.perception)?;
    let (step, mut timings) = plan_step(&analysis, gait, settings, planner)?;
    timings.total_s = t0.elapsed().as_secs_f64();
    Ok(PipelineOutput {
        analysis,
        gait: *gait,
        step,
        timings,
    })
}

/// The stages after perception: the gated step ([`plan_safe_step`]: plan, IK, legs,
/// floor, joint limits and rates, with time scaling and margin re-planning). Borrows the
/// analysis, so a study can plan one analysis with several backends without copying it;
/// `total_s` of the timings covers only these stages.
pub fn plan_step(
    analysis: &FootholdAnalysis,
    gait: &GaitState,
    settings: Settings<'_>,
    planner: &dyn SwingPlanner,
) -> Result<(Step, PipelineTimings), Error> {
    let t0 = Instant::now();
    let track_of = |side: Side| analysis.track(side);
    let track = track_of(gait.swing);
    let mut timings = PipelineTimings::default();
    let goal = match (gait.goal_y_m, track.verdict, track.foothold_y_m) {
        (_, Verdict::Blocked | Verdict::Drop, _) => None,
        (Some(g), _, _) => Some(g),
        (None, _, Some(y)) => Some(y),
        (None, _, None) => None,
    };
    let step = match goal {
        None => Step::Blocked {
            verdict: track.verdict,
        },
        Some(goal) => {
            let request = StepRequest {
                swing: gait.swing,
                support_heel_y_m: gait.support_heel_y_m,
                goal_y_m: goal,
                swing_profile: &track.profile,
                support_profile: &track_of(gait.swing.other()).profile,
            };
            let planned = plan_safe_step(settings.exo, settings.joints, planner, &request);
            timings.plan_s = t0.elapsed().as_secs_f64();
            match planned {
                Ok(step) => Step::Planned(Box::new(step)),
                Err(error) => {
                    // The problem as first posed, for the report; input it cannot even
                    // pose (a goal beyond any step, a non-finite heel) is an error, not an
                    // infeasible step.
                    let problem = SwingProblem::from_gait(
                        settings.exo,
                        gait.support_heel_y_m,
                        goal,
                        track.profile.clone(),
                    )
                    .map_err(Error::Problem)?;
                    Step::Infeasible {
                        problem: Some(Box::new(problem)),
                        error,
                    }
                }
            }
        }
    };
    timings.total_s = t0.elapsed().as_secs_f64();
    Ok((step, timings))
}

impl Step {
    /// The gated step, when one was planned.
    pub fn planned(&self) -> Option<&SafeStep> {
        match self {
            Step::Planned(s) => Some(s),
            _ => None,
        }
    }

    /// Why there is no step, `None` when one was planned.
    pub fn error(&self) -> Option<&PlanError> {
        match self {
            Step::Infeasible { error, .. } => Some(error),
            _ => None,
        }
    }
}
