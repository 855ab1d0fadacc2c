//! `exoplan bench`: the comparative study of trajectory generators. For each scenario,
//! perception runs once and every backend plans the same swing problem; each result is
//! judged by the shared referee and the leg referee and measured ([`metrics`]).
//! Parallel over scenarios; the results (all but wall times) do not depend on `--jobs`.

pub mod folder;
pub mod metrics;
pub mod output;
pub mod shard;
pub mod stats;
pub mod suite;
pub mod walks;
pub mod walks_summary;

use anyhow::Context;
use gait::{GaitState, Step, StepStatus, pipeline::plan_step};
use indicatif::{ProgressBar, ProgressStyle};
use perception::analyze;
use planner_api::SwingPlanner;
use rayon::prelude::*;
use robot::config::Config;

use crate::Scenario;

/// Builds a planner by its backend's name, as the composition root's registry does.
pub type Planners<'a> = dyn Fn(&str) -> anyhow::Result<Box<dyn SwingPlanner>> + Sync + 'a;

/// One scenario × backend.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Scenario name.
    pub scenario: String,
    /// Backend name.
    pub backend: String,
    /// The step's status.
    pub status: StepStatus,
    /// Referee clearance above f2 (m).
    pub clearance_m: Option<f64>,
    /// Leg referee: thigh, shank and sole of both legs to the raw obstacle (m).
    pub leg_clearance_m: Option<f64>,
    /// Lowest point of the swing sole above the floor (m).
    pub floor_clearance_m: Option<f64>,
    /// The swing's duration after time scaling (s).
    pub duration_s: Option<f64>,
    /// Whether the gates had to lengthen the swing for the rate limit.
    pub stretched: Option<bool>,
    /// Why no step was planned (the planner's or a gate's words), `None` when planned.
    pub reason: Option<String>,
    /// Whether the joint controller would refuse the published trajectory (must never be
    /// true: the gates enforce the controller's own limits).
    pub controller_refuses: Option<bool>,
    /// Peak centroid height (m).
    pub peak_m: Option<f64>,
    /// Goal − start (m).
    pub step_length_m: Option<f64>,
    /// Length of the centroid path (m).
    pub path_length_m: Option<f64>,
    /// ∫ |a|² dt of the centroid (m²/s³).
    pub int_sq_acc: Option<f64>,
    /// ∫ |j|² dt of the centroid (m²/s⁵).
    pub int_sq_jerk: Option<f64>,
    /// Largest joint rate (rad/s).
    pub max_joint_speed_rad_s: Option<f64>,
    /// Backend iterations.
    pub iterations: Option<u64>,
    /// Backend wall time (s).
    pub solve_time_s: Option<f64>,
    /// Wall time of the whole step after perception: swing problem, plans, IK and the
    /// gates, re-plans included (s).
    pub step_time_s: Option<f64>,
    /// Centroid path `(y, z)` for the sagittal plot, and the raw/enlarged profiles.
    pub path: Vec<(f64, f64)>,
    /// Raw obstacle runs `(y_lo, y_hi, z)`.
    pub obstacle: Vec<(f64, f64, f64)>,
    /// Enlarged obstacle runs.
    pub enlarged: Vec<(f64, f64, f64)>,
}

impl Row {
    fn empty(scenario: &str, backend: &str, status: StepStatus) -> Self {
        Self {
            scenario: scenario.to_owned(),
            backend: backend.to_owned(),
            status,
            clearance_m: None,
            leg_clearance_m: None,
            floor_clearance_m: None,
            duration_s: None,
            stretched: None,
            reason: None,
            controller_refuses: None,
            peak_m: None,
            step_length_m: None,
            path_length_m: None,
            int_sq_acc: None,
            int_sq_jerk: None,
            max_joint_speed_rad_s: None,
            iterations: None,
            solve_time_s: None,
            step_time_s: None,
            path: Vec::new(),
            obstacle: Vec::new(),
            enlarged: Vec::new(),
        }
    }

    /// True when the backend returned a trajectory.
    pub fn planned(&self) -> bool {
        self.peak_m.is_some()
    }
}

/// The planner's time of a planned step.
fn solve_time(step: &Step) -> Option<f64> {
    match step {
        Step::Planned(s) => Some(s.plan().stats().solve_time_s),
        _ => None,
    }
}

