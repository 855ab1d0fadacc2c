//! The swing height constrained above the enlarged obstacle and optimised for smoothness
//! as a convex QP solved by Clarabel, as a `planner_api::SwingPlanner`; and the thesis's
//! own curve family solved exactly ([`thesis`], `qp-thesis`).
//!
//! y(t) is the shared smoothstep with its lift-off delay (fixed, or chosen by argmin's
//! golden-section search); z(τ) is, by `shape`, one Bezier curve or the thesis's
//! `cubicpolytraj` — cubic pieces through waypoints whose heights (and velocities) are the
//! variables. Either way z is Bezier pieces linear in the variables, whose clearance above
//! f2 is certified between samples by the convex hull of their restriction to
//! sub-intervals, so the dense referee finds no violation (see [`qp`]). Clarabel's statuses map onto `PlanStatus` and
//! `PlanError`: solved → optimal, almost solved → approximate (if the referee agrees),
//! primal infeasible → infeasible, anything else → solver failed.
//!
//! It depends only on `planner-api`; it knows nothing of perception, other backends or
//! LCM.

mod basis;
pub mod bezier;
pub mod config;
pub mod curve;
pub mod qp;
mod search;
pub mod thesis;

use planner_api::Validate;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use clarabel::solver::SolverStatus;
use planner_api::{PlanError, PlanStats, PlanStatus, SwingPlan, SwingPlanner, SwingProblem};

pub use config::{Config, ConfigError, Delay, LinearSolver, Objective, Shape, Velocities};
pub use thesis::{Certified, THESIS_DOCUMENTED_DEFAULTS, ThesisConfig, ThesisOptimum};

/// [`Config`]'s defaults as a TOML section body, every key commented: what
/// `exoplan config --print-default` prints under `[planner.qp]`.
pub const DOCUMENTED_DEFAULTS: &str = include_str!("../default-config.toml");
use basis::Basis;
use curve::BezierSwing;
use qp::Solved;

/// The QP backend.
#[derive(Debug, Clone)]
pub struct QpPlanner {
    config: Config,
    basis: Basis,
    bounds: qp::Bounds,
    cache: qp::SolverCache,
    name: String,
}

impl QpPlanner {
    /// A planner with validated settings; the objective's matrices are built here, once.
    pub fn new(config: Config) -> Result<Self, ConfigError> {
        config.validate()?;
        let basis = Basis::new(&config);
        Ok(Self {
            bounds: qp::Bounds::new(&basis, &config),
            cache: qp::SolverCache::default(),
            basis,
            config,
            name: "qp".to_owned(),
        })
    }

    /// The same planner under another name (its plans carry it): how a registry lists
    /// one shape as its own backend, e.g. `qp-cubic`.
    pub fn named(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The settings.
    pub fn config(&self) -> &Config {
        &self.config
    }

    fn solve_at(&self, problem: &SwingProblem, delay: f64) -> Result<Solved, PlanError> {
        qp::solve(
            &self.basis,
            &self.bounds,
            &self.cache,
            &self.config,
            &problem.with_lift_off_delay(delay)?,
        )
    }

    /// The delay with the lowest objective, by golden-section search.
    fn best_delay(&self, problem: &SwingProblem) -> Result<(f64, u64), PlanError> {
        let cost = |d: f64| match self.solve_at(problem, d) {
            Ok(s) if s.status == SolverStatus::Solved => s.objective,
            // Infeasible or failed delays are worse than any solved one.
            _ => 1e9,
        };
        let range = (self.config.delay_min, self.config.delay_max);
        search::golden_section(&cost, range, problem.timing().lift_off_delay, 1e-3, 40)
    }
}

fn failed(solver: &str, e: &dyn std::fmt::Display) -> PlanError {
    PlanError::SolverFailed {
        solver: solver.to_owned(),
        status: e.to_string(),
    }
}

impl SwingPlanner for QpPlanner {
    fn name(&self) -> &str {
        &self.name
    }

    fn plan(&self, problem: &SwingProblem) -> Result<SwingPlan, PlanError> {
        let started = Instant::now();
        problem.check_feasible()?;
        let (delay, searches) = match self.config.delay {
            Delay::Fixed => (problem.timing().lift_off_delay, 0),
            Delay::Optimize => self.best_delay(problem)?,
        };
        let problem = &problem.with_lift_off_delay(delay)?;
        let solved = self.solve_at(problem, delay)?;
        let status = match solved.status {
            SolverStatus::Solved => PlanStatus::Optimal,
            SolverStatus::AlmostSolved => PlanStatus::Approximate,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Err(PlanError::Infeasible {
                    reason: format!(
                        "no {} with the lift-off delay {delay:.3} stays above the enlarged obstacle under the \
                         max step height (certified over {} sub-intervals)",
                        self.basis.describe(),
                        solved.certified_intervals
                    ),
                });
            }
            other => return Err(failed("clarabel", &format!("{other:?}"))),
        };
        let curve = BezierSwing::piecewise(problem.y_trajectory()?, self.basis.breaks(), solved.pieces);
        let mut params = BTreeMap::from([
            ("lift_off_delay".to_owned(), delay),
            ("objective".to_owned(), solved.objective),
        ]);
        match self.config.shape {
            Shape::Bezier => params.insert("degree".to_owned(), self.config.degree as f64),
            Shape::Cubic => params.insert("waypoints".to_owned(), self.config.waypoints as f64),
        };
        let stats = PlanStats {
            iterations: u64::from(solved.iterations),
            rejected_samples: 0,
            solve_time_s: started.elapsed().as_secs_f64(),
            extra: BTreeMap::from([
                ("rows".to_owned(), solved.rows as f64),
                (
                    "certified_intervals".to_owned(),
                    solved.certified_intervals as f64,
                ),
                ("delay_search_iterations".to_owned(), searches as f64),
                ("setup_reused".to_owned(), f64::from(u8::from(solved.reused))),
            ]),
        };
        SwingPlan::judged(&self.name, status, Arc::new(curve), problem, params, stats)
    }
}