fn evaluate(
    name: &str,
    scenario: &Scenario,
    config: &Config,
    planners: &Planners<'_>,
    backends: &[String],
    repeats: usize,
) -> anyhow::Result<Vec<Row>> {
    let render = scenario.render();
    let gait = GaitState::from(&scenario.walker);
    let analysis = match analyze(&render.cloud, &config.exo, &config.perception) {
        Ok(a) => a,
        Err(_) => {
            return Ok(backends
                .iter()
                .map(|b| Row::empty(name, b, StepStatus::PerceptionFailed))
                .collect());
        }
    };
    backends
        .iter()
        .map(|b| {
            let planner = planners(b)?;
            let (step, timings) = plan_step(&analysis, &gait, config.pipeline(), planner.as_ref())?;
            // The same plan again, warm: its times are the median of all.
            let mut solve_times = vec![solve_time(&step)];
            let mut step_times = vec![timings.total_s];
            for _ in 1..repeats {
                let (again, t) = plan_step(&analysis, &gait, config.pipeline(), planner.as_ref())?;
                solve_times.push(solve_time(&again));
                step_times.push(t.total_s);
            }
            let solve_times: Vec<f64> = solve_times.into_iter().flatten().collect();
            let solve_time_s = output::quantile(&solve_times, 0.5);
            let step_time_s = output::quantile(&step_times, 0.5).unwrap_or(timings.total_s);
            Ok(match &step {
                Step::Blocked { verdict } => Row::empty(name, b, StepStatus::from(*verdict)),
                Step::Infeasible { error, .. } => Row {
                    reason: Some(error.to_string()),
                    ..Row::empty(name, b, StepStatus::Infeasible)
                },
                Step::Planned(step) => {
                    let (problem, plan, kinematics, r) =
                        (step.problem(), step.plan(), step.kinematics(), step.report());
                    let (acc, jerk, length) = metrics::curve_integrals(plan.trajectory().curve());
                    let message = robot::messages::trajectory_to_msg(&kinematics.joints, 0);
                    Row {
                        status: plan.status().into(),
                        clearance_m: plan.clearance().min_clearance_m,
                        leg_clearance_m: r.leg_clearance_m(),
                        floor_clearance_m: Some(r.floor_clearance_m),
                        duration_s: Some(r.duration_s),
                        stretched: Some(r.duration_s > config.exo.step_duration_s),
                        controller_refuses: Some(controller::admissible(&config.joints, &message).is_err()),
                        peak_m: Some(plan.peak_height_m()),
                        step_length_m: Some(problem.goal_y_m() - problem.start_y_m()),
                        path_length_m: Some(length),
                        int_sq_acc: Some(acc),
                        int_sq_jerk: Some(jerk),
                        max_joint_speed_rad_s: Some(metrics::max_joint_speed(&kinematics.joints)),
                        iterations: Some(plan.stats().iterations),
                        solve_time_s,
                        step_time_s: Some(step_time_s),
                        path: plan
                            .trajectory()
                            .samples()
                            .iter()
                            .map(|s| (s.y_m, s.z_m))
                            .collect(),
                        obstacle: problem.profile().runs(),
                        enlarged: problem.enlarged().runs(),
                        ..Row::empty(name, b, StepStatus::Planned)
                    }
                }
            })
        })
        .collect()
}

/// A progress bar over `len` items called `what`, with the time elapsed and an ETA, on the
/// terminal when `show` (hidden otherwise, and by indicatif when stderr is no terminal).
pub(crate) fn progress_bar(len: usize, what: &str, show: bool) -> ProgressBar {
    let bar = if show {
        ProgressBar::new(len as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} elapsed, ETA {{eta}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Runs every backend on every scenario with `jobs` threads, each step planned `repeats`
/// times by one planner (the times the median: the planner warm, as in the node); rows in
/// scenario order.
pub fn run(
    scenarios: &[(String, Scenario)],
    config: &Config,
    planners: &Planners<'_>,
    backends: &[String],
    jobs: usize,
    repeats: usize,
    progress: bool,
) -> anyhow::Result<Vec<Row>> {
    for b in backends {
        planners(b).with_context(|| format!("--backends {b}"))?;
    }
    let bar = progress_bar(scenarios.len(), "scenarios", progress);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs.max(1)).build()?;
    let rows: anyhow::Result<Vec<Vec<Row>>> = pool.install(|| {
        scenarios
            .par_iter()
            .map(|(name, s)| {
                let r = evaluate(name, s, config, planners, backends, repeats)
                    .with_context(|| format!("scenario {name}"));
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    Ok(rows?.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strip_times(rows: &[Row]) -> Vec<Row> {
        rows.iter()
            .map(|r| Row {
                solve_time_s: r.solve_time_s.map(|_| 0.0),
                step_time_s: r.step_time_s.map(|_| 0.0),
                ..r.clone()
            })
            .collect()
    }

    /// The two built-in backends the tests compare, by name.
    fn planners(name: &str) -> anyhow::Result<Box<dyn SwingPlanner>> {
        Ok(match name {
            "random" => Box::new(backend_random::RandomPlanner::new(
                backend_random::Config::default(),
            )?),
            "qp" => Box::new(backend_qp::QpPlanner::new(backend_qp::Config::default())?),
            other => anyhow::bail!("unknown planner backend `{other}`"),
        })
    }

    #[test]
    fn results_do_not_depend_on_jobs() {
        let scenarios = suite::random(6, 9);
        let config = Config::default();
        let backends = vec!["random".to_owned(), "qp".to_owned()];
        let one = run(&scenarios, &config, &planners, &backends, 1, 1, false).unwrap();
        let two = run(&scenarios, &config, &planners, &backends, 2, 1, false).unwrap();
        assert_eq!(one.len(), 12);
        assert_eq!(strip_times(&one), strip_times(&two));
        // Nor on the repeats, which only time the same plans again.
        let again = run(&scenarios, &config, &planners, &backends, 1, 3, false).unwrap();
        assert_eq!(strip_times(&one), strip_times(&again));
        // Every planned step clears the enlarged obstacle.
        assert!(one.iter().filter_map(|r| r.clearance_m).all(|c| c >= -1e-9));
    }

    #[test]
    fn unknown_backends_are_rejected_up_front() {
        let err = run(
            &suite::random(1, 1),
            &Config::default(),
            &planners,
            &["warp".to_owned()],
            1,
            1,
            false,
        )
        .unwrap_err();
        let text = format!("{err:#}");
        assert!(
            text.contains("--backends warp") && text.contains("unknown planner backend"),
            "{text}"
        );
    }
}
